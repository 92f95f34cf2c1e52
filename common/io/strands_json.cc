#include "common/io/strands_json.h"

#include <nlohmann/json.hpp>

#include "common/io/file_util.h"

namespace hair {

using nlohmann::json;

const std::vector<StrandRecord>* StrandSet::Stage(const std::string& name) const {
  for (const auto& [n, s] : stages)
    if (n == name) return &s;
  return nullptr;
}

Status WriteStrandsJson(const std::filesystem::path& path, const StrandSet& set) {
  json j{{"format", "hair-rig strands"}, {"format_version", 1}, {"units", "m"}, {"stages", json::array()}};
  for (const auto& [name, recs] : set.stages) {
    json js{{"name", name}, {"strands", json::array()}};
    for (const auto& r : recs) {
      json pts = json::array();
      for (const auto& p : r.strand.points) pts.push_back({p[0], p[1], p[2]});
      json rec{{"id", r.id}, {"view", r.view}, {"provenance", r.provenance}, {"points", pts}};
      if (r.extrapolated_root_m > 0) rec["extrapolated_root_m"] = r.extrapolated_root_m;
      js["strands"].push_back(std::move(rec));
    }
    j["stages"].push_back(js);
  }
  return WriteFileAtomic(path, j.dump());
}

Result<StrandSet> ReadStrandsJson(const std::filesystem::path& path) {
  HAIR_ASSIGN_OR_RETURN(std::string text, ReadFileText(path));
  StrandSet set;
  try {
    json j = json::parse(text);
    if (j.value("format", "") != "hair-rig strands") return DataLoss(path.string() + ": 'format' is not 'hair-rig strands'");
    if (j.value("units", "") != "m") return DataLoss(path.string() + ": units must be 'm'");
    for (const auto& js : j.at("stages")) {
      std::vector<StrandRecord> recs;
      for (const auto& r : js.at("strands")) {
        StrandRecord rec;
        rec.id = r.value("id", 0);
        rec.view = r.value("view", 0);
        rec.provenance = r.value("provenance", "");
        rec.extrapolated_root_m = r.value("extrapolated_root_m", 0.0);
        if (!(rec.extrapolated_root_m >= 0))
          return DataLoss(path.string() + ": stage '" + js.value("name", "") + "' strand " + std::to_string(rec.id) +
                          ": extrapolated_root_m must be >= 0");
        for (const auto& p : r.at("points")) rec.strand.points.push_back({p.at(0).get<float>(), p.at(1).get<float>(), p.at(2).get<float>()});
        recs.push_back(std::move(rec));
      }
      set.stages.emplace_back(js.at("name").get<std::string>(), std::move(recs));
    }
  } catch (const json::exception& e) {
    return DataLoss(path.string() + ": malformed strands.json: " + e.what());
  }
  return set;
}

}  // namespace hair
