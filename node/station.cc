#include "node/station.h"

#include <spdlog/spdlog.h>

#include <climits>
#include <cmath>
#include <deque>
#include <functional>
#include <future>
#include <mutex>
#include <optional>
#include <thread>
#include <pthread.h>
#include <sched.h>
#include <unistd.h>

#include <cstring>

#include "common/codec/depth_codec.h"
#include "common/codec/image_codec.h"
#include "common/core/clock.h"
#include "common/geometry/depth.h"
#include "common/net/clock_sync.h"
#include "common/net/convert.h"
#include "common/net/curve.h"
#include "common/sim/rig.h"
#include "node/devices/gphoto2_camera.h"
#include "node/devices/openni2_camera.h"
#include "node/devices/v4l2_camera.h"
#include "node/devices/usb_devices.h"
#include "node/frame_ring.h"
#include "node/openni2_driver/sim_station.h"

namespace hair::node {
namespace {

constexpr int64_t kFramePeriodNs = 33'333'333;

// A real still camera, shared by capture jobs that may overlap: one still at a time.
struct RealDslr {
  std::mutex mu;
  std::unique_ptr<DslrSource> source;
  std::string driver;
};

// The simulated DSLR's noise-free view, rendered again when the simulated world changes.
class SimDslrViews {
 public:
  explicit SimDslrViews(const SimStationScene& base) : base_(base), scenes_(base) {}
  Result<std::shared_ptr<const sim::Frame>> ViewFor(const SimWorld& world) {
    std::lock_guard<std::mutex> lock(mu_);
    if (view_ && generation_ == world.generation) return view_;
    HAIR_ASSIGN_OR_RETURN(sim::Scene scene, scenes_.SceneFor(world));
    sim::Frame f = sim::RenderDslrView(scene, base_.station());
    f.z_m = {};  // only the colour is needed for exposures
    f.material = {};
    f.hair_alpha = {};
    view_ = std::make_shared<sim::Frame>(std::move(f));
    generation_ = world.generation;
    return view_;
  }

