// A V4L2 video device (a UVC webcam, or an HDMI capture card on a camera's clean output) used as
// the station's still camera: one frame per Capture(), delivered as a JPEG.
#pragma once

#include <cstdint>
#include <memory>
#include <span>
#include <string>
#include <vector>

#include "common/core/status.h"
#include "node/devices/dslr_source.h"

namespace hair::node {

// A V4L2 pixel format code, as v4l2_fourcc builds it.
constexpr uint32_t FourCc(char a, char b, char c, char d) {
  return uint32_t(uint8_t(a)) | uint32_t(uint8_t(b)) << 8 | uint32_t(uint8_t(c)) << 16 | uint32_t(uint8_t(d)) << 24;
}
inline constexpr uint32_t kFourCcMjpeg = FourCc('M', 'J', 'P', 'G');
inline constexpr uint32_t kFourCcJpeg = FourCc('J', 'P', 'E', 'G');
inline constexpr uint32_t kFourCcYuyv = FourCc('Y', 'U', 'Y', 'V');
// "MJPG"; unprintable bytes become '?'.
std::string FourCcName(uint32_t fourcc);

struct V4l2Options {
  // Device node.
  std::string device = "/dev/video0";
  // Wanted frame size, pixels; the nearest size the device offers is taken.
  int width = 1920, height = 1080;
  // Pixel formats to accept, most wanted first; MJPG, JPEG and YUYV are the ones we can store.
  std::vector<uint32_t> fourccs = {kFourCcMjpeg, kFourCcYuyv};
  // Driver buffers to stream into, 1..32.
  int buffers = 4;
  // JPEG quality for frames we encode ourselves (YUYV), 1..100.
  int jpeg_quality = 95;
  // Longest wait for one frame, milliseconds, > 0.
  int timeout_ms = 2000;
  // Frames dropped after the stream starts so auto-exposure can settle, 0..100.
  int warmup_frames = 5;
  Status Validate() const;
};

// One pixel format at one frame size that a device offers.
struct V4l2FormatOption {
  uint32_t fourcc = 0;
  int width = 0, height = 0;
  bool operator==(const V4l2FormatOption&) const = default;
};

// The offered format to ask for. The size nearest the wanted one (least |dw| + |dh|, the larger on
// a tie) wins, since a still is about resolution; among formats at that size, the earlier in
// options.fourccs. FailedPrecondition when nothing offered is in options.fourccs, listing what was.
Result<V4l2FormatOption> ChooseV4l2Format(const std::vector<V4l2FormatOption>& offered, const V4l2Options& options);

// Packed YUYV 4:2:2 (Y0 U Y1 V per pixel pair) to packed BGR, BT.601 limited range (OpenCV's
// COLOR_YUV2BGR_YUYV). `bytes_per_line` 0 means 2 * width. Width must be even.
Result<std::vector<uint8_t>> YuyvToBgr(std::span<const uint8_t> yuyv, int width, int height, int bytes_per_line);

// One captured frame as a still: MJPG and JPEG frames pass through, with the standard Huffman
// tables inserted when the frame has none; YUYV frames are converted and encoded at jpeg_quality.
// width and height come from the resulting JPEG's SOF. Settings are left to the caller.
Result<DslrStill> StillFromV4l2Frame(std::span<const uint8_t> frame, const V4l2FormatOption& format, int bytes_per_line, int jpeg_quality);

class V4l2Camera final : public DslrSource {
 public:
  // Opens, negotiates the format, maps the buffers and starts streaming. Errors name the device,
  // the ioctl and strerror(errno).
  static Result<std::unique_ptr<V4l2Camera>> Open(const V4l2Options& options);
  // Stops the stream, unmaps the buffers and closes the device.
  ~V4l2Camera() override;
  V4l2Camera(const V4l2Camera&) = delete;
  V4l2Camera& operator=(const V4l2Camera&) = delete;

  // The first frame that completes after the call (frames already queued are dropped).
  // Settings: "format" ("MJPG 1920x1080"), "driver", "card", "model" (the card), "bus", and
  // "iso", "shutter", "aperture" as "n/a".
  Result<DslrStill> Capture() override;
  std::string Describe() const override;  // "V4L2 /dev/video0 (uvcvideo: HD Webcam C920), MJPG 1920x1080"

  const V4l2FormatOption& format() const { return format_; }

 private:
  V4l2Camera() = default;
  struct Impl;
  std::unique_ptr<Impl> impl_;
  V4l2Options options_;
  V4l2FormatOption format_;
  int bytes_per_line_ = 0;
  std::string driver_, card_, bus_;
};

Result<std::unique_ptr<DslrSource>> OpenV4l2Camera(const V4l2Options& options);

}  // namespace hair::node
