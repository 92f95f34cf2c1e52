#include "node/devices/v4l2_camera.h"

#include <errno.h>
#include <fcntl.h>
#include <linux/videodev2.h>
#include <poll.h>
#include <string.h>
#include <sys/ioctl.h>
#include <sys/mman.h>
#include <unistd.h>

#include <algorithm>
#include <cstdlib>
#include <cstring>
#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "common/core/clock.h"
#include "node/devices/jpeg_info.h"

namespace hair::node {

static_assert(kFourCcMjpeg == V4L2_PIX_FMT_MJPEG);
static_assert(kFourCcJpeg == V4L2_PIX_FMT_JPEG);
static_assert(kFourCcYuyv == V4L2_PIX_FMT_YUYV);

namespace {

bool IsJpegFourCc(uint32_t f) { return f == kFourCcMjpeg || f == kFourCcJpeg; }
bool CanStore(uint32_t f) { return IsJpegFourCc(f) || f == kFourCcYuyv; }

std::string FormatName(const V4l2FormatOption& f) { return FourCcName(f.fourcc) + " " + std::to_string(f.width) + "x" + std::to_string(f.height); }

// `call` on `device` failed with errno `err`.
Status ErrnoStatus(const std::string& device, const std::string& call, int err) {
  std::string m = device + ": " + call + " failed: " + std::strerror(err);
  switch (err) {
    case ENOENT:
    case ENODEV:
    case ENXIO: return NotFound(m);
    case EACCES:
    case EPERM:
    case EBUSY:
    case EAGAIN: return Status(StatusCode::kUnavailable, m);
    case ENOTTY: return FailedPrecondition(m + " (not a V4L2 device)");
    case EINVAL: return InvalidArgument(m);
    default: return IoError(m);
  }
}

// 0, or the errno of the failed ioctl (retried while interrupted).
int Xioctl(int fd, unsigned long request, void* arg) {
  while (ioctl(fd, request, arg) == -1)
    if (errno != EINTR) return errno;
  return 0;
}

// A fixed-size, NUL-padded string field of a V4L2 struct.
template <size_t N>
std::string Field(const uint8_t (&f)[N]) {
  const char* p = reinterpret_cast<const char*>(f);
  return std::string(p, strnlen(p, N));
}

// The one size of a stepwise or continuous range nearest the wanted size.
V4l2FormatOption Snap(uint32_t fourcc, const v4l2_frmsize_stepwise& s, int want_w, int want_h) {
  auto snap = [](int want, uint32_t lo, uint32_t hi, uint32_t step) {
    const int64_t clamped = std::clamp<int64_t>(want, lo, hi);
    if (step <= 1) return int(clamped);
    const int64_t k = (clamped - int64_t(lo) + step / 2) / step;
    return int(std::min<int64_t>(int64_t(lo) + k * step, hi));
  };
  return {fourcc, snap(want_w, s.min_width, s.max_width, s.step_width), snap(want_h, s.min_height, s.max_height, s.step_height)};
}

}  // namespace

std::string FourCcName(uint32_t f) {
  std::string s(4, '?');
  for (int i = 0; i < 4; ++i) {
    const char c = char((f >> (8 * i)) & 0xFF);
    if (c >= 0x20 && c < 0x7F) s[size_t(i)] = c;
  }
  while (!s.empty() && s.back() == ' ') s.pop_back();
  return s;
}

Status V4l2Options::Validate() const {
  if (device.empty()) return InvalidArgument("V4l2Options.device is empty; expected a path such as /dev/video0");
  if (width <= 0 || height <= 0)
    return InvalidArgument("V4l2Options size " + std::to_string(width) + "x" + std::to_string(height) + " must be positive");
  if (fourccs.empty()) return InvalidArgument("V4l2Options.fourccs is empty; expected e.g. MJPG, YUYV");
  for (uint32_t f : fourccs)
    if (!CanStore(f)) return InvalidArgument("V4l2Options.fourccs holds " + FourCcName(f) + "; only MJPG, JPEG and YUYV can be stored");
  if (buffers < 1 || buffers > 32) return InvalidArgument("V4l2Options.buffers is " + std::to_string(buffers) + ", expected 1..32");
  if (jpeg_quality < 1 || jpeg_quality > 100)
    return InvalidArgument("V4l2Options.jpeg_quality is " + std::to_string(jpeg_quality) + ", expected 1..100");
  if (timeout_ms <= 0) return InvalidArgument("V4l2Options.timeout_ms is " + std::to_string(timeout_ms) + ", expected > 0");
  if (warmup_frames < 0 || warmup_frames > 100)
    return InvalidArgument("V4l2Options.warmup_frames is " + std::to_string(warmup_frames) + ", expected 0..100");
  return Status::Ok();
}

Result<V4l2FormatOption> ChooseV4l2Format(const std::vector<V4l2FormatOption>& offered, const V4l2Options& o) {
  if (offered.empty()) return FailedPrecondition(o.device + " offers no capture formats");
  const V4l2FormatOption* best = nullptr;
  int64_t best_distance = 0;
  size_t best_rank = 0;
  for (const auto& f : offered) {
    const auto it = std::find(o.fourccs.begin(), o.fourccs.end(), f.fourcc);
    if (it == o.fourccs.end() || f.width <= 0 || f.height <= 0) continue;
    const size_t rank = size_t(it - o.fourccs.begin());
    const int64_t distance = std::abs(int64_t(f.width) - o.width) + std::abs(int64_t(f.height) - o.height);
    const int64_t area = int64_t(f.width) * f.height;
    const bool better = !best || distance < best_distance ||
                        (distance == best_distance &&
                         (area > int64_t(best->width) * best->height || (area == int64_t(best->width) * best->height && rank < best_rank)));
    if (better) {
      best = &f;
      best_distance = distance;
      best_rank = rank;
    }
  }
  if (best) return *best;
  std::string wanted, have;
  for (uint32_t f : o.fourccs) wanted += (wanted.empty() ? "" : ", ") + FourCcName(f);
  for (const auto& f : offered) have += (have.empty() ? "" : ", ") + FormatName(f);
  return FailedPrecondition(o.device + " offers none of " + wanted + "; it offers " + have);
}

Result<std::vector<uint8_t>> YuyvToBgr(std::span<const uint8_t> yuyv, int width, int height, int bytes_per_line) {
  if (width <= 0 || height <= 0 || width % 2 != 0)
    return InvalidArgument("YUYV frame size " + std::to_string(width) + "x" + std::to_string(height) +
                           ": expected a positive, even width and a positive height");
  const size_t row = size_t(width) * 2;
  const size_t stride = bytes_per_line == 0 ? row : size_t(bytes_per_line);
  if (bytes_per_line < 0 || stride < row)
    return InvalidArgument("YUYV bytes per line " + std::to_string(bytes_per_line) + " is less than 2 * width = " + std::to_string(row));
  const size_t need = stride * size_t(height - 1) + row;
  if (yuyv.size() < need)
    return DataLoss("YUYV frame of " + std::to_string(yuyv.size()) + " bytes is short of the " + std::to_string(need) + " that " +
                    std::to_string(width) + "x" + std::to_string(height) + " needs");
  std::vector<uint8_t> bgr(size_t(width) * size_t(height) * 3);
  try {
    const cv::Mat src(height, width, CV_8UC2, const_cast<uint8_t*>(yuyv.data()), stride);
    cv::Mat dst(height, width, CV_8UC3, bgr.data());
    cv::cvtColor(src, dst, cv::COLOR_YUV2BGR_YUYV);
    if (dst.data != bgr.data()) return Internal("cvtColor reallocated its output for a YUYV frame");
  } catch (const cv::Exception& e) {
    return Internal(std::string("YUYV to BGR conversion failed: ") + e.what());
  }
  return bgr;
}

Result<DslrStill> StillFromV4l2Frame(std::span<const uint8_t> frame, const V4l2FormatOption& format, int bytes_per_line, int jpeg_quality) {
  DslrStill still;
  if (IsJpegFourCc(format.fourcc)) {
    auto info = ReadJpegInfo(frame);
    if (!info.ok()) return info.status().WithContext(FourCcName(format.fourcc) + " frame");
    if (!info->has_end_marker)
      return DataLoss(FourCcName(format.fourcc) + " frame of " + std::to_string(frame.size()) +
                      " bytes ends without an EOI marker (frame cut short)");
    still.jpeg = InsertDefaultHuffmanTables(frame, *info);
    still.width = info->width;
    still.height = info->height;
    return still;
  }
  if (format.fourcc != kFourCcYuyv)
    return InvalidArgument("cannot make a still from " + FourCcName(format.fourcc) + " frames; expected MJPG, JPEG or YUYV");
  if (jpeg_quality < 1 || jpeg_quality > 100) return InvalidArgument("JPEG quality " + std::to_string(jpeg_quality) + ", expected 1..100");
  HAIR_ASSIGN_OR_RETURN(std::vector<uint8_t> bgr, YuyvToBgr(frame, format.width, format.height, bytes_per_line));
  try {
    const cv::Mat image(format.height, format.width, CV_8UC3, bgr.data());
    if (!cv::imencode(".jpg", image, still.jpeg, {cv::IMWRITE_JPEG_QUALITY, jpeg_quality}))
      return Internal("OpenCV could not encode a " + FormatName(format) + " frame as JPEG");
  } catch (const cv::Exception& e) {
    return Internal("JPEG encoding of a " + FormatName(format) + " frame failed: " + e.what());
  }
  HAIR_ASSIGN_OR_RETURN(JpegInfo info, ReadJpegInfo(still.jpeg));
  still.width = info.width;
  still.height = info.height;
  return still;
}

struct V4l2Camera::Impl {
  struct Buffer {
    void* start = MAP_FAILED;
    size_t length = 0;
  };
  std::string device;
  int fd = -1;
  std::vector<Buffer> buffers;
  bool streaming = false;