 private:
  std::mutex mu_;
  const SimStationScene& base_;
  SimWorldScenes scenes_;
  std::shared_ptr<const sim::Frame> view_;
  int64_t generation_ = -1;
};

struct IrShot {
  std::vector<uint8_t> gray;
  int width = 0, height = 0;
};

struct CaptureOutput {
  v1::Envelope envelope;
  std::vector<std::string> blobs;
};

// Everything a capture job needs, copied so that it can run off the socket thread.
struct CaptureJob {
  v1::CaptureCommand command;
  uint64_t reply_to = 0;
  int station_id = 0;
  const FrameRing* ring = nullptr;
  ClockEstimate clock;
  const SimStationScene* sim = nullptr;
  // The simulated DSLR's view of the still scene, rendered once at start-up.
  std::shared_future<std::shared_ptr<const sim::Frame>> dslr_view;
  uint64_t exposure = 0;
  std::shared_ptr<RealDslr> real_dslr;
  // A simulated station in a changing world: its DSLR views, and the world generation the
  // camera's frames show.
  SimDslrViews* sim_dslr = nullptr;
  std::function<Result<int>()> device_world_generation;
  // Asks the camera thread for one IR frame (calibration captures).
  std::function<Result<IrShot>()> capture_ir;
};

CaptureOutput RunCapture(const CaptureJob& job) {
  CaptureOutput out;
  out.envelope.set_reply_to(job.reply_to);
  v1::CaptureResult* r = out.envelope.mutable_capture_result();
  r->set_capture_id(job.command.capture_id());
  r->set_station_id(uint32_t(job.station_id));
  r->set_depth_unit_m(kSessionDepthUnitM);
  auto fail = [&](const std::string& why) {
    r->set_ok(false);
    r->set_error(why);
    return out;
  };
  const int n = std::max(1, int(job.command.depth_frames()));
  const int64_t trigger = job.command.trigger_server_ns();
  const int64_t t_node = job.clock.ServerToNode(trigger);
  // Wait until the ring holds the frame nearest T and the n-1 after it (frames reach the ring a
  // little after they are taken), or give up two seconds after they should have arrived.
  // A busy PC drops frames, so wait for n frames rather than for n periods.
  // In a changing simulated world, the frames at T must show the world as it is at T.
  std::optional<SimWorld> world;
  if (job.sim && !job.sim->uri.world.empty()) {
    // The generation the camera shows now, a margin before T: if it changes before T, the frames
    // around T may mix the two worlds (colour lags depth by up to a frame).
    auto before = job.device_world_generation();
    if (!before.ok()) return fail(before.status().message());
    std::this_thread::sleep_until(std::chrono::steady_clock::time_point(std::chrono::nanoseconds(t_node)));
    auto w = ReadSimWorld(job.sim->uri.world);
    if (!w.ok()) return fail(w.status().message());
    world = *w;
    auto shown = job.device_world_generation();
    if (!shown.ok()) return fail(shown.status().message());
    if (*shown != world->generation || *before != *shown)
      return fail("the simulated world is at generation " + std::to_string(world->generation) + " but the camera still shows generation " +
                  std::to_string(*before) + (*before != *shown ? " (it changed just before T)" : "") + "; wait a second after moving the board");
  }
  // A real DSLR fires at T; its still waits in memory while the depth frames after T arrive.
  // The DSLR fires at T and its still is taken (a real camera's download, or the simulated
  // exposure) while the depth frames after T arrive.
  std::future<Result<DslrStill>> still;
  if (job.command.dslr() && job.real_dslr) {
    still = std::async(std::launch::async, [&job, t_node]() -> Result<DslrStill> {
      std::this_thread::sleep_until(std::chrono::steady_clock::time_point(std::chrono::nanoseconds(t_node)));
      std::lock_guard<std::mutex> lock(job.real_dslr->mu);
      auto s = job.real_dslr->source->Capture();
      if (!s.ok()) return s.status().WithContext("DSLR (" + job.real_dslr->source->Describe() + ")");
      return s;
    });
  } else if (job.command.dslr() && job.sim && (job.dslr_view.valid() || world)) {
    still = std::async(std::launch::async, [&job, &world]() -> Result<DslrStill> {
      std::shared_ptr<const sim::Frame> view;
      if (world) {
        HAIR_ASSIGN_OR_RETURN(view, job.sim_dslr->ViewFor(*world));
      } else {
        view = job.dslr_view.get();
      }
      sim::StationRenderOptions ro;
      std::mt19937_64 rng(job.sim->uri.seed * 1000 + job.exposure);
      DslrStill s;
      HAIR_ASSIGN_OR_RETURN(s.jpeg, sim::ExposeDslrJpeg(*view, ro, rng));
      s.width = job.sim->station().dslr.width;
      s.height = job.sim->station().dslr.height;
      s.settings = {{"iso", "100"}, {"shutter", "1/125"}, {"aperture", "f/8"}, {"model", "simulated Canon 500D class, 20 mm"}};
      return s;
    });
  }
  // Every way out of here waits for the still, which refers to this job.
  struct JoinStill {
    std::future<Result<DslrStill>>& f;
    ~JoinStill() {
      if (f.valid()) f.wait();
    }
  } join_still{still};
  const int64_t from = t_node - kFramePeriodNs / 2;
  const int64_t give_up = t_node + int64_t(n) * kFramePeriodNs + 2'000'000'000;
  while (MonotonicNs() < give_up && job.ring->CountSince(from) < size_t(n))
    std::this_thread::sleep_for(std::chrono::milliseconds(5));
  std::vector<RingFrame> frames = job.ring->Between(t_node - 3 * kFramePeriodNs, INT64_MAX);
  std::vector<int64_t> server_times;
  for (const auto& f : frames) server_times.push_back(job.clock.NodeToServer(f.node_time_ns));
  auto choice = ChooseFrames(server_times, trigger, n);
  if (!choice.ok()) {
    auto newest = job.ring->NewestTimeNs();
    return fail(choice.status().message() + " (ring holds " + std::to_string(job.ring->size()) + " frames, newest at node " +
                std::to_string(newest ? *newest * 1e-9 : 0.0) + " s; trigger at node " + std::to_string(t_node * 1e-9) + " s)");
  }
  std::vector<DepthImage> depth;
  for (size_t k = 0; k < choice->indices.size(); ++k) {
    const RingFrame& f = frames[choice->indices[k]];
    depth.push_back(f.depth);
    v1::FrameStamp* s = r->add_frames();
    s->set_kind(v1::DEVICE_KIND_DEPTH);
    s->set_device_timestamp_us(f.device_timestamp_us);
    s->set_server_time_ns(server_times[choice->indices[k]]);
    s->set_skew_ns(choice->skew_ns[k]);
  }
  // The trigger skew: how far the frame nearest T is from T. The frames after it are later by design.
  r->set_max_skew_ns(choice->skew_ns[0]);
  TemporalFilterResult filtered = TemporalFilter(depth);
  DepthImage mean = QuantizeDepth(filtered, kSessionDepthUnitM);
  auto add_blob = [&](const std::string& name, const std::string& type, std::vector<uint8_t> bytes, int w, int h) {
    v1::BlobInfo* b = r->add_blobs();
    b->set_name(name);
    b->set_media_type(type);
    b->set_width(uint32_t(w));
    b->set_height(uint32_t(h));
    b->set_size_bytes(bytes.size());
    if (name == "depth") b->set_depth_codec(v1::DEPTH_CODEC_HAIR_LOSSLESS);
    out.blobs.emplace_back(bytes.begin(), bytes.end());
  };
  add_blob("depth", "application/x-hair-depth", EncodeDepthLossless(mean), mean.width, mean.height);
  auto count_png = EncodeGrayPng(mean.width, mean.height, filtered.count);
  if (!count_png.ok()) return fail(count_png.status().message());
  add_blob("depth_count", "image/png", *count_png, mean.width, mean.height);
  const RingFrame& first = frames[choice->indices[0]];
  if (!first.color.rgb.empty()) {
    auto png = EncodeColorPng(first.color);
    if (!png.ok()) return fail(png.status().message());
    add_blob("kinect_rgb", "image/png", *png, first.color.width, first.color.height);
  }
  if (still.valid()) {
    auto s = still.get();
    if (!s.ok()) return fail(s.status().message());
    add_blob("dslr", "image/jpeg", std::move(s->jpeg), s->width, s->height);
    for (const auto& [k, v] : s->settings) (*r->mutable_dslr_settings())[k] = v;
  }
  if (job.command.kind() == v1::CAPTURE_KIND_CALIBRATION) {
    // The IR image shows the board for the depth camera's own calibration.
    auto ir = job.capture_ir();
    if (!ir.ok()) return fail("calibration capture needs an IR frame: " + ir.status().message());
    auto png = EncodeGrayPng(ir->width, ir->height, ir->gray);
    if (!png.ok()) return fail(png.status().message());
    add_blob("ir", "image/png", *png, ir->width, ir->height);
  }
  if (world) {
    auto shown = job.device_world_generation();
    if (shown.ok() && *shown != world->generation) return fail("the simulated world changed during the capture; capture again");
  }
  r->set_ok(true);
  return out;
}

}  // namespace

Status StationOptions::Validate() const {
  if (station_id < 1 || station_id > 64) return InvalidArgument("station id must be 1..64, got " + std::to_string(station_id));
  if (dslr != "auto" && dslr != "sim" && dslr != "none" && dslr.rfind("gphoto2", 0) != 0 && dslr.rfind("v4l2", 0) != 0)
    return InvalidArgument("dslr must be auto, sim, none, gphoto2[:PORT] or v4l2[:/dev/videoN], got '" + dslr + "'");
  if (ring_frames < 8) return InvalidArgument("ring_frames must be at least 8");
  if (heartbeat_ms < 50 || clock_ping_ms < 20) return InvalidArgument("heartbeat_ms must be >= 50 and clock_ping_ms >= 20");
  if (!insecure && (key_file.empty() || server_key_file.empty()))
    return InvalidArgument("no keys: give --key STATION.key and --server-key SERVER.pub (hair-keys makes them), or --insecure on a test bench");
  return Status::Ok();
}

Status RunStation(const StationOptions& o, const std::atomic<bool>& stop) {
  HAIR_RETURN_IF_ERROR(o.Validate());
  std::optional<SimStationScene> sim;
  if (o.camera_uri.rfind(kSimUriScheme, 0) == 0) {
    HAIR_ASSIGN_OR_RETURN(SimStationUri u, ParseSimStationUri(o.camera_uri));
    HAIR_ASSIGN_OR_RETURN(sim, MakeSimStationScene(u));
  }
  const std::string dslr = o.dslr == "auto" ? (sim ? "sim" : "none") : o.dslr;
  if (dslr == "sim" && !sim) return InvalidArgument("--dslr sim needs a simulated camera (hairsim://...)");
  std::shared_future<std::shared_ptr<const sim::Frame>> dslr_view;
  std::unique_ptr<SimDslrViews> sim_dslr;
  if (sim && !sim->uri.world.empty()) sim_dslr = std::make_unique<SimDslrViews>(*sim);
  if (sim && dslr == "sim" && sim->uri.world.empty()) {
    const SimStationScene* scene = &*sim;
    dslr_view = std::async(std::launch::async, [scene] {
                  sim::Frame f = sim::RenderDslrView(scene->scene, scene->station());
                  f.z_m = {};  // only the colour is needed for exposures
                  f.material = {};
                  f.hair_alpha = {};
                  return std::shared_ptr<const sim::Frame>(std::make_shared<sim::Frame>(std::move(f)));
                }).share();
  }
  std::shared_ptr<RealDslr> real_dslr;
  if (dslr.rfind("gphoto2", 0) == 0 || dslr.rfind("v4l2", 0) == 0) {
    real_dslr = std::make_shared<RealDslr>();
    const size_t colon = dslr.find(':');
    const std::string where = colon == std::string::npos ? "" : dslr.substr(colon + 1);
    real_dslr->driver = dslr.substr(0, colon);
    if (real_dslr->driver == "gphoto2") {
      HAIR_ASSIGN_OR_RETURN(real_dslr->source, OpenGphoto2Camera(where));
    } else {
      V4l2Options vo;
      if (!where.empty()) vo.device = where;
      HAIR_ASSIGN_OR_RETURN(real_dslr->source, OpenV4l2Camera(vo));
    }
    spdlog::info("station {}: still camera {}", o.station_id, real_dslr->source->Describe());
  }
  HAIR_ASSIGN_OR_RETURN(std::unique_ptr<OpenNiCamera> camera, OpenNiCamera::Open({o.camera_uri, true, true}));
  spdlog::info("station {}: camera {} ({}), serial '{}', {} fps", o.station_id, camera->info().uri, camera->info().name, camera->serial(), camera->fps());
  if (!o.record_path.empty()) {
    HAIR_RETURN_IF_ERROR(camera->StartRecording(o.record_path));
    spdlog::info("station {}: recording to {}", o.station_id, o.record_path);
  }

  // USB presence: what is attached now, and attach/detach events for the heartbeats.
  std::mutex usb_mu;
  std::vector<v1::UsbEvent> usb_events;
  if (auto devices = ListUsbDevices(); devices.ok()) {
    for (const auto& d : *devices)
      if (d.role != UsbDeviceRole::kOther) spdlog::info("station {}: USB {}", o.station_id, d.Describe());
  } else {
    spdlog::warn("station {}: {}", o.station_id, devices.status().message());
  }
  auto usb_monitor = UsbHotplugMonitor::Start([&](bool attached, const UsbDevice& d) {
    spdlog::info("station {}: USB {} {}", o.station_id, attached ? "attached" : "detached", d.Describe());
    v1::UsbEvent e;
    e.set_attached(attached);
    e.set_vendor_id(d.vendor_id);
    e.set_product_id(d.product_id);
    e.set_description(d.Describe());
    e.set_node_time_ns(MonotonicNs());
    std::lock_guard<std::mutex> lock(usb_mu);
    usb_events.push_back(e);
  });
  if (!usb_monitor.ok()) spdlog::warn("station {}: no USB hotplug events: {}", o.station_id, usb_monitor.status().message());

  FrameRing ring(size_t(o.ring_frames));
  std::atomic<uint64_t> dropped{0};
  std::atomic<bool> camera_stop{false};
  std::string camera_error;
  // IR frames are taken by the camera thread, between depth frames, for the capture jobs.
  std::mutex ir_mu;
  std::deque<std::shared_ptr<std::promise<Result<IrShot>>>> ir_requests;
  std::thread camera_thread([&] {
    // Frames the camera thread does not read within a frame period are lost (OpenNI2 keeps the
    // newest frame of a stream), so it runs at real-time priority where the node may.
    sched_param sp{};
    sp.sched_priority = 10;
    if (int rc = pthread_setschedparam(pthread_self(), SCHED_FIFO, &sp); rc != 0)
      spdlog::warn("station {}: camera thread at normal priority ({}); frames may drop on a busy PC. Grant CAP_SYS_NICE (the systemd unit does)",
                   o.station_id, std::strerror(rc));
    DeviceClockMapper mapper;
    int last_index = -1;
    ColorFrame color;
    while (!camera_stop) {
      std::shared_ptr<std::promise<Result<IrShot>>> ir_request;
      {
        std::lock_guard<std::mutex> lock(ir_mu);
        if (!ir_requests.empty()) {
          ir_request = ir_requests.front();
          ir_requests.pop_front();
        }
      }
      if (ir_request) {
        IrShot shot;
        auto gray = camera->CaptureIr(&shot.width, &shot.height);
        if (gray.ok()) {
          shot.gray = std::move(*gray);
          ir_request->set_value(std::move(shot));
        } else {
          ir_request->set_value(gray.status());
        }
        last_index = -1;  // the colour stream restarted; do not count the gap as drops
      }
      auto d = camera->ReadDepthKeepingColor(&color, 1000);
      if (!d.ok()) {
        camera_error = d.status().message();
        continue;
      }
      if (last_index >= 0 && d->frame_index > last_index + 1) {
        dropped += uint64_t(d->frame_index - last_index - 1);
        spdlog::warn("station {}: {} depth frame(s) dropped before frame {} ({} in all)", o.station_id, d->frame_index - last_index - 1, d->frame_index,
                     dropped.load());
      }
      last_index = d->frame_index;
      RingFrame f;
      f.node_time_ns = mapper.Map(d->device_timestamp_us, d->host_monotonic_ns);
      f.device_timestamp_us = d->device_timestamp_us;
      f.depth = std::move(d->depth);
      f.color = color.color;
      ring.Push(std::move(f));
    }
  });

  zmq::context_t ctx(1);
  zmq::socket_t sock(ctx, zmq::socket_type::dealer);
  sock.set(zmq::sockopt::linger, 0);
  if (!o.insecure) {
    HAIR_ASSIGN_OR_RETURN(net::CurveKeyPair mine, net::ReadCurveKeyFile(o.key_file));
    HAIR_ASSIGN_OR_RETURN(net::CurveKeyPair server, net::ReadCurveKeyFile(o.server_key_file));
    if (mine.secret_z85.empty()) return InvalidArgument(o.key_file + " holds no secret key; give the station's .key file");
    net::MakeCurveClient(sock, mine, server.public_z85);
  }
  sock.connect(o.server_endpoint);
  ClockEstimator clock;
  uint64_t next_id = 1, ping_seq = 0;
  bool welcomed = false;
  int64_t last_hello = 0, last_beat = 0, last_ping = 0;
  int pings_sent = 0;
  std::deque<std::future<CaptureOutput>> jobs;
  uint64_t exposures = 0;
  Status exit_status = Status::Ok();
  const std::string host = o.hostname.empty() ? [] { char b[256] = {0}; gethostname(b, sizeof(b) - 1); return std::string(b); }() : o.hostname;

  auto send = [&](v1::Envelope e, const std::vector<std::string_view>& blobs = {}) {
    e.set_message_id(next_id++);
    Status s = net::Send(sock, "", std::move(e), blobs);
    if (!s.ok()) spdlog::warn("station {}: {}", o.station_id, s.ToString());
  };

  // In a changing simulated world the DSLR view of each new world is rendered as soon as the world
  // changes, so that the capture after a board move does not wait for it.
  std::future<void> prerender;
  int64_t prerendered = -1, last_world_check = 0;
  while (!stop) {
    const int64_t now = MonotonicNs();
    if (sim_dslr && dslr == "sim" && now - last_world_check > 250'000'000 &&
        (!prerender.valid() || prerender.wait_for(std::chrono::seconds(0)) == std::future_status::ready)) {
      last_world_check = now;
      if (auto w = ReadSimWorld(sim->uri.world); w.ok() && w->generation != prerendered) {
        prerendered = w->generation;
        prerender = std::async(std::launch::async, [&sim_dslr, world = *w, id = o.station_id] {
          if (auto v = sim_dslr->ViewFor(world); !v.ok()) spdlog::warn("station {}: simulated DSLR: {}", id, v.status().message());
        });
      }
    }
    if (!welcomed && now - last_hello > 1'000'000'000) {
      v1::Envelope e;
      v1::Hello* h = e.mutable_hello();
      h->set_station_id(uint32_t(o.station_id));
      h->set_hostname(host);
      h->set_software_version(HAIR_VERSION);
      auto add = [&](v1::DeviceKind kind, const std::string& driver, const Intrinsics& k, const std::string& model) {
        v1::DeviceDescription* d = h->add_devices();
        d->set_kind(kind);
        d->set_driver(driver);
        d->set_uri(camera->info().uri);
        d->set_serial(camera->serial());
        d->set_model(model);
        *d->mutable_factory_intrinsics() = net::ToProto(k);
      };
      if (sim) {
        const StationCalibration& f = sim->rig.factory[size_t(sim->uri.station_id - 1)];
        add(v1::DEVICE_KIND_DEPTH, "openni2", f.depth, "simulated Kinect v1 depth");
        add(v1::DEVICE_KIND_KINECT_RGB, "openni2", f.rgb, "simulated Kinect v1 RGB (not registered)");
        if (dslr == "sim") add(v1::DEVICE_KIND_DSLR, "sim", f.dslr, "simulated Canon 500D class, 20 mm");
        add(v1::DEVICE_KIND_IR, "openni2", f.ir, "simulated Kinect v1 IR");
      } else {
        add(v1::DEVICE_KIND_DEPTH, "openni2", sim::NominalIrIntrinsics(), camera->info().name);
        add(v1::DEVICE_KIND_KINECT_RGB, "openni2", sim::NominalRgbIntrinsics(), camera->info().name);
      }
      if (real_dslr) {
        v1::DeviceDescription* d = h->add_devices();
        d->set_kind(v1::DEVICE_KIND_DSLR);
        d->set_driver(real_dslr->driver);
        d->set_model(real_dslr->source->Describe());
        *d->mutable_factory_intrinsics() = net::ToProto(sim::NominalDslrIntrinsics());
      }
      send(e);
      last_hello = now;
    }
    const int ping_interval = pings_sent < 10 ? 100 : o.clock_ping_ms;
    if (welcomed && now - last_ping > int64_t(ping_interval) * 1'000'000) {
      v1::Envelope e;
      v1::ClockPing* p = e.mutable_clock_ping();
      p->set_station_id(uint32_t(o.station_id));
      p->set_sequence(++ping_seq);
      p->set_t1_node_ns(MonotonicNs());
      send(e);
      last_ping = now;
      ++pings_sent;
    }
    if (welcomed && now - last_beat > int64_t(o.heartbeat_ms) * 1'000'000) {
      v1::Envelope e;
      v1::Heartbeat* b = e.mutable_heartbeat();
      b->set_station_id(uint32_t(o.station_id));
      b->set_state(jobs.empty() ? v1::STATION_STATE_STREAMING : v1::STATION_STATE_CAPTURING);
      if (sim && !sim->uri.world.empty() && jobs.empty()) {
        // Settling: the simulated world changed and the camera or the DSLR view does not show it yet.
        auto w = ReadSimWorld(sim->uri.world);
        auto shown = camera->IntProperty(kSimWorldGenerationProperty);
        const bool dslr_ready = !sim_dslr || dslr != "sim" ||
                                (w.ok() && prerendered == w->generation && prerender.valid() &&
                                 prerender.wait_for(std::chrono::seconds(0)) == std::future_status::ready);
        if (!w.ok() || !shown.ok() || *shown != w->generation || !dslr_ready) b->set_state(v1::STATION_STATE_STARTING);
      }
      b->set_fps(camera->fps());
      b->set_buffer_fill(uint32_t(ring.size()));
      b->set_buffer_capacity(uint32_t(ring.capacity()));
      b->set_frames_dropped(dropped);
      b->set_last_error(camera_error);
      const ClockEstimate& ce = clock.estimate();
      b->set_clock_offset_ms(ce.offset_ns * 1e-6);
      b->set_clock_drift_ppm(ce.drift * 1e6);
      b->set_clock_round_trip_ms(ce.min_round_trip_ns * 1e-6);
      {
        std::lock_guard<std::mutex> lock(usb_mu);
        for (auto& ue : usb_events) *b->add_usb_events() = std::move(ue);
        usb_events.clear();
      }
      send(e);
      last_beat = now;
    }
    while (!jobs.empty() && jobs.front().wait_for(std::chrono::seconds(0)) == std::future_status::ready) {
      CaptureOutput out = jobs.front().get();
      jobs.pop_front();
      std::vector<std::string_view> views(out.blobs.begin(), out.blobs.end());
      const auto& r = out.envelope.capture_result();
      spdlog::info("station {}: capture {} {} ({} blobs, max skew {:.1f} ms)", o.station_id, r.capture_id(), r.ok() ? "done" : "failed: " + r.error(),
                   out.blobs.size(), r.max_skew_ns() * 1e-6);
      send(std::move(out.envelope), views);
    }

    zmq::pollitem_t items[] = {{sock.handle(), 0, ZMQ_POLLIN, 0}};
    net::PollOrInterrupted(items, 1, std::chrono::milliseconds(10));
    if (!(items[0].revents & ZMQ_POLLIN)) continue;
    auto received = net::Receive(sock, false, o.limits);
    if (auto* err = std::get_if<net::WireError>(&received)) {
      spdlog::warn("station {}: dropped a message from the server: {}", o.station_id, err->status.ToString());
      continue;
    }
    const v1::Envelope& e = std::get<net::WireMessage>(received).envelope;
    switch (e.payload_case()) {
      case v1::Envelope::kWelcome:
        if (!welcomed) spdlog::info("station {}: welcomed by server {}", o.station_id, e.welcome().server_version());
        welcomed = true;
        break;
      case v1::Envelope::kReject:
        if (e.reject().reason() == v1::Reject::REASON_DUPLICATE_STATION) {
          // Another node holds this number, or this node's previous run has not timed out yet.
          spdlog::error("station {}: {}; trying again", o.station_id, e.reject().message());
          last_hello = MonotonicNs() + 1'000'000'000;
          break;
        }
        if (e.reject().reason() == v1::Reject::REASON_VERSION_MISMATCH) {
          exit_status = FailedPrecondition("the server refused station " + std::to_string(o.station_id) + ": " + e.reject().message());
          spdlog::error("station {}: {}", o.station_id, exit_status.message());
          camera_stop = true;
          camera_thread.join();
          return exit_status;
        }
        spdlog::warn("station {}: server says: {}; saying hello again", o.station_id, e.reject().message());
        welcomed = false;
        last_hello = 0;
        break;
      case v1::Envelope::kClockPong: {
        ClockSample s{e.clock_pong().t1_node_ns(), e.clock_pong().t2_server_ns(), e.clock_pong().t3_server_ns(), MonotonicNs()};
        if (Status st = clock.AddSample(s); !st.ok()) spdlog::warn("station {}: clock sample refused: {}", o.station_id, st.message());
        break;
      }
      case v1::Envelope::kCaptureCommand: {
        CaptureJob job;
        job.command = e.capture_command();
        job.reply_to = e.message_id();
        job.station_id = o.station_id;
        job.ring = &ring;
        job.clock = clock.estimate();
        job.sim = sim ? &*sim : nullptr;
        job.dslr_view = dslr_view;
        job.exposure = ++exposures;
        job.real_dslr = real_dslr;
        job.sim_dslr = sim_dslr.get();
        job.device_world_generation = [&camera] { return camera->IntProperty(kSimWorldGenerationProperty); };
        job.capture_ir = [&ir_mu, &ir_requests]() -> Result<IrShot> {
          auto p = std::make_shared<std::promise<Result<IrShot>>>();
          auto f = p->get_future();
          {
            std::lock_guard<std::mutex> lock(ir_mu);
            ir_requests.push_back(p);
          }
          if (f.wait_for(std::chrono::seconds(8)) != std::future_status::ready) return Status(StatusCode::kUnavailable, "the camera thread took no IR frame within 8 s");
          return f.get();
        };
        if (!job.clock.valid) {
          v1::Envelope r;
          r.mutable_capture_result()->set_capture_id(job.command.capture_id());
          r.mutable_capture_result()->set_station_id(uint32_t(o.station_id));
          r.mutable_capture_result()->set_error("no clock estimate yet");
          send(r);
          break;
        }
        spdlog::info("station {}: capture {} at T = {:.3f} s (server clock), {} frames", o.station_id, job.command.capture_id(),
                     job.command.trigger_server_ns() * 1e-9, job.command.depth_frames());
        jobs.push_back(std::async(std::launch::async, RunCapture, job));
        break;
      }
      default:
        spdlog::warn("station {}: ignoring an unexpected {} message", o.station_id, e.GetDescriptor()->FindFieldByNumber(e.payload_case())->name());
    }
  }
  for (auto& j : jobs) j.wait();
  if (prerender.valid()) prerender.wait();
  camera_stop = true;
  camera_thread.join();
  camera->StopRecording();
  return exit_status;
}

}  // namespace hair::node
