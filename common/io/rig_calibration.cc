#include "common/io/rig_calibration.h"

#include <opencv2/core.hpp>
#include <opencv2/core/eigen.hpp>
#include <algorithm>
#include <cctype>
#include <cstdlib>
#include <cstring>
#include <sstream>

#include "common/io/file_util.h"

namespace hair {
namespace {

void WriteIntrinsics(cv::FileStorage& fs, const std::string& name, const Intrinsics& k) {
  fs << name << "{";
  fs << "width" << k.width << "height" << k.height;
  cv::Mat K = (cv::Mat_<double>(3, 3) << k.fx, 0, k.cx, 0, k.fy, k.cy, 0, 0, 1);
  cv::Mat d = (cv::Mat_<double>(1, 5) << k.distortion[0], k.distortion[1], k.distortion[2], k.distortion[3], k.distortion[4]);
  fs << "camera_matrix" << K << "distortion" << d;
  fs << "}";
}

void WriteTransform(cv::FileStorage& fs, const std::string& name, const RigidTransform& t) {
  cv::Mat m;
  Eigen::Matrix4d e = t.Matrix();
  cv::eigen2cv(e, m);
  fs << name << m;
}

// OpenCV allocates the rows x cols a matrix node declares before it reads the data, so the
// declared size is checked first: a file claiming billions of elements is refused, not allocated.
// rows x cols or its transpose.
Status ReadMatrix(const cv::FileNode& n, const std::string& where, int rows, int cols, cv::Mat* m) {
  if (n.empty()) return DataLoss(where + " is missing");
  if (!n.isMap() || !n["rows"].isInt() || !n["cols"].isInt()) return DataLoss(where + " is not an OpenCV matrix (rows, cols, dt, data)");
  const int r = int(n["rows"]), c = int(n["cols"]);
  if (!(r == rows && c == cols) && !(r == cols && c == rows))
    return DataLoss(where + " is a " + std::to_string(r) + "x" + std::to_string(c) + " matrix, expected " + std::to_string(rows) + "x" +
                    std::to_string(cols));
  n >> *m;
  if (m->rows != r || m->cols != c || m->channels() != 1)
    return DataLoss(where + ": its data is not " + std::to_string(r) + "x" + std::to_string(c) + " single numbers");
  return Status::Ok();
}

// A number as OpenCV's writer writes one ("3", "-2.0000000000000001e-01", "525.", ".Inf", ".Nan").
bool WriterNumber(const std::string& t) {
  if (t == ".Inf" || t == "-.Inf" || t == ".Nan") return true;
  char* end = nullptr;
  std::strtod(t.c_str(), &end);
  return !t.empty() && end == t.c_str() + t.size();
}

// A string as OpenCV's writer writes one: bare when it holds only letters, digits, '_', ' ', '-',
// '(', ')', '/', '+' and ';' and does not start with a digit, '+', '-', '.' or ' ' (a session's
// absolute path is bare); quoted otherwise, each '"' and '\' inside escaped. Of OpenCV 4.6's
// escapes only those that read back as they were written are taken: \\ \" \' \n \r \t. Its
// reader drops an unknown one ("a\qb" reads "ab"), and after \x or an octal digit it takes the
// characters that follow too, so that a file reads differently after a write (found by the
// rig_yaml fuzz target: "2026-1\2-13T18:37:45Z").
bool WriterString(const std::string& t) {
  auto alnum = [](char c) { return std::isalnum(static_cast<unsigned char>(c)) != 0; };
  if (t.size() >= 2 && t.front() == '"' && t.back() == '"') {
    for (size_t i = 1; i + 1 < t.size(); ++i) {
      const char c = t[i];
      if (!std::isprint(static_cast<unsigned char>(c))) return false;
      if (c == '\\') {
        if (++i + 1 >= t.size()) return false;  // an escape needs its character, before the closing quote
        if (t[i] == '\0' || std::strchr("\\\"'nrt", t[i]) == nullptr) return false;
      } else if (c == '"') {
        return false;
      }
    }
    return true;
  }
  if (t.empty() || !(std::isalpha(static_cast<unsigned char>(t[0])) || std::strchr("_()/;", t[0]) != nullptr)) return false;
  return std::all_of(t.begin(), t.end(), [&](char c) { return alnum(c) || std::strchr("_ -()/+;", c) != nullptr; });
}

// A row of numbers or quoted strings continuing a flow sequence ("0., 5.0000000000000003e-02 ]"),
// or one whole, opened ("[ 525., 0.,") or empty ("[]").
bool WriterRow(std::string t) {
  if (!t.empty() && t.back() == ']') t.pop_back();
  if (!t.empty() && t.front() == '[') t.erase(0, 1);
  std::istringstream row(t);
  for (std::string token; std::getline(row, token, ',');) {
    const size_t a = token.find_first_not_of(' '), b = token.find_last_not_of(' ');
    if (a == std::string::npos) continue;
    token = token.substr(a, b - a + 1);
    const bool quoted = token.size() >= 2 && token.front() == '"' && WriterString(token);
    if (!WriterNumber(token) && !quoted) return false;
  }
  return true;
}

// What the writer writes after "key: " or "- ": a number, a string, a matrix's tag, or a flow
// sequence or map (empty, or a sequence's first row).
bool WriterValue(const std::string& v) {
  return v.empty() || v == "{}" || v == "!!opencv-matrix" || WriterNumber(v) || WriterString(v) || (v.front() == '[' && WriterRow(v));
}

// What a line (without its indentation) below the "---" is, outside a flow sequence: one the
// writer writes (a key with or without its value, a sequence item "-" or "- value", "{}"), and
// whether its value opens a flow sequence that the next lines continue ("data: [ 1., 0.,").
enum class YamlLine { kNotWritten, kWritten, kOpensFlow };

YamlLine WriterLine(std::string t) {
  while (!t.empty() && (t.back() == ' ' || t.back() == '\r')) t.pop_back();
  if (t.empty() || t == "-" || t == "{}" || t == "[]") return YamlLine::kWritten;
  std::string value;
  auto key_char = [](char c) { return std::isalnum(static_cast<unsigned char>(c)) || c == '_' || c == '-' || c == ' '; };
  const size_t colon = t.find(':');
  if (t.rfind("- ", 0) == 0) {
    const size_t v = t.find_first_not_of(' ', 2);
    if (v != std::string::npos) value = t.substr(v);
  } else if (colon != std::string::npos && colon > 0 && (std::isalpha(static_cast<unsigned char>(t[0])) || t[0] == '_') &&
             std::all_of(t.begin(), t.begin() + std::ptrdiff_t(colon), key_char) && (colon + 1 == t.size() || t[colon + 1] == ' ')) {
    if (colon + 1 < t.size()) value = t.substr(colon + 2);
  } else {
    return YamlLine::kNotWritten;
  }
  if (!WriterValue(value)) return YamlLine::kNotWritten;
  return !value.empty() && value.front() == '[' && value.back() != ']' ? YamlLine::kOpensFlow : YamlLine::kWritten;
}

// The form WriteRigCalibration writes: "%YAML:1.0", "---", then one document whose every line is
// one the writer writes, in the block structure it writes:
// - top-level keys at the first column;
// - below a key or a "-" with no value (or a matrix's tag), a block indented deeper than it;
// - back out only to the indentation of a block still open;
// - keys and "-" items not mixed in one block, and an empty "[]" or "{}" a block of its own;
// - rows of numbers only inside a '[' sequence a key opened, and every sequence closed.
// OpenCV 4.6's YAML parser never returns on some other input: malformed document markers, bare
// lines after an indented key ("--8-", "s-8-", "- cv003 ]", a lone "]"), and lines that back out
// to an indentation no block has. All were found by the rig_yaml fuzz target. So a file of
// another shape is refused before it is parsed.
Status CheckOneYamlDocument(const std::string& text, const std::string& where) {
  struct Block {
    size_t indent;
    int kind;  // 0 not known yet, 1 keys, 2 "-" items
  };
  std::vector<Block> blocks = {{0, 0}};
  int child_of = 0;   // the line whose key or "-" wants a deeper block next; 0 for none
  int flow_from = 0;  // the line whose value opened the flow sequence still open; 0 for none
  std::istringstream lines(text);
  std::string line;
  auto refuse = [&](int n, const std::string& why) { return DataLoss(where + ": line " + std::to_string(n) + " " + why); };
  for (int n = 1; std::getline(lines, line); ++n) {
    if (!line.empty() && line.back() == '\r') line.pop_back();
    if (n == 1 && line != "%YAML:1.0") return DataLoss(where + ": the first line is not '%YAML:1.0'; not an OpenCV YAML file");
    if (n == 2 && line != "---") return DataLoss(where + ": the second line is not '---', the start of the one YAML document");
    const size_t first = line.find_first_not_of(' ');
    if (n <= 2 || first == std::string::npos) continue;
    std::string t = line.substr(first);
    while (!t.empty() && (t.back() == ' ' || t.back() == '\r')) t.pop_back();
    if (t.empty()) continue;
    if (t.compare(0, 3, "---") == 0 || t.compare(0, 3, "...") == 0 || t[0] == '%') return refuse(n, "starts a new YAML document or directive; expected one document");
    if (flow_from > 0) {
      if (t.empty() || t.front() == '[' || !WriterRow(t))
        return refuse(n, "continues the sequence opened on line " + std::to_string(flow_from) + " but is not a row of numbers: '" + t.substr(0, 40) + "'");
      if (t.back() == ']') flow_from = 0;
      continue;
    }
    const YamlLine shape = WriterLine(t);
    if (shape == YamlLine::kNotWritten)
      return refuse(n, "is not one the rig writer writes (a key, a '-' item, or inside a '[' sequence a row of numbers): '" + t.substr(0, 40) + "'");
    // An empty sequence or map is written as the whole block of its key or "-": "key:\n   []".
    const bool empty = t == "[]" || t == "{}";
    if (empty && child_of == 0) return refuse(n, "is an empty '" + t + "' that is not the value of the key or '-' above it");
    const int kind = empty ? 3 : t[0] == '-' ? 2 : 1;
    if (child_of > 0) {
      if (first <= blocks.back().indent) return refuse(n, "should be indented under line " + std::to_string(child_of) + ", whose value it is");
      blocks.push_back({first, kind});
      child_of = 0;
    } else {
      while (blocks.size() > 1 && first < blocks.back().indent) blocks.pop_back();
      if (first != blocks.back().indent)
        return refuse(n, "is indented by " + std::to_string(first) + ", which is no open block's indentation (" + std::to_string(blocks.back().indent) + ")");
      if (blocks.back().kind == 0) blocks.back().kind = kind;
      if (blocks.back().kind == 3) return refuse(n, "follows an empty '[]' or '{}' in its block");
      if (blocks.back().kind != kind) return refuse(n, "mixes keys and '-' items in one block");
    }
    if (shape == YamlLine::kOpensFlow) flow_from = n;
    if (t == "-" || t.back() == ':' || t.find(": !!opencv-matrix") != std::string::npos) child_of = n;
  }
  if (flow_from > 0) return DataLoss(where + ": the sequence opened on line " + std::to_string(flow_from) + " is not closed");
  if (child_of > 0) return DataLoss(where + ": line " + std::to_string(child_of) + " has no value: the file ends before it");
  return Status::Ok();
}

// A name the YAML writer can write back as a key: a letter or '_' first, then letters, digits,
// '-', '_' and ' ' (OpenCV's rule; its reader is laxer than its writer).
Status CheckKeyName(const std::string& key, const std::string& where) {
  auto alpha = [](char c) { return (c >= 'a' && c <= 'z') || (c >= 'A' && c <= 'Z'); };
  bool ok = !key.empty() && (alpha(key[0]) || key[0] == '_');
  for (char c : key) ok = ok && (alpha(c) || (c >= '0' && c <= '9') || c == '-' || c == '_' || c == ' ');
  if (!ok) return DataLoss(where + ": key '" + key + "' must start with a letter or '_' and hold only letters, digits, '-', '_' and ' '");
  return Status::Ok();
}

Status ReadIntrinsics(const cv::FileNode& n, const std::string& where, Intrinsics* k) {
  if (n.empty()) return DataLoss(where + " is missing");
  cv::Mat K, d;
  HAIR_RETURN_IF_ERROR(ReadMatrix(n["camera_matrix"], where + ".camera_matrix", 3, 3, &K));
  HAIR_RETURN_IF_ERROR(ReadMatrix(n["distortion"], where + ".distortion", 1, 5, &d));
  if (K.rows != 3 || K.cols != 3) return DataLoss(where + ".camera_matrix must be a 3x3 matrix");
  if (d.total() != 5) return DataLoss(where + ".distortion must hold 5 values (k1 k2 p1 p2 k3), has " + std::to_string(d.total()));
  K.convertTo(K, CV_64F);
  d.convertTo(d, CV_64F);
  k->width = int(n["width"]);
  k->height = int(n["height"]);
  k->fx = K.at<double>(0, 0);
  k->fy = K.at<double>(1, 1);
  k->cx = K.at<double>(0, 2);
  k->cy = K.at<double>(1, 2);
  for (int i = 0; i < 5; ++i) k->distortion[i] = d.at<double>(int(i));
  if (k->width <= 0 || k->height <= 0 || k->fx <= 0 || k->fy <= 0) return DataLoss(where + " needs positive width, height, fx and fy");
  return Status::Ok();
}

Status ReadTransform(const cv::FileNode& n, const std::string& where, RigidTransform* t) {
  cv::Mat m;
  HAIR_RETURN_IF_ERROR(ReadMatrix(n, where, 4, 4, &m));
  m.convertTo(m, CV_64F);
  Eigen::Matrix4d e;
  cv::cv2eigen(m, e);
  Eigen::Matrix3d r = e.topLeftCorner<3, 3>();
  if ((r * r.transpose() - Eigen::Matrix3d::Identity()).norm() > 1e-4 || r.determinant() < 0)
    return DataLoss(where + " is not a rigid transform (its rotation part is not orthonormal)");
  *t = RigidTransform::FromMatrix(e);
  return Status::Ok();
}

// The rig's free strings as the writer can write them back: OpenCV's writer takes a string that
// starts with a quote for one it need not quote, and writes it as it is; it writes a control
// character other than a tab, newline or carriage return as a \x escape, which its reader does
// not read back (see WriterString); and it leaves "hair-calibrate " bare, which its reader reads
// without the trailing space (found by the rig_yaml fuzz target).
Status CheckRigStrings(const RigCalibration& rig, const std::string& where) {
  // Starts with a quote or ends with a space: not written back as it is.
  auto misquoted = [](const std::string& v) { return !v.empty() && (v.front() == '"' || v.front() == '\'' || v.back() == ' '); };
  auto control = [](const std::string& v) {
    return std::any_of(v.begin(), v.end(), [](char c) { return std::iscntrl(static_cast<unsigned char>(c)) && c != '\t' && c != '\n' && c != '\r'; });
  };
  for (const auto& [key, value] : {std::pair{"source", &rig.source}, {"created_utc", &rig.created_utc}}) {
    if (misquoted(*value)) return DataLoss(where + ": '" + key + "' starts with a quote or ends with a space: '" + value->substr(0, 40) + "'");
    if (control(*value)) return DataLoss(where + ": '" + key + "' holds a control character other than a tab or line break");
  }
  for (const auto& s : rig.sessions) {
    if (s.empty() || misquoted(s)) return DataLoss(where + ": a session in 'sessions' is empty, starts with a quote or ends with a space: '" + s.substr(0, 40) + "'");
    if (control(s)) return DataLoss(where + ": a session in 'sessions' holds a control character other than a tab or line break");
  }
  return Status::Ok();
}

}  // namespace

Status WriteRigCalibration(const std::filesystem::path& path, const RigCalibration& rig) {
  HAIR_RETURN_IF_ERROR(CheckRigStrings(rig, path.string()));
  std::string text;
  try {
    cv::FileStorage fs(".yaml", cv::FileStorage::WRITE | cv::FileStorage::MEMORY | cv::FileStorage::FORMAT_YAML);
    fs << "format"
       << "hair-rig calibration"
       << "format_version" << 1;
    // write(), not <<: << takes a string that starts with '{', '[', '}' or ']' for a structure.
    fs.write("source", rig.source);
    fs.write("created_utc", rig.created_utc);
    fs << "stations"
       << "[";
    for (const auto& s : rig.stations) {
      fs << "{"
         << "station_id" << s.station_id;
      WriteIntrinsics(fs, "depth", s.depth);
      WriteIntrinsics(fs, "ir", s.ir);
      WriteIntrinsics(fs, "rgb", s.rgb);
      WriteIntrinsics(fs, "dslr", s.dslr);
      fs << "ir_to_depth_offset_px" << std::vector<double>{s.ir_to_depth_offset_px.x(), s.ir_to_depth_offset_px.y()};
      WriteTransform(fs, "rgb_from_depth", s.rgb_from_depth);
      WriteTransform(fs, "dslr_from_rgb", s.dslr_from_rgb);
      WriteTransform(fs, "rig_from_station", s.rig_from_station);
      fs << "}";
    }
    fs << "]";
    fs << "residuals"
       << "{";
    for (const auto& [k, v] : rig.residuals) fs << k << v;
    fs << "}";
    fs << "loop_closure_rotation_deg" << rig.loop_closure_rotation_deg;
    fs << "loop_closure_translation_mm" << rig.loop_closure_translation_mm;
    fs << "sessions" << "[";
    for (const auto& session : rig.sessions) fs.write("", session);
    fs << "]";
    text = fs.releaseAndGetString();
  } catch (const cv::Exception& e) {
    return Internal("cannot format rig calibration: " + std::string(e.what()));
  }
  return WriteFileAtomic(path, text);
}

Result<RigCalibration> ReadRigCalibration(const std::filesystem::path& path) {
  HAIR_ASSIGN_OR_RETURN(std::string text, ReadFileText(path));
  const std::string where = path.string();
  HAIR_RETURN_IF_ERROR(CheckOneYamlDocument(text, where));
  RigCalibration rig;
  try {
    cv::FileStorage fs(text, cv::FileStorage::READ | cv::FileStorage::MEMORY);
    if (!fs.isOpened()) return DataLoss(where + ": not an OpenCV YAML file");
    if (std::string(fs["format"]) != "hair-rig calibration")
      return DataLoss(where + ": 'format' is not 'hair-rig calibration'; is this a rig calibration file?");
    if (int(fs["format_version"]) != 1)
      return DataLoss(where + ": format_version " + std::to_string(int(fs["format_version"])) + ", this build reads 1");
    rig.source = std::string(fs["source"]);
    rig.created_utc = std::string(fs["created_utc"]);
    cv::FileNode stations = fs["stations"];
    if (stations.type() != cv::FileNode::SEQ || stations.size() == 0) return DataLoss(where + ": 'stations' must be a non-empty list");
    for (const auto& n : stations) {
      StationCalibration s;
      s.station_id = int(n["station_id"]);
      std::string sw = where + ": station " + std::to_string(s.station_id);
      if (s.station_id <= 0) return DataLoss(where + ": a station has no positive station_id");
      HAIR_RETURN_IF_ERROR(ReadIntrinsics(n["depth"], sw + " depth", &s.depth));
      HAIR_RETURN_IF_ERROR(ReadIntrinsics(n["ir"], sw + " ir", &s.ir));
      HAIR_RETURN_IF_ERROR(ReadIntrinsics(n["rgb"], sw + " rgb", &s.rgb));
      HAIR_RETURN_IF_ERROR(ReadIntrinsics(n["dslr"], sw + " dslr", &s.dslr));
      std::vector<double> off;
      n["ir_to_depth_offset_px"] >> off;
      if (off.size() != 2) return DataLoss(sw + " ir_to_depth_offset_px must hold 2 values");
      s.ir_to_depth_offset_px = {off[0], off[1]};
      HAIR_RETURN_IF_ERROR(ReadTransform(n["rgb_from_depth"], sw + " rgb_from_depth", &s.rgb_from_depth));
      HAIR_RETURN_IF_ERROR(ReadTransform(n["dslr_from_rgb"], sw + " dslr_from_rgb", &s.dslr_from_rgb));
      HAIR_RETURN_IF_ERROR(ReadTransform(n["rig_from_station"], sw + " rig_from_station", &s.rig_from_station));
      if (rig.Station(s.station_id)) return DataLoss(where + ": station " + std::to_string(s.station_id) + " appears twice");
      rig.stations.push_back(s);
    }
    for (const auto& r : fs["residuals"]) {
      HAIR_RETURN_IF_ERROR(CheckKeyName(r.name(), where + ": residuals"));
      rig.residuals[r.name()] = double(r);
    }
    rig.loop_closure_rotation_deg = double(fs["loop_closure_rotation_deg"]);
    rig.loop_closure_translation_mm = double(fs["loop_closure_translation_mm"]);
    fs["sessions"] >> rig.sessions;
    HAIR_RETURN_IF_ERROR(CheckRigStrings(rig, where));
  } catch (const std::exception& e) {  // cv::Exception, and the std::length_error OpenCV's parser lets through
    return DataLoss(where + ": malformed rig calibration: " + e.what());
  }
  return rig;
}

}  // namespace hair