  ~Impl() {
    if (fd < 0) return;
    if (streaming) {
      v4l2_buf_type type = V4L2_BUF_TYPE_VIDEO_CAPTURE;
      Xioctl(fd, VIDIOC_STREAMOFF, &type);
    }
    for (const auto& b : buffers)
      if (b.start != MAP_FAILED) munmap(b.start, b.length);
    if (!buffers.empty()) {
      v4l2_requestbuffers req{};
      req.count = 0;
      req.type = V4L2_BUF_TYPE_VIDEO_CAPTURE;
      req.memory = V4L2_MEMORY_MMAP;
      Xioctl(fd, VIDIOC_REQBUFS, &req);
    }
    close(fd);
  }

  Status Fail(const std::string& call, int err) const { return ErrnoStatus(device, call, err); }

  // Dequeues one filled buffer within timeout_ms. Returns the buffer, which the caller queues back.
  Result<v4l2_buffer> Dequeue(int timeout_ms) {
    const int64_t deadline = MonotonicNs() + int64_t(timeout_ms) * 1'000'000;
    while (true) {
      v4l2_buffer buf{};
      buf.type = V4L2_BUF_TYPE_VIDEO_CAPTURE;
      buf.memory = V4L2_MEMORY_MMAP;
      const int dq = Xioctl(fd, VIDIOC_DQBUF, &buf);
      if (dq == 0) return buf;
      if (dq != EAGAIN) return Fail("VIDIOC_DQBUF", dq);
      const int left_ms = int((deadline - MonotonicNs()) / 1'000'000);
      if (left_ms <= 0) return Status(StatusCode::kUnavailable, device + ": no frame within " + std::to_string(timeout_ms) + " ms");
      pollfd p{fd, POLLIN, 0};
      const int r = poll(&p, 1, left_ms);
      const int poll_err = r < 0 ? errno : 0;
      if (r < 0 && poll_err != EINTR) return Fail("poll", poll_err);
      if (r > 0 && (p.revents & (POLLERR | POLLHUP | POLLNVAL)) && !(p.revents & POLLIN))
        return IoError(device + ": poll reported an error on the stream (device unplugged?)");
    }
  }

