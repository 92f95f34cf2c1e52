// The export and render stages with the real Blender (issue 14 item 8): a tiny synthetic
// reconstruction (one station, 40 strands hanging from a head) rendered at 64 px with a few
// samples; the render is not blank and its hair lies where the strands project; the saved .blend
// holds one hair particle system of 40 guides at 25 keys each; strands.abc imports back as
// curves where this Blender has Alembic. Skipped where Blender is missing.
#include <gtest/gtest.h>
#include <unistd.h>

#include <cmath>
#include <filesystem>
#include <nlohmann/json.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "common/codec/image_codec.h"
#include "common/core/rig_calibration.h"
#include "common/geometry/camera.h"
#include "common/io/file_util.h"
#include "common/io/hair_format.h"
#include "common/io/ply.h"
#include "common/io/rig_calibration.h"
#include "common/io/session_store.h"
#include "common/io/strands_json.h"
#include "server/export/blender_scene.h"
#include "server/export/strand_obj.h"
#include "server/pipeline/export_session.h"

namespace hair {
namespace {
namespace fs = std::filesystem;
using nlohmann::json;

constexpr int kGuides = 40;
const Eigen::Vector3d kHead(0.0, 0.0, 1.0);  // rig frame = the station's camera frame (y down)
constexpr double kRadius = 0.09;

StationCalibration Station() {
  StationCalibration s;
  s.station_id = 1;
  Intrinsics k;
  k.width = 640;
  k.height = 427;
  k.fx = k.fy = 900;
  k.cx = 322.0;
  k.cy = 210.0;
  s.dslr = s.rgb = s.depth = s.ir = k;
  return s;  // every extrinsic the identity
}

std::vector<Strand> Guides() {
  std::vector<Strand> out;
  for (int i = 0; i < kGuides; ++i) {
    const double a = 2 * M_PI * i / kGuides, tilt = 0.9;  // roots on a ring over the top
    const Eigen::Vector3d dir(std::sin(tilt) * std::cos(a), -std::cos(tilt), std::sin(tilt) * std::sin(a));
    const Eigen::Vector3d root = kHead + kRadius * dir;
    Strand s;
    for (int k = 0; k < 18; ++k) {  // 18 points: the stage resamples to 25 keys
      const double t = k / 17.0;
      // Out from the head first, then down, so that the head hides none of the front strands.
      const Eigen::Vector3d p = root + 0.05 * std::min(1.0, 3 * t) * Eigen::Vector3d(dir.x(), 0, dir.z()) + Eigen::Vector3d(0, 0.16 * t, 0);
      s.points.push_back({float(p.x()), float(p.y()), float(p.z())});
    }
    out.push_back(std::move(s));
  }
  return out;
}

class BlenderTest : public ::testing::Test {
 protected:
  void SetUp() override {
    if (Status st = pipeline::CheckBlender("blender"); !st.ok()) GTEST_SKIP() << "no usable Blender: " << st.message();
    root_ = fs::temp_directory_path() / ("blender_test_" + std::to_string(getpid()));
    fs::remove_all(root_);
    dir_ = root_ / "recon";
    fs::create_directories(dir_);
    const StationCalibration st = Station();
    RigCalibration rig;
    rig.stations = {st};
    rig.source = "blender_test";
    calibration_ = root_ / "rig.yaml";
    ASSERT_TRUE(WriteRigCalibration(calibration_, rig).ok());

    // The mask: the strands drawn through the DSLR; the photo: brown hair on grey.
    const std::vector<Strand> guides = Guides();
    cv::Mat mask(st.dslr.height, st.dslr.width, CV_8U, cv::Scalar(0));
    for (const Strand& s : guides)
      for (size_t k = 1; k < s.points.size(); ++k) {
        auto a = Project(st.dslr, Eigen::Vector3d(s.points[k - 1][0], s.points[k - 1][1], s.points[k - 1][2]));
        auto b = Project(st.dslr, Eigen::Vector3d(s.points[k][0], s.points[k][1], s.points[k][2]));
        ASSERT_TRUE(a && b);
        cv::line(mask, cv::Point(int(a->x()), int(a->y())), cv::Point(int(b->x()), int(b->y())), cv::Scalar(255), 5);
      }
    mask_ = mask;
    auto png = EncodeGrayPng(mask.cols, mask.rows, std::span<const uint8_t>(mask.data, mask.total()));
    ASSERT_TRUE(png.ok());
    ASSERT_TRUE(WriteFileAtomic(dir_ / "mask-1.png", *png).ok());
    ColorImage photo(st.dslr.width, st.dslr.height);
    for (int i = 0; i < photo.width * photo.height; ++i) {
      const bool hair = mask.data[i] != 0;
      photo.rgb[size_t(i) * 3 + 0] = hair ? 110 : 128;
      photo.rgb[size_t(i) * 3 + 1] = hair ? 70 : 128;
      photo.rgb[size_t(i) * 3 + 2] = hair ? 40 : 128;
    }
    auto jpg = EncodeColorJpeg(photo);
    ASSERT_TRUE(jpg.ok());
    auto writer = SessionWriter::Begin(root_, "20261216T120000Z-blender");
    ASSERT_TRUE(writer.ok()) << writer.status().ToString();
    ASSERT_TRUE(writer->AddFile("station-1/dslr.jpg", *jpg).ok());
    SessionManifest m;
    m.label = "blender";
    m.source = "simulator";
    ManifestStation ms;
    ms.station_id = 1;
    ms.present = true;
    m.stations = {ms};
    auto committed = writer->Commit(m);
    ASSERT_TRUE(committed.ok()) << committed.status().ToString();
    session_ = *committed;

    StrandSet set;
    std::vector<StrandRecord> recs;
    for (size_t i = 0; i < guides.size(); ++i) recs.push_back({int(i), 0, "test", guides[i]});
    set.stages = {{"final", recs}};
    ASSERT_TRUE(WriteStrandsJson(dir_ / "strands.json", set).ok());
    ASSERT_TRUE(WriteHairFile(dir_ / "strands.hair", HairFile::FromStrands(guides, "blender_test")).ok());
    const json skull = {{"scalp", {{"centre_m", {kHead.x(), kHead.y(), kHead.z()}}, {"radius_m", kRadius}}},
                        {"robust", {{"centre_m", {kHead.x(), kHead.y(), kHead.z()}}, {"radius_m", kRadius}}}};
    ASSERT_TRUE(WriteFileAtomic(dir_ / "skull.json", skull.dump()).ok());
    PointCloud cloud;
    for (const Strand& s : guides)
      for (const auto& p : s.points) cloud.points.emplace_back(p[0], p[1], p[2]);
    ASSERT_TRUE(WritePly(dir_ / "fused.ply", cloud).ok());
    ASSERT_TRUE(WritePly(dir_ / "hair_cloud.ply", cloud).ok());
  }
  void TearDown() override {
    if (!root_.empty() && !std::getenv("HAIR_KEEP_TEST_OUTPUT")) fs::remove_all(root_);
  }

