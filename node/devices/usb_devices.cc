#include "node/devices/usb_devices.h"

#include <libusb.h>

#include <atomic>
#include <cstdio>
#include <thread>

namespace hair::node {

const char* UsbDeviceRoleName(UsbDeviceRole r) {
  switch (r) {
    case UsbDeviceRole::kKinectCamera: return "Kinect camera";
    case UsbDeviceRole::kKinectMotor: return "Kinect motor";
    case UsbDeviceRole::kKinectAudio: return "Kinect audio";
    case UsbDeviceRole::kDslr: return "DSLR";
    case UsbDeviceRole::kVideoCapture: return "video capture (UVC)";
    case UsbDeviceRole::kOther: return "other";
  }
  return "other";
}

std::string UsbDevice::Describe() const {
  char buf[96];
  std::snprintf(buf, sizeof(buf), "%04x:%04x %s (bus %u, address %u)", vendor_id, product_id, UsbDeviceRoleName(role), bus, address);
  return buf;
}

UsbDeviceRole ClassifyUsbDevice(uint16_t vid, uint16_t pid, uint8_t device_class, uint8_t interface_class) {
  if (vid == 0x045e) {  // Microsoft: the Kinect v1 shows up as three devices
    if (pid == 0x02ae) return UsbDeviceRole::kKinectCamera;
    if (pid == 0x02b0) return UsbDeviceRole::kKinectMotor;
    if (pid == 0x02ad || pid == 0x02bb) return UsbDeviceRole::kKinectAudio;
  }
  if (vid == 0x1d27) return UsbDeviceRole::kKinectCamera;                                             // PrimeSense / ASUS Xtion, same PS1080 driver
  if (vid == 0x04a9 || vid == 0x04b0 || vid == 0x054c || vid == 0x04cb) return UsbDeviceRole::kDslr;  // Canon, Nikon, Sony, Fujifilm
  if (device_class == LIBUSB_CLASS_VIDEO || interface_class == LIBUSB_CLASS_VIDEO) return UsbDeviceRole::kVideoCapture;
  return UsbDeviceRole::kOther;
}

namespace {

UsbDevice Describe(libusb_device* dev) {
  UsbDevice d;
  libusb_device_descriptor desc{};
  libusb_get_device_descriptor(dev, &desc);
  d.vendor_id = desc.idVendor;
  d.product_id = desc.idProduct;
  d.bus = libusb_get_bus_number(dev);
  d.address = libusb_get_device_address(dev);
  uint8_t interface_class = 0;
  libusb_config_descriptor* cfg = nullptr;
  if (libusb_get_active_config_descriptor(dev, &cfg) == 0 && cfg) {
    if (cfg->bNumInterfaces > 0 && cfg->interface[0].num_altsetting > 0) interface_class = cfg->interface[0].altsetting[0].bInterfaceClass;
    libusb_free_config_descriptor(cfg);
  }
  d.role = ClassifyUsbDevice(d.vendor_id, d.product_id, desc.bDeviceClass, interface_class);
  return d;
}

}  // namespace

Result<std::vector<UsbDevice>> ListUsbDevices() {
  libusb_context* ctx = nullptr;
  if (int rc = libusb_init(&ctx); rc != 0) return FailedPrecondition(std::string("libusb could not start: ") + libusb_strerror(rc));
  libusb_device** list = nullptr;
  ssize_t n = libusb_get_device_list(ctx, &list);
  if (n < 0) {
    libusb_exit(ctx);
    return FailedPrecondition(std::string("libusb could not list devices: ") + libusb_strerror(int(n)));
  }
  std::vector<UsbDevice> out;
  for (ssize_t i = 0; i < n; ++i) out.push_back(Describe(list[i]));
  libusb_free_device_list(list, 1);
  libusb_exit(ctx);
  return out;
}

struct UsbHotplugMonitor::Impl {
  libusb_context* ctx = nullptr;
  libusb_hotplug_callback_handle handle = 0;
  Callback callback;
  std::atomic<bool> stop{false};
  std::thread thread;
  static int LIBUSB_CALL OnEvent(libusb_context*, libusb_device* dev, libusb_hotplug_event ev, void* self) {
    static_cast<Impl*>(self)->callback(ev == LIBUSB_HOTPLUG_EVENT_DEVICE_ARRIVED, Describe(dev));
    return 0;
  }
};

Result<std::unique_ptr<UsbHotplugMonitor>> UsbHotplugMonitor::Start(Callback callback) {
  std::unique_ptr<UsbHotplugMonitor> m(new UsbHotplugMonitor());
  m->impl_ = std::make_unique<Impl>();
  Impl& im = *m->impl_;
  im.callback = std::move(callback);
  if (int rc = libusb_init(&im.ctx); rc != 0) return FailedPrecondition(std::string("libusb could not start: ") + libusb_strerror(rc));
  if (!libusb_has_capability(LIBUSB_CAP_HAS_HOTPLUG)) return FailedPrecondition("this libusb has no hotplug support");
  int rc = libusb_hotplug_register_callback(im.ctx, libusb_hotplug_event(LIBUSB_HOTPLUG_EVENT_DEVICE_ARRIVED | LIBUSB_HOTPLUG_EVENT_DEVICE_LEFT),
                                            LIBUSB_HOTPLUG_NO_FLAGS, LIBUSB_HOTPLUG_MATCH_ANY, LIBUSB_HOTPLUG_MATCH_ANY, LIBUSB_HOTPLUG_MATCH_ANY,
                                            &Impl::OnEvent, &im, &im.handle);
  if (rc != LIBUSB_SUCCESS) return FailedPrecondition(std::string("libusb hotplug registration failed: ") + libusb_strerror(rc));
  im.thread = std::thread([&im] {
    while (!im.stop) {
      timeval tv{0, 200000};
      libusb_handle_events_timeout_completed(im.ctx, &tv, nullptr);
    }
  });
  return m;
}

UsbHotplugMonitor::~UsbHotplugMonitor() {
  if (!impl_) return;
  impl_->stop = true;
  if (impl_->ctx && impl_->handle) libusb_hotplug_deregister_callback(impl_->ctx, impl_->handle);
  if (impl_->thread.joinable()) impl_->thread.join();
  if (impl_->ctx) libusb_exit(impl_->ctx);
}

}  // namespace hair::node
