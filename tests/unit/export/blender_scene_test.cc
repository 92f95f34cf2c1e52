#include "server/export/blender_scene.h"

#include <gtest/gtest.h>

#include <nlohmann/json.hpp>

#include "common/geometry/camera.h"

namespace hair {
namespace {

Intrinsics Dslr() {
  Intrinsics k;
  k.width = 4752;
  k.height = 3168;
  k.fx = 4269.49;
  k.fy = 4265.72;
  k.cx = 2370.73;  // off centre, so the shifts matter
  k.cy = 1588.76;
  return k;
}

RigidTransform SomePose() {
  const Eigen::Matrix3d r =
      (Eigen::AngleAxisd(0.7, Eigen::Vector3d(0.2, 1, 0.1).normalized()) * Eigen::AngleAxisd(0.3, Eigen::Vector3d::UnitX())).toRotationMatrix();
  return RigidTransform(r, Eigen::Vector3d(0.4, -1.1, 0.2));
}

TEST(BlenderCamera, ProjectsAsTheOpenCvCameraDoes) {
  const Intrinsics k = Dslr();
  const RigidTransform world_from_cam = SomePose();
  for (int width : {594, 64, 4752}) {
    const BlenderCamera c = BlenderCameraFromOpenCv(3, k, world_from_cam, width);
    const Intrinsics ks = ScaleIntrinsics(k, width);
    EXPECT_EQ(c.width_px, width);
    EXPECT_EQ(c.height_px, ks.height);
    EXPECT_GE(c.pixel_aspect_x, 1.0);
    EXPECT_GE(c.pixel_aspect_y, 1.0);
    for (const Eigen::Vector3d& p_cam : {Eigen::Vector3d(0, 0, 1.1), Eigen::Vector3d(0.12, -0.08, 1.0), Eigen::Vector3d(-0.3, 0.2, 1.4)}) {
      const Eigen::Vector3d p_world = world_from_cam * p_cam;
      const auto cv = Project(ks, p_cam);
      const auto bl = ProjectBlenderCamera(c, p_world);
      ASSERT_TRUE(cv && bl);
      EXPECT_NEAR(cv->x(), bl->x(), 1e-6 * width) << "width " << width;
      EXPECT_NEAR(cv->y(), bl->y(), 1e-6 * width) << "width " << width;
    }
    EXPECT_FALSE(ProjectBlenderCamera(c, world_from_cam * Eigen::Vector3d(0, 0, -1)));
  }
}

TEST(BlenderCamera, LensAndShiftFromIntrinsics) {
  const BlenderCamera c = BlenderCameraFromOpenCv(1, Dslr(), RigidTransform(), 594);
  EXPECT_NEAR(c.lens_mm, 4269.49 * 36 / 4752, 1e-9);
  // cx + 0.5 = 2371.23 is left of the centre 2376: the view moves left, a positive shift.
  EXPECT_NEAR(c.shift_x, (2376 - 2371.23) / 4752, 1e-6);
  EXPECT_NEAR(c.shift_y, (1589.26 - 1584) / 4752 * (4269.49 / 4265.72), 1e-6);
  // Blender's camera looks down its -Z: the OpenCV camera's +Z.
  EXPECT_NEAR(c.world_from_camera(2, 2), -1, 1e-12);
  EXPECT_NEAR(c.world_from_camera(1, 1), -1, 1e-12);
}

TEST(BlenderFromSubject, UpBecomesZAndStationOneIsAtMinusY) {
  const RigidTransform b = BlenderFromSubject();
  EXPECT_TRUE((b * Eigen::Vector3d::UnitY()).isApprox(Eigen::Vector3d::UnitZ()));
  EXPECT_TRUE((b * Eigen::Vector3d::UnitZ()).isApprox(-Eigen::Vector3d::UnitY()));
  EXPECT_NEAR(b.R().determinant(), 1.0, 1e-12);
}

BlenderSceneSpec SmallSpec() {
  BlenderSceneSpec s;
  Strand g;
  for (int i = 0; i < 25; ++i) g.points.push_back({0.f, 0.f, 0.1f - 0.01f * i});
  s.guides = {g, g};
  s.cameras = {BlenderCameraFromOpenCv(1, Dslr(), RigidTransform(), 64)};
  s.camera_outputs = {"/tmp/r1.png"};
  s.silhouette_outputs = {"/tmp/s1.png"};
  s.lights = {{Eigen::Vector3d(1, -1, 1), Eigen::Vector3d::Zero(), 1.0, 100}};
  s.hair_rgb = {0.3, 0.25, 0.2};
  s.children = 7;
  s.blend = "/tmp/scene.blend";
  return s;
}

TEST(BlenderSceneSpec, JsonHoldsGuidesCamerasAndSettings) {
  auto text = BlenderSceneSpecJson(SmallSpec());
  ASSERT_TRUE(text.ok()) << text.status().ToString();
  const auto j = nlohmann::json::parse(*text);
  EXPECT_EQ(j["keys_per_guide"], 25);
  EXPECT_EQ(j["guides"].size(), 2u);
  EXPECT_EQ(j["guides"][0].size(), 25u);
  EXPECT_EQ(j["emitter"]["type"], "ellipsoid");
  EXPECT_EQ(j["cameras"][0]["station"], 1);
  EXPECT_EQ(j["cameras"][0]["output"], "/tmp/r1.png");
  EXPECT_EQ(j["cameras"][0]["silhouette"], "/tmp/s1.png");
  EXPECT_EQ(j["cameras"][0]["matrix_world"].size(), 4u);
  EXPECT_EQ(j["render"]["width_px"], 64);
  EXPECT_EQ(j["render"]["height_px"], 43);
  EXPECT_EQ(j["render"]["children"], 7);
  EXPECT_EQ(j["outputs"]["blend"], "/tmp/scene.blend");
  EXPECT_FALSE(j.contains("simulate"));
  BlenderSceneSpec sim = SmallSpec();
  sim.simulate = true;
  sim.emitter.mesh = "/tmp/head.obj";
  const auto js = nlohmann::json::parse(*BlenderSceneSpecJson(sim));
  EXPECT_EQ(js["simulate"]["frames"], 24);
  EXPECT_EQ(js["emitter"]["type"], "mesh");
}

TEST(BlenderSceneSpec, RejectsGuidesOfDifferentKeyCounts) {
  BlenderSceneSpec s = SmallSpec();
  s.guides[1].points.pop_back();
  auto text = BlenderSceneSpecJson(s);
  ASSERT_FALSE(text.ok());
  EXPECT_NE(text.status().message().find("same key count"), std::string::npos);
  s = SmallSpec();
  s.camera_outputs.clear();
  EXPECT_FALSE(BlenderSceneSpecJson(s).ok());
  s = SmallSpec();
  s.guides.clear();
  EXPECT_FALSE(BlenderSceneSpecJson(s).ok());
}

TEST(RunChildProcess, CapturesTheLogAndTheExitCode) {
  const std::string log = "/tmp/run_child_process_test_" + std::to_string(getpid()) + ".log";
  std::vector<std::string> lines;
  auto run = RunChildProcess("sh", {"-c", "echo one; echo two >&2; exit 3"}, log, [&](const std::string& l) {
    lines.push_back(l);
    return true;
  });
  ASSERT_TRUE(run.ok()) << run.status().ToString();
  EXPECT_EQ(run->exit_code, 3);
  EXPECT_EQ(lines.size(), 2u);
  EXPECT_EQ(LastLines(log, 1), "two\n");
  auto cancelled = RunChildProcess("sh", {"-c", "echo go; sleep 30"}, log, [](const std::string&) { return false; });
  ASSERT_FALSE(cancelled.ok());
  EXPECT_EQ(cancelled.status().code(), StatusCode::kCancelled);
  EXPECT_FALSE(RunChildProcess("/nonexistent/blender", {}, log).ok());
  std::remove(log.c_str());
}

}  // namespace
}  // namespace hair
