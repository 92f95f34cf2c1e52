// The station simulator (common/sim/simulator.h). The renderer against geometry it must reproduce:
// chessboard corners found by OpenCV in the simulated RGB, IR and DSLR images land where the true
// board projects; and the depth frames it streams, against the storage unit of a session.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <opencv2/calib3d.hpp>
#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "common/geometry/camera.h"
#include "common/geometry/depth.h"
#include "common/sim/rig.h"
#include "common/sim/simulator.h"

namespace hair::sim {
namespace {

struct CornerError {
  bool found = false;
  double mean_px = 0, max_px = 0;
};

CornerError Compare(const cv::Mat& gray, const Intrinsics& k, const RigidTransform& cam_from_rig, const Board& board, double detect_scale) {
  CornerError e;
  cv::Size pattern(board.options.cols, board.options.rows);
  cv::Mat small;
  cv::resize(gray, small, cv::Size(), detect_scale, detect_scale, cv::INTER_AREA);
  std::vector<cv::Point2f> corners;
  e.found = cv::findChessboardCorners(small, pattern, corners, cv::CALIB_CB_ADAPTIVE_THRESH | cv::CALIB_CB_NORMALIZE_IMAGE);
  if (!e.found) return e;
  for (auto& c : corners) c = (c + cv::Point2f(0.5f, 0.5f)) * float(1 / detect_scale) - cv::Point2f(0.5f, 0.5f);
  cv::cornerSubPix(gray, corners, cv::Size(5, 5), cv::Size(-1, -1), cv::TermCriteria(cv::TermCriteria::EPS + cv::TermCriteria::COUNT, 50, 1e-3));
  auto truth = board.CornersInRig();
  // OpenCV may report the grid from either end; take the ordering that fits.
  for (bool reversed : {false, true}) {
    double sum = 0, worst = 0;
    for (size_t i = 0; i < truth.size(); ++i) {
      auto px = Project(k, cam_from_rig * truth[i]);
      const cv::Point2f& c = corners[reversed ? corners.size() - 1 - i : i];
      double d = std::hypot(c.x - px->x(), c.y - px->y());
      sum += d;
      worst = std::max(worst, d);
    }
    if (!reversed || sum / truth.size() < e.mean_px) {
      e.mean_px = sum / truth.size();
      e.max_px = worst;
    }
  }
  return e;
}

TEST(StationRender, DefaultsAreValid) { EXPECT_TRUE(StationRenderOptions{}.Validate().ok()); }

class RenderedBoard : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    auto rig = MakeRig({});
    station_ = new StationCalibration(rig->truth.stations[0]);
    scene_ = new Scene(MakeStudio());
    Board b;
    // 0.85 m in front of station 1, tilted 25 degrees about the vertical.
    RigidTransform rig_from_station = station_->rig_from_station;
    Eigen::Matrix3d tilt(Eigen::AngleAxisd(25 * M_PI / 180, Eigen::Vector3d::UnitY()));
    Eigen::Vector4d ext = b.Extent();
    Eigen::Vector3d centre_local(0.5 * (ext[0] + ext[1]), 0.5 * (ext[2] + ext[3]), 0);
    RigidTransform station_from_board(tilt, Eigen::Vector3d(0, 0, 0.85) - tilt * centre_local);
    b.rig_from_board = rig_from_station * station_from_board;
    scene_->board = b;
    StationRenderOptions o;
    o.ir = true;
    o.depth_frames = 2;
    auto cap = RenderStation(*scene_, *station_, o);
    ASSERT_TRUE(cap.ok()) << cap.status().ToString();
    capture_ = new StationCapture(std::move(cap).value());
  }
  static void TearDownTestSuite() {
    delete capture_;
    delete scene_;
    delete station_;
  }
  static StationCalibration* station_;
  static Scene* scene_;
  static StationCapture* capture_;
};
StationCalibration* RenderedBoard::station_ = nullptr;
Scene* RenderedBoard::scene_ = nullptr;
StationCapture* RenderedBoard::capture_ = nullptr;

// Sub-pixel corner detection on a sharp render is good to about a tenth of a pixel; a render
// that misplaced the board, the lens or the pixel centres would be off by 0.5 px or more.
TEST_F(RenderedBoard, KinectRgbCornersMatchTheTrueProjection) {
  const ColorImage& c = capture_->kinect_rgb;
  cv::Mat rgb(c.height, c.width, CV_8UC3, const_cast<uint8_t*>(c.rgb.data())), gray;
  cv::cvtColor(rgb, gray, cv::COLOR_RGB2GRAY);
  CornerError e = Compare(gray, station_->rgb, RgbFromRig(*station_), *scene_->board, 1.0);
  ASSERT_TRUE(e.found);
  EXPECT_LT(e.mean_px, 0.15);
  EXPECT_LT(e.max_px, 0.4);
}

TEST_F(RenderedBoard, IrCornersMatchTheTrueProjection) {
  cv::Mat ir(480, 640, CV_8U, capture_->ir.data());
  CornerError e = Compare(ir, station_->ir, DepthFromRig(*station_), *scene_->board, 1.0);
  ASSERT_TRUE(e.found);
  EXPECT_LT(e.mean_px, 0.2);
  EXPECT_LT(e.max_px, 0.5);
}

