#include "server/export/contact_sheet.h"

#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "common/io/file_util.h"
#include "common/io/session_reader.h"
#include "common/io/session_store.h"

namespace hair {
namespace {

cv::Mat Fit(const cv::Mat& m, int h) {
  cv::Mat out;
  cv::resize(m, out, cv::Size(int(std::lround(double(m.cols) * h / m.rows)), h), 0, 0, cv::INTER_AREA);
  return out;
}

void Label(cv::Mat& tile, const std::string& text) {
  cv::rectangle(tile, {0, 0}, {tile.cols, 26}, cv::Scalar(0, 0, 0), cv::FILLED);
  cv::putText(tile, text, {8, 19}, cv::FONT_HERSHEY_SIMPLEX, 0.55, cv::Scalar(255, 255, 255), 1, cv::LINE_AA);
}

}  // namespace

Status ContactSheetOptions::Validate() const {
  if (tile_height_px < 16 || tile_height_px > 4096)
    return InvalidArgument("contact sheet tile_height_px must be 16..4096, got " + std::to_string(tile_height_px));
  if (!(depth_near_m > 0 && depth_near_m < depth_far_m))
    return InvalidArgument("contact sheet depth range must satisfy 0 < depth_near_m < depth_far_m, got " + std::to_string(depth_near_m) + ".." +
                           std::to_string(depth_far_m));
  return Status::Ok();
}

Result<ContactSheetSummary> WriteContactSheet(const std::filesystem::path& dir, const std::filesystem::path& out_png, const ContactSheetOptions& o) {
  HAIR_RETURN_IF_ERROR(o.Validate());
  HAIR_ASSIGN_OR_RETURN(SessionManifest m, ReadManifest(dir));
  std::vector<cv::Mat> rows;
  const int h = o.tile_height_px;
  ContactSheetSummary s;
  for (const auto& st : m.stations) {
    if (!st.present) continue;
    HAIR_ASSIGN_OR_RETURN(StationFrames f, LoadStationFrames(dir, m, st.station_id));
    cv::Mat depth(f.depth.height, f.depth.width, CV_8UC3, cv::Scalar(0, 0, 0));
    cv::Mat scaled(f.depth.height, f.depth.width, CV_8U);
    for (int v = 0; v < f.depth.height; ++v)
      for (int u = 0; u < f.depth.width; ++u) {
        double z = f.depth.at(u, v) * f.depth.unit_m;
        scaled.at<uint8_t>(v, u) = uint8_t(std::clamp(255.0 * (z - o.depth_near_m) / (o.depth_far_m - o.depth_near_m), 0.0, 255.0));
      }
    cv::applyColorMap(scaled, depth, cv::COLORMAP_TURBO);
    for (int v = 0; v < f.depth.height; ++v)
      for (int u = 0; u < f.depth.width; ++u)
        if (f.depth.at(u, v) == 0) depth.at<cv::Vec3b>(v, u) = cv::Vec3b(0, 0, 0);
    cv::Mat rgb(f.kinect_rgb.height, f.kinect_rgb.width, CV_8UC3, f.kinect_rgb.rgb.data());
    cv::Mat bgr;
    cv::cvtColor(rgb, bgr, cv::COLOR_RGB2BGR);
    std::vector<cv::Mat> tiles{Fit(depth, h), Fit(bgr, h)};
    Label(tiles[0],
          "station " + std::to_string(st.station_id) + " depth (" + std::to_string(f.depth.width) + "x" + std::to_string(f.depth.height) + ")");
    Label(tiles[1], "Kinect RGB");
    if (!f.dslr_jpeg.empty()) {
      cv::Mat dslr = cv::imdecode(cv::Mat(1, int(f.dslr_jpeg.size()), CV_8U, f.dslr_jpeg.data()), cv::IMREAD_COLOR);
      if (dslr.empty()) return DataLoss((dir / StationFolder(st.station_id) / "dslr.jpg").string() + ": not a decodable JPEG");
      tiles.push_back(Fit(dslr, h));
      Label(tiles.back(), "DSLR (" + std::to_string(dslr.cols) + "x" + std::to_string(dslr.rows) + ")");
    }
    cv::Mat row;
    cv::hconcat(tiles, row);
    rows.push_back(row);
    ++s.stations;
  }
  if (rows.empty()) return FailedPrecondition(dir.string() + ": no station is present in this session");
  int width = 0;
  for (const auto& r : rows) width = std::max(width, r.cols);
  for (auto& r : rows)
    if (r.cols < width) cv::copyMakeBorder(r, r, 0, 0, 0, width - r.cols, cv::BORDER_CONSTANT, cv::Scalar(0, 0, 0));
  cv::Mat sheet;
  cv::vconcat(rows, sheet);
  std::vector<uint8_t> png;
  if (!cv::imencode(".png", sheet, png)) return Internal("cannot encode the contact sheet");
  HAIR_RETURN_IF_ERROR(WriteFileAtomic(out_png, png));
  s.width_px = sheet.cols;
  s.height_px = sheet.rows;
  return s;
}

}  // namespace hair
