#include <algorithm>
#include "node/station.h"

#include <spdlog/spdlog.h>
#include <unistd.h>

#include <cmath>
#include <mutex>
#include <optional>
#include <random>
#include <utility>

#include "common/core/clock.h"
#include "common/net/curve.h"
#include "node/camera_thread.h"
#include "node/capture_job.h"
#include "node/devices/gphoto2_camera.h"
#include "node/devices/openni2_camera.h"
#include "node/devices/sim_dslr.h"
#include "node/devices/usb_devices.h"
#include "node/devices/v4l2_camera.h"
#include "node/openni2_driver/sim_station.h"
#include "node/station_actor.h"

namespace hair::node {
namespace {

constexpr std::chrono::seconds kIrTimeout{8};

// A real still camera: "gphoto2[:PORT]" or "v4l2[:/dev/videoN]".
Result<std::shared_ptr<StillCamera>> OpenRealStillCamera(const std::string& dslr) {
  const size_t colon = dslr.find(':');
  const std::string driver = dslr.substr(0, colon);
  const std::string where = colon == std::string::npos ? "" : dslr.substr(colon + 1);
  std::unique_ptr<DslrSource> source;
  if (driver == "gphoto2") {
    HAIR_ASSIGN_OR_RETURN(source, OpenGphoto2Camera(where));
  } else {
    V4l2Options vo;
    if (!where.empty()) vo.device = where;
    HAIR_ASSIGN_OR_RETURN(source, OpenV4l2Camera(vo));
  }
  return std::make_shared<StillCamera>(std::move(source), driver);
}

// USB attach and detach events, from the hotplug thread to the heartbeats.
class UsbEvents {
 public:
  void Add(bool attached, const UsbDevice& d) {
    std::lock_guard<std::mutex> lock(mu_);
    events_.push_back({attached, d.vendor_id, d.product_id, d.Describe(), MonotonicNs()});
  }
  std::vector<net::UsbEvent> Take() {
    std::lock_guard<std::mutex> lock(mu_);
    return std::exchange(events_, {});
  }

