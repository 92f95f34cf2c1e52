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
