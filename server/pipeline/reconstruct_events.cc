#include "server/pipeline/reconstruct_events.h"

#include <nlohmann/json.hpp>

namespace hair::pipeline {
using nlohmann::json;

namespace {

const char* KindName(ReconstructEventKind k) {
  switch (k) {
    case ReconstructEventKind::kStage: return "stage";
    case ReconstructEventKind::kProgress: return "progress";
    case ReconstructEventKind::kDone: return "done";
    case ReconstructEventKind::kError: return "error";
    case ReconstructEventKind::kCancelled: return "cancelled";
  }
  return "stage";
}

}  // namespace

std::string ReconstructEventLine(const ReconstructEvent& e) {
  // nlohmann's ordered_json keeps the fields in the documented order, for a person reading the log.
  nlohmann::ordered_json j;
  j["event"] = KindName(e.kind);
  switch (e.kind) {
    case ReconstructEventKind::kStage:
      j["stage"] = e.stage;
      j["index"] = e.index;
      j["count"] = e.count;
      j["state"] = e.state;
      if (e.state != "running") j["time_s"] = e.time_s;
      break;
    case ReconstructEventKind::kProgress:
      j["stage"] = e.stage;
      j["fraction"] = e.fraction;
      j["overall"] = e.overall;
      j["step"] = e.step;
      break;
    case ReconstructEventKind::kDone:
      j["out"] = e.out;
      j["summary"] = e.summary;
      j["reused"] = e.reused;
      j["time_s"] = e.time_s;
      break;
    case ReconstructEventKind::kError:
      j["stage"] = e.stage;
      j["message"] = e.message;
      break;
    case ReconstructEventKind::kCancelled: j["stage"] = e.stage; break;
  }
  // Replace invalid UTF-8 (a file name from the disk) rather than throw.
  return j.dump(-1, ' ', false, json::error_handler_t::replace);
}

Result<ReconstructEvent> ParseReconstructEventLine(const std::string& line) {
  const json j = json::parse(line, nullptr, false);
  auto bad = [&](const std::string& why) {
    return InvalidArgument("progress line '" + line.substr(0, 200) + "': " + why +
                           "; expected one JSON object with \"event\" stage, progress, done, error or cancelled");
  };
  if (j.is_discarded() || !j.is_object()) return bad("not a JSON object");
  if (!j.contains("event") || !j["event"].is_string()) return bad("no \"event\"");
  const std::string kind = j["event"];
  ReconstructEvent e;
  try {
    e.stage = j.value("stage", "");
    if (kind == "stage") {
      e.kind = ReconstructEventKind::kStage;
      e.index = j.at("index").get<int>();
      e.count = j.at("count").get<int>();
      e.state = j.at("state").get<std::string>();
      e.time_s = j.value("time_s", 0.0);
      if (e.state != "running" && e.state != "reused" && e.state != "done") return bad("state '" + e.state + "'");
    } else if (kind == "progress") {
      e.kind = ReconstructEventKind::kProgress;
      e.fraction = j.at("fraction").get<double>();
      e.overall = j.at("overall").get<double>();
      e.step = j.value("step", "");
    } else if (kind == "done") {
      e.kind = ReconstructEventKind::kDone;
      e.out = j.at("out").get<std::string>();
      e.summary = j.at("summary").get<std::string>();
      e.reused = j.at("reused").get<std::vector<std::string>>();
      e.time_s = j.value("time_s", 0.0);
    } else if (kind == "error") {
      e.kind = ReconstructEventKind::kError;
      e.message = j.at("message").get<std::string>();
    } else if (kind == "cancelled") {
      e.kind = ReconstructEventKind::kCancelled;
    } else {
      return bad("event '" + kind + "'");
    }
  } catch (const json::exception& ex) {
    return bad(ex.what());
  }
  if (e.kind != ReconstructEventKind::kDone && e.stage.empty()) return bad("no \"stage\"");
  return e;
}

}  // namespace hair::pipeline
