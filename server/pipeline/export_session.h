// The export and render stages (issue 14 items 2 and 3; thesis §5.1-5.2). Both read a
// reconstruction folder DIR that fusion and the strand stage filled (fused.ply, station-N.ply,
// rig-fused.yaml, mask-N.png, skull.json, strands.json, strands.hair, hair_cloud.ply, ...) and
// add to it:
//   export: strands.obj, export.json (strands.hair read back and checked, PLY clouds checked);
//   render: scene.blend, render_station-N.png, render.png, strands.abc (when Blender has
//           Alembic), render.json, blender.log and, with simulate, simulation/frame-####.png,
//           through the shipped Blender script (server/export/blender/hair_scene.py).
#pragma once

#include <array>
#include <filesystem>
#include <string>
#include <vector>

#include "common/core/status.h"
#include "common/core/summary.h"
#include "server/pipeline/stage_progress.h"

namespace hair::pipeline {

enum class RenderQuality { kPreview, kFull };
Result<RenderQuality> ParseRenderQuality(const std::string& name);  // "preview" | "full"
const char* RenderQualityName(RenderQuality q);

struct ExportFilesOptions {
  // The strands.json stage exported (and checked against strands.hair).
  std::string stage = "final";
  // strands.hair and strands.json agree when every point is within this, metres (> 0; HAIR stores float32).
  double readback_tolerance_m = 1e-6;
  Status Validate() const;
};

struct ExportFilesSummary : StageSummary {
  size_t strands = 0, points = 0;
  std::vector<std::string> files;  // written, relative to DIR
  bool hair_readback_ok = false;   // strands.hair holds strands.json's strands
  double hair_readback_max_error_m = 0;
  bool obj_readback_ok = false;  // strands.obj read back holds the same strands
  size_t fused_points = 0, hair_cloud_points = 0;
  std::string BriefReport() const;
};
struct ExportFilesResult {
  ExportFilesSummary summary;
};

// From DIR's strand-stage outputs: strands.obj (polylines, `v` + `l` records, metres, rig frame),
// strands.hair read back and checked against strands.json's final strands (a mismatch is an error),
// the PLY clouds (fused.ply, hair_cloud.ply) checked to load; writes DIR/export.json.
Result<ExportFilesResult> RunExportFiles(const ExportFilesOptions& options, const std::filesystem::path& recon_dir,
                                         const StageProgress& progress = {});
std::string ExportFilesSummaryJson(const ExportFilesResult& result);

struct RenderSessionOptions {
  RenderQuality quality = RenderQuality::kPreview;
  // Hair dynamics, gravity, a scripted head turn, a baked short animation rendered as frames (§5.2.3).
  bool simulate = false;
  // The Blender to run (PATH is searched when it has no '/'); 3.x or newer.
  std::string blender_executable = "blender";
  // The scene script; empty: FindBlenderScript().
  std::filesystem::path blender_script;
  // Render width, px (0: by quality, preview 594, full 1188; the height follows the DSLR's aspect; else 16..8192).
  int render_width_px = 0;
  // Cycles samples per pixel (0: by quality, preview 16, full 128; else 1..4096).
  int samples = 0;
  // Rendered SIMPLE children per guide (-1: by quality, preview 10, full 350; else 0..1000).
  int children_per_guide = -1;
  // A head mesh (.obj or .ply, metres, in the calibration's rig frame) as the emitter; empty: the
  // skull stage's ellipsoid (or sphere) from skull.json, shaped toward a head (§5.2.1).
  std::filesystem::path head_mesh;
  // Guide key count (the thesis's 25 control points; 2..100).
  int keys_per_guide = 25;
  // Strand diameter at the root, metres (0: by quality, preview 1.5 mm, full 0.12 mm; else > 0).
  double strand_diameter_m = 0;
  // The children's radius about their guide (the thesis's 0.4), in units of 2 cm (> 0).
  double child_radius = 0.4;
  // Simulation: frames baked and rendered (2..500), the head turn (degrees), the frames' width (px, 16..2048).
  int sim_frames = 24;
  double sim_turn_deg = 35;
  int sim_width_px = 240;
  // Threads Blender renders with (1..64).
  int threads = 2;
  Status Validate() const;
};

// The render of one station beside its photo: its silhouette (hair alpha, head held out) against
// DIR/mask-N.png brought to the render's size.
struct StationRender {
  int station_id = 0;
  std::string image;
  double iou = 0, precision = 0, recall = 0;
};
struct RenderSessionSummary : StageSummary {
  std::vector<StationRender> stations;
  size_t guides = 0;
  int keys_per_guide = 0, children_per_guide = 0;
  std::array<double, 3> hair_rgb{};  // mean sRGB of the DSLR hair pixels, 0..255
  size_t roots_moved = 0;            // guides whose root was within 1 cm of the emitter, moved onto it
  size_t roots_grown = 0;            // guides that start farther out, grown from the emitter's nearest point
  double blender_s = 0;              // wall time of the Blender process
  int width_px = 0, height_px = 0, samples = 0;
  std::string quality;
  std::vector<std::string> files;  // written, relative to DIR
  std::vector<std::string> notes;  // what a person should know (no Alembic in this Blender, ...)
  std::string BriefReport() const;
};
struct RenderSessionResult {
  RenderSessionSummary summary;
};

// Writes DIR/scene.blend, DIR/render_station-N.png (one per station camera), DIR/render.png
// (the station renders side by side), DIR/strands.abc (Alembic groom, curves; only where the
// Blender was built with Alembic, else a note says so), DIR/render.json, DIR/blender.log, and
// with simulate DIR/simulation/frame-####.png. Reads DIR's strands.json (final), skull.json,
// mask-N.png and the session's station-N/dslr.jpg (mean RGB of the DSLR hair pixels, §5.2.3).
// Blender writes into DIR/.render.tmp; the outputs are renamed into DIR when it succeeded. A
// failing Blender run is an error carrying the last lines of its log; progress returning false
// stops Blender and leaves nothing half written (kCancelled).
Result<RenderSessionResult> RunRenderSession(const RenderSessionOptions& options, const std::filesystem::path& session_dir,
                                             const std::filesystem::path& calibration, const std::filesystem::path& recon_dir,
                                             const StageProgress& progress = {});
std::string RenderSummaryJson(const RenderSessionResult& result);

// The installed script (<prefix>/share/hair-rig/blender/hair_scene.py beside the executable's ../share),
// else the source tree's (a compile definition), else HAIR_BLENDER_SCRIPT from the environment first if set.
Result<std::filesystem::path> FindBlenderScript();
// "blender" runs and is 3.x or newer; a clear error otherwise.
Status CheckBlender(const std::string& executable);

}  // namespace hair::pipeline
