#include "common/io/strand_visibility.h"

#include <nlohmann/json.hpp>

#include "common/io/file_util.h"

namespace hair {

using nlohmann::json;

Result<StrandVisibility> ParseStrandVisibility(const std::string& json_text, const std::string& where) {
  const json j = json::parse(json_text, nullptr, /*allow_exceptions=*/false);
  if (j.is_discarded() || !j.is_object()) return DataLoss(where + ": not a JSON object, expected {\"station-N\": {\"strands\": [...]}}");
  StrandVisibility out;
  for (const auto& [key, value] : j.items()) {
    if (key.rfind("station-", 0) != 0) continue;
    const std::string sw = where + ": " + key;
    int station = 0;
    try {
      size_t used = 0;
      station = std::stoi(key.substr(8), &used);
      if (used != key.size() - 8) station = 0;
    } catch (const std::exception&) {
      station = 0;
    }
    if (station < 1) return DataLoss(sw + ": expected a key 'station-N' with N >= 1");
    if (!value.is_object() || !value.contains("strands") || !value["strands"].is_array())
      return DataLoss(sw + ": expected an object with a 'strands' array");
    std::vector<std::vector<uint8_t>>& strands = out[station];
    for (size_t i = 0; i < value["strands"].size(); ++i) {
      const json& s = value["strands"][i];
      if (!s.is_string()) return DataLoss(sw + ", strand " + std::to_string(i) + ": is a " + s.type_name() + ", expected a string of '0' and '1'");
      const std::string& bits = s.get_ref<const std::string&>();
      std::vector<uint8_t> v(bits.size());
      for (size_t k = 0; k < bits.size(); ++k) {
        if (bits[k] != '0' && bits[k] != '1')
          return DataLoss(sw + ", strand " + std::to_string(i) + ", point " + std::to_string(k) + ": '" + bits[k] + "', expected '0' or '1'");
        v[k] = bits[k] == '1';
      }
      strands.push_back(std::move(v));
    }
  }
  if (out.empty()) return DataLoss(where + ": no 'station-N' entry");
  return out;
}

Result<StrandVisibility> ReadStrandVisibility(const std::filesystem::path& path) {
  HAIR_ASSIGN_OR_RETURN(std::string text, ReadFileText(path));
  return ParseStrandVisibility(text, path.string());
}

}  // namespace hair
