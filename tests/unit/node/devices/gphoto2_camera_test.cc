// gphoto2 still cameras without a camera (node/devices/gphoto2_camera): the helpers, and the
// download path through libgphoto2's real "directory" driver.
#include "node/devices/gphoto2_camera.h"

#include <gmock/gmock.h>
#include <gphoto2/gphoto2-port-result.h>
#include <gphoto2/gphoto2-result.h>
#include <gtest/gtest.h>

#include <filesystem>

#include "tests/support/test_data.h"
#include "tests/unit/node/devices/test_jpeg.h"

namespace hair::node {
namespace {

using ::testing::HasSubstr;
using namespace test_jpeg;

// ---------------------------------------------------------------- gphoto2 helpers

TEST(Gphoto2Choice, NoCameraIsNotFound) {
  auto c = ChooseGphoto2Camera({}, "");
  EXPECT_EQ(c.status().code(), StatusCode::kNotFound);
  EXPECT_THAT(c.status().message(), HasSubstr("no camera attached"));
}

TEST(Gphoto2Choice, TheFirstCameraOrTheOneOnThePort) {
  const std::vector<Gphoto2Detected> d = {
      {"USB PTP Class Camera", "usb:001,004"}, {"Canon EOS 500D", "usb:001,004"}, {"Nikon DSC D90", "usb:002,007"}};
  auto first = ChooseGphoto2Camera(d, "");
  ASSERT_TRUE(first.ok());
  EXPECT_EQ(first->model, "Canon EOS 500D");  // the named driver, not the generic one, on the same port
  EXPECT_EQ(first->port, "usb:001,004");
  auto nikon = ChooseGphoto2Camera(d, "usb:002,007");
  ASSERT_TRUE(nikon.ok());
  EXPECT_EQ(nikon->model, "Nikon DSC D90");
  auto missing = ChooseGphoto2Camera(d, "usb:003,001");
  EXPECT_EQ(missing.status().code(), StatusCode::kNotFound);
  EXPECT_THAT(missing.status().message(), HasSubstr("'usb:003,001'"));
  EXPECT_THAT(missing.status().message(), HasSubstr("Nikon DSC D90 at usb:002,007"));
}

TEST(Gphoto2Choice, ADiskPortGetsTheDirectoryDriver) {
  auto disk = ChooseGphoto2Camera({}, "disk:/media/card");
  ASSERT_TRUE(disk.ok()) << disk.status().ToString();
  EXPECT_EQ(disk->model, "Directory Browse");
  EXPECT_EQ(disk->port, "disk:/media/card");
  EXPECT_EQ(ChooseGphoto2Camera({}, "disk:").status().code(), StatusCode::kInvalidArgument);
}

TEST(Gphoto2Widgets, TheFirstNameTheCameraHasIsUsed) {
  EXPECT_EQ(Gphoto2WidgetNames("shutter"), (std::vector<std::string>{"shutterspeed", "shutterspeed2", "exposuretime"}));
  EXPECT_TRUE(Gphoto2WidgetNames("focus").empty());
  const std::vector<std::string> nikon = {"iso", "shutterspeed2", "f-number", "serialnumber"};
  EXPECT_EQ(ChooseGphoto2Widget("shutter", nikon), "shutterspeed2");
  EXPECT_EQ(ChooseGphoto2Widget("aperture", nikon), "f-number");
  EXPECT_EQ(ChooseGphoto2Widget("serial", nikon), "serialnumber");
  const std::vector<std::string> canon = {"iso", "shutterspeed", "shutterspeed2", "aperture"};
  EXPECT_EQ(ChooseGphoto2Widget("shutter", canon), "shutterspeed");
  EXPECT_EQ(ChooseGphoto2Widget("aperture", canon), "aperture");
  EXPECT_EQ(ChooseGphoto2Widget("serial", canon), "");
}

TEST(Gphoto2Settings, NormalizeToOneSpelling) {
  EXPECT_EQ(NormalizeAperture("f/8"), "f/8");
  EXPECT_EQ(NormalizeAperture("8"), "f/8");
  EXPECT_EQ(NormalizeAperture(" F8.0 "), "f/8");
  EXPECT_EQ(NormalizeAperture("f5.6"), "f/5.6");
  EXPECT_EQ(NormalizeAperture("implicit auto"), "implicit auto");
  EXPECT_EQ(NormalizeShutter("1/125"), "1/125");
  EXPECT_EQ(NormalizeShutter("1/125s"), "1/125");
  EXPECT_EQ(NormalizeShutter("0.008"), "1/125");
  EXPECT_EQ(NormalizeShutter("0.0080s"), "1/125");
  EXPECT_EQ(NormalizeShutter("1/4000"), "1/4000");
  EXPECT_EQ(NormalizeShutter("30"), "30");
  EXPECT_EQ(NormalizeShutter("30\""), "30");
  EXPECT_EQ(NormalizeShutter("2.5"), "2.5");
  EXPECT_EQ(NormalizeShutter("0.3"), "0.3");  // not a whole reciprocal
  EXPECT_EQ(NormalizeShutter("bulb"), "bulb");
  EXPECT_EQ(NormalizeIso("100"), "100");
  EXPECT_EQ(NormalizeIso("ISO 1600"), "1600");
  EXPECT_EQ(NormalizeIso("Auto"), "auto");
  EXPECT_EQ(NormalizeIso("Auto ISO"), "auto");
  EXPECT_EQ(NormalizeIso("Hi 1"), "Hi 1");
}

TEST(Gphoto2Errors, NameTheCallTheCameraAndGphotosText) {
  Status claim = Gphoto2Error("gp_camera_init", GP_ERROR_IO_USB_CLAIM, "Canon EOS 500D at usb:001,004");
  EXPECT_EQ(claim.code(), StatusCode::kUnavailable);
  EXPECT_THAT(claim.message(), HasSubstr("gp_camera_init on Canon EOS 500D at usb:001,004 failed: "));
  EXPECT_THAT(claim.message(), HasSubstr(gp_port_result_as_string(GP_ERROR_IO_USB_CLAIM)));
  EXPECT_THAT(claim.message(), HasSubstr("(gphoto2 error -53)"));
  EXPECT_EQ(Gphoto2Error("gp_camera_capture", GP_ERROR_CAMERA_BUSY).code(), StatusCode::kUnavailable);
  EXPECT_EQ(Gphoto2Error("gp_camera_capture", GP_ERROR_NOT_SUPPORTED).code(), StatusCode::kFailedPrecondition);
  EXPECT_EQ(Gphoto2Error("gp_abilities_list_lookup_model", GP_ERROR_MODEL_NOT_FOUND).code(), StatusCode::kNotFound);
  EXPECT_EQ(Gphoto2Error("gp_camera_file_get", GP_ERROR_CORRUPTED_DATA).code(), StatusCode::kDataLoss);
  EXPECT_EQ(Gphoto2Error("gp_port_info_list_lookup_path", GP_ERROR_UNKNOWN_PORT).code(), StatusCode::kInvalidArgument);
  EXPECT_EQ(Gphoto2Error("gp_camera_capture", GP_ERROR).code(), StatusCode::kIoError);
  EXPECT_EQ(Gphoto2Error("gp_camera_autodetect", GP_ERROR).message().rfind("gp_camera_autodetect failed: ", 0), 0u);
}

// ---------------------------------------------------------------- gphoto2 through the directory driver
// libgphoto2's "Directory Browse" driver serves a folder as a camera card, so the open, list,
// download, delete and settings paths run through the real library here. It cannot capture.

TEST(Gphoto2Directory, DownloadsTheFileUntouchedAndDeletesItWhenAsked) {
  testing::ScopedTempDir dir("hair-gphoto2");
  const Bytes jpeg = Encode(TestImage(640, 480));
  WriteFile(dir.path() / "still.jpg", jpeg);
  auto cam = Gphoto2Camera::Open("disk:" + dir.path().string());
  ASSERT_TRUE(cam.ok()) << cam.status().ToString();
  EXPECT_EQ((*cam)->model(), "Directory Browse");
  EXPECT_EQ((*cam)->Describe(), "gphoto2 Directory Browse at disk:" + dir.path().string());
  auto files = (*cam)->ListFiles("/");
  ASSERT_TRUE(files.ok()) << files.status().ToString();
  EXPECT_EQ(*files, std::vector<std::string>{"still.jpg"});

  auto kept = (*cam)->Download("/", "still.jpg", /*delete_from_camera=*/false);
  ASSERT_TRUE(kept.ok()) << kept.status().ToString();
  EXPECT_EQ(kept->jpeg, jpeg);
  EXPECT_EQ(kept->width, 640);
  EXPECT_EQ(kept->height, 480);
  EXPECT_EQ(kept->settings.at("model"), "Directory Browse");
  // The driver has no config widgets, so the exposure is unknown rather than invented.
  EXPECT_EQ(kept->settings.at("iso"), "unknown");
  EXPECT_EQ(kept->settings.at("shutter"), "unknown");
  EXPECT_EQ(kept->settings.at("aperture"), "unknown");
  EXPECT_EQ(kept->settings.count("serial"), 0u);
  EXPECT_TRUE(std::filesystem::exists(dir.path() / "still.jpg"));

  auto taken = (*cam)->Download("/", "still.jpg", /*delete_from_camera=*/true);
  ASSERT_TRUE(taken.ok()) << taken.status().ToString();
  EXPECT_EQ(taken->jpeg, jpeg);
  EXPECT_FALSE(std::filesystem::exists(dir.path() / "still.jpg"));
}

TEST(Gphoto2Directory, CaptureIsUnsupportedAndSaysSo) {
  testing::ScopedTempDir dir("hair-gphoto2");
  auto cam = OpenGphoto2Camera("disk:" + dir.path().string());
  ASSERT_TRUE(cam.ok()) << cam.status().ToString();
  auto still = (*cam)->Capture();
  ASSERT_FALSE(still.ok());
  EXPECT_EQ(still.status().code(), StatusCode::kFailedPrecondition);
  EXPECT_THAT(still.status().message(), HasSubstr("gp_camera_capture on Directory Browse at disk:" + dir.path().string() + " failed: "));
  EXPECT_THAT(still.status().message(), HasSubstr(gp_port_result_as_string(GP_ERROR_NOT_SUPPORTED)));
}

TEST(Gphoto2Directory, NonJpegAndMissingFilesAreNamed) {
  testing::ScopedTempDir dir("hair-gphoto2");
  Bytes png;
  ASSERT_TRUE(cv::imencode(".png", TestImage(8, 8), png));
  WriteFile(dir.path() / "IMG_0001.png", png);
  const Bytes jpeg = Encode(TestImage(64, 64));
  WriteFile(dir.path() / "cut.jpg", Bytes(jpeg.begin(), jpeg.begin() + std::ptrdiff_t(jpeg.size() / 2)));
  auto cam = Gphoto2Camera::Open("disk:" + dir.path().string());
  ASSERT_TRUE(cam.ok()) << cam.status().ToString();

  auto png_still = (*cam)->Download("/", "IMG_0001.png", false);
  EXPECT_EQ(png_still.status().code(), StatusCode::kInvalidArgument);
  EXPECT_THAT(png_still.status().message(), HasSubstr("'/IMG_0001.png' of Directory Browse"));
  EXPECT_THAT(png_still.status().message(), HasSubstr("not a JPEG"));

  auto cut = (*cam)->Download("/", "cut.jpg", false);
  EXPECT_EQ(cut.status().code(), StatusCode::kDataLoss);
  EXPECT_THAT(cut.status().message(), HasSubstr("without an EOI marker"));

  auto missing = (*cam)->Download("/", "nope.jpg", false);
  ASSERT_FALSE(missing.ok());
  EXPECT_THAT(missing.status().message(), HasSubstr("gp_camera_file_get on '/nope.jpg' of Directory Browse"));
}

TEST(Gphoto2Directory, AMissingFolderIsNotFound) {
  testing::ScopedTempDir dir("hair-gphoto2");
  const std::string port = "disk:" + (dir.path() / "no-such-card").string();
  auto cam = OpenGphoto2Camera(port);
  EXPECT_EQ(cam.status().code(), StatusCode::kNotFound);
  EXPECT_THAT(cam.status().message(), HasSubstr("gphoto2 port '" + port + "': no such folder"));
}

TEST(Gphoto2Camera, APortWithNoCameraIsNotFound) {
  // No machine has USB bus 999, so this holds with or without a camera attached.
  auto cam = OpenGphoto2Camera("usb:999,999");
  ASSERT_FALSE(cam.ok());
  EXPECT_EQ(cam.status().code(), StatusCode::kNotFound);
  EXPECT_THAT(cam.status().message(), HasSubstr("no camera at gphoto2 port 'usb:999,999'"));
}

}  // namespace
}  // namespace hair::node
