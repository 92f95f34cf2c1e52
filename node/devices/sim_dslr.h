// The simulated station's DSLR as a still camera like the real ones: exposures of the station's
// noise-free DSLR view (common/sim), in a still world or in a changing one (sim_world.h).
#pragma once

#include <condition_variable>
#include <cstdint>
#include <memory>
#include <mutex>
#include <optional>
#include <string>
#include <thread>

#include "common/sim/simulator.h"
#include "node/devices/dslr_source.h"
#include "node/openni2_driver/sim_station.h"

namespace hair::node {

// A background thread renders the view as soon as it can: at once for a still world, and again
// whenever a changing world moves on (polled every 250 ms), so that a capture does not wait for
// it. In a still world it also exposes the next still ahead, so Capture() at the trigger time
// returns at once. Still k (1, 2, ...) is exposed with the seed uri.seed * 1000 + k.
class SimDslr : public DslrSource {
 public:
  // base must outlive this.
  explicit SimDslr(const SimStationScene& base);
  ~SimDslr() override;
  SimDslr(const SimDslr&) = delete;
  SimDslr& operator=(const SimDslr&) = delete;

  // The still of the world as it is now.
  Result<DslrStill> Capture() override;
  std::string Describe() const override;
  // Whether the view of this world generation is rendered, so that exposures of it start at once.
  bool ViewReadyFor(int64_t generation) const;

 private:
  using View = std::shared_ptr<const sim::Frame>;
  void Loop();
  Result<View> ViewFor(const sim::SimWorld& world);
  Result<DslrStill> Expose(const sim::Frame& view, uint64_t exposure) const;
  bool changing() const { return !base_.uri.world.empty(); }

  const SimStationScene& base_;
  std::mutex render_mu_;  // one render at a time; guards scenes_
  SimWorldScenes scenes_;
  mutable std::mutex mu_;
  std::condition_variable cv_;
  bool stop_ = false;
  View view_;
  int64_t view_generation_ = -1;
  uint64_t exposures_ = 0;
  // Still world: the next still, exposed ahead.
  std::optional<Result<DslrStill>> next_;
  std::thread thread_;
};

}  // namespace hair::node