TEST_F(RenderedBoard, DslrCornersMatchTheTrueProjection) {
  cv::Mat jpeg(1, int(capture_->dslr_jpeg.size()), CV_8U, capture_->dslr_jpeg.data());
  cv::Mat gray = cv::imdecode(jpeg, cv::IMREAD_GRAYSCALE);
  ASSERT_EQ(gray.cols, 4752);
  CornerError e = Compare(gray, station_->dslr, DslrFromRig(*station_), *scene_->board, 0.25);
  ASSERT_TRUE(e.found);
  EXPECT_LT(e.mean_px, 0.25);
  EXPECT_LT(e.max_px, 0.6);
}

TEST_F(RenderedBoard, DepthOfTheBoardPlaneIsRight) {
  // Depth pixels on the board deproject onto its plane within the Kinect noise.
  Board b = *scene_->board;
  RigidTransform board_from_depth = (DepthFromRig(*station_) * b.rig_from_board).Inverse();
  double sum = 0;
  int n = 0;
  for (int v = 0; v < 480; ++v)
    for (int u = 0; u < 640; ++u) {
      uint16_t d = capture_->depth.at(u, v);
      if (!d) continue;
      Eigen::Vector3d q = board_from_depth * Deproject(station_->depth, {double(u), double(v)}, d * capture_->depth.unit_m);
      Eigen::Vector4d e = b.Extent();
      if (q.x() < e[0] + 0.02 || q.x() > e[1] - 0.02 || q.y() < e[2] + 0.02 || q.y() > e[3] - 0.02) continue;
      if (std::abs(q.z()) > 0.05) continue;
      sum += q.z();
      ++n;
    }
  ASSERT_GT(n, 5000);
  EXPECT_NEAR(sum / n, 0.0, 1.5e-3);
}

// How finely the session must store the temporally filtered depth (DESIGN §5, §3.2.2). The filter
// averages N Kinect frames, so its mean carries fractions of a millimetre. This measures, on a
// simulated station at the rig's working distance, how much each storage unit adds to the error of
// that mean against the true depth. The session's unit (StationRenderOptions::depth_unit_m and the
// node's capture) follows from these figures.
struct Errors {
  double mean_rms_mm = 0, stored_rms_mm = 0;
  size_t pixels = 0;
};

// RMS against the truth of the float mean and of the mean stored in unit_m counts, over the
// pixels where every frame had a reading of the head (nearer than 1.5 m) and not of hair.
Errors Measure(const StationViews& views, const TemporalFilterResult& f, int frames, double unit_m) {
  DepthImage q = QuantizeDepth(f, unit_m);
  Errors e;
  double s_mean = 0, s_q = 0;
  for (size_t i = 0; i < f.mean_m.size(); ++i) {
    if (f.count[i] != frames || views.depth.hair[i] || views.depth.z_m[i] <= 0 || views.depth.z_m[i] > 1.5) continue;
    double t = views.depth.z_m[i];
    s_mean += std::pow(f.mean_m[i] - t, 2);
    s_q += std::pow(q.data[i] * unit_m - t, 2);
    ++e.pixels;
  }
  e.mean_rms_mm = 1e3 * std::sqrt(s_mean / double(e.pixels));
  e.stored_rms_mm = 1e3 * std::sqrt(s_q / double(e.pixels));
  return e;
}

TEST(DepthStorage, QuarterMillimetreKeepsTheFilteredMeanAndMillimetresDoNot) {
  auto rig = MakeRig({});
  ASSERT_TRUE(rig.ok());
  Scene scene = MakeStudio();
  auto head = MakeHead({});
  ASSERT_TRUE(head.ok());
  scene.head = *head;
  StationViews views = RenderStationViews(scene, rig->truth.stations[0]);
  StationRenderOptions o;
  o.depth_unit_m = 1e-3;  // each Kinect frame arrives in OpenNI's whole millimetres
  std::mt19937_64 rng(7);
  std::vector<DepthImage> frames;
  for (int k = 0; k < o.depth_frames; ++k) frames.push_back(NextDepthFrame(views, o, rng));
  TemporalFilterResult f = TemporalFilter(frames);
  Errors mm = Measure(views, f, o.depth_frames, 1e-3);
  Errors quarter = Measure(views, f, o.depth_frames, 0.25e-3);
  std::printf("depth storage over %zu head pixels, %d frames: mean %.3f mm RMS; stored in 1 mm %.3f mm, in 0.25 mm %.3f mm\n", mm.pixels,
              o.depth_frames, mm.mean_rms_mm, mm.stored_rms_mm, quarter.stored_rms_mm);
  ASSERT_GT(mm.pixels, 5000u);
  // What the storage adds, in quadrature. Whole millimetres round by up to 0.5 mm (0.29 mm RMS)
  // an average that is itself good to under a millimetre; quarter millimetres add 0.07 mm RMS.
  auto added = [](const Errors& e) { return std::sqrt(std::max(0.0, e.stored_rms_mm * e.stored_rms_mm - e.mean_rms_mm * e.mean_rms_mm)); };
  std::printf("added by the storage: 1 mm %.3f mm RMS, 0.25 mm %.3f mm RMS\n", added(mm), added(quarter));
  EXPECT_GT(added(mm), 0.2);
  EXPECT_LT(added(quarter), 0.1);
  EXPECT_LT(quarter.stored_rms_mm, 1.01 * quarter.mean_rms_mm);
}

}  // namespace
}  // namespace hair::sim
