#include "common/codec/image_codec.h"

#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "common/codec/jpeg_region.h"

namespace hair {
namespace {

Result<Bytes> Encode(const char* ext, const cv::Mat& m, const std::vector<int>& params) {
  Bytes out;
  try {
    if (!cv::imencode(ext, m, out, params)) return Internal(std::string("OpenCV could not encode ") + ext);
  } catch (const cv::Exception& e) {
    return Internal(std::string("OpenCV ") + ext + " encode failed: " + e.what());
  }
  return out;
}

Result<cv::Mat> Decode(std::span<const uint8_t> bytes, int flags, const char* what) {
  if (bytes.empty()) return DataLoss(std::string(what) + ": empty buffer");
  HAIR_RETURN_IF_ERROR(CheckDeclaredImageSize(bytes, what));
  cv::Mat m;
  try {
    cv::Mat buf(1, int(bytes.size()), CV_8U, const_cast<uint8_t*>(bytes.data()));
    m = cv::imdecode(buf, flags);
  } catch (const cv::Exception& e) {
    return DataLoss(std::string(what) + ": " + e.what());
  }
  if (m.empty()) return DataLoss(std::string(what) + ": not a decodable image (" + std::to_string(bytes.size()) + " bytes)");
  return m;
}

}  // namespace

Result<Bytes> EncodeDepthPng(const DepthImage& d) {
  cv::Mat m(d.height, d.width, CV_16U, const_cast<uint16_t*>(d.data.data()));
  return Encode(".png", m, {cv::IMWRITE_PNG_COMPRESSION, 3});
}

Result<DepthImage> DecodeDepthPng(std::span<const uint8_t> png, double unit_m) {
  HAIR_ASSIGN_OR_RETURN(cv::Mat m, Decode(png, cv::IMREAD_UNCHANGED, "depth PNG"));
  if (m.type() != CV_16UC1) return DataLoss("depth PNG: expected 16-bit single channel, got OpenCV type " + std::to_string(m.type()));
  DepthImage d(m.cols, m.rows, unit_m);
  for (int r = 0; r < m.rows; ++r) std::memcpy(&d.data[size_t(r) * m.cols], m.ptr<uint16_t>(r), size_t(m.cols) * 2);
  return d;
}

Result<Bytes> EncodeGrayPng(int w, int h, std::span<const uint8_t> gray) {
  if (gray.size() != size_t(w) * h) return InvalidArgument("gray image: size does not match width x height");
  cv::Mat m(h, w, CV_8U, const_cast<uint8_t*>(gray.data()));
  return Encode(".png", m, {cv::IMWRITE_PNG_COMPRESSION, 3});
}

Result<std::vector<uint8_t>> DecodeGrayPng(std::span<const uint8_t> png, int* w, int* h) {
  HAIR_ASSIGN_OR_RETURN(cv::Mat m, Decode(png, cv::IMREAD_GRAYSCALE, "gray PNG"));
  *w = m.cols;
  *h = m.rows;
  std::vector<uint8_t> out(size_t(m.cols) * m.rows);
  for (int r = 0; r < m.rows; ++r) std::memcpy(&out[size_t(r) * m.cols], m.ptr<uint8_t>(r), m.cols);
  return out;
}

Result<std::vector<uint8_t>> DecodeGray(std::span<const uint8_t> bytes, int* w, int* h) {
  HAIR_ASSIGN_OR_RETURN(cv::Mat m, Decode(bytes, cv::IMREAD_GRAYSCALE, "image"));
  *w = m.cols;
  *h = m.rows;
  std::vector<uint8_t> out(size_t(m.cols) * m.rows);
  for (int r = 0; r < m.rows; ++r) std::memcpy(&out[size_t(r) * m.cols], m.ptr<uint8_t>(r), m.cols);
  return out;
}

Result<std::vector<uint8_t>> DecodeGrayReduced(std::span<const uint8_t> bytes, int factor, int* w, int* h) {
  const int flag = factor == 2   ? cv::IMREAD_REDUCED_GRAYSCALE_2
                   : factor == 4 ? cv::IMREAD_REDUCED_GRAYSCALE_4
                   : factor == 8 ? cv::IMREAD_REDUCED_GRAYSCALE_8
                                 : -1;
  if (flag < 0) return InvalidArgument("reduction factor must be 2, 4 or 8, got " + std::to_string(factor));
  HAIR_ASSIGN_OR_RETURN(cv::Mat m, Decode(bytes, flag, "image"));
  *w = m.cols;
  *h = m.rows;
  std::vector<uint8_t> out(size_t(m.cols) * m.rows);
  for (int r = 0; r < m.rows; ++r) std::memcpy(&out[size_t(r) * m.cols], m.ptr<uint8_t>(r), m.cols);
  return out;
}

static cv::Mat ToBgr(const ColorImage& im) {
  cv::Mat rgb(im.height, im.width, CV_8UC3, const_cast<uint8_t*>(im.rgb.data()));
  cv::Mat bgr;
  cv::cvtColor(rgb, bgr, cv::COLOR_RGB2BGR);
  return bgr;
}

Result<Bytes> EncodeColorPng(const ColorImage& im) { return Encode(".png", ToBgr(im), {cv::IMWRITE_PNG_COMPRESSION, 3}); }

Result<Bytes> EncodeColorJpeg(const ColorImage& im, int quality) { return Encode(".jpg", ToBgr(im), {cv::IMWRITE_JPEG_QUALITY, quality}); }

Result<ColorImage> DecodeColor(std::span<const uint8_t> bytes) {
  HAIR_ASSIGN_OR_RETURN(cv::Mat m, Decode(bytes, cv::IMREAD_COLOR, "colour image"));
  ColorImage out(m.cols, m.rows);
  cv::Mat rgb(m.rows, m.cols, CV_8UC3, out.rgb.data());
  cv::cvtColor(m, rgb, cv::COLOR_BGR2RGB);
  return out;
}

}  // namespace hair
