// OpenNI2 driver plugin that exposes simulated stations (common/sim) as OpenNI2 devices: a depth
// stream (640x480, 1 mm), a colour stream (640x480 RGB888) and an IR stream (640x480 GRAY16,
// 10-bit, projector off) at 30 fps, with the video-mode, stride and cropping properties that
// OpenNI2's recorder and file driver need. A station whose URI names a world file re-renders its
// views when the file changes (sim_station.h) and reports the world generation it shows.
//
// OpenNI2 loads every library in its driver repository (<libdir>/OpenNI2/Drivers, extended by the
// Repository key of /etc/openni2/OpenNI.ini). Devices appear when opened by a "hairsim://" URI,
// or at start-up for each station listed in HAIR_SIM_STATIONS (e.g. "1,2,3,4").
#define XN_NEW(type, arg) new type(arg)
#define XN_DELETE(p) delete (p)
#include <Driver/OniDriverAPI.h>

#include <pthread.h>
#include <sched.h>

#include <atomic>
#include <chrono>
#include <cmath>
#include <cstdlib>
#include <cstring>
#include <map>
#include <memory>
#include <mutex>
#include <random>
#include <sstream>
#include <thread>
#include <vector>

#include "common/sim/rig.h"
#include "common/sim/simulator.h"
#include "node/openni2_driver/sim_station.h"

namespace hair::node {
namespace {

constexpr int kWidth = 640, kHeight = 480;

// What one simulated station renders, shared by its streams.
struct SimStation {
  SimStationUri uri;
  SimStationScene base;
  sim::StationRenderOptions render;
  std::string serial;
  float hfov_rad = 0, vfov_rad = 0;
  // The scenes of its world, with the board plan cached; used by the world watcher only.
  std::unique_ptr<SimWorldScenes> scenes;

  // What the station sees now, swapped by the world watcher.
  std::shared_ptr<const sim::StationViews> Views(int64_t* generation) const {
    std::lock_guard<std::mutex> lock(mu);
    *generation = generation_;
    return views_;
  }
  void SetViews(std::shared_ptr<const sim::StationViews> v, int64_t generation) {
    std::lock_guard<std::mutex> lock(mu);
    views_ = std::move(v);
    generation_ = generation;
  }

 private:
  mutable std::mutex mu;
  std::shared_ptr<const sim::StationViews> views_;
  int64_t generation_ = 0;
};

OniPixelFormat PixelFormatOf(OniSensorType type) {
  switch (type) {
    case ONI_SENSOR_DEPTH: return ONI_PIXEL_FORMAT_DEPTH_1_MM;
    case ONI_SENSOR_IR: return ONI_PIXEL_FORMAT_GRAY16;
    default: return ONI_PIXEL_FORMAT_RGB888;
  }
}

class SimStream : public oni::driver::StreamBase {
 public:
  SimStream(std::shared_ptr<const SimStation> station, OniSensorType type) : station_(std::move(station)), type_(type) {
    mode_.pixelFormat = PixelFormatOf(type);
    mode_.resolutionX = kWidth;
    mode_.resolutionY = kHeight;
    mode_.fps = int(std::lround(station_->uri.fps));
  }
  ~SimStream() override { stop(); }

  OniStatus start() override {
    if (running_) return ONI_STATUS_OK;
    running_ = true;
    thread_ = std::thread([this] {
      // A sensor streams on its own clock whatever the PC does: real-time priority where allowed.
      sched_param sp{};
      sp.sched_priority = 20;
      pthread_setschedparam(pthread_self(), SCHED_FIFO, &sp);
      Run();
    });
    return ONI_STATUS_OK;
  }
  void stop() override {
    running_ = false;
    if (thread_.joinable()) thread_.join();
  }

  int BytesPerPixel() const { return type_ == ONI_SENSOR_COLOR ? 3 : 2; }
  int getRequiredFrameSize() override { return kWidth * kHeight * BytesPerPixel(); }