 private:
  std::mutex mu_;
  std::vector<net::UsbEvent> events_;
};

// Logs the USB devices a rig cares about, and starts the hotplug monitor (none where libusb has no hotplug).
std::unique_ptr<UsbHotplugMonitor> WatchUsb(int station_id, UsbEvents* events) {
  if (auto devices = ListUsbDevices(); devices.ok()) {
    for (const auto& d : *devices)
      if (d.role != UsbDeviceRole::kOther) spdlog::info("station {}: USB {}", station_id, d.Describe());
  } else {
    spdlog::warn("station {}: {}", station_id, devices.status().message());
  }
  auto monitor = UsbHotplugMonitor::Start([station_id, events](bool attached, const UsbDevice& d) {
    spdlog::info("station {}: USB {} {}", station_id, attached ? "attached" : "detached", d.Describe());
    events->Add(attached, d);
  });
  if (!monitor.ok()) {
    spdlog::warn("station {}: no USB hotplug events: {}", station_id, monitor.status().message());
    return nullptr;
  }
  return std::move(*monitor);
}

// A DEALER to the server, with CURVE unless insecure.
Result<zmq::socket_t> ConnectToServer(const StationOptions& o, zmq::context_t& ctx) {
  zmq::socket_t sock(ctx, zmq::socket_type::dealer);
  sock.set(zmq::sockopt::linger, 0);
  // A cut cable leaves the TCP connection open with nothing flowing, and TCP's retransmission
  // backoff would take tens of seconds to notice a restored one. ZMTP heartbeats drop a
  // connection whose peer has not answered for 10 s (generous, so a loaded server is not cut
  // off), and a bounded connect retries every 2 s, so the station is back within seconds of
  // its link.
  sock.set(zmq::sockopt::heartbeat_ivl, o.heartbeat_ms);
  sock.set(zmq::sockopt::heartbeat_timeout, std::max(10'000, 3 * o.heartbeat_ms));
  sock.set(zmq::sockopt::connect_timeout, 2000);
  if (!o.insecure) {
    HAIR_ASSIGN_OR_RETURN(net::CurveKeyPair mine, net::ReadCurveKeyFile(o.key_file));
    HAIR_ASSIGN_OR_RETURN(net::CurveKeyPair server, net::ReadCurveKeyFile(o.server_key_file));
    if (mine.secret_z85.empty()) return InvalidArgument(o.key_file + " holds no secret key; give the station's .key file");
    net::MakeCurveClient(sock, mine, server.public_z85);
  }
  sock.connect(o.server_endpoint);
  return sock;
}

std::string HostName(const StationOptions& o) {
  if (!o.hostname.empty()) return o.hostname;
  char b[256] = {0};
  gethostname(b, sizeof(b) - 1);
  return b;
}

// fps: the depth stream's frame rate as the camera reports it (0 when it does not say).
StationActorOptions ActorOptions(const StationOptions& o, int fps) {
  StationActorOptions a;
  // A capture job waits for its frames by the camera's own period: a Kinect at 15 fps (or a
  // simulated station at a lower rate) delivers n frames in twice the time it takes at 30.
  if (fps > 0) a.capture.frame_period_ns = int64_t(std::llround(1e9 / fps));
  a.station_id = o.station_id;
  a.heartbeat_ms = o.heartbeat_ms;
  a.clock_ping_ms = o.clock_ping_ms;
  a.preview_ms = o.preview_ms;
  a.limits = o.limits;
  return a;
}

}  // namespace

Status StationOptions::Validate() const {
  if (station_id < 1 || station_id > 64) return InvalidArgument("station id must be 1..64, got " + std::to_string(station_id));
  if (dslr != "auto" && dslr != "sim" && dslr != "none" && dslr.rfind("gphoto2", 0) != 0 && dslr.rfind("v4l2", 0) != 0)
    return InvalidArgument("dslr must be auto, sim, none, gphoto2[:PORT] or v4l2[:/dev/videoN], got '" + dslr + "'");
  if (ring_frames < 8) return InvalidArgument("ring_frames must be at least 8");
  if (heartbeat_ms < 50 || clock_ping_ms < 20) return InvalidArgument("heartbeat_ms must be >= 50 and clock_ping_ms >= 20");
  if (preview_ms != 0 && preview_ms < 100) return InvalidArgument("--preview-ms must be 0 (no previews) or 100 or more");
  if (!insecure && (key_file.empty() || server_key_file.empty()))
    return InvalidArgument("no keys: give --key STATION.key and --server-key SERVER.pub (hair-keys makes them), or --insecure on a test bench");
  return Status::Ok();
}

namespace {

// The still camera --dslr names ("auto" resolved): the simulated one (also returned as sim_dslr),
// a real one, or none (null).
Result<std::shared_ptr<StillCamera>> OpenStillCamera(const StationOptions& o, const std::string& dslr, const SimStationScene* sim,
                                                     SimDslr** sim_dslr) {
  if (dslr == "none") return std::shared_ptr<StillCamera>();
  if (dslr == "sim") {
    if (!sim) return InvalidArgument("--dslr sim needs a simulated camera (hairsim://...)");
    auto s = std::make_unique<SimDslr>(*sim);
    *sim_dslr = s.get();
    return std::make_shared<StillCamera>(std::move(s), "sim");
  }
  HAIR_ASSIGN_OR_RETURN(std::shared_ptr<StillCamera> still, OpenRealStillCamera(dslr));
  spdlog::info("station {}: still camera {}", o.station_id, still->description());
  return still;
}

// What the actor works with, from the parts RunStation made (which outlive it).
StationParts WireParts(const StationOptions& o, const SimStationScene* sim, std::shared_ptr<StillCamera> still, SimDslr* sim_dslr,
                       CameraThread& camera_thread, UsbEvents& usb_events) {
  OpenNiCamera& camera = camera_thread.camera();
  StationDeviceInfo devices{camera.info().uri, camera.serial(), camera.info().name, std::nullopt, "", ""};
  if (sim) {
    const StationCalibration& f = sim->rig.factory[size_t(sim->uri.station_id - 1)];
    devices.sim_factory = StationDeviceInfo::Factory{f.depth, f.rgb, f.dslr, f.ir};
  }
  if (still) {
    devices.dslr_driver = still->driver();
    devices.dslr_description = still->description();
  }
  StationParts parts;
  parts.hello = MakeHello(o.station_id, HostName(o), devices);
  // This process's instance: a hello on a reconnected socket then takes the station over from the
  // server's stale view of the old connection, instead of being refused as a second station.
  std::random_device entropy;
  while (parts.hello.instance == 0) parts.hello.instance = (uint64_t(entropy()) << 32) | entropy();
  parts.ring = &camera_thread.ring();
  parts.camera_status = [&camera_thread] { return camera_thread.status(); };
  parts.capture_ir = [&camera_thread] { return camera_thread.CaptureIr(kIrTimeout); };
  parts.still = std::move(still);
  if (sim && !sim->uri.world.empty()) {
    ChangingWorld world{sim->uri.world, [&camera_thread] { return camera_thread.IntProperty(kSimWorldGenerationProperty, kIrTimeout); }, {}};
    if (sim_dslr) world.still_ready = [sim_dslr](int64_t generation) { return sim_dslr->ViewReadyFor(generation); };
    parts.world = std::move(world);
  }
  parts.take_usb_events = [&usb_events] { return usb_events.Take(); };
  return parts;
}

}  // namespace

Status RunStation(const StationOptions& o, const std::atomic<bool>& stop) {
  HAIR_RETURN_IF_ERROR(o.Validate());
  // Declared in the order they are needed, so that they go in reverse: the actor (waiting for its
  // capture jobs) before the camera thread (joined) before the cameras and the scene.
  std::optional<SimStationScene> sim;
  if (o.camera_uri.rfind(kSimUriScheme, 0) == 0) {
    HAIR_ASSIGN_OR_RETURN(SimStationUri u, ParseSimStationUri(o.camera_uri));
    HAIR_ASSIGN_OR_RETURN(sim, MakeSimStationScene(u));
  }
  const std::string dslr = o.dslr == "auto" ? (sim ? "sim" : "none") : o.dslr;
  SimDslr* sim_dslr = nullptr;
  HAIR_ASSIGN_OR_RETURN(std::shared_ptr<StillCamera> still, OpenStillCamera(o, dslr, sim ? &*sim : nullptr, &sim_dslr));
  HAIR_ASSIGN_OR_RETURN(std::unique_ptr<OpenNiCamera> opened, OpenNiCamera::Open({o.camera_uri, true, true}));
  const int fps = opened->fps();
  spdlog::info("station {}: camera {} ({}), serial '{}', {} fps", o.station_id, opened->info().uri, opened->info().name, opened->serial(), fps);
  CameraThread camera_thread({o.station_id, o.ring_frames, o.record_path}, std::move(opened));
  HAIR_RETURN_IF_ERROR(camera_thread.Start());
  UsbEvents usb_events;
  std::unique_ptr<UsbHotplugMonitor> usb_monitor = WatchUsb(o.station_id, &usb_events);
  StationParts parts = WireParts(o, sim ? &*sim : nullptr, still, sim_dslr, camera_thread, usb_events);
  zmq::context_t ctx(1);
  HAIR_ASSIGN_OR_RETURN(zmq::socket_t socket, ConnectToServer(o, ctx));
  StationActor actor(ActorOptions(o, fps), std::move(parts), std::move(socket));
  return actor.Run(stop);
}

}  // namespace hair::node
