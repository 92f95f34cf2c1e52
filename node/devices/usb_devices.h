// USB presence and hotplug through libusb: which Kinect, Kinect motor and camera devices are
// attached, and when one comes or goes.
#pragma once

#include <cstdint>
#include <functional>
#include <memory>
#include <string>
#include <vector>

#include "common/core/status.h"

namespace hair::node {

enum class UsbDeviceRole { kOther, kKinectCamera, kKinectMotor, kKinectAudio, kDslr, kVideoCapture };
const char* UsbDeviceRoleName(UsbDeviceRole role);

struct UsbDevice {
  uint16_t vendor_id = 0, product_id = 0;
  uint8_t bus = 0, address = 0;
  UsbDeviceRole role = UsbDeviceRole::kOther;
  std::string Describe() const;  // "045e:02ae Kinect camera (bus 1, address 4)"
};

// What a vendor:product (and the device class, 0x0e being video) is to a capture rig.
UsbDeviceRole ClassifyUsbDevice(uint16_t vendor_id, uint16_t product_id, uint8_t device_class, uint8_t interface_class);

// Every attached device, classified. Fails with a clear message when libusb cannot start.
Result<std::vector<UsbDevice>> ListUsbDevices();

// Calls back on attach and detach of any device, from its own thread, until destroyed.
class UsbHotplugMonitor {
 public:
  using Callback = std::function<void(bool attached, const UsbDevice& device)>;
  // Fails where libusb has no hotplug support (no udev or usbfs, as in a container).
  static Result<std::unique_ptr<UsbHotplugMonitor>> Start(Callback callback);
  ~UsbHotplugMonitor();

 private:
  UsbHotplugMonitor() = default;
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace hair::node