  OniBool isPropertySupported(int id) override {
    switch (id) {
      case ONI_STREAM_PROPERTY_VIDEO_MODE:
      case ONI_STREAM_PROPERTY_STRIDE:
      case ONI_STREAM_PROPERTY_CROPPING:
      case ONI_STREAM_PROPERTY_MIRRORING:
      case ONI_STREAM_PROPERTY_HORIZONTAL_FOV:
      case ONI_STREAM_PROPERTY_VERTICAL_FOV: return TRUE;
      case ONI_STREAM_PROPERTY_MAX_VALUE:
      case ONI_STREAM_PROPERTY_MIN_VALUE: return type_ == ONI_SENSOR_DEPTH;
      default: return FALSE;
    }
  }

  OniStatus getProperty(int id, void* data, int* size) override {
    auto put = [&](const auto& v) {
      if (*size != int(sizeof(v))) return ONI_STATUS_BAD_PARAMETER;
      std::memcpy(data, &v, sizeof(v));
      return ONI_STATUS_OK;
    };
    switch (id) {
      case ONI_STREAM_PROPERTY_VIDEO_MODE: return put(mode_);
      case ONI_STREAM_PROPERTY_STRIDE: return put(int(kWidth * BytesPerPixel()));
      case ONI_STREAM_PROPERTY_CROPPING: {
        OniCropping c{FALSE, 0, 0, kWidth, kHeight};
        return put(c);
      }
      case ONI_STREAM_PROPERTY_MIRRORING: return put(OniBool(FALSE));
      case ONI_STREAM_PROPERTY_HORIZONTAL_FOV: return put(station_->hfov_rad);
      case ONI_STREAM_PROPERTY_VERTICAL_FOV: return put(station_->vfov_rad);
      case ONI_STREAM_PROPERTY_MAX_VALUE: return put(int(10000));
      case ONI_STREAM_PROPERTY_MIN_VALUE: return put(int(0));
      default: return ONI_STATUS_NOT_SUPPORTED;
    }
  }

  OniStatus setProperty(int id, const void* data, int size) override {
    if (id == ONI_STREAM_PROPERTY_VIDEO_MODE && size == int(sizeof(OniVideoMode))) {
      const OniVideoMode& m = *static_cast<const OniVideoMode*>(data);
      // One mode only, as the simulated sensor has.
      if (m.pixelFormat == mode_.pixelFormat && m.resolutionX == kWidth && m.resolutionY == kHeight && m.fps == mode_.fps) return ONI_STATUS_OK;
      return ONI_STATUS_NOT_SUPPORTED;
    }
    if (id == ONI_STREAM_PROPERTY_MIRRORING && size == int(sizeof(OniBool))) {
      return *static_cast<const OniBool*>(data) ? ONI_STATUS_NOT_SUPPORTED : ONI_STATUS_OK;
    }
    if (id == ONI_STREAM_PROPERTY_CROPPING && size == int(sizeof(OniCropping))) {
      return static_cast<const OniCropping*>(data)->enabled ? ONI_STATUS_NOT_SUPPORTED : ONI_STATUS_OK;
    }
    return ONI_STATUS_NOT_SUPPORTED;
  }

  void notifyAllProperties() override {
    for (int id : {ONI_STREAM_PROPERTY_VIDEO_MODE, ONI_STREAM_PROPERTY_STRIDE, ONI_STREAM_PROPERTY_CROPPING, ONI_STREAM_PROPERTY_MIRRORING,
                   ONI_STREAM_PROPERTY_HORIZONTAL_FOV, ONI_STREAM_PROPERTY_VERTICAL_FOV}) {
      std::vector<uint8_t> buf(64);
      int size = 0;
      switch (id) {
        case ONI_STREAM_PROPERTY_VIDEO_MODE: size = sizeof(OniVideoMode); break;
        case ONI_STREAM_PROPERTY_CROPPING: size = sizeof(OniCropping); break;
        case ONI_STREAM_PROPERTY_HORIZONTAL_FOV:
        case ONI_STREAM_PROPERTY_VERTICAL_FOV: size = sizeof(float); break;
        default: size = sizeof(int); break;
      }
      if (getProperty(id, buf.data(), &size) == ONI_STATUS_OK) raisePropertyChanged(id, buf.data(), size);
    }
  }

