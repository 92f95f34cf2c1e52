#include "common/io/strand_annotations.h"

#include <cmath>
#include <limits>
#include <nlohmann/json.hpp>
#include <set>

#include "common/io/file_util.h"

namespace hair {

using nlohmann::json;

namespace {

std::string ViewWhere(int view_index, int station) { return "view " + std::to_string(view_index) + " (station " + std::to_string(station) + ")"; }

std::string StrandWhere(const std::string& view, int strand_index, int id) {
  return view + ", strand " + std::to_string(strand_index) + " (id " + std::to_string(id) + ")";
}

std::string Kind(const json& j) { return j.type_name(); }

bool FitsInt(const json& j) {
  if (j.is_number_unsigned()) return j.get<uint64_t>() <= uint64_t(std::numeric_limits<int>::max());
  const int64_t v = j.get<int64_t>();
  return v >= std::numeric_limits<int>::min() && v <= std::numeric_limits<int>::max();
}

Result<int> IntField(const json& obj, const char* key, const std::string& where) {
  auto it = obj.find(key);
  if (it == obj.end()) return DataLoss(where + ": '" + key + "' is missing, expected an integer");
  if (!it->is_number_integer()) return DataLoss(where + ": '" + key + "' is a " + Kind(*it) + ", expected an integer");
  if (!FitsInt(*it)) return DataLoss(where + ": '" + key + "' is " + it->dump() + ", expected an integer of 32 bits");
  return it->get<int>();
}

Result<std::string> StringField(const json& obj, const char* key, const std::string& where) {
  auto it = obj.find(key);
  if (it == obj.end()) return DataLoss(where + ": '" + key + "' is missing, expected a string");
  if (!it->is_string()) return DataLoss(where + ": '" + key + "' is a " + Kind(*it) + ", expected a string");
  return it->get<std::string>();
}

Status CheckView(const AnnotationView& v, int view_index) {
  const std::string where = ViewWhere(view_index, v.station);
  if (v.station < 1) return DataLoss(where + ": station must be >= 1");
  if (v.width <= 0 || v.height <= 0)
    return DataLoss(where + ": image size " + std::to_string(v.width) + " x " + std::to_string(v.height) + ", expected positive width and height");
  if (v.crop_box) {
    const auto& b = *v.crop_box;
    if (b[2] <= 0 || b[3] <= 0 || b[0] < 0 || b[1] < 0 || int64_t(b[0]) + b[2] > v.width || int64_t(b[1]) + b[3] > v.height)
      return DataLoss(where + ": crop_box [" + std::to_string(b[0]) + ", " + std::to_string(b[1]) + ", " + std::to_string(b[2]) + ", " +
                      std::to_string(b[3]) + "] is not inside the " + std::to_string(v.width) + " x " + std::to_string(v.height) +
                      " image, expected x, y >= 0, w, h > 0, x + w <= width, y + h <= height");
  }
  std::set<int> ids;
  for (size_t s = 0; s < v.strands.size(); ++s) {
    const AnnotatedStrand& st = v.strands[s];
    const std::string swhere = StrandWhere(where, static_cast<int>(s), st.id);
    if (!ids.insert(st.id).second) return DataLoss(swhere + ": id " + std::to_string(st.id) + " is used twice in this view, expected unique ids");
    if (st.points_px.size() < 2)
      return DataLoss(swhere + ": has " + std::to_string(st.points_px.size()) + " point(s), expected at least 2 (root to tip)");
    for (size_t p = 0; p < st.points_px.size(); ++p) {
      const double x = st.points_px[p][0], y = st.points_px[p][1];
      if (!std::isfinite(x) || !std::isfinite(y)) return DataLoss(swhere + ", point " + std::to_string(p) + ": not a finite number");
      if (x < -0.5 || y < -0.5 || x > v.width - 0.5 || y > v.height - 0.5) {
        char buf[64];
        std::snprintf(buf, sizeof buf, "(%.2f, %.2f)", x, y);
        return DataLoss(swhere + ", point " + std::to_string(p) + ": " + buf + " is outside the " + std::to_string(v.width) + " x " +
                        std::to_string(v.height) + " image, expected -0.5 <= x <= width - 0.5 and -0.5 <= y <= height - 0.5");
      }
    }
  }
  return Status::Ok();
}

Result<AnnotationView> ParseView(const json& jv, int view_index) {
  std::string where = "view " + std::to_string(view_index);
  if (!jv.is_object()) return DataLoss(where + ": is a " + Kind(jv) + ", expected an object");
  AnnotationView v;
  HAIR_ASSIGN_OR_RETURN(v.station, IntField(jv, "station", where));
  where = ViewWhere(view_index, v.station);
  HAIR_ASSIGN_OR_RETURN(v.image, StringField(jv, "image", where));
  HAIR_ASSIGN_OR_RETURN(v.width, IntField(jv, "width", where));
  HAIR_ASSIGN_OR_RETURN(v.height, IntField(jv, "height", where));
  if (auto it = jv.find("crop_box"); it != jv.end() && !it->is_null()) {
    if (!it->is_array() || it->size() != 4) return DataLoss(where + ": crop_box is not 4 integers, expected [x, y, w, h]");
    std::array<int, 4> b{};
    for (int i = 0; i < 4; ++i) {
      if (!(*it)[i].is_number_integer() || !FitsInt((*it)[i]))
        return DataLoss(where + ": crop_box[" + std::to_string(i) + "] is " + (*it)[i].dump() + ", expected an integer of 32 bits");
      b[i] = (*it)[i].get<int>();
    }
    v.crop_box = b;
  }
  auto js = jv.find("strands");
  if (js == jv.end() || !js->is_array()) return DataLoss(where + ": 'strands' is missing or not an array, expected a list of strands");
  for (size_t s = 0; s < js->size(); ++s) {
    const json& jst = (*js)[s];
    std::string swhere = where + ", strand " + std::to_string(s);
    if (!jst.is_object()) return DataLoss(swhere + ": is a " + Kind(jst) + ", expected an object with 'id' and 'points'");
    AnnotatedStrand st;
    HAIR_ASSIGN_OR_RETURN(st.id, IntField(jst, "id", swhere));
    swhere = StrandWhere(where, static_cast<int>(s), st.id);
    auto jp = jst.find("points");
    if (jp == jst.end() || !jp->is_array()) return DataLoss(swhere + ": 'points' is missing or not an array, expected [[x, y], ...]");
    for (size_t p = 0; p < jp->size(); ++p) {
      const json& pt = (*jp)[p];
      const std::string pwhere = swhere + ", point " + std::to_string(p);
      if (!pt.is_array() || pt.size() != 2) return DataLoss(pwhere + ": is not a pair, expected [x, y] in pixels");
      if (!pt[0].is_number() || !pt[1].is_number())
        return DataLoss(pwhere + ": holds a " + Kind(pt[0].is_number() ? pt[1] : pt[0]) + ", expected numbers [x, y] in pixels");
      st.points_px.push_back({pt[0].get<double>(), pt[1].get<double>()});
    }
    v.strands.push_back(std::move(st));
  }
  return v;
}

}  // namespace

const AnnotationView* StrandAnnotations::View(int station) const {
  for (const auto& v : views)
    if (v.station == station) return &v;
  return nullptr;
}

Status ValidateStrandAnnotations(const StrandAnnotations& a) {
  if (a.version != kStrandAnnotationsVersion)
    return DataLoss("strand annotations: version " + std::to_string(a.version) + ", expected " + std::to_string(kStrandAnnotationsVersion));
  std::set<int> stations;
  for (size_t i = 0; i < a.views.size(); ++i) {
    if (!stations.insert(a.views[i].station).second)
      return DataLoss(ViewWhere(static_cast<int>(i), a.views[i].station) + ": station " + std::to_string(a.views[i].station) +
                      " has a second view, expected one view per station");
    HAIR_RETURN_IF_ERROR(CheckView(a.views[i], static_cast<int>(i)));
  }
  return Status::Ok();
}

Result<StrandAnnotations> ParseStrandAnnotations(const std::string& json_text) {
  json j = json::parse(json_text, nullptr, /*allow_exceptions=*/false);
  if (j.is_discarded()) return DataLoss("strand annotations: not valid JSON");
  if (!j.is_object()) return DataLoss("strand annotations: the top level is a " + Kind(j) + ", expected an object");
  const std::string top = "strand annotations";
  HAIR_ASSIGN_OR_RETURN(std::string format, StringField(j, "format", top));
  if (format != kStrandAnnotationsFormat) return DataLoss(top + ": format '" + format + "', expected '" + kStrandAnnotationsFormat + "'");
  StrandAnnotations a;
  HAIR_ASSIGN_OR_RETURN(a.version, IntField(j, "version", top));
  if (a.version != kStrandAnnotationsVersion)
    return DataLoss(top + ": version " + std::to_string(a.version) + ", this reader knows version " + std::to_string(kStrandAnnotationsVersion));
  if (auto it = j.find("session"); it != j.end()) {
    if (!it->is_string()) return DataLoss(top + ": 'session' is a " + Kind(*it) + ", expected a string");
    a.session = it->get<std::string>();
  }
  HAIR_ASSIGN_OR_RETURN(std::string space, StringField(j, "image_space", top));
  if (space != "dslr") return DataLoss(top + ": image_space '" + space + "', expected 'dslr'");
  auto jv = j.find("views");
  if (jv == j.end() || !jv->is_array()) return DataLoss(top + ": 'views' is missing or not an array, expected a list of views");
  for (size_t i = 0; i < jv->size(); ++i) {
    HAIR_ASSIGN_OR_RETURN(AnnotationView v, ParseView((*jv)[i], static_cast<int>(i)));
    a.views.push_back(std::move(v));
  }
  HAIR_RETURN_IF_ERROR(ValidateStrandAnnotations(a));
  return a;
}

std::string StrandAnnotationsToJson(const StrandAnnotations& a) {
  json j{{"format", kStrandAnnotationsFormat}, {"version", a.version}, {"session", a.session}, {"image_space", "dslr"}, {"views", json::array()}};
  for (const auto& v : a.views) {
    json jv{{"station", v.station}, {"image", v.image}, {"width", v.width}, {"height", v.height}};
    if (v.crop_box) jv["crop_box"] = *v.crop_box;
    jv["strands"] = json::array();
    for (const auto& s : v.strands) {
      json pts = json::array();
      for (const auto& p : s.points_px) pts.push_back({p[0], p[1]});
      jv["strands"].push_back({{"id", s.id}, {"points", std::move(pts)}});
    }
    j["views"].push_back(std::move(jv));
  }
  return j.dump();
}

Result<StrandAnnotations> ReadStrandAnnotations(const std::filesystem::path& path) {
  HAIR_ASSIGN_OR_RETURN(std::string text, ReadFileText(path));
  auto a = ParseStrandAnnotations(text);
  if (!a.ok()) return a.status().WithContext(path.string());
  return a;
}

Status WriteStrandAnnotations(const std::filesystem::path& path, const StrandAnnotations& a) {
  HAIR_RETURN_IF_ERROR(ValidateStrandAnnotations(a).WithContext(path.string()));
  return WriteFileAtomic(path, StrandAnnotationsToJson(a));
}

}  // namespace hair
