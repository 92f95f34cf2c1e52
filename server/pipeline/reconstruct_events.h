// hair-reconstruct's progress protocol (issue 14): one JSON object per line, as `--json` prints
// it and hair-server's job runner reads it. Four kinds of line:
//   {"event":"stage","stage":"fuse","index":1,"count":6,"state":"running"|"reused"|"done","time_s":1.2}
//   {"event":"progress","stage":"strands","fraction":0.5,"overall":0.42,"step":"view 2 of 4"}
// and last, exactly one of
//   {"event":"done","out":DIR,"summary":DIR/summary.json,"reused":["fuse"],"time_s":3.4}
//   {"event":"error","stage":"strands","message":"..."}
//   {"event":"cancelled","stage":"render"}
#pragma once

#include <string>
#include <vector>

#include "common/core/status.h"

namespace hair::pipeline {

enum class ReconstructEventKind { kStage, kProgress, kDone, kError, kCancelled };

// One line of the protocol. Which fields a kind carries is in the header comment; the others
// keep their defaults.
struct ReconstructEvent {
  ReconstructEventKind kind = ReconstructEventKind::kStage;
  std::string stage;                // stage, progress, error, cancelled
  int index = 0, count = 0;         // stage: 1-based position among the stages this run has, and how many
  std::string state;                // stage: "running", "reused" or "done"
  double time_s = 0;                // stage (done, reused): the stage's time this run; done: the whole run's
  double fraction = 0;              // progress: how far the stage is, 0..1
  double overall = 0;               // progress: how far the whole run is, 0..1
  std::string step;                 // progress: what the stage is doing, for a person
  std::string out, summary;         // done: the reconstruction folder and its summary.json
  std::vector<std::string> reused;  // done: the stages reused from the cache, in order
  std::string message;              // error
};

// The event as one line of JSON, without the newline.
std::string ReconstructEventLine(const ReconstructEvent& e);

// Reads one line back; a line that is not one of the four kinds is an InvalidArgument that quotes it.
Result<ReconstructEvent> ParseReconstructEventLine(const std::string& line);

}  // namespace hair::pipeline