 private:
  void Run() {
    std::mt19937_64 rng(station_->uri.seed * 1000003ull + uint64_t(station_->uri.station_id) * 17 + uint64_t(type_));
    int64_t exposures_generation = -1;
    const auto period = std::chrono::duration<double>(1.0 / station_->uri.fps);
    const auto t0 = std::chrono::steady_clock::now();
    int index = 0;
    while (running_) {
      auto due = t0 + std::chrono::duration_cast<std::chrono::steady_clock::duration>(period * index);
      auto now = std::chrono::steady_clock::now();
      if (now - due > period) {
        // Behind schedule (a busy PC): like a real sensor, skip the frames that were never taken
        // rather than stamp late frames with old times.
        index = int(std::chrono::duration<double>(now - t0) / period);
        due = t0 + std::chrono::duration_cast<std::chrono::steady_clock::duration>(period * index);
      }
      std::this_thread::sleep_until(due);
      if (!running_) break;
      OniFrame* f = getServices().acquireFrame();
      if (!f) continue;
      f->frameIndex = ++index;
      f->timestamp = uint64_t(std::chrono::duration_cast<std::chrono::microseconds>(due - t0).count());
      f->videoMode = mode_;
      f->width = kWidth;
      f->height = kHeight;
      f->stride = kWidth * BytesPerPixel();
      f->croppingEnabled = FALSE;
      f->cropOriginX = 0;
      f->cropOriginY = 0;
      f->sensorType = type_;
      f->dataSize = getRequiredFrameSize();
      int64_t generation = 0;
      const std::shared_ptr<const sim::StationViews> views = station_->Views(&generation);
      if (type_ == ONI_SENSOR_DEPTH) {
        DepthImage d = sim::NextDepthFrame(*views, station_->render, rng);
        std::memcpy(f->data, d.data.data(), size_t(f->dataSize));
      } else if (type_ == ONI_SENSOR_IR) {
        // The IR camera with the projector covered, 10-bit like the Kinect's.
        std::vector<uint8_t> ir = sim::SimulateIrImage(views->ir, rng);
        uint16_t* out = static_cast<uint16_t*>(f->data);
        for (size_t i = 0; i < ir.size() && i < size_t(kWidth * kHeight); ++i) out[i] = uint16_t(ir[i] << 2);
      } else {
        // Colour noise matters less than depth noise and costs as much: eight exposures made when
        // the view changes are cycled, which leaves the station PC time for its depth frames.
        if (exposures_generation != generation) {
          exposures_.clear();
          exposures_generation = generation;
        }
        if (exposures_.empty())
          for (int k = 0; k < 8; ++k) exposures_.push_back(sim::DevelopColor(views->rgb, station_->render.rgb, rng));
        const ColorImage& c = exposures_[size_t(index) % exposures_.size()];
        std::memcpy(f->data, c.rgb.data(), size_t(f->dataSize));
      }
      raiseNewFrame(f);
      getServices().releaseFrame(f);
    }
  }

