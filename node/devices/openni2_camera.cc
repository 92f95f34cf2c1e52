#include "node/devices/openni2_camera.h"

#include <OpenNI.h>

#include <algorithm>
#include <cstring>
#include <mutex>

#include "common/core/clock.h"

namespace hair::node {
namespace {

Status OniError(const std::string& what) { return FailedPrecondition(what + ": " + openni::OpenNI::getExtendedError()); }

Status InitializeOnce() {
  static std::mutex mu;
  static bool done = false;
  std::lock_guard<std::mutex> lock(mu);
  if (done) return Status::Ok();
  if (openni::OpenNI::initialize() != openni::STATUS_OK) return OniError("OpenNI2 did not initialize");
  done = true;
  return Status::Ok();
}

}  // namespace

struct OpenNiCamera::Impl {
  openni::Device device;
  openni::VideoStream depth, color;
  openni::Recorder recorder;
  bool has_color = false;
  ~Impl() {
    if (recorder.isValid()) {
      recorder.stop();
      recorder.destroy();
    }
    depth.stop();
    depth.destroy();
    if (has_color) {
      color.stop();
      color.destroy();
    }
    device.close();
  }
};

Result<std::vector<OpenNiDeviceInfo>> ListOpenNiDevices() {
  HAIR_RETURN_IF_ERROR(InitializeOnce());
  openni::Array<openni::DeviceInfo> list;
  openni::OpenNI::enumerateDevices(&list);
  std::vector<OpenNiDeviceInfo> out;
  for (int i = 0; i < list.getSize(); ++i)
    out.push_back({list[i].getUri(), list[i].getVendor(), list[i].getName(), list[i].getUsbVendorId(), list[i].getUsbProductId()});
  return out;
}

OpenNiCamera::~OpenNiCamera() = default;

Result<std::unique_ptr<OpenNiCamera>> OpenNiCamera::Open(const OpenNiCameraOptions& o) {
  HAIR_RETURN_IF_ERROR(o.Validate());
  HAIR_RETURN_IF_ERROR(InitializeOnce());
  std::unique_ptr<OpenNiCamera> cam(new OpenNiCamera());
  cam->impl_ = std::make_unique<Impl>();
  Impl& im = *cam->impl_;
  std::string wanted = o.uri;
  if (o.uri.rfind("serial:", 0) == 0) {
    // A serial number: the device among those listed whose serial it is.
    const std::string serial = o.uri.substr(7);
    HAIR_ASSIGN_OR_RETURN(std::vector<OpenNiDeviceInfo> listed, ListOpenNiDevices());
    std::vector<std::string> seen;
    wanted.clear();
    for (const auto& d : listed) {
      openni::Device probe;
      if (probe.open(d.uri.c_str()) != openni::STATUS_OK) continue;
      char sn[128] = {0};
      int n = sizeof(sn);
      if (probe.getProperty(ONI_DEVICE_PROPERTY_SERIAL_NUMBER, sn, &n) == openni::STATUS_OK) seen.push_back(std::string(sn) + " (" + d.uri + ")");
      probe.close();
      if (serial == sn) {
        wanted = d.uri;
        break;
      }
    }
    if (wanted.empty()) {
      std::string list;
      for (const auto& s : seen) list += (list.empty() ? "" : ", ") + s;
      return NotFound("no OpenNI2 device has serial '" + serial + "'; attached: " + (list.empty() ? "none" : list));
    }
  }
  const char* uri = wanted.empty() ? openni::ANY_DEVICE : wanted.c_str();
  if (im.device.open(uri) != openni::STATUS_OK)
    return OniError("cannot open OpenNI2 device '" + (o.uri.empty() ? std::string("<first device>") : o.uri) + "'");
  const openni::DeviceInfo& di = im.device.getDeviceInfo();
  cam->info_ = {di.getUri(), di.getVendor(), di.getName(), di.getUsbVendorId(), di.getUsbProductId()};
  char serial[128] = {0};
  int size = sizeof(serial);
  if (im.device.getProperty(ONI_DEVICE_PROPERTY_SERIAL_NUMBER, serial, &size) == openni::STATUS_OK) cam->serial_ = serial;

  if (im.depth.create(im.device, openni::SENSOR_DEPTH) != openni::STATUS_OK) return OniError("device '" + cam->info_.uri + "' has no depth stream");
  // Prefer 640x480 at 30 fps in millimetres, the Kinect v1 mode the pipeline expects.
  if (const openni::SensorInfo* si = im.device.getSensorInfo(openni::SENSOR_DEPTH)) {
    const auto& modes = si->getSupportedVideoModes();
    for (int i = 0; i < modes.getSize(); ++i) {
      if (modes[i].getResolutionX() == 640 && modes[i].getResolutionY() == 480 && modes[i].getFps() == 30 &&
          modes[i].getPixelFormat() == openni::PIXEL_FORMAT_DEPTH_1_MM) {
        im.depth.setVideoMode(modes[i]);
        break;
      }
    }
  }
  if (o.color && im.device.hasSensor(openni::SENSOR_COLOR)) {
    if (im.color.create(im.device, openni::SENSOR_COLOR) != openni::STATUS_OK) return OniError("cannot create the colour stream");
    im.has_color = true;
  }
  if (o.register_depth_to_color && im.has_color && im.device.isImageRegistrationModeSupported(openni::IMAGE_REGISTRATION_DEPTH_TO_COLOR)) {
    cam->depth_registered_ = im.device.setImageRegistrationMode(openni::IMAGE_REGISTRATION_DEPTH_TO_COLOR) == openni::STATUS_OK;
  }
  if (im.has_color) im.device.setDepthColorSyncEnabled(true);
  if (im.depth.start() != openni::STATUS_OK) return OniError("cannot start the depth stream");
  if (im.has_color && im.color.start() != openni::STATUS_OK) return OniError("cannot start the colour stream");
  cam->fps_ = im.depth.getVideoMode().getFps();
  return cam;
}

namespace {

// Makes the image w x h, keeping its buffer when it is already that size.
void Reshape(DepthImage& img, int w, int h) {
  img.width = w;
  img.height = h;
  img.unit_m = 1e-3;
  img.data.resize(size_t(w) * size_t(h));
}
void Reshape(ColorImage& img, int w, int h) {
  img.width = w;
  img.height = h;
  img.rgb.resize(size_t(w) * size_t(h) * 3);
}

}  // namespace

Status OpenNiCamera::ReadDepthInto(DepthFrame* out, int timeout_ms) {
  openni::VideoStream* streams[] = {&impl_->depth};
  int ready = -1;
  if (openni::OpenNI::waitForAnyStream(streams, 1, &ready, timeout_ms) != openni::STATUS_OK)
    return OniError("no depth frame from '" + info_.uri + "' within " + std::to_string(timeout_ms) + " ms");
  openni::VideoFrameRef f;
  if (impl_->depth.readFrame(&f) != openni::STATUS_OK) return OniError("depth read failed");
  if (f.getVideoMode().getPixelFormat() != openni::PIXEL_FORMAT_DEPTH_1_MM)
    return FailedPrecondition("depth stream of '" + info_.uri + "' is not in millimetres (PIXEL_FORMAT_DEPTH_1_MM)");
  out->host_monotonic_ns = MonotonicNs();
  out->device_timestamp_us = f.getTimestamp();
  out->frame_index = f.getFrameIndex();
  Reshape(out->depth, f.getWidth(), f.getHeight());
  const uint8_t* src = static_cast<const uint8_t*>(f.getData());
  for (int v = 0; v < f.getHeight(); ++v)
    std::memcpy(&out->depth.data[size_t(v) * f.getWidth()], src + size_t(v) * f.getStrideInBytes(), size_t(f.getWidth()) * 2);
  return Status::Ok();
}

Result<DepthFrame> OpenNiCamera::ReadDepth(int timeout_ms) {
  DepthFrame out;
  HAIR_RETURN_IF_ERROR(ReadDepthInto(&out, timeout_ms));
  return out;
}

// Leaves *out as it was unless a whole frame is read.
Status OpenNiCamera::ReadColorInto(ColorFrame* out, int timeout_ms) {
  if (!impl_->has_color) return FailedPrecondition("device '" + info_.uri + "' has no colour stream");
  openni::VideoStream* streams[] = {&impl_->color};
  int ready = -1;
  if (openni::OpenNI::waitForAnyStream(streams, 1, &ready, timeout_ms) != openni::STATUS_OK)
    return OniError("no colour frame from '" + info_.uri + "' within " + std::to_string(timeout_ms) + " ms");
  openni::VideoFrameRef f;
  if (impl_->color.readFrame(&f) != openni::STATUS_OK) return OniError("colour read failed");
  if (f.getVideoMode().getPixelFormat() != openni::PIXEL_FORMAT_RGB888)
    return FailedPrecondition("colour stream of '" + info_.uri + "' is not RGB888");
  out->host_monotonic_ns = MonotonicNs();
  out->device_timestamp_us = f.getTimestamp();
  out->frame_index = f.getFrameIndex();
  Reshape(out->color, f.getWidth(), f.getHeight());
  const uint8_t* src = static_cast<const uint8_t*>(f.getData());
  for (int v = 0; v < f.getHeight(); ++v)
    std::memcpy(&out->color.rgb[size_t(v) * f.getWidth() * 3], src + size_t(v) * f.getStrideInBytes(), size_t(f.getWidth()) * 3);
  return Status::Ok();
}

Result<ColorFrame> OpenNiCamera::ReadColor(int timeout_ms) {
  ColorFrame out;
  HAIR_RETURN_IF_ERROR(ReadColorInto(&out, timeout_ms));
  return out;
}

Status OpenNiCamera::ReadDepthKeepingColor(DepthFrame* depth, ColorFrame* latest, int timeout_ms) {
  if (!impl_->has_color) return ReadDepthInto(depth, timeout_ms);
  const int64_t deadline = MonotonicNs() + int64_t(timeout_ms) * 1'000'000;
  openni::VideoStream* streams[] = {&impl_->depth, &impl_->color};
  while (true) {
    int left_ms = int((deadline - MonotonicNs()) / 1'000'000);
    int ready = -1;
    if (left_ms < 0 || openni::OpenNI::waitForAnyStream(streams, 2, &ready, left_ms) != openni::STATUS_OK)
      return OniError("no depth frame from '" + info_.uri + "' within " + std::to_string(timeout_ms) + " ms");
    if (ready == 0) return ReadDepthInto(depth, 0);
    (void)ReadColorInto(latest, 0);  // a colour frame that fails to read leaves the last one
  }
}

Result<std::vector<uint8_t>> OpenNiCamera::CaptureIr(int* width, int* height, int timeout_ms) {
  if (!impl_->device.hasSensor(openni::SENSOR_IR)) return FailedPrecondition("device '" + info_.uri + "' has no IR stream");
  if (impl_->has_color) impl_->color.stop();
  struct Restart {
    Impl* im;
    ~Restart() {
      if (im->has_color) im->color.start();
    }
  } restart{impl_.get()};
  openni::VideoStream ir;
  if (ir.create(impl_->device, openni::SENSOR_IR) != openni::STATUS_OK) return OniError("cannot create the IR stream of '" + info_.uri + "'");
  struct Destroy {
    openni::VideoStream* s;
    ~Destroy() {
      s->stop();
      s->destroy();
    }
  } destroy{&ir};
  if (ir.start() != openni::STATUS_OK) return OniError("cannot start the IR stream of '" + info_.uri + "'");
  // The first frames after a switch can be dark while the sensor settles: take the third.
  openni::VideoFrameRef f;
  for (int k = 0; k < 3; ++k) {
    openni::VideoStream* streams[] = {&ir};
    int ready = -1;
    if (openni::OpenNI::waitForAnyStream(streams, 1, &ready, timeout_ms) != openni::STATUS_OK)
      return OniError("no IR frame from '" + info_.uri + "' within " + std::to_string(timeout_ms) + " ms");
    if (ir.readFrame(&f) != openni::STATUS_OK) return OniError("IR read failed");
  }
  const openni::PixelFormat pf = f.getVideoMode().getPixelFormat();
  if (pf != openni::PIXEL_FORMAT_GRAY16 && pf != openni::PIXEL_FORMAT_GRAY8)
    return FailedPrecondition("IR stream of '" + info_.uri + "' is neither GRAY16 nor GRAY8");
  *width = f.getWidth();
  *height = f.getHeight();
  std::vector<uint8_t> out(size_t(f.getWidth()) * f.getHeight());
  const uint8_t* src = static_cast<const uint8_t*>(f.getData());
  for (int v = 0; v < f.getHeight(); ++v) {
    const uint8_t* row = src + size_t(v) * f.getStrideInBytes();
    uint8_t* o = &out[size_t(v) * f.getWidth()];
    if (pf == openni::PIXEL_FORMAT_GRAY8) {
      std::memcpy(o, row, size_t(f.getWidth()));
    } else {
      // The Kinect's IR is 10-bit in 16-bit pixels.
      const uint16_t* r16 = reinterpret_cast<const uint16_t*>(row);
      for (int u = 0; u < f.getWidth(); ++u) o[u] = uint8_t(std::min<int>(255, r16[u] >> 2));
    }
  }
  return out;
}

Result<int> OpenNiCamera::IntProperty(int id) {
  int value = 0;
  if (impl_->device.getProperty(id, &value) != openni::STATUS_OK) return OniError("device '" + info_.uri + "' has no property " + std::to_string(id));
  return value;
}

Status OpenNiCamera::StartRecording(const std::string& path) {
  if (impl_->recorder.isValid()) return FailedPrecondition("already recording");
  if (impl_->recorder.create(path.c_str()) != openni::STATUS_OK) return OniError("cannot create recording '" + path + "'");
  if (impl_->recorder.attach(impl_->depth) != openni::STATUS_OK) return OniError("cannot record the depth stream");
  if (impl_->has_color && impl_->recorder.attach(impl_->color) != openni::STATUS_OK) return OniError("cannot record the colour stream");
  if (impl_->recorder.start() != openni::STATUS_OK) return OniError("cannot start recording '" + path + "'");
  return Status::Ok();
}

void OpenNiCamera::StopRecording() {
  if (!impl_->recorder.isValid()) return;
  impl_->recorder.stop();
  impl_->recorder.destroy();
}

}  // namespace hair::node
