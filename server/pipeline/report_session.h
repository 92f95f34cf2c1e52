// The report stage (issue 14 item 4): DIR/report.html, one self-contained page a person opens in a
// browser, gathered from a reconstruction folder's outputs (the HTML itself is server/export's
// report_html.h). Per station the DSLR photo, the mask overlay, the 2D strands, the lifted
// strands reprojected onto the photo and the render beside it; the fused cloud; the thesis's
// Tables 3-6; every stage's summary and time; the accuracy against the truth when there is one.
#pragma once

#include <filesystem>
#include <string>
#include <vector>

#include "common/core/status.h"
#include "common/core/summary.h"
#include "server/pipeline/stage_progress.h"

namespace hair::pipeline {

struct ReportOptions {
  // Photos, overlays and renders are shrunk to at most this width in the page, px (64..8000).
  int image_width_px = 1200;
  // Points of the fused cloud in the page's drag-to-rotate viewer (100..500000).
  int cloud_points = 20000;
  // JPEG quality of the embedded pictures (30..100).
  int jpeg_quality = 82;
  // DIR/overlay-lifted-N.png (the lifted strands on the photo) is shrunk to at most this width, px (64..8000).
  int overlay_width_px = 1600;
  Status Validate() const;
};

struct ReportSummary : StageSummary {
  size_t bytes = 0;                   // report.html's size
  size_t images = 0;                  // pictures embedded
  std::vector<std::string> sections;  // section titles, in order
  std::vector<std::string> missing;   // inputs it did not find, said in the report
  std::string BriefReport() const;
};

struct ReportResult {
  ReportSummary summary;
};

// Writes DIR/report.html (atomically) and DIR/overlay-lifted-N.png. `session_dir` is the hair
// session (station-N/dslr.jpg), `calibration` the rig the reconstruction is in (rig-fused.yaml).
// Missing renders, stage summaries or accuracy are said in the report; missing strand outputs
// (strands.json, strands_summary.json) or fusion outputs (fused.ply) are errors naming the file.
Result<ReportResult> WriteReportHtml(const ReportOptions& options, const std::filesystem::path& session_dir, const std::filesystem::path& calibration,
                                     const std::filesystem::path& recon_dir, const StageProgress& progress = {});

// The report stage's summary as JSON (bytes, images, sections, missing, time).
std::string ReportSummaryJson(const ReportResult& result);

}  // namespace hair::pipeline