  std::shared_ptr<const SimStation> station_;
  OniSensorType type_;
  OniVideoMode mode_{};
  std::atomic<bool> running_{false};
  std::thread thread_;
  std::vector<ColorImage> exposures_;
};

class SimDevice : public oni::driver::DeviceBase {
 public:
  explicit SimDevice(std::shared_ptr<SimStation> s) : station_(std::move(s)) {
    const OniSensorType types[kSensors] = {ONI_SENSOR_DEPTH, ONI_SENSOR_COLOR, ONI_SENSOR_IR};
    for (int i = 0; i < kSensors; ++i) {
      modes_[i].pixelFormat = PixelFormatOf(types[i]);
      modes_[i].resolutionX = kWidth;
      modes_[i].resolutionY = kHeight;
      modes_[i].fps = int(std::lround(station_->uri.fps));
      sensors_[i].sensorType = types[i];
      sensors_[i].numSupportedVideoModes = 1;
      sensors_[i].pSupportedVideoModes = &modes_[i];
    }
    if (!station_->uri.world.empty()) watcher_ = std::thread([this] { WatchWorld(); });
  }
  ~SimDevice() override {
    watching_ = false;
    if (watcher_.joinable()) watcher_.join();
  }
  OniStatus getSensorInfoList(OniSensorInfo** infos, int* n) override {
    *infos = sensors_;
    *n = kSensors;
    return ONI_STATUS_OK;
  }
  oni::driver::StreamBase* createStream(OniSensorType type) override {
    if (type != ONI_SENSOR_DEPTH && type != ONI_SENSOR_COLOR && type != ONI_SENSOR_IR) return nullptr;
    return new SimStream(station_, type);
  }
  void destroyStream(oni::driver::StreamBase* s) override { delete s; }
  OniBool isPropertySupported(int id) override {
    return id == ONI_DEVICE_PROPERTY_SERIAL_NUMBER || id == ONI_DEVICE_PROPERTY_IMAGE_REGISTRATION || id == kSimWorldGenerationProperty;
  }
  OniStatus getProperty(int id, void* data, int* size) override {
    if (id == kSimWorldGenerationProperty && *size == int(sizeof(int))) {
      int64_t generation = 0;
      station_->Views(&generation);
      *static_cast<int*>(data) = int(generation);
      return ONI_STATUS_OK;
    }
    if (id == ONI_DEVICE_PROPERTY_SERIAL_NUMBER) {
      if (*size < int(station_->serial.size()) + 1) return ONI_STATUS_BAD_PARAMETER;
      std::memcpy(data, station_->serial.c_str(), station_->serial.size() + 1);
      *size = int(station_->serial.size()) + 1;
      return ONI_STATUS_OK;
    }
    if (id == ONI_DEVICE_PROPERTY_IMAGE_REGISTRATION && *size == int(sizeof(OniImageRegistrationMode))) {
      *static_cast<OniImageRegistrationMode*>(data) = ONI_IMAGE_REGISTRATION_OFF;
      return ONI_STATUS_OK;
    }
    return ONI_STATUS_NOT_SUPPORTED;
  }

 private:
  // Polls the world file and re-renders the station's views when its generation changes.
  void WatchWorld() {
    SimWorldScenes& scenes = *station_->scenes;
    std::string last_error;
    while (watching_) {
      int64_t shown = 0;
      station_->Views(&shown);
      auto world = ReadSimWorld(station_->uri.world);
      Status st = world.status();
      if (world.ok() && world->generation != shown) {
        auto scene = scenes.SceneFor(*world);
        st = scene.status();
        if (scene.ok())
          station_->SetViews(std::make_shared<const sim::StationViews>(sim::RenderStationViews(*scene, station_->base.station())), world->generation);
      }
      if (!st.ok() && st.message() != last_error)
        std::fprintf(stderr, "hair-sim driver: station %d: %s\n", station_->uri.station_id, st.message().c_str());
      last_error = st.ok() ? "" : st.message();
      for (int i = 0; i < 4 && watching_; ++i) std::this_thread::sleep_for(std::chrono::milliseconds(50));
    }
  }

