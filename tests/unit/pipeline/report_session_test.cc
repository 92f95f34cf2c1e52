// The accuracy stage and report.html (issue 14 item 4) on a tiny synthetic reconstruction folder:
// two stations with 320x240 DSLRs looking at ten straight strands, and a truth that holds the same
// strands.
#include <gtest/gtest.h>

#include <openssl/evp.h>
#include <nlohmann/json.hpp>
#include <opencv2/core.hpp>

#include <opencv2/imgcodecs.hpp>

#include "common/codec/image_codec.h"
#include "common/io/file_util.h"
#include "common/io/hair_format.h"
#include "common/io/ply.h"
#include "common/io/rig_calibration.h"
#include "common/io/session_store.h"
#include "common/io/strands_json.h"
#include "server/pipeline/accuracy_session.h"
#include "server/pipeline/report_session.h"
#include "tests/support/test_data.h"

namespace hair::pipeline {
namespace {

namespace fs = std::filesystem;
using nlohmann::json;

constexpr int kW = 320, kH = 240;

RigCalibration TinyRig() {
  RigCalibration rig;
  for (int id : {1, 2}) {
    StationCalibration s;
    s.station_id = id;
    Intrinsics k;
    k.width = kW, k.height = kH, k.fx = k.fy = 300, k.cx = 160, k.cy = 120;
    s.depth = s.ir = s.rgb = s.dslr = k;
    s.rig_from_station.translation = Eigen::Vector3d(0.02 * (id - 1), 0, 0);
    rig.stations.push_back(s);
  }
  rig.source = "report_session_test";
  return rig;
}

// Ten vertical strands 2 cm apart at z = 1 m, 51 points each, root at the top.
std::vector<Strand> TrueStrands(double dz_m = 0) {
  std::vector<Strand> out;
  for (int i = 0; i < 10; ++i) {
    Strand s;
    for (int k = 0; k <= 50; ++k) s.points.push_back({float(-0.1 + 0.02 * i), float(-0.05 + 0.002 * k), float(1.0 + dz_m)});
    out.push_back(s);
  }
  return out;
}

ColorImage Solid(uint8_t r, uint8_t g, uint8_t b) {
  ColorImage im(kW, kH);
  for (size_t i = 0; i < im.rgb.size(); i += 3) im.rgb[i] = r, im.rgb[i + 1] = g, im.rgb[i + 2] = b;
  return im;
}

// The strands' region of the photo: columns 125..190, rows 100..140.
std::vector<uint8_t> HairMask() {
  std::vector<uint8_t> m(size_t(kW) * kH, 0);
  for (int y = 100; y < 140; ++y)
    for (int x = 125; x < 190; ++x) m[size_t(y) * kW + x] = 255;
  return m;
}

std::vector<uint8_t> Unbase64(const std::string& b64) {
  std::vector<uint8_t> out(b64.size() / 4 * 3 + 3);
  const int n = EVP_DecodeBlock(out.data(), reinterpret_cast<const unsigned char*>(b64.data()), int(b64.size()));
  if (n < 0) return {};
  const size_t pad = b64.size() - std::min(b64.size(), b64.find_last_not_of('=') + 1);
  out.resize(size_t(n) - pad);
  return out;
}

// The values of every name="..." attribute in the page.
std::vector<std::string> Attributes(const std::string& html, const std::string& name) {
  std::vector<std::string> out;
  const std::string key = " " + name + "=\"";
  for (size_t at = html.find(key); at != std::string::npos; at = html.find(key, at + 1)) {
    const size_t begin = at + key.size(), end = html.find('"', begin);
    if (end == std::string::npos) break;
    out.push_back(html.substr(begin, end - begin));
  }
  return out;
}

void Write(const fs::path& p, const std::string& text) { ASSERT_TRUE(WriteFileAtomic(p, text).ok()) << p; }
void Write(const fs::path& p, const Result<Bytes>& bytes) {
  ASSERT_TRUE(bytes.ok()) << bytes.status().ToString();
  ASSERT_TRUE(WriteFileAtomic(p, *bytes).ok()) << p;
}

class ReportAccuracyTest : public ::testing::Test {
 protected:
  void SetUp() override {
    session_ = scratch_.path() / "20261216T120000Z-tiny";
    recon_ = scratch_.path() / "recon";
    truth_ = scratch_.path() / "truth" / "20261216T120000Z-tiny";
    for (const fs::path& d : {session_ / "station-1", session_ / "station-2", recon_, truth_ / "station-1", truth_ / "station-2"})
      fs::create_directories(d);
    const RigCalibration rig = TinyRig();
    calibration_ = recon_ / "rig-fused.yaml";
    ASSERT_TRUE(WriteRigCalibration(calibration_, rig).ok());
    ASSERT_TRUE(WriteRigCalibration(scratch_.path() / "truth" / "rig.yaml", rig).ok());

    // The session: a manifest and one DSLR photo per station.
    SessionManifest m;
    m.capture_id = "tiny";
    m.label = "tiny";
    for (int id : {1, 2}) {
      ManifestStation s;
      s.station_id = id;
      s.present = true;
      m.stations.push_back(s);
      Write(session_ / ("station-" + std::to_string(id)) / "dslr.jpg", EncodeColorJpeg(Solid(90, 110, 130)));
    }
    Write(session_ / "manifest.json", ManifestToJson(m));

    // The truth: the strands, every point visible, the head, and a hair mask per station.
    const std::vector<Strand> truth = TrueStrands();
    ASSERT_TRUE(WriteHairFile(truth_ / "strands.hair", HairFile::FromStrands(truth, "truth")).ok());
    json vis;
    for (int id : {1, 2}) vis["station-" + std::to_string(id)]["strands"] = std::vector<std::string>(truth.size(), std::string(51, '1'));
    Write(truth_ / "visibility.json", vis.dump());
    Write(truth_ / "scene.json", json{{"head_centre_m", {0, 0, 1.1}}, {"head_semi_axes_m", {0.08, 0.1, 0.1}}}.dump());
    TriangleMesh head;
    head.vertices = {{0, 0, 1.5f}, {0.1f, 0, 1.5f}, {0, 0.1f, 1.5f}};
    head.triangles = {{0, 1, 2}};
    ASSERT_TRUE(WritePlyMesh(truth_ / "head.ply", head).ok());
    for (int id : {1, 2}) Write(truth_ / ("station-" + std::to_string(id)) / "hair_mask_dslr.png", EncodeGrayPng(kW, kH, HairMask()));

    // The reconstruction: the strand and fusion stages' files; a render for station 1 only.
    WriteStrandOutputs(truth);
    PointCloud cloud;
    for (const Strand& s : truth)
      for (const auto& p : s.points) {
        cloud.points.emplace_back(p[0], p[1], p[2]);
        cloud.colors.push_back({120, 90, 60});
      }
    ASSERT_TRUE(WritePly(recon_ / "fused.ply", cloud).ok());
    Write(recon_ / "fusion.json", json{{"decision", "calibration kept"}, {"total_s", 1.5}}.dump());
    Write(recon_ / "skull.json", json{{"robust", {{"centre_m", {0, 0, 1.1}}, {"radius_m", 0.0933}}}}.dump());
    json views = json::array(), conns = json::array();
    for (int id : {1, 2}) {
      const std::string n = std::to_string(id);
      Write(recon_ / ("mask-" + n + ".png"), EncodeGrayPng(kW, kH, HairMask()));
      Write(recon_ / ("overlay-mask-" + n + ".png"), EncodeColorPng(Solid(200, 0, 200)));
      Write(recon_ / ("overlay-strands-" + n + ".png"), EncodeColorPng(Solid(0, 200, 0)));
      views.push_back({{"station", id},
                       {"table3", {{"hair_pixels", 2600}, {"hair_points", 100}, {"cloud_points", 510}}},
                       {"table4", {{"strands_2d", 10}, {"points_2d", 300}, {"strands_3d", 10}, {"points_3d", 510}, {"fallback_points", 0}}},
                       {"table5", {{"before", 10}, {"after", 10}, {"connections", 0}}},
                       {"table6", {{{"keep_one_in", 1}, {"cloud_points", 510}, {"strands", 10}, {"points", 510}}}},
                       {"times_s", {{"segment", 0.1}, {"orientation", 0.1}, {"trace", 0.1}, {"lift", 0.1}, {"connect", 0.1}, {"smooth", 0.1}}},
                       {"notes", json::array()}});
      conns.push_back({{"station", id}, {"connections", json::array()}});
    }
    Write(recon_ / "strands_summary.json", json{{"termination", "converged"},
                                                {"message", "every view went through stages 1-8"},
                                                {"time_s", 2.0},
                                                {"final_strands", 10},
                                                {"final_points", 510},
                                                {"views", views}}
                                               .dump());
    Write(recon_ / "connections.json", json{{"stage", "lifted"}, {"views", conns}}.dump());
    cv::Mat rgba(kH, kW, CV_8UC4, cv::Scalar(40, 40, 40, 0));
    rgba(cv::Rect(125, 100, 65, 40)).setTo(cv::Scalar(60, 90, 120, 255));
    std::vector<uchar> png;
    ASSERT_TRUE(cv::imencode(".png", rgba, png));
    Write(recon_ / "render_station-1.png", Bytes(png.begin(), png.end()));
  }

