// hair-report: a reconstruction folder's report.html (issue 14 item 4), one self-contained page.
#include <spdlog/spdlog.h>
#include <CLI/CLI.hpp>
#include <nlohmann/json.hpp>

#include "common/core/logging.h"
#include "server/pipeline/report_session.h"
#include "server/tools/tool_output.h"

namespace fs = std::filesystem;

int main(int argc, char** argv) {
  CLI::App app{"hair-report: report.html of a reconstruction folder (photos, overlays, renders, cloud, tables, stages, accuracy)"};
  bool as_json = false;
  std::string session, calibration, dir;
  hair::pipeline::ReportOptions o;
  app.add_flag("--json", as_json, "print one JSON object");
  app.add_option("--session", session, "the hair session (station-N/dslr.jpg)")->required()->check(CLI::ExistingDirectory);
  app.add_option("--reconstruction", dir, "reconstruction folder; report.html is written into it")->required()->check(CLI::ExistingDirectory);
  app.add_option("--calibration", calibration, "rig calibration the reconstruction is in (default: DIR/rig-fused.yaml)")->check(CLI::ExistingFile);
  app.add_option("--image-width", o.image_width_px, "photos and overlays are shrunk to this width in the page, px")->check(CLI::Range(64, 8000));
  app.add_option("--cloud-points", o.cloud_points, "points of the fused cloud in the page's viewer")->check(CLI::Range(100, 500000));
  app.add_option("--jpeg-quality", o.jpeg_quality, "JPEG quality of the embedded pictures")->check(CLI::Range(30, 100));
  CLI11_PARSE(app, argc, argv);
  hair::SetUpLogging("hair-report", as_json ? "warn" : "info");
  if (calibration.empty()) calibration = (fs::path(dir) / "rig-fused.yaml").string();
  auto r = hair::pipeline::WriteReportHtml(o, session, calibration, dir);
  if (!r.ok()) return hair::tools::ReportFailure("hair-report", r.status(), as_json, 2);
  nlohmann::json j = nlohmann::json::parse(hair::pipeline::ReportSummaryJson(*r));
  j["ok"] = true;
  j["out"] = (fs::path(dir) / "report.html").string();
  hair::tools::PrintResult(as_json, j, r->summary.BriefReport() + "\nwrote " + j["out"].get<std::string>());
  return 0;
}
