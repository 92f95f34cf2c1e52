// Needs a person and a Kinect: plug the Kinect in within 30 s of the start. Label `hardware`.
#include <gtest/gtest.h>

#include <atomic>
#include <chrono>
#include <thread>

#include "node/devices/usb_devices.h"

namespace hair::node {
namespace {

TEST(UsbHotplug, SeesAKinectArrive) {
  std::atomic<bool> seen{false};
  auto m = UsbHotplugMonitor::Start([&](bool attached, const UsbDevice& d) {
    if (attached && d.role == UsbDeviceRole::kKinectCamera) seen = true;
  });
  ASSERT_TRUE(m.ok()) << m.status().ToString();
  for (int i = 0; i < 300 && !seen; ++i) std::this_thread::sleep_for(std::chrono::milliseconds(100));
  EXPECT_TRUE(seen) << "no Kinect camera (045e:02ae) arrived within 30 s";
}

}  // namespace
}  // namespace hair::node
