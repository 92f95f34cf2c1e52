#include "node/devices/sim_dslr.h"

#include <spdlog/spdlog.h>
#include <sys/resource.h>
#include <unistd.h>

#include <chrono>
#include <cstdio>
#include <random>

namespace hair::node {
namespace {

// The still world's scene is the base scene; its view is cached under this generation.
constexpr int64_t kStillWorld = 0;

sim::Frame RenderView(const sim::Scene& scene, const StationCalibration& station) {
  sim::Frame f = sim::RenderDslrView(scene, station);
  f.material = {};  // exposures need the colour, and the depth and hair coverage for the lens blur
  return f;
}

}  // namespace

SimDslr::SimDslr(const SimStationScene& base) : base_(base), scenes_(base) {
  thread_ = std::thread([this] { Loop(); });
}

SimDslr::~SimDslr() {
  {
    std::lock_guard<std::mutex> lock(mu_);
    stop_ = true;
  }
  cv_.notify_all();
  thread_.join();
}

std::string SimDslr::Describe() const { return "simulated Canon 500D class, 20 mm"; }

bool SimDslr::ViewReadyFor(int64_t generation) const {
  std::lock_guard<std::mutex> lock(mu_);
  return view_ && view_generation_ == generation;
}

Result<SimDslr::View> SimDslr::ViewFor(const sim::SimWorld& world) {
  std::lock_guard<std::mutex> render(render_mu_);
  {
    std::lock_guard<std::mutex> lock(mu_);
    if (view_ && view_generation_ == world.generation) return view_;
  }
  View view;
  if (changing()) {
    HAIR_ASSIGN_OR_RETURN(sim::Scene scene, scenes_.SceneFor(world));
    view = std::make_shared<sim::Frame>(RenderView(scene, base_.station()));
  } else {
    view = std::make_shared<sim::Frame>(RenderView(base_.scene, base_.station()));
  }
  std::lock_guard<std::mutex> lock(mu_);
  view_ = view;
  view_generation_ = world.generation;
  return view;
}

Result<DslrStill> SimDslr::Expose(const sim::Frame& view, uint64_t exposure) const {
  sim::StationRenderOptions ro;
  std::mt19937_64 rng(base_.uri.seed * 1000 + exposure);
  DslrStill s;
  HAIR_ASSIGN_OR_RETURN(s.jpeg, sim::ExposeDslrJpeg(view, ro, rng));
  s.width = base_.station().dslr.width;
  s.height = base_.station().dslr.height;
  char aperture[16];
  std::snprintf(aperture, sizeof aperture, "f/%.3g", ro.dslr_sensor.f_number);
  s.settings = {{"iso", std::to_string(int(ro.dslr_sensor.iso))}, {"shutter", "1/125"}, {"aperture", aperture}, {"model", Describe()}};
  return s;
}

Result<DslrStill> SimDslr::Capture() {
  if (changing()) {
    HAIR_ASSIGN_OR_RETURN(sim::SimWorld world, sim::ReadSimWorld(base_.uri.world));
    HAIR_ASSIGN_OR_RETURN(View view, ViewFor(world));
    uint64_t exposure;
    {
      std::lock_guard<std::mutex> lock(mu_);
      exposure = ++exposures_;
    }
    return Expose(*view, exposure);
  }
  std::unique_lock<std::mutex> lock(mu_);
  cv_.wait(lock, [this] { return next_.has_value() || stop_; });
  if (!next_) return Status(StatusCode::kCancelled, "the simulated DSLR is shutting down");
  Result<DslrStill> still = std::move(*next_);
  next_.reset();
  lock.unlock();
  cv_.notify_all();
  return still;
}

void SimDslr::Loop() {
  // A real DSLR renders and encodes in the camera, not on the station PC. Here that work shares
  // the PC with the Kinect's stream, so it runs at a lower priority: an exposure ahead, made just
  // after a trigger, must not delay the depth frames around it (a frame late by more than half a
  // period is a skew the rig would not have). A failure only leaves the default priority.
  if (setpriority(PRIO_PROCESS, static_cast<id_t>(gettid()), 10) != 0)
    spdlog::debug("station {}: simulated DSLR: could not lower its render thread's priority", base_.uri.station_id);
  std::unique_lock<std::mutex> lock(mu_);
  while (!stop_) {
    lock.unlock();
    if (changing()) {
      auto world = sim::ReadSimWorld(base_.uri.world);
      if (world.ok() && !ViewReadyFor(world->generation)) {
        if (auto v = ViewFor(*world); !v.ok()) spdlog::warn("station {}: simulated DSLR: {}", base_.uri.station_id, v.status().message());
      }
      lock.lock();
      cv_.wait_for(lock, std::chrono::milliseconds(250), [this] { return stop_; });
      continue;
    }
    Result<DslrStill> still = Status(StatusCode::kInternal, "not exposed");
    sim::SimWorld still_world;
    still_world.generation = kStillWorld;
    auto view = ViewFor(still_world);
    uint64_t exposure;
    {
      std::lock_guard<std::mutex> l(mu_);
      exposure = ++exposures_;
    }
    if (view.ok())
      still = Expose(**view, exposure);
    else
      still = view.status();
    lock.lock();
    next_ = std::move(still);
    cv_.notify_all();
    cv_.wait(lock, [this] { return stop_ || !next_.has_value(); });
  }
}

}  // namespace hair::node
