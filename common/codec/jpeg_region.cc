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

}  // namespace

Result<GrayRegion> DecodeJpegGrayRegion(std::span<const uint8_t> jpeg, int x0, int y0, int width, int height) {
  if (jpeg.size() < 4) return DataLoss("JPEG: " + std::to_string(jpeg.size()) + " bytes is not an image");
  jpeg_decompress_struct cinfo;
  ErrorManager err;
  cinfo.err = jpeg_std_error(&err.pub);
  err.pub.error_exit = OnError;
  err.pub.output_message = [](j_common_ptr) {};  // warnings (a corrupt tail) are not printed; errors are returned
  GrayRegion out;
  if (setjmp(err.jump)) {
    jpeg_destroy_decompress(&cinfo);
    return DataLoss(std::string("JPEG: ") + err.message);
  }
  jpeg_create_decompress(&cinfo);
  jpeg_mem_src(&cinfo, jpeg.data(), static_cast<unsigned long>(jpeg.size()));
  jpeg_read_header(&cinfo, TRUE);
  cinfo.out_color_space = JCS_GRAYSCALE;
  jpeg_start_decompress(&cinfo);
  const int W = int(cinfo.output_width), H = int(cinfo.output_height);
  x0 = std::clamp(x0, 0, W - 1), y0 = std::clamp(y0, 0, H - 1);
  width = std::clamp(width, 1, W - x0), height = std::clamp(height, 1, H - y0);
  JDIMENSION xoff = JDIMENSION(x0), cw = JDIMENSION(width);
  jpeg_crop_scanline(&cinfo, &xoff, &cw);  // moves xoff back to a block boundary and widens cw
  if (y0 > 0) jpeg_skip_scanlines(&cinfo, JDIMENSION(y0));
  out.x0 = int(xoff), out.y0 = y0, out.width = int(cw), out.height = height;
  out.full_width = W, out.full_height = H;
  out.pixels.resize(size_t(out.width) * size_t(out.height));
  for (int r = 0; r < height; ++r) {
    JSAMPROW row = out.pixels.data() + size_t(r) * size_t(out.width);
    if (jpeg_read_scanlines(&cinfo, &row, 1) != 1) {
      jpeg_destroy_decompress(&cinfo);
      return DataLoss("JPEG: ended at row " + std::to_string(y0 + r) + " of " + std::to_string(H));
    }
  }
  jpeg_abort_decompress(&cinfo);  // the rows below are not needed
  jpeg_destroy_decompress(&cinfo);
  return out;
}

}  // namespace hair