  Status Requeue(v4l2_buffer& buf) {
    if (int err = Xioctl(fd, VIDIOC_QBUF, &buf)) return Fail("VIDIOC_QBUF", err);
    return Status::Ok();
  }
};

Result<std::unique_ptr<V4l2Camera>> V4l2Camera::Open(const V4l2Options& o) {
  HAIR_RETURN_IF_ERROR(o.Validate());
  std::unique_ptr<V4l2Camera> cam(new V4l2Camera());
  cam->options_ = o;
  cam->impl_ = std::make_unique<Impl>();
  Impl& im = *cam->impl_;
  im.device = o.device;
  im.fd = open(o.device.c_str(), O_RDWR | O_NONBLOCK | O_CLOEXEC);
  if (im.fd < 0) {
    const int err = errno;
    return im.Fail("open", err);
  }

  v4l2_capability cap{};
  if (int err = Xioctl(im.fd, VIDIOC_QUERYCAP, &cap)) return im.Fail("VIDIOC_QUERYCAP", err);
  cam->driver_ = Field(cap.driver);
  cam->card_ = Field(cap.card);
  cam->bus_ = Field(cap.bus_info);
  const uint32_t caps = (cap.capabilities & V4L2_CAP_DEVICE_CAPS) ? cap.device_caps : cap.capabilities;
  const std::string who = o.device + " (" + cam->driver_ + ": " + cam->card_ + ")";
  if (!(caps & V4L2_CAP_VIDEO_CAPTURE)) {
    if (caps & V4L2_CAP_VIDEO_CAPTURE_MPLANE) return FailedPrecondition(who + " is a multi-planar capture device, which we do not support");
    return FailedPrecondition(who + " cannot capture video (no V4L2_CAP_VIDEO_CAPTURE; a metadata or output node?)");
  }
  if (!(caps & V4L2_CAP_STREAMING)) return FailedPrecondition(who + " cannot stream (no V4L2_CAP_STREAMING)");

  std::vector<V4l2FormatOption> offered;
  for (uint32_t i = 0;; ++i) {
    v4l2_fmtdesc desc{};
    desc.index = i;
    desc.type = V4L2_BUF_TYPE_VIDEO_CAPTURE;
    if (int err = Xioctl(im.fd, VIDIOC_ENUM_FMT, &desc)) {
      if (err == EINVAL) break;  // past the last format
      return im.Fail("VIDIOC_ENUM_FMT", err);
    }
    bool any_size = false;
    for (uint32_t j = 0;; ++j) {
      v4l2_frmsizeenum fs{};
      fs.index = j;
      fs.pixel_format = desc.pixelformat;
      if (int err = Xioctl(im.fd, VIDIOC_ENUM_FRAMESIZES, &fs)) {
        if (err == EINVAL || err == ENOTTY) break;  // past the last size, or not enumerable
        return im.Fail("VIDIOC_ENUM_FRAMESIZES " + FourCcName(desc.pixelformat), err);
      }
      any_size = true;
      if (fs.type == V4L2_FRMSIZE_TYPE_DISCRETE) {
        offered.push_back({desc.pixelformat, int(fs.discrete.width), int(fs.discrete.height)});
      } else {
        offered.push_back(Snap(desc.pixelformat, fs.stepwise, o.width, o.height));
        break;  // a range is reported once, at index 0
      }
    }
    // Drivers that do not enumerate sizes take the wanted size and adjust it in VIDIOC_S_FMT.
    if (!any_size) offered.push_back({desc.pixelformat, o.width, o.height});
  }
  auto chosen = ChooseV4l2Format(offered, o);
  if (!chosen.ok()) return chosen.status().WithContext(who);

  v4l2_format fmt{};
  fmt.type = V4L2_BUF_TYPE_VIDEO_CAPTURE;
  fmt.fmt.pix.width = uint32_t(chosen->width);
  fmt.fmt.pix.height = uint32_t(chosen->height);
  fmt.fmt.pix.pixelformat = chosen->fourcc;
  fmt.fmt.pix.field = V4L2_FIELD_NONE;
  if (int err = Xioctl(im.fd, VIDIOC_S_FMT, &fmt)) return im.Fail("VIDIOC_S_FMT " + FormatName(*chosen), err);
  cam->format_ = {fmt.fmt.pix.pixelformat, int(fmt.fmt.pix.width), int(fmt.fmt.pix.height)};
  if (cam->format_.fourcc != chosen->fourcc)
    return FailedPrecondition(who + ": asked VIDIOC_S_FMT for " + FormatName(*chosen) + ", the driver set " + FormatName(cam->format_));
  cam->bytes_per_line_ = int(fmt.fmt.pix.bytesperline);

  v4l2_requestbuffers req{};
  req.count = uint32_t(o.buffers);
  req.type = V4L2_BUF_TYPE_VIDEO_CAPTURE;
  req.memory = V4L2_MEMORY_MMAP;
  if (int err = Xioctl(im.fd, VIDIOC_REQBUFS, &req)) return im.Fail("VIDIOC_REQBUFS", err);
  if (req.count < 1) return FailedPrecondition(who + ": VIDIOC_REQBUFS granted no buffers");
  im.buffers.resize(req.count);
  for (uint32_t i = 0; i < req.count; ++i) {
    v4l2_buffer buf{};
    buf.type = V4L2_BUF_TYPE_VIDEO_CAPTURE;
    buf.memory = V4L2_MEMORY_MMAP;
    buf.index = i;
    if (int err = Xioctl(im.fd, VIDIOC_QUERYBUF, &buf)) return im.Fail("VIDIOC_QUERYBUF " + std::to_string(i), err);
    void* p = mmap(nullptr, buf.length, PROT_READ | PROT_WRITE, MAP_SHARED, im.fd, buf.m.offset);
    if (p == MAP_FAILED) {
      const int err = errno;
      return im.Fail("mmap of buffer " + std::to_string(i), err);
    }
    im.buffers[i] = {p, buf.length};
    if (int err = Xioctl(im.fd, VIDIOC_QBUF, &buf)) return im.Fail("VIDIOC_QBUF " + std::to_string(i), err);
  }
  v4l2_buf_type type = V4L2_BUF_TYPE_VIDEO_CAPTURE;
  if (int err = Xioctl(im.fd, VIDIOC_STREAMON, &type)) return im.Fail("VIDIOC_STREAMON", err);
  im.streaming = true;
  for (int i = 0; i < o.warmup_frames; ++i) {
    HAIR_ASSIGN_OR_RETURN(v4l2_buffer buf, im.Dequeue(o.timeout_ms));
    HAIR_RETURN_IF_ERROR(im.Requeue(buf));
  }
  return cam;
}

V4l2Camera::~V4l2Camera() = default;

std::string V4l2Camera::Describe() const { return "V4L2 " + options_.device + " (" + driver_ + ": " + card_ + "), " + FormatName(format_); }

Result<DslrStill> V4l2Camera::Capture() {
  Impl& im = *impl_;
  // Frames already waiting were exposed before this call; hand them back to the driver.
  while (true) {
    v4l2_buffer buf{};
    buf.type = V4L2_BUF_TYPE_VIDEO_CAPTURE;
    buf.memory = V4L2_MEMORY_MMAP;
    if (int err = Xioctl(im.fd, VIDIOC_DQBUF, &buf)) {
      if (err == EAGAIN) break;
      return im.Fail("VIDIOC_DQBUF", err);
    }
    HAIR_RETURN_IF_ERROR(im.Requeue(buf));
  }
  // A driver flags a frame it could not complete, and capture cards sometimes hand over a cut
  // MJPEG frame; skip a few damaged frames before giving up.
  constexpr int kMaxBadFrames = 5;
  for (int bad = 0;; ++bad) {
    HAIR_ASSIGN_OR_RETURN(v4l2_buffer buf, im.Dequeue(options_.timeout_ms));
    if (buf.index >= im.buffers.size())
      return Internal(options_.device + ": VIDIOC_DQBUF returned buffer " + std::to_string(buf.index) + " of " + std::to_string(im.buffers.size()));
    const bool broken = (buf.flags & V4L2_BUF_FLAG_ERROR) || buf.bytesused == 0;
    std::vector<uint8_t> frame;
    if (!broken) {
      const auto* start = static_cast<const uint8_t*>(im.buffers[buf.index].start);
      frame.assign(start, start + std::min<size_t>(buf.bytesused, im.buffers[buf.index].length));
    }
    HAIR_RETURN_IF_ERROR(im.Requeue(buf));
    auto still = broken ? Result<DslrStill>(DataLoss("the driver flagged the frame as damaged"))
                        : StillFromV4l2Frame(frame, format_, bytes_per_line_, options_.jpeg_quality);
    if (!still.ok() && still.status().code() == StatusCode::kDataLoss && bad + 1 < kMaxBadFrames) continue;
    if (!still.ok())
      return still.status().WithContext(options_.device + (bad > 0 ? " (after " + std::to_string(bad) + " damaged frames)" : std::string()));
    still->settings = {{"format", FormatName(format_)},
                       {"driver", driver_},
                       {"card", card_},
                       {"model", card_},
                       {"bus", bus_},
                       {"iso", "n/a"},
                       {"shutter", "n/a"},
                       {"aperture", "n/a"}};
    return still;
  }
}

Result<std::unique_ptr<DslrSource>> OpenV4l2Camera(const V4l2Options& options) {
  HAIR_ASSIGN_OR_RETURN(std::unique_ptr<V4l2Camera> cam, V4l2Camera::Open(options));
  return std::unique_ptr<DslrSource>(std::move(cam));
}

}  // namespace hair::node
