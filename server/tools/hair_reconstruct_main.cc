// hair-reconstruct: a hair session and its rig calibration to a reconstruction folder, every stage
// in order, cached (issue 14; server/pipeline/reconstruct.h).
//   hair-reconstruct SESSION --calibration RIG --out DIR [--annotations FILE] [--quality preview|full]
//                    [--simulate] [--json] [--truth TRUTH_DIR] [--force] [--allow-missing-stations]
//                    [--segmentation thesis|default] [--render-width PX] [--samples N] [--no-render]
// On a terminal: a progress bar per stage. With --json: the progress protocol of
// server/pipeline/reconstruct_events.h, one JSON object per line. Otherwise plain lines.
// Exit 0 done, 1 a stage failed, 2 bad arguments, 130 / 143 cancelled by SIGINT / SIGTERM.
#include <unistd.h>
#include <CLI/CLI.hpp>

#include <csignal>
#include <cstdio>
#include <iostream>
#include <string>

#include "common/core/logging.h"
#include "server/pipeline/reconstruct.h"

namespace pipeline = hair::pipeline;
using pipeline::ReconstructEvent;
using pipeline::ReconstructEventKind;

namespace {

volatile std::sig_atomic_t g_signal = 0;

void OnSignal(int signo) { g_signal = signo; }

enum class Mode { kJson, kBars, kLines };

void PrintLine(const ReconstructEvent& e) { std::cout << pipeline::ReconstructEventLine(e) << std::endl; }

// The terminal view: one line per stage, redrawn in place while it runs.
class Bars {
 public:
  void Stage(const ReconstructEvent& e) {
    const std::string head = "[" + std::to_string(e.index) + "/" + std::to_string(e.count) + "] " + Pad(e.stage, 9);
    char t[32];
    std::snprintf(t, sizeof t, "%.1f s", e.time_s);
    if (e.state == "running") {
      current_ = head;
      Draw(0, "");
    } else if (e.state == "reused") {
      std::cout << "\r\x1b[2K" << head << "reused from the cache (checked in " << t << ")" << std::endl;
    } else {
      std::cout << "\r\x1b[2K" << head << "done in " << t << std::endl;
    }
  }
  void Progress(const ReconstructEvent& e) { Draw(e.fraction, e.step); }
  void Break() {
    if (!current_.empty()) std::cout << std::endl;
    current_.clear();
  }

