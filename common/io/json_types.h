// JSON forms of the core types (nlohmann-json), shared by the io readers and writers.
#pragma once

#include <nlohmann/json.hpp>
#include <string>

#include "common/core/rigid_transform.h"
#include "common/core/status.h"
#include "common/core/types.h"

namespace hair {

inline nlohmann::json IntrinsicsToJson(const Intrinsics& k) {
  return {{"width", k.width}, {"height", k.height}, {"fx", k.fx}, {"fy", k.fy}, {"cx", k.cx}, {"cy", k.cy}, {"distortion", k.distortion}};
}

inline Result<Intrinsics> IntrinsicsFromJson(const nlohmann::json& j, const std::string& where) {
  Intrinsics k;
  try {
    k.width = j.at("width").get<int>();
    k.height = j.at("height").get<int>();
    k.fx = j.at("fx").get<double>();
    k.fy = j.at("fy").get<double>();
    k.cx = j.at("cx").get<double>();
    k.cy = j.at("cy").get<double>();
    auto d = j.at("distortion").get<std::vector<double>>();
    if (d.size() != 5) return DataLoss(where + ": distortion has " + std::to_string(d.size()) + " values, expected 5 (k1 k2 p1 p2 k3)");
    for (int i = 0; i < 5; ++i) k.distortion[i] = d[i];
  } catch (const nlohmann::json::exception& e) {
    return DataLoss(where + ": malformed intrinsics: " + e.what());
  }
  if (k.width <= 0 || k.height <= 0 || k.fx <= 0 || k.fy <= 0) return DataLoss(where + ": intrinsics need positive width, height, fx and fy");
  return k;
}

}  // namespace hair