  static constexpr int kSensors = 3;
  std::shared_ptr<SimStation> station_;
  OniVideoMode modes_[kSensors]{};
  OniSensorInfo sensors_[kSensors]{};
  std::atomic<bool> watching_{true};
  std::thread watcher_;
};

Result<std::shared_ptr<SimStation>> BuildStation(const SimStationUri& u) {
  auto st = std::make_shared<SimStation>();
  HAIR_ASSIGN_OR_RETURN(st->base, MakeSimStationScene(u));
  st->uri = u;
  const StationCalibration& cal = st->base.station();
  // The world as it is when the device opens; the watcher follows its changes.
  int64_t generation = 0;
  sim::Scene scene = st->base.scene;
  if (!u.world.empty()) {
    HAIR_ASSIGN_OR_RETURN(SimWorld world, ReadSimWorld(u.world));
    st->scenes = std::make_unique<SimWorldScenes>(st->base);
    HAIR_ASSIGN_OR_RETURN(scene, st->scenes->SceneFor(world));
    generation = world.generation;
  }
  st->SetViews(std::make_shared<const sim::StationViews>(sim::RenderStationViews(scene, cal)), generation);
  st->serial = "SIM" + std::to_string(u.rig_seed) + "-" + std::to_string(u.station_id);
  st->hfov_rad = float(2 * std::atan(kWidth / (2 * cal.ir.fx)));
  st->vfov_rad = float(2 * std::atan(kHeight / (2 * cal.ir.fy)));
  return st;
}

class HairSimDriver : public oni::driver::DriverBase {
 public:
  explicit HairSimDriver(OniDriverServices* services) : DriverBase(services) {}

  OniStatus initialize(oni::driver::DeviceConnectedCallback c, oni::driver::DeviceDisconnectedCallback d, oni::driver::DeviceStateChangedCallback s,
                       void* cookie) override {
    DriverBase::initialize(c, d, s, cookie);
    if (const char* list = std::getenv("HAIR_SIM_STATIONS")) {
      std::istringstream in(list);
      std::string id;
      while (std::getline(in, id, ',')) {
        if (!id.empty()) tryDevice((std::string(kSimUriScheme) + "station/" + id).c_str());
      }
    }
    return ONI_STATUS_OK;
  }

  OniStatus tryDevice(const char* uri) override {
    auto parsed = ParseSimStationUri(uri);
    if (!parsed.ok()) return ONI_STATUS_ERROR;
    std::lock_guard<std::mutex> lock(mu_);
    if (infos_.count(uri)) return ONI_STATUS_OK;
    auto info = std::make_unique<OniDeviceInfo>();
    std::memset(info.get(), 0, sizeof(OniDeviceInfo));
    std::snprintf(info->uri, sizeof(info->uri), "%s", uri);
    std::snprintf(info->vendor, sizeof(info->vendor), "hair-rig");
    std::snprintf(info->name, sizeof(info->name), "simulated station %d", parsed->station_id);
    info->usbVendorId = 0;
    info->usbProductId = 0;
    deviceConnected(info.get());
    infos_[uri] = std::move(info);
    return ONI_STATUS_OK;
  }

  oni::driver::DeviceBase* deviceOpen(const char* uri, const char* /*mode*/) override {
    auto parsed = ParseSimStationUri(uri);
    if (!parsed.ok()) {
      getServices().errorLoggerAppend("hair-sim driver: %s", parsed.status().message().c_str());
      return nullptr;
    }
    auto station = BuildStation(*parsed);
    if (!station.ok()) {
      getServices().errorLoggerAppend("hair-sim driver: %s", station.status().message().c_str());
      return nullptr;
    }
    return new SimDevice(*station);
  }

  void deviceClose(oni::driver::DeviceBase* d) override { delete d; }
  void shutdown() override {}

 private:
  std::mutex mu_;
  std::map<std::string, std::unique_ptr<OniDeviceInfo>> infos_;
};

}  // namespace
}  // namespace hair::node

using hair::node::HairSimDriver;
ONI_EXPORT_DRIVER(HairSimDriver)