  pipeline::RenderSessionOptions Tiny() const {
    pipeline::RenderSessionOptions o;
    o.render_width_px = 64;
    o.samples = 4;
    o.children_per_guide = 3;
    o.strand_diameter_m = 0.004;  // a 64 px view: a pixel is ~1.1 cm at the head
    return o;
  }

  // The script in query mode on a .blend (or an imported Alembic file): what the scene holds.
  json Query(const std::vector<std::string>& pre, const std::vector<std::string>& post) {
    auto script = pipeline::FindBlenderScript();
    EXPECT_TRUE(script.ok()) << script.status().ToString();
    const fs::path out = root_ / "query.json";
    std::vector<std::string> args = pre;
    for (const std::string& a : {std::string("--factory-startup"), std::string("-P"), script->string(), std::string("--")}) args.push_back(a);
    for (const std::string& a : post) args.push_back(a);
    args.push_back("--query");
    args.push_back(out.string());
    auto run = RunChildProcess("blender", args, root_ / "query.log");
    EXPECT_TRUE(run.ok() && run->exit_code == 0) << LastLines(root_ / "query.log", 10);
    auto text = ReadFileText(out);
    EXPECT_TRUE(text.ok());
    return text.ok() ? json::parse(*text) : json();
  }

  fs::path root_, dir_, session_, calibration_;
  cv::Mat mask_;
};

TEST_F(BlenderTest, ExportWritesObjAndChecksTheHairFile) {
  auto r = pipeline::RunExportFiles({}, dir_);
  ASSERT_TRUE(r.ok()) << r.status().ToString();
  EXPECT_EQ(r->summary.strands, size_t(kGuides));
  EXPECT_TRUE(r->summary.hair_readback_ok);
  EXPECT_TRUE(r->summary.obj_readback_ok);
  auto obj = ReadStrandObj(dir_ / "strands.obj");
  ASSERT_TRUE(obj.ok());
  EXPECT_EQ(obj->size(), size_t(kGuides));
  EXPECT_TRUE(fs::exists(dir_ / "export.json"));
  // A strands.hair that is not strands.json's strands is an error.
  std::vector<Strand> other = Guides();
  other[3].points[2][1] += 0.01f;
  ASSERT_TRUE(WriteHairFile(dir_ / "strands.hair", HairFile::FromStrands(other, "changed")).ok());
  auto bad = pipeline::RunExportFiles({}, dir_);
  ASSERT_FALSE(bad.ok());
  EXPECT_NE(bad.status().message().find("differs"), std::string::npos) << bad.status().message();
}

TEST_F(BlenderTest, RendersTheStrandsWhereTheyProjectAndSavesTheParticleSystem) {
  auto r = pipeline::RunRenderSession(Tiny(), session_, calibration_, dir_);
  ASSERT_TRUE(r.ok()) << r.status().ToString();
  const auto& s = r->summary;
  EXPECT_EQ(s.guides, size_t(kGuides));
  EXPECT_EQ(s.width_px, 64);
  EXPECT_EQ(s.height_px, 43);
  ASSERT_EQ(s.stations.size(), 1u);
  for (const char* f : {"scene.blend", "render_station-1.png", "render_silhouette-1.png", "render.png", "render.json", "blender.log"})
    EXPECT_TRUE(fs::exists(dir_ / f)) << f;
  EXPECT_FALSE(fs::exists(dir_ / ".render.tmp"));
  // The hair colour is the photo's hair pixels' mean (JPEG moves it a little).
  EXPECT_NEAR(s.hair_rgb[0], 110, 12);
  EXPECT_NEAR(s.hair_rgb[2], 40, 12);

  // Not blank, and the hair is where the strands project: the render differs from its
  // background inside the mask, and the silhouette overlaps the mask.
  const cv::Mat im = cv::imread((dir_ / "render_station-1.png").string(), cv::IMREAD_COLOR);
  ASSERT_EQ(im.cols, 64);
  cv::Mat small;
  cv::resize(mask_, small, im.size(), 0, 0, cv::INTER_AREA);
  const cv::Vec3b corner = im.at<cv::Vec3b>(0, 0);
  int hair_differs = 0, inside = 0;
  for (int y = 0; y < im.rows; ++y)
    for (int x = 0; x < im.cols; ++x)
      if (small.at<uint8_t>(y, x) >= 128) {
        ++inside;
        const cv::Vec3b p = im.at<cv::Vec3b>(y, x);
        if (std::abs(p[0] - corner[0]) + std::abs(p[1] - corner[1]) + std::abs(p[2] - corner[2]) > 30) ++hair_differs;
      }
  ASSERT_GT(inside, 20);
  EXPECT_GT(hair_differs, inside / 3) << hair_differs << " of " << inside;
  EXPECT_GT(s.stations[0].iou, 0.3) << "precision " << s.stations[0].precision << " recall " << s.stations[0].recall;
  EXPECT_GT(s.stations[0].precision, 0.5);

  // The saved scene: one hair particle system, every guide at 25 keys, SIMPLE children.
  const json q = Query({"-b", (dir_ / "scene.blend").string()}, {});
  json ps;
  for (const json& o : q["objects"])
    if (o.contains("particle_systems")) ps = o["particle_systems"];
  ASSERT_EQ(ps.size(), 1u) << q.dump();
  EXPECT_EQ(ps[0]["type"], "HAIR");
  EXPECT_EQ(ps[0]["particles"], kGuides);
  EXPECT_EQ(ps[0]["keys_per_particle"], json::array({25}));
  EXPECT_EQ(ps[0]["child_type"], "SIMPLE");
  EXPECT_EQ(ps[0]["rendered_children"], 3);

  // render.json says which transform took the rig into Blender's Z-up world.
  auto text = ReadFileText(dir_ / "render.json");
  ASSERT_TRUE(text.ok());
  const json rj = json::parse(*text);
  EXPECT_EQ(rj["frames"]["blender_from_rig"].size(), 4u);
  EXPECT_EQ(rj["stations"][0]["station"], 1);

  // strands.abc: curves that import back, where this Blender has Alembic.
  if (fs::exists(dir_ / "strands.abc")) {
    const json a = Query({"-b"}, {"--import-abc", (dir_ / "strands.abc").string()});
    size_t curves = 0;
    for (const json& o : a["objects"]) curves += o.value("curves", size_t(0));
    EXPECT_GE(curves, size_t(kGuides));
  } else {
    bool noted = false;
    for (const std::string& n : s.notes) noted |= n.find("without Alembic") != std::string::npos;
    EXPECT_TRUE(noted) << "strands.abc missing without a note";
  }
}

TEST_F(BlenderTest, AHeadMeshIsTheEmitter) {
  // A UV sphere of the skull's size in the rig frame, as a PLY mesh.
  TriangleMesh mesh;
  const int rings = 12, segments = 16;
  for (int r = 0; r <= rings; ++r)
    for (int k = 0; k < segments; ++k) {
      const double th = M_PI * r / rings, ph = 2 * M_PI * k / segments;
      mesh.vertices.push_back(
          (kHead + kRadius * Eigen::Vector3d(std::sin(th) * std::cos(ph), std::cos(th), std::sin(th) * std::sin(ph))).cast<float>());
    }
  for (int r = 0; r < rings; ++r)
    for (int k = 0; k < segments; ++k) {
      const int a = r * segments + k, b = r * segments + (k + 1) % segments;
      mesh.triangles.push_back({a, a + segments, b});
      mesh.triangles.push_back({b, a + segments, b + segments});
    }
  const fs::path head = root_ / "head.ply";
  ASSERT_TRUE(WritePlyMesh(head, mesh).ok());
  pipeline::RenderSessionOptions o = Tiny();
  o.head_mesh = head;
  auto r = pipeline::RunRenderSession(o, session_, calibration_, dir_);
  ASSERT_TRUE(r.ok()) << r.status().ToString();
  ASSERT_EQ(r->summary.stations.size(), 1u);
  EXPECT_GT(r->summary.stations[0].iou, 0.3);
  EXPECT_EQ(r->summary.roots_grown, 0u);  // every root lies on this head
}

TEST_F(BlenderTest, CancelStopsBlenderAndLeavesNothingHalfWritten) {
  bool blender_started = false;
  auto r = pipeline::RunRenderSession(Tiny(), session_, calibration_, dir_, [&](double, const std::string& step) {
    if (step.rfind("blender:", 0) == 0) blender_started = true;
    return !blender_started;
  });
  ASSERT_FALSE(r.ok());
  EXPECT_EQ(r.status().code(), StatusCode::kCancelled) << r.status().ToString();
  EXPECT_TRUE(blender_started);
  EXPECT_FALSE(fs::exists(dir_ / "render_station-1.png"));
  EXPECT_FALSE(fs::exists(dir_ / "scene.blend"));
  EXPECT_FALSE(fs::exists(dir_ / ".render.tmp"));
}

TEST_F(BlenderTest, AFailingBlenderIsAnErrorWithItsLog) {
  pipeline::RenderSessionOptions o = Tiny();
  const fs::path broken = root_ / "broken.py";
  ASSERT_TRUE(WriteFileAtomic(broken, std::string("import sys\nprint('hair_scene: error: broken on purpose')\nsys.exit(1)\n")).ok());
  o.blender_script = broken;
  auto r = pipeline::RunRenderSession(o, session_, calibration_, dir_);
  ASSERT_FALSE(r.ok());
  EXPECT_NE(r.status().message().find("broken on purpose"), std::string::npos) << r.status().message();
  EXPECT_FALSE(fs::exists(dir_ / ".render.tmp"));
}

}  // namespace
}  // namespace hair