  // extrapolated_root_m: per strand, the arc length of its root part marked as extrapolated.
  void WriteStrandOutputs(const std::vector<Strand>& strands, const std::vector<double>& extrapolated_root_m = {}) {
    ASSERT_TRUE(WriteHairFile(recon_ / "strands.hair", HairFile::FromStrands(strands, "estimate")).ok());
    StrandSet set;
    std::vector<StrandRecord> lifted, final_strands;
    for (int id : {1, 2})
      for (size_t i = 0; i < strands.size(); ++i) lifted.push_back({int(lifted.size()), id, "auto", strands[i]});
    for (size_t i = 0; i < strands.size(); ++i)
      final_strands.push_back({int(i), 0, "merged", strands[i], extrapolated_root_m.empty() ? 0.0 : extrapolated_root_m[i]});
    set.stages = {{"lifted", lifted}, {"final", final_strands}};
    ASSERT_TRUE(WriteStrandsJson(recon_ / "strands.json", set).ok());
  }

  AccuracyOptions Accuracy() const {
    AccuracyOptions o;
    o.truth_dir = truth_;
    return o;
  }

  std::string Html() const {
    auto text = ReadFileText(recon_ / "report.html");
    EXPECT_TRUE(text.ok());
    return text.ok() ? *text : "";
  }

