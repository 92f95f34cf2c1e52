#include "node/devices/usb_devices.h"

#include <gtest/gtest.h>

namespace hair::node {
namespace {

TEST(UsbDevices, KinectMotorAndCamerasAreRecognised) {
  EXPECT_EQ(ClassifyUsbDevice(0x045e, 0x02ae, 0, 0), UsbDeviceRole::kKinectCamera);
  EXPECT_EQ(ClassifyUsbDevice(0x045e, 0x02b0, 0, 0), UsbDeviceRole::kKinectMotor);
  EXPECT_EQ(ClassifyUsbDevice(0x045e, 0x02ad, 0, 0), UsbDeviceRole::kKinectAudio);
  EXPECT_EQ(ClassifyUsbDevice(0x04a9, 0x31cf, 0, 6), UsbDeviceRole::kDslr);  // a Canon in PTP mode
  EXPECT_EQ(ClassifyUsbDevice(0x1234, 0x5678, 0xef, 0x0e), UsbDeviceRole::kVideoCapture);
  EXPECT_EQ(ClassifyUsbDevice(0x045e, 0x0745, 0, 3), UsbDeviceRole::kOther);  // a Microsoft mouse
  UsbDevice d{0x045e, 0x02ae, 1, 4, UsbDeviceRole::kKinectCamera};
  EXPECT_EQ(d.Describe(), "045e:02ae Kinect camera (bus 1, address 4)");
}

TEST(UsbDevices, ListingRunsOnThisMachine) {
  // This machine has no USB devices of its own, but libusb must start and list without error.
  auto list = ListUsbDevices();
  ASSERT_TRUE(list.ok()) << list.status().ToString();
  for (const auto& d : *list) EXPECT_FALSE(d.Describe().empty());
}

}  // namespace
}  // namespace hair::node