 private:
  static std::string Pad(const std::string& s, size_t n) { return s.size() >= n ? s + " " : s + std::string(n - s.size(), ' '); }
  void Draw(double fraction, const std::string& step) {
    constexpr int kWidth = 30;
    const int filled = int(fraction * kWidth + 0.5);
    std::cout << "\r\x1b[2K" << current_ << "[" << std::string(size_t(filled), '#') << std::string(size_t(kWidth - filled), ' ') << "] "
              << int(fraction * 100 + 0.5) << "%  " << step.substr(0, 60) << std::flush;
  }
  std::string current_;
};

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"hair-reconstruct: a hair session to strands, exports, a Blender render and a report, every stage cached"};
  pipeline::ReconstructOptions o;
  bool json = false, no_render = false;
  std::string segmentation = "default", log_level = "warn";
  app.add_option("session", o.session, "the hair session folder")->required();
  app.add_option("--calibration", o.calibration, "the rig calibration YAML (hair-calibrate's rig)")->required();
  app.add_option("--out", o.out_dir, "the reconstruction folder to write (every output, flat)")->required();
  app.add_option("--annotations", o.annotations, "the operator's strand annotation file (v1): manual 2D strands instead of automatic");
  app.add_option("--quality", o.quality, "preview (a few children, a small render) or full (350 children per guide)")
      ->check(CLI::IsMember({"preview", "full"}));
  app.add_flag("--simulate", o.simulate, "hair dynamics, gravity and a head turn, rendered as a short animation");
  app.add_flag("--json", json, "print the progress protocol: one JSON object per line");
  app.add_option("--truth", o.truth_dir, "the simulator's truth/<session> folder: adds the accuracy stage");
  app.add_flag("--force", o.force, "rerun every stage, whatever the cache holds");
  app.add_flag("--allow-missing-stations", o.allow_missing_stations, "leave out a station the session or the rig lacks instead of failing");
  app.add_option("--segmentation", segmentation, "2D hair segmentation: default (rig-seeded GrabCut) or thesis (§4.1)")
      ->check(CLI::IsMember({"default", "thesis"}));
  app.add_option("--render-width", o.render_width_px, "width of each station's render, px (default: the quality's)")->check(CLI::Range(16, 8192));
  app.add_option("--samples", o.samples, "Cycles samples per pixel (default: the quality's)")->check(CLI::Range(1, 4096));
  app.add_option("--blender", o.blender_executable, "the Blender binary");
  app.add_flag("--no-render", no_render, "skip the Blender stage (no Blender here, or a fast run); the report says there is no render");
  app.add_option("--threads", o.fusion.threads, "threads for stations and views")->check(CLI::Range(1, 16));
  app.add_option("--log-level", log_level, "trace, debug, info, warn, error");
  auto bad_arguments = [&](const std::string& message) {
    if (json) {
      ReconstructEvent e;
      e.kind = ReconstructEventKind::kError;
      e.stage = pipeline::kValidateStage;
      e.message = message;
      PrintLine(e);
    } else {
      std::cerr << "hair-reconstruct: " << message << "\n";
    }
    return 2;
  };
  try {
    app.parse(argc, argv);
  } catch (const CLI::CallForHelp& e) {
    return app.exit(e);
  } catch (const CLI::ParseError& e) {
    for (int i = 1; i < argc; ++i)
      if (std::string(argv[i]) == "--json") json = true;
    if (json) return bad_arguments(std::string("bad arguments: ") + e.what() + "; expected " + app.get_name() + " --help's form");
    app.exit(e);
    return 2;
  }
  hair::SetUpLogging("hair-reconstruct", log_level);
  o.render = !no_render;
  o.strands.threads = o.fusion.threads;
  auto method = pipeline::ParseSegmentationMethod(segmentation);
  if (!method.ok()) return bad_arguments(method.status().message());
  o.strands.segmentation = *method;
  if (auto v = o.Validate(); !v.ok()) return bad_arguments("stage validate: " + v.message());

  struct sigaction sa {};
  sa.sa_handler = OnSignal;
  sigemptyset(&sa.sa_mask);
  sigaction(SIGINT, &sa, nullptr);
  sigaction(SIGTERM, &sa, nullptr);

  const Mode mode = json ? Mode::kJson : (isatty(STDOUT_FILENO) ? Mode::kBars : Mode::kLines);
  Bars bars;
  pipeline::ReconstructObserver observer;
  observer.on_stage = [&](const ReconstructEvent& e) {
    if (mode == Mode::kJson) {
      PrintLine(e);
    } else if (mode == Mode::kBars) {
      bars.Stage(e);
    } else {
      std::cout << "stage " << e.index << "/" << e.count << " " << e.stage << ": " << e.state;
      if (e.state != "running") std::cout << " in " << e.time_s << " s";
      std::cout << std::endl;
    }
  };
  observer.on_progress = [&](const ReconstructEvent& e) {
    if (mode == Mode::kJson) {
      PrintLine(e);
    } else if (mode == Mode::kBars) {
      bars.Progress(e);
    } else {
      std::cout << "  " << e.stage << " " << int(e.fraction * 100 + 0.5) << "%: " << e.step << std::endl;
    }
    return g_signal == 0;
  };

  auto r = pipeline::Reconstruct(o, observer);
  if (mode == Mode::kBars && !r.ok()) bars.Break();
  if (!r.ok()) {
    const std::string stage = pipeline::ErrorStage(r.status());
    ReconstructEvent e;
    e.stage = stage;
    if (r.status().code() == hair::StatusCode::kCancelled) {
      e.kind = ReconstructEventKind::kCancelled;
      if (mode == Mode::kJson)
        PrintLine(e);
      else
        std::cerr << "hair-reconstruct: stage " << stage << ": cancelled by " << (g_signal == SIGTERM ? "SIGTERM" : "SIGINT") << "\n";
      return g_signal == SIGTERM ? 143 : 130;
    }
    e.kind = ReconstructEventKind::kError;
    e.message = "hair-reconstruct: " + r.status().message();
    if (mode == Mode::kJson)
      PrintLine(e);
    else
      std::cerr << e.message << "\n";
    return 1;
  }
  const auto& s = r->summary;
  if (mode == Mode::kJson) {
    ReconstructEvent e;
    e.kind = ReconstructEventKind::kDone;
    e.out = std::filesystem::absolute(r->out_dir).lexically_normal().string();
    e.summary = std::filesystem::absolute(r->summary_path).lexically_normal().string();
    e.reused = s.reused;
    e.time_s = s.time_s;
    PrintLine(e);
  } else {
    std::string reused;
    for (const auto& n : s.reused) reused += (reused.empty() ? "" : ", ") + n;
    char t[32];
    std::snprintf(t, sizeof t, "%.1f s", s.time_s);
    // What each stage found, in a person's words (its summary's message), reused ones included.
    for (const auto& st : s.stages)
      std::cout << "  " << st.name << (st.reused ? " (reused)" : "") << ": " << st.message << "\n";
    std::cout << "done in " << t << (reused.empty() ? "" : "; reused " + reused) << "\n"
              << "wrote " << r->out_dir.string() << " (summary " << r->summary_path.string() << ")\n";
  }
  return 0;
}
