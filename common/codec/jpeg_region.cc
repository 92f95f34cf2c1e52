#include "common/codec/jpeg_region.h"

#include <csetjmp>
#include <cstdio>
// jpeglib.h needs FILE and size_t first.
#include <jpeglib.h>

#include <algorithm>
#include <string>

namespace hair {
namespace {

struct ErrorManager {
  jpeg_error_mgr pub;
  std::jmp_buf jump;
  char message[JMSG_LENGTH_MAX] = {0};
};

void OnError(j_common_ptr cinfo) {
  auto* e = reinterpret_cast<ErrorManager*>(cinfo->err);
  (*cinfo->err->format_message)(cinfo, e->message);
  std::longjmp(e->jump, 1);
}

// libjpeg only warns about a truncated or corrupt stream and fills in grey; here that is an
// error, so that no board is refined in made-up pixels.
void OnMessage(j_common_ptr cinfo, int level) {
  if (level < 0) OnError(cinfo);
}

// Decodes the rectangle into `out` (pixels of `channels` bytes each), in the colour space asked.
Status DecodeRegion(std::span<const uint8_t> jpeg, const int x0, const int y0, const int width, const int height, const J_COLOR_SPACE space,
                    const int channels, JpegRegion& out) {
  if (jpeg.size() < 4) return DataLoss("JPEG: " + std::to_string(jpeg.size()) + " bytes is not an image");
  jpeg_decompress_struct cinfo;
  ErrorManager err;
  cinfo.err = jpeg_std_error(&err.pub);
  err.pub.error_exit = OnError;
  err.pub.emit_message = OnMessage;
  // Everything that changes after setjmp lives in `out`, in memory, so that a longjmp cannot
  // leave it stale.
  if (setjmp(err.jump)) {
    jpeg_destroy_decompress(&cinfo);
    return DataLoss(std::string("JPEG: ") + err.message);
  }
  jpeg_create_decompress(&cinfo);
  jpeg_mem_src(&cinfo, jpeg.data(), static_cast<unsigned long>(jpeg.size()));
  jpeg_read_header(&cinfo, TRUE);
  if (int64_t(cinfo.image_width) * cinfo.image_height > kMaxImagePixels) {
    const std::string size = std::to_string(cinfo.image_width) + " x " + std::to_string(cinfo.image_height);
    jpeg_destroy_decompress(&cinfo);
    return DataLoss("JPEG: declares " + size + " pixels, more than the " + std::to_string(kMaxImagePixels) + " a still may have");
  }
  // The coefficient buffer of a progressive image is the one large allocation: bound it, so
  // that libjpeg fails (it has no backing store) rather than the process running out of memory.
  cinfo.mem->max_memory_to_use = 1L << 30;
  cinfo.out_color_space = space;
  jpeg_start_decompress(&cinfo);
  out.full_width = int(cinfo.output_width), out.full_height = int(cinfo.output_height);
  out.x0 = std::clamp(x0, 0, out.full_width - 1), out.y0 = std::clamp(y0, 0, out.full_height - 1);
  out.width = std::clamp(width, 1, out.full_width - out.x0), out.height = std::clamp(height, 1, out.full_height - out.y0);
  JDIMENSION xoff = JDIMENSION(out.x0), cw = JDIMENSION(out.width);
  jpeg_crop_scanline(&cinfo, &xoff, &cw);  // moves xoff back to a block boundary and widens cw
  out.x0 = int(xoff), out.width = int(cw);
  if (out.y0 > 0) jpeg_skip_scanlines(&cinfo, JDIMENSION(out.y0));
  out.pixels.resize(size_t(out.width) * size_t(out.height) * size_t(channels));
  while (int(cinfo.output_scanline) < out.y0 + out.height) {
    JSAMPROW row = out.pixels.data() + size_t(int(cinfo.output_scanline) - out.y0) * size_t(out.width) * size_t(channels);
    if (jpeg_read_scanlines(&cinfo, &row, 1) != 1) {
      jpeg_destroy_decompress(&cinfo);
      return DataLoss("JPEG: ended at row " + std::to_string(cinfo.output_scanline) + " of " + std::to_string(out.full_height));
    }
  }
  jpeg_abort_decompress(&cinfo);  // the rows below are not needed
  jpeg_destroy_decompress(&cinfo);
  return Status::Ok();
}

}  // namespace

Result<ImageSize> ReadJpegSize(std::span<const uint8_t> jpeg) {
  if (jpeg.size() < 4) return DataLoss("JPEG: " + std::to_string(jpeg.size()) + " bytes is not an image");
  jpeg_decompress_struct cinfo;
  ErrorManager err;
  cinfo.err = jpeg_std_error(&err.pub);
  err.pub.error_exit = OnError;
  err.pub.emit_message = [](j_common_ptr, int) {};  // the decoders judge the warnings; a size needs none
  ImageSize size;
  if (setjmp(err.jump)) {
    jpeg_destroy_decompress(&cinfo);
    return DataLoss(std::string("JPEG header: ") + err.message);
  }
  jpeg_create_decompress(&cinfo);
  jpeg_mem_src(&cinfo, jpeg.data(), static_cast<unsigned long>(jpeg.size()));
  jpeg_read_header(&cinfo, TRUE);
  size.width = int(cinfo.image_width), size.height = int(cinfo.image_height);
  jpeg_destroy_decompress(&cinfo);
  return size;
}

Status CheckDeclaredImageSize(std::span<const uint8_t> bytes, const std::string& what) {
  ImageSize size;
  static constexpr uint8_t kPng[8] = {0x89, 'P', 'N', 'G', '\r', '\n', 0x1a, '\n'};
  if (bytes.size() >= 24 && std::equal(kPng, kPng + 8, bytes.begin())) {
    // The IHDR chunk comes first: its width and height, big-endian, at bytes 16 and 20.
    auto be32 = [&](size_t at) { return uint32_t(bytes[at]) << 24 | uint32_t(bytes[at + 1]) << 16 | uint32_t(bytes[at + 2]) << 8 | bytes[at + 3]; };
    if (be32(16) > (1u << 30) || be32(20) > (1u << 30))
      return DataLoss(what + ": the PNG declares " + std::to_string(be32(16)) + " x " + std::to_string(be32(20)) + " pixels");
    size = {int(be32(16)), int(be32(20))};
  } else if (bytes.size() >= 4 && bytes[0] == 0xff && bytes[1] == 0xd8) {
    auto jpeg = ReadJpegSize(bytes);
    if (!jpeg.ok()) return DataLoss(what + ": " + jpeg.status().message());
    size = *jpeg;
  } else {
    return Status::Ok();
  }
  if (size.width <= 0 || size.height <= 0 || int64_t(size.width) * size.height > kMaxImagePixels)
    return DataLoss(what + ": declares " + std::to_string(size.width) + " x " + std::to_string(size.height) + " pixels; a still may have from 1 to " +
                    std::to_string(kMaxImagePixels));
  return Status::Ok();
}

Result<JpegRegion> DecodeJpegGrayRegion(std::span<const uint8_t> jpeg, const int x0, const int y0, const int width, const int height) {
  JpegRegion out;
  HAIR_RETURN_IF_ERROR(DecodeRegion(jpeg, x0, y0, width, height, JCS_GRAYSCALE, 1, out));
  return out;
}

Result<JpegRegion> DecodeJpegRgbRegion(std::span<const uint8_t> jpeg, const int x0, const int y0, const int width, const int height) {
  JpegRegion out;
  HAIR_RETURN_IF_ERROR(DecodeRegion(jpeg, x0, y0, width, height, JCS_RGB, 3, out));
  return out;
}

}  // namespace hair