  testing::ScopedTempDir scratch_{"hair-report-test"};
  fs::path session_, recon_, truth_, calibration_;
};

TEST(ReportOptionsTest, DefaultsAreValid) {
  EXPECT_TRUE(ReportOptions{}.Validate().ok());
  ReportOptions bad;
  bad.image_width_px = 10;
  EXPECT_FALSE(bad.Validate().ok());
}

TEST(AccuracyOptionsTest, DefaultsWithATruthAreValid) {
  AccuracyOptions o;
  EXPECT_FALSE(o.Validate().ok());  // no truth folder
  o.truth_dir = "/somewhere/truth/session";
  EXPECT_TRUE(o.Validate().ok());
}

TEST_F(ReportAccuracyTest, ReportIsOneSelfContainedFileWithEverySectionAndStation) {
  auto r = WriteReportHtml(ReportOptions{}, session_, calibration_, recon_);
  ASSERT_TRUE(r.ok()) << r.status().ToString();
  const std::string html = Html();
  EXPECT_EQ(r->summary.bytes, html.size());
  EXPECT_EQ(fs::file_size(recon_ / "report.html"), html.size());
  // Nothing outside the file: no web or file links, no paths of this machine.
  for (const char* bad : {"http:", "https:", "file:", "//"}) EXPECT_EQ(html.find(std::string("src=\"") + bad), std::string::npos) << bad;
  EXPECT_EQ(html.find("http://"), std::string::npos);
  EXPECT_EQ(html.find("https://"), std::string::npos);
  EXPECT_EQ(html.find(scratch_.path().string()), std::string::npos) << "the page names a file path";
  const std::vector<std::string> srcs = Attributes(html, "src"), hrefs = Attributes(html, "href");
  for (const std::string& h : hrefs) EXPECT_EQ(h.rfind("#", 0), 0u) << h;
  // Every embedded image decodes.
  size_t decoded = 0;
  for (const std::string& src : srcs) {
    const size_t comma = src.find(";base64,");
    ASSERT_EQ(src.rfind("data:image/", 0), 0u) << src.substr(0, 40);
    ASSERT_NE(comma, std::string::npos);
    std::vector<uint8_t> bytes = Unbase64(src.substr(comma + 8));
    ASSERT_FALSE(bytes.empty());
    cv::Mat m = cv::imdecode(cv::Mat(1, int(bytes.size()), CV_8UC1, bytes.data()), cv::IMREAD_COLOR);
    EXPECT_FALSE(m.empty());
    decoded += !m.empty();
  }
  EXPECT_EQ(decoded, srcs.size());
  EXPECT_EQ(decoded, r->summary.images);
  // Station 1: photo, render, silhouette on the photo, mask, 2D strands, lifted; station 2 without
  // the two render pictures; the cloud's two static views.
  EXPECT_EQ(decoded, 6u + 4u + 2u);
  for (const char* id : {"stations", "cloud", "tables", "stages", "accuracy"})
    EXPECT_NE(html.find(std::string("id=\"") + id + "\""), std::string::npos) << id;
  for (const char* station : {"Station 1", "Station 2"}) EXPECT_NE(html.find(station), std::string::npos) << station;
  for (const char* table : {"Table 3", "Table 4", "Table 5", "Table 6"}) EXPECT_NE(html.find(table), std::string::npos) << table;
  EXPECT_NE(html.find("id=\"cloud-canvas\""), std::string::npos);
  // What is missing is said: station 2's render, the accuracy, summary.json.
  EXPECT_NE(html.find("no render (render_station-2.png)"), std::string::npos);
  EXPECT_NE(html.find("No accuracy.json"), std::string::npos);
  EXPECT_NE(html.find("No summary.json"), std::string::npos);
  const auto& missing = r->summary.missing;
  EXPECT_NE(std::find(missing.begin(), missing.end(), "render_station-2.png"), missing.end());
  EXPECT_EQ(std::find(missing.begin(), missing.end(), "render_station-1.png"), missing.end());
  EXPECT_NE(std::find(missing.begin(), missing.end(), "accuracy.json"), missing.end());
  // The lifted strands on each photo are written beside the report.
  for (const char* f : {"overlay-lifted-1.png", "overlay-lifted-2.png"}) EXPECT_TRUE(fs::exists(recon_ / f)) << f;
}

TEST_F(ReportAccuracyTest, ReportShowsTheAccuracyAndSummaryJson) {
  ASSERT_TRUE(RunAccuracySession(Accuracy(), calibration_, recon_).ok());
  Write(
      recon_ / "summary.json",
      json{
          {"stages",
           {{{"name", "fuse"},
             {"reused", true},
             {"time_s", 1.5},
             {"termination", "converged"},
             {"message", "ok"},
             {"summary", {{"fused_points", 510}}}},
            {{"name", "strands"}, {"reused", false}, {"time_s", 2.5}, {"termination", "converged"}, {"message", "ok"}, {"summary", json::object()}}}},
          {"time_s", 4.0}}
          .dump());
  auto r = WriteReportHtml(ReportOptions{}, session_, calibration_, recon_);
  ASSERT_TRUE(r.ok()) << r.status().ToString();
  const std::string html = Html();
  EXPECT_EQ(html.find("No accuracy.json"), std::string::npos);
  EXPECT_EQ(html.find("No summary.json"), std::string::npos);
  EXPECT_NE(html.find("From summary.json"), std::string::npos);
  EXPECT_NE(html.find("fused_points: 510"), std::string::npos);
  EXPECT_NE(html.find("Render silhouettes against the true DSLR hair mask"), std::string::npos);
  EXPECT_NE(html.find("visible true points"), std::string::npos);
}

TEST_F(ReportAccuracyTest, MissingStrandOrFusionOutputsAreErrorsNamingTheFile) {
  for (const char* f : {"strands.json", "fused.ply"}) {
    fs::rename(recon_ / f, recon_ / (std::string(f) + ".away"));
    auto r = WriteReportHtml(ReportOptions{}, session_, calibration_, recon_);
    ASSERT_FALSE(r.ok()) << f;
    EXPECT_NE(r.status().message().find(f), std::string::npos) << r.status().ToString();
    EXPECT_FALSE(fs::exists(recon_ / "report.html"));
    fs::rename(recon_ / (std::string(f) + ".away"), recon_ / f);
  }
}

TEST_F(ReportAccuracyTest, StrandsEqualToTheTruthScoreOne) {
  auto r = RunAccuracySession(Accuracy(), calibration_, recon_);
  ASSERT_TRUE(r.ok()) << r.status().ToString();
  const AccuracySummary& s = r->summary;
  ASSERT_TRUE(s.strands.has_value());
  ASSERT_EQ(s.strands->all.scores.size(), 3u);
  for (const auto& sc : s.strands->all.scores) {
    EXPECT_DOUBLE_EQ(sc.precision, 1.0);
    EXPECT_DOUBLE_EQ(sc.recall, 1.0);
  }
  ASSERT_TRUE(s.strands->visible.has_value());
  EXPECT_DOUBLE_EQ(s.strands->visible->scores[0].precision, 1.0);
  ASSERT_TRUE(s.cloud.has_value());
  EXPECT_LT(s.cloud->mean_mm, 0.1);
  ASSERT_EQ(s.masks.size(), 2u);
  EXPECT_DOUBLE_EQ(s.masks[0].score.iou, 1.0);
  ASSERT_EQ(s.renders.size(), 1u);  // station 2 has no render
  EXPECT_EQ(s.renders[0].station_id, 1);
  EXPECT_GT(s.renders[0].score.iou, 0.95);
  ASSERT_FALSE(s.skull.empty());
  EXPECT_LT(s.skull[0].error.centre_error_m, 1e-9);
  ASSERT_TRUE(s.connections.has_value());
  EXPECT_EQ(s.connections->made, 0u);
  bool render_missing = false;
  for (const auto& m : s.missing) render_missing |= m.find("render_station-2.png") != std::string::npos;
  EXPECT_TRUE(render_missing);
  auto text = ReadFileText(recon_ / "accuracy.json");
  ASSERT_TRUE(text.ok());
  const json j = json::parse(*text);
  EXPECT_DOUBLE_EQ(j["strands"]["all"]["scores"][2]["precision"].get<double>(), 1.0);
  EXPECT_EQ(j["masks"].size(), 2u);
}

TEST_F(ReportAccuracyTest, StrandsAreAlsoScoredWithoutTheirExtrapolatedRoots) {
  // Each 100 mm true strand with a 38 mm root part prepended, 10 mm off the truth and marked as
  // extrapolated: as written it costs precision, without it the strands are the truth.
  std::vector<Strand> strands = TrueStrands();
  std::vector<double> extrapolated;
  for (Strand& s : strands) {
    const std::array<float, 3> root = s.points.front();
    std::vector<std::array<float, 3>> ext;
    for (int k = 15; k >= 1; --k) ext.push_back({root[0], root[1] - 0.002f * float(k), root[2] + 0.010f});
    s.points.insert(s.points.begin(), ext.begin(), ext.end());
    double arc = 0;
    for (size_t k = 1; k <= ext.size(); ++k) {
      double d2 = 0;
      for (int c = 0; c < 3; ++c) d2 += double(s.points[k][c] - s.points[k - 1][c]) * double(s.points[k][c] - s.points[k - 1][c]);
      arc += std::sqrt(d2);
    }
    extrapolated.push_back(arc - 1e-6);
  }
  WriteStrandOutputs(strands, extrapolated);
  auto r = RunAccuracySession(Accuracy(), calibration_, recon_);
  ASSERT_TRUE(r.ok()) << r.status().ToString();
  ASSERT_TRUE(r->summary.strands.has_value());
  ASSERT_TRUE(r->summary.observed_strands.has_value());
  const auto& written = r->summary.strands->all.scores.back();      // (4 mm, 40°)
  const auto& observed = r->summary.observed_strands->all.scores.back();
  EXPECT_LT(written.precision, 0.9) << "a quarter of each written strand is 10 mm off";
  EXPECT_DOUBLE_EQ(observed.precision, 1.0);
  EXPECT_NE(r->summary.BriefReport().find("without the extrapolated roots P 1.000"), std::string::npos) << r->summary.BriefReport();
  auto text = ReadFileText(recon_ / "accuracy.json");
  ASSERT_TRUE(text.ok());
  const json j = json::parse(*text);
  EXPECT_DOUBLE_EQ(j["strands_observed"]["all"]["scores"][2]["precision"].get<double>(), 1.0);
  EXPECT_LT(j["strands"]["all"]["scores"][2]["precision"].get<double>(), 0.9);
}

TEST_F(ReportAccuracyTest, StrandsShiftedByTenMillimetresScoreZeroAtFour) {
  WriteStrandOutputs(TrueStrands(0.010));
  auto r = RunAccuracySession(Accuracy(), calibration_, recon_);
  ASSERT_TRUE(r.ok()) << r.status().ToString();
  ASSERT_TRUE(r->summary.strands.has_value());
  for (const auto& sc : r->summary.strands->all.scores) {
    EXPECT_DOUBLE_EQ(sc.precision, 0.0) << sc.threshold.distance_m;
    EXPECT_DOUBLE_EQ(sc.recall, 0.0) << sc.threshold.distance_m;
  }
}

TEST_F(ReportAccuracyTest, ABadTruthIsAnErrorThatNamesTheFile) {
  AccuracyOptions o = Accuracy();
  o.truth_dir = scratch_.path() / "no-such-truth";
  auto r = RunAccuracySession(o, calibration_, recon_);
  ASSERT_FALSE(r.ok());
  EXPECT_NE(r.status().message().find("no-such-truth"), std::string::npos) << r.status().ToString();

  Write(truth_ / "scene.json", "{ not json");
  r = RunAccuracySession(Accuracy(), calibration_, recon_);
  ASSERT_FALSE(r.ok());
  EXPECT_NE(r.status().message().find("scene.json"), std::string::npos) << r.status().ToString();

  fs::remove(truth_ / "strands.hair");
  r = RunAccuracySession(Accuracy(), calibration_, recon_);
  ASSERT_FALSE(r.ok());
  EXPECT_NE(r.status().message().find("strands.hair"), std::string::npos) << r.status().ToString();
  EXPECT_FALSE(fs::exists(recon_ / "accuracy.json"));
}

}  // namespace
}  // namespace hair::pipeline
