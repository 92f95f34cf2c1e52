#include "server/export/blender_scene.h"

#include <fcntl.h>
#include <signal.h>
#include <spawn.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <cmath>
#include <cstring>
#include <deque>
#include <fstream>
#include <nlohmann/json.hpp>
#include <thread>

#include "common/core/stopwatch.h"

extern char** environ;

namespace hair {
namespace fs = std::filesystem;
using nlohmann::json;

RigidTransform BlenderFromSubject() {
  Eigen::Matrix3d r;
  r << 1, 0, 0,  //
      0, 0, -1,  //
      0, 1, 0;
  return RigidTransform(r, Eigen::Vector3d::Zero());
}

Intrinsics ScaleIntrinsics(const Intrinsics& k, int width_px) {
  const double s = double(width_px) / k.width;
  Intrinsics out = k;
  out.width = width_px;
  out.height = std::max(1, int(std::lround(k.height * s)));
  const double sy = double(out.height) / k.height;
  out.fx = k.fx * s;
  out.fy = k.fy * sy;
  // Pixel centres at integers: the image spans [-0.5, w - 0.5], so scale about (-0.5, -0.5).
  out.cx = (k.cx + 0.5) * s - 0.5;
  out.cy = (k.cy + 0.5) * sy - 0.5;
  return out;
}

BlenderCamera BlenderCameraFromOpenCv(int station_id, const Intrinsics& k_full, const RigidTransform& world_from_opencv, int width_px,
                                      double sensor_width_mm) {
  const Intrinsics k = ScaleIntrinsics(k_full, width_px);
  BlenderCamera c;
  c.station_id = station_id;
  c.width_px = k.width;
  c.height_px = k.height;
  c.sensor_width_mm = sensor_width_mm;
  c.lens_mm = k.fx * sensor_width_mm / k.width;
  const double ycor = k.fx / k.fy;  // Blender's aspect_y / aspect_x
  if (ycor >= 1) {
    c.pixel_aspect_x = 1;
    c.pixel_aspect_y = ycor;
  } else {
    c.pixel_aspect_x = 1 / ycor;
    c.pixel_aspect_y = 1;
  }
  // Blender's principal point, from the left edge: W/2 - shift_x * W (continuous coordinates,
  // where OpenCV's pixel u is at u + 0.5); from the top: H/2 + shift_y * W / ycor rows.
  c.shift_x = (0.5 * k.width - (k.cx + 0.5)) / k.width;
  c.shift_y = ((k.cy + 0.5) - 0.5 * k.height) * ycor / k.width;
  // OpenCV camera axes (x right, y down, z forward) to Blender's (x right, y up, z backward).
  Eigen::Matrix4d flip = Eigen::Matrix4d::Identity();
  flip(1, 1) = -1;
  flip(2, 2) = -1;
  c.world_from_camera = world_from_opencv.Matrix() * flip;
  return c;
}

std::optional<Eigen::Vector2d> ProjectBlenderCamera(const BlenderCamera& c, const Eigen::Vector3d& p_world) {
  const Eigen::Vector4d pc = c.world_from_camera.inverse() * Eigen::Vector4d(p_world.x(), p_world.y(), p_world.z(), 1.0);
  if (pc.z() >= 0) return std::nullopt;
  // The view plane at unit distance, as BKE_camera_params_compute_viewplane builds it with
  // sensor fit HORIZONTAL (viewfac = winx).
  const double ycor = c.pixel_aspect_y / c.pixel_aspect_x;
  const double pixsize = c.sensor_width_mm / c.lens_mm / c.width_px;
  const double xmin = (-0.5 * c.width_px + c.shift_x * c.width_px) * pixsize;
  const double ymin = (-0.5 * ycor * c.height_px + c.shift_y * c.width_px) * pixsize;
  const double x = pc.x() / -pc.z(), y = pc.y() / -pc.z();
  const double u_cont = (x - xmin) / pixsize;                             // from the left edge
  const double v_cont_up = (y - ymin) / (pixsize * ycor);                 // from the bottom edge, in rows
  return Eigen::Vector2d(u_cont - 0.5, (c.height_px - v_cont_up) - 0.5);  // OpenCV pixel centres
}

namespace {

json Vec(const Eigen::Vector3d& v) { return json::array({v.x(), v.y(), v.z()}); }
json Vec(const std::array<double, 3>& v) { return json::array({v[0], v[1], v[2]}); }
json Mat(const Eigen::Matrix4d& m) {
  json rows = json::array();
  for (int r = 0; r < 4; ++r) rows.push_back({m(r, 0), m(r, 1), m(r, 2), m(r, 3)});
  return rows;
}

}  // namespace

Result<std::string> BlenderSceneSpecJson(const BlenderSceneSpec& s) {
  if (s.guides.empty()) return InvalidArgument("the Blender scene needs at least one guide strand");
  const size_t keys = s.guides.front().points.size();
  if (keys < 2) return InvalidArgument("guide strands need 2 or more points, the first has " + std::to_string(keys));
  for (size_t i = 0; i < s.guides.size(); ++i)
    if (s.guides[i].points.size() != keys)
      return InvalidArgument("every guide of a particle system has the same key count: guide 0 has " + std::to_string(keys) + ", guide " +
                             std::to_string(i) + " has " + std::to_string(s.guides[i].points.size()));
  if (s.cameras.size() != s.camera_outputs.size())
    return InvalidArgument(std::to_string(s.cameras.size()) + " cameras but " + std::to_string(s.camera_outputs.size()) + " outputs");
  if (!s.silhouette_outputs.empty() && s.silhouette_outputs.size() != s.cameras.size())
    return InvalidArgument(std::to_string(s.cameras.size()) + " cameras but " + std::to_string(s.silhouette_outputs.size()) + " silhouette outputs");
  if (s.cameras.empty()) return InvalidArgument("the Blender scene needs at least one camera");
  json guides = json::array();
  for (const Strand& g : s.guides) {
    json pts = json::array();
    for (const auto& p : g.points) pts.push_back({p[0], p[1], p[2]});
    guides.push_back(std::move(pts));
  }
  json emitter;
  if (!s.emitter.mesh.empty())
    emitter = {{"type", "mesh"}, {"path", s.emitter.mesh.string()}, {"world_from_mesh", Mat(s.emitter.world_from_mesh)}};
  else
    emitter = {{"type", "ellipsoid"},
               {"centre", Vec(s.emitter.centre_m)},
               {"semi_axes", Vec(s.emitter.semi_axes_m)},
               {"lower_stretch", s.emitter.lower_stretch},
               {"jaw_taper", s.emitter.jaw_taper}};
  json cameras = json::array();
  for (size_t i = 0; i < s.cameras.size(); ++i) {
    const BlenderCamera& c = s.cameras[i];
    if (c.width_px != s.cameras.front().width_px || c.height_px != s.cameras.front().height_px)
      return InvalidArgument("every camera renders at one resolution: camera 0 is " + std::to_string(s.cameras.front().width_px) + "x" +
                             std::to_string(s.cameras.front().height_px) + ", camera " + std::to_string(i) + " " + std::to_string(c.width_px) + "x" +
                             std::to_string(c.height_px));
    json jc = {{"station", c.station_id},
               {"sensor_width_mm", c.sensor_width_mm},
               {"lens_mm", c.lens_mm},
               {"shift_x", c.shift_x},
               {"shift_y", c.shift_y},
               {"pixel_aspect_x", c.pixel_aspect_x},
               {"pixel_aspect_y", c.pixel_aspect_y},
               {"matrix_world", Mat(c.world_from_camera)},
               {"output", s.camera_outputs[i].string()}};
    if (!s.silhouette_outputs.empty()) jc["silhouette"] = s.silhouette_outputs[i].string();
    cameras.push_back(std::move(jc));
  }
  json lights = json::array();
  for (const BlenderLight& l : s.lights)
    lights.push_back({{"location", Vec(l.location_m)}, {"target", Vec(l.target_m)}, {"size_m", l.size_m}, {"power_w", l.power_w}});
  json j = {{"format", "hair-rig blender scene"},
            {"format_version", 1},
            {"units", "metres, Blender world (+Z up)"},
            {"keys_per_guide", keys},
            {"guides", std::move(guides)},
            {"emitter", std::move(emitter)},
            {"roots_to_emitter", s.roots_to_emitter},
            {"cameras", std::move(cameras)},
            {"lights", std::move(lights)},
            {"ambient", s.ambient},
            {"hair_rgb", Vec(s.hair_rgb)},
            {"head_rgb", Vec(s.head_rgb)},
            {"child_radius_scale_m", s.child_radius_unit_m},
            {"render",
             {{"width_px", s.cameras.front().width_px},
              {"height_px", s.cameras.front().height_px},
              {"samples", s.samples},
              {"silhouette_samples", s.silhouette_samples},
              {"children", s.children},
              {"display_children", s.display_children},
              {"child_radius", s.child_radius},
              {"strand_diameter_m", s.strand_diameter_m},
              {"render_step", s.render_step},
              {"threads", s.threads}}},
            {"outputs", {{"blend", s.blend.string()}, {"alembic", s.alembic.string()}, {"result", s.result_json.string()}}}};
  if (s.simulate)
    j["simulate"] = {{"frames", s.sim_frames},     {"width_px", s.sim_width_px},  {"height_px", s.sim_height_px}, {"samples", s.sim_samples},
                     {"turn_deg", s.sim_turn_deg}, {"pivot", Vec(s.sim_pivot_m)}, {"out_dir", s.sim_dir.string()}};
  return j.dump() + "\n";
}

Result<ChildRun> RunChildProcess(const std::string& executable, const std::vector<std::string>& args, const fs::path& log_path,
                                 const std::function<bool(const std::string& line)>& on_line) {
  Stopwatch sw;
  posix_spawn_file_actions_t actions;
  posix_spawn_file_actions_init(&actions);
  posix_spawn_file_actions_addopen(&actions, 1, log_path.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
  posix_spawn_file_actions_adddup2(&actions, 1, 2);
  posix_spawn_file_actions_addopen(&actions, 0, "/dev/null", O_RDONLY, 0);
  posix_spawnattr_t attr;
  posix_spawnattr_init(&attr);
  posix_spawnattr_setflags(&attr, POSIX_SPAWN_SETPGROUP);
  posix_spawnattr_setpgroup(&attr, 0);  // its own group: a cancel stops Blender and anything it started
  std::vector<char*> argv{const_cast<char*>(executable.c_str())};
  for (const std::string& a : args) argv.push_back(const_cast<char*>(a.c_str()));
  argv.push_back(nullptr);
  pid_t pid = -1;
  const int rc = posix_spawnp(&pid, executable.c_str(), &actions, &attr, argv.data(), environ);
  posix_spawn_file_actions_destroy(&actions);
  posix_spawnattr_destroy(&attr);
  if (rc != 0) return FailedPrecondition("cannot start '" + executable + "': " + std::strerror(rc) + " (is it installed and on PATH?)");

  std::ifstream log;
  std::string pending;
  auto read_lines = [&]() -> bool {
    if (!log.is_open()) log.open(log_path);
    if (!log.is_open()) return true;
    log.clear();
    char buf[4096];
    while (log.read(buf, sizeof buf) || log.gcount() > 0) {
      pending.append(buf, size_t(log.gcount()));
      if (log.eof()) break;
    }
    for (size_t nl; (nl = pending.find('\n')) != std::string::npos;) {
      const std::string line = pending.substr(0, nl);
      pending.erase(0, nl + 1);
      if (on_line && !on_line(line)) return false;
    }
    return true;
  };
  ChildRun run;
  int status = 0;
  for (;;) {
    const pid_t w = waitpid(pid, &status, WNOHANG);
    if (w == pid) break;
    if (w < 0) return Internal("waitpid on '" + executable + "' failed: " + std::strerror(errno));
    if (!read_lines()) {
      kill(-pid, SIGTERM);
      for (int i = 0; i < 40 && waitpid(pid, &status, WNOHANG) == 0; ++i) std::this_thread::sleep_for(std::chrono::milliseconds(50));
      if (waitpid(pid, &status, WNOHANG) == 0) {
        kill(-pid, SIGKILL);
        waitpid(pid, &status, 0);
      }
      return Cancelled("'" + executable + "' stopped on request after " + std::to_string(sw.ElapsedS()) + " s");
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(100));
  }
  read_lines();
  if (!pending.empty() && on_line) on_line(pending);
  run.wall_s = sw.ElapsedS();
  run.exit_code = WIFEXITED(status) ? WEXITSTATUS(status) : -1;
  return run;
}

std::string LastLines(const fs::path& path, int n) {
  std::ifstream in(path);
  if (!in) return "";
  std::deque<std::string> lines;
  for (std::string line; std::getline(in, line);) {
    lines.push_back(line);
    if (int(lines.size()) > n) lines.pop_front();
  }
  std::string out;
  for (const std::string& l : lines) out += l + "\n";
  return out;
}

}  // namespace hair
