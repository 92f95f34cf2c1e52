#include "server/web/web_console.h"

#include <httplib.h>
#include <openssl/crypto.h>
#include <spdlog/spdlog.h>
#include <chrono>
#include <cmath>

#include <algorithm>
#include <fstream>
#include <nlohmann/json.hpp>
#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <regex>
#include <thread>
#include <type_traits>

#include "common/io/file_util.h"
#include "common/io/session_store.h"
#include "common/io/strand_annotations.h"
#include "server/service/operator_json.h"

namespace hair::web {

namespace fs = std::filesystem;
using nlohmann::json;

Status WebConsoleOptions::Validate() const {
  const auto colon = listen.rfind(':');
  if (colon == std::string::npos || colon == 0) return InvalidArgument("--http '" + listen + "': expected HOST:PORT, e.g. 127.0.0.1:8470");
  try {
    const int port = std::stoi(listen.substr(colon + 1));
    if (port < 0 || port > 65535) throw std::out_of_range("port");
  } catch (const std::exception&) {
    return InvalidArgument("--http '" + listen + "': the port must be a number 0..65535");
  }
  if (token.size() < 16)
    return InvalidArgument("the console's operator token is missing or shorter than 16 characters (hair-keys rig writes one to KEYS/console.token)");
  if (max_body_bytes < (64u << 10)) return InvalidArgument("max_body_bytes " + std::to_string(max_body_bytes) + ": expected at least 65536");
  std::error_code ec;
  if (!fs::exists(static_root / "index.html", ec))
    return NotFound("the console's files are not in " + static_root.string() + " (expected index.html there; give --web-root)");
  return Status::Ok();
}

fs::path DefaultConsoleRoot() {
  std::error_code ec;
  const fs::path exe = fs::read_symlink("/proc/self/exe", ec);
  if (!ec) {
    const fs::path installed = exe.parent_path().parent_path() / "share" / "hair-rig" / "web";
    if (fs::exists(installed / "index.html", ec)) return installed;
  }
  return HAIR_WEB_SOURCE_ROOT;
}

Result<std::string> ReadConsoleToken(const fs::path& path) {
  HAIR_ASSIGN_OR_RETURN(std::string text, ReadFileText(path));
  const auto first = text.find_first_not_of(" \t\r\n");
  if (first == std::string::npos) return InvalidArgument(path.string() + " is empty; expected the console token on its first line");
  text = text.substr(first);
  text = text.substr(0, text.find_first_of(" \t\r\n"));
  return text;
}

namespace {

// HTTP status of an operator or file error.
int HttpStatusOf(const Status& s) {
  switch (s.code()) {
    case StatusCode::kInvalidArgument:
    case StatusCode::kDataLoss: return 400;
    case StatusCode::kNotFound: return 404;
    case StatusCode::kFailedPrecondition: return 409;
    case StatusCode::kUnavailable: return 503;
    default: return 500;
  }
}

void SendJson(httplib::Response& res, const json& j, int status = 200) {
  res.status = status;
  res.set_header("Cache-Control", "no-store");
  res.set_content(j.dump(), "application/json");
}

void SendError(httplib::Response& res, const Status& s) { SendJson(res, {{"ok", false}, {"error", s.message()}}, HttpStatusOf(s)); }

// Session and job names come from URLs: plain names only, never a path.
bool PlainName(const std::string& name) {
  static const std::regex re(R"([A-Za-z0-9][A-Za-z0-9._-]{0,200})");
  return std::regex_match(name, re) && name.find("..") == std::string::npos;
}

Result<json> BodyJson(const httplib::Request& req) {
  json j = json::parse(req.body, nullptr, false);
  if (j.is_discarded() || !j.is_object()) return InvalidArgument("the request body must be a JSON object");
  return j;
}

template <typename T>
const char* JsonTypeName() {
  if constexpr (std::is_same_v<T, bool>) return "true or false";
  else if constexpr (std::is_arithmetic_v<T>) return "a number";
  else return "a string";
}

// The body's field `key` as a T, or `fallback` when it is absent or null. A field of another
// type is an error that names it: {"frames": "eight"} is the caller's mistake, not the server's.
template <typename T>
Result<T> Field(const json& body, const char* key, T fallback) {
  const auto it = body.find(key);
  if (it == body.end() || it->is_null()) return fallback;
  const bool fits = std::is_same_v<T, bool> ? it->is_boolean() : std::is_arithmetic_v<T> ? it->is_number() : it->is_string();
  if (!fits) return InvalidArgument(std::string("field '") + key + "' is " + it->type_name() + "; expected " + JsonTypeName<T>());
  return it->get<T>();
}

Result<net::CaptureRequest> CaptureRequestFromJson(const httplib::Request& req) {
  HAIR_ASSIGN_OR_RETURN(const json body, BodyJson(req));
  net::CaptureRequest c;
  HAIR_ASSIGN_OR_RETURN(c.label, Field<std::string>(body, "label", ""));
  HAIR_ASSIGN_OR_RETURN(const std::string kind, Field<std::string>(body, "kind", "hair"));
  if (kind != "hair" && kind != "calibration") return InvalidArgument("kind '" + kind + "': expected 'hair' or 'calibration'");
  c.kind = kind == "calibration" ? net::CaptureKind::kCalibration : net::CaptureKind::kHair;
  HAIR_ASSIGN_OR_RETURN(const double frames, Field<double>(body, "frames", 8));
  if (!(frames >= 1 && frames <= 64) || frames != std::floor(frames)) return InvalidArgument("frames " + body["frames"].dump() + ": expected a whole number 1..64");
  c.depth_frames = uint32_t(frames);
  HAIR_ASSIGN_OR_RETURN(c.dslr, Field<bool>(body, "dslr", true));
  return c;
}

Result<net::CalibrateRequest> CalibrateRequestFromJson(const httplib::Request& req) {
  HAIR_ASSIGN_OR_RETURN(const json body, BodyJson(req));
  net::CalibrateRequest c;
  if (const auto it = body.find("sessions"); it != body.end() && !it->is_null()) {
    if (!it->is_array()) return InvalidArgument(std::string("field 'sessions' is ") + it->type_name() + "; expected an array of session names");
    for (const auto& s : *it) {
      if (!s.is_string()) return InvalidArgument(std::string("field 'sessions' holds ") + s.type_name() + "; expected session names");
      c.sessions.push_back(s);
    }
  }
  HAIR_ASSIGN_OR_RETURN(c.output_name, Field<std::string>(body, "name", ""));
  return c;
}

Result<net::ReconstructRequest> ReconstructRequestFromJson(const httplib::Request& req) {
  HAIR_ASSIGN_OR_RETURN(const json body, BodyJson(req));
  net::ReconstructRequest c;
  HAIR_ASSIGN_OR_RETURN(c.session, Field<std::string>(body, "session", ""));
  HAIR_ASSIGN_OR_RETURN(c.calibration, Field<std::string>(body, "calibration", ""));
  HAIR_ASSIGN_OR_RETURN(c.with_annotations, Field<bool>(body, "annotations", false));
  return c;
}

std::string ContentTypeOf(const fs::path& p) {
  const std::string e = p.extension().string();
  if (e == ".html") return "text/html; charset=utf-8";
  if (e == ".png") return "image/png";
  if (e == ".jpg" || e == ".jpeg") return "image/jpeg";
  if (e == ".json") return "application/json";
  if (e == ".svg") return "image/svg+xml";
  if (e == ".css") return "text/css";
  if (e == ".js") return "text/javascript";
  return "application/octet-stream";
}

// A session image as JPEG: the DSLR photo as stored, or any station image scaled to width_px
// (0: as is); depth (16-bit millimetres) shown with a colour map over its valid range.
Result<std::string> SessionImageJpeg(const fs::path& file, bool depth, int width_px) {
  std::error_code ec;
  if (!fs::exists(file, ec)) return NotFound(file.filename().string() + " is not in this session");
  if (!depth && width_px == 0 && file.extension() == ".jpg") {
    HAIR_ASSIGN_OR_RETURN(std::string bytes, ReadFileText(file));
    return bytes;
  }
  cv::Mat img;
  try {
    img = cv::imread(file.string(), depth ? cv::IMREAD_UNCHANGED : cv::IMREAD_COLOR);
    if (img.empty()) return DataLoss("cannot decode " + file.string());
    if (depth) {
      cv::Mat valid = img > 0;
      double lo = 0, hi = 0;
      cv::minMaxLoc(img, &lo, &hi, nullptr, nullptr, valid);
      cv::Mat d8;
      img.convertTo(d8, CV_8U, hi > lo ? -255.0 / (hi - lo) : 1.0, hi > lo ? 255.0 * hi / (hi - lo) : 0.0);
      cv::applyColorMap(d8, img, cv::COLORMAP_TURBO);
      img.setTo(cv::Scalar(0, 0, 0), ~valid);
    }
    if (width_px > 0 && width_px < img.cols)
      cv::resize(img, img, cv::Size(width_px, std::max(1, img.rows * width_px / img.cols)), 0, 0, cv::INTER_AREA);
    std::vector<uint8_t> out;
    cv::imencode(".jpg", img, out, {cv::IMWRITE_JPEG_QUALITY, 85});
    return std::string(out.begin(), out.end());
  } catch (const cv::Exception& e) {
    return DataLoss("cannot read " + file.string() + ": " + e.what());
  }
}

// A file of folder named by a relative path that stays inside it, symlinks resolved.
Result<fs::path> FileInside(const fs::path& folder, const std::string& relative) {
  HAIR_ASSIGN_OR_RETURN(fs::path p, PathInside(folder, relative, "file"));
  std::error_code ec;
  if (!fs::is_regular_file(p, ec)) return NotFound("'" + relative + "' is not a file in " + folder.string());
  return p;
}

}  // namespace

class WebConsole::Impl {
 public:
  Impl(WebConsoleOptions o, service::OperatorClient client, const service::PreviewStore* previews)
      : o_(std::move(o)), client_(std::move(client)), previews_(previews) {}
  ~Impl() { Stop(); }

  Status Start();
  void Stop() {
    server_.stop();
    if (thread_.joinable()) thread_.join();
  }
  int port() const { return port_; }

 private:
  bool Authorized(const httplib::Request& req) const;
  void Routes();
  void Stations(httplib::Response& res);
  void Preview(const httplib::Request& req, httplib::Response& res);
  void Capture(const httplib::Request& req, httplib::Response& res);
  void Sessions(httplib::Response& res);
  void Session(const std::string& name, httplib::Response& res);
  void SessionImage(const httplib::Request& req, httplib::Response& res);
  void Jobs(httplib::Response& res);
  void Job(const std::string& id, bool cancel, httplib::Response& res);
  void JobFile(const std::string& id, const std::string& file, httplib::Response& res);
  void Calibrate(const httplib::Request& req, httplib::Response& res);
  void Reconstruct(const httplib::Request& req, httplib::Response& res);
  void GetAnnotations(const std::string& session, httplib::Response& res);
  void PutAnnotations(const std::string& session, const httplib::Request& req, httplib::Response& res);
  void AutoStrands(const std::string& session, httplib::Response& res);
  Result<fs::path> SessionDir(const std::string& name) const;

  WebConsoleOptions o_;
  service::OperatorClient client_;
  const service::PreviewStore* previews_;
  httplib::Server server_;
  std::thread thread_;
  int port_ = 0;
};

bool WebConsole::Impl::Authorized(const httplib::Request& req) const {
  std::string given;
  const std::string auth = req.get_header_value("Authorization");
  if (auth.starts_with("Bearer ")) given = auth.substr(7);
  if (given.empty() && req.has_param("token")) given = req.get_param_value("token");
  return given.size() == o_.token.size() && CRYPTO_memcmp(given.data(), o_.token.data(), given.size()) == 0;
}

Status WebConsole::Impl::Start() {
  HAIR_RETURN_IF_ERROR(o_.Validate());
  const auto colon = o_.listen.rfind(':');
  std::string host = o_.listen.substr(0, colon);
  if (host.size() > 2 && host.front() == '[' && host.back() == ']') host = host.substr(1, host.size() - 2);
  const int port = std::stoi(o_.listen.substr(colon + 1));
  server_.set_payload_max_length(o_.max_body_bytes);
  if (!server_.set_mount_point("/", o_.static_root.string())) return NotFound("cannot serve the console's files from " + o_.static_root.string());
  server_.set_pre_routing_handler([this](const httplib::Request& req, httplib::Response& res) {
    if (!req.path.starts_with("/api/")) return httplib::Server::HandlerResponse::Unhandled;
    if (Authorized(req)) return httplib::Server::HandlerResponse::Unhandled;
    res.set_header("WWW-Authenticate", "Bearer realm=\"hair-rig\"");
    SendJson(res,
             {{"ok", false},
              {"error", "this API needs the operator token (Authorization: Bearer TOKEN); the server's keys folder holds it in console.token"}},
             401);
    return httplib::Server::HandlerResponse::Handled;
  });
  Routes();
  port_ = port == 0 ? server_.bind_to_any_port(host) : (server_.bind_to_port(host, port) ? port : -1);
  if (port_ <= 0) return Status(StatusCode::kUnavailable, "cannot listen on " + o_.listen + " (is the address local and the port free?)");
  thread_ = std::thread([this] { server_.listen_after_bind(); });
  // httplib's stop() is lost if it comes before the listening loop runs, and join() would then
  // wait for ever: Start returns only once the server is listening.
  for (int i = 0; i < 500 && !server_.is_running(); ++i) std::this_thread::sleep_for(std::chrono::milliseconds(10));
  if (!server_.is_running()) {
    server_.stop();
    thread_.join();
    return Status(StatusCode::kUnavailable, "the console on " + o_.listen + " did not start listening within 5 s");
  }
  return Status::Ok();
}

void WebConsole::Impl::Routes() {
  using Req = httplib::Request;
  using Res = httplib::Response;
  server_.Get("/api/stations", [this](const Req&, Res& res) { Stations(res); });
  server_.Get(R"(/api/stations/(\d+)/preview/(depth|rgb))", [this](const Req& req, Res& res) { Preview(req, res); });
  server_.Post("/api/capture", [this](const Req& req, Res& res) { Capture(req, res); });
  server_.Get("/api/sessions", [this](const Req&, Res& res) { Sessions(res); });
  server_.Get(R"(/api/sessions/([^/]+))", [this](const Req& req, Res& res) { Session(req.matches[1], res); });
  server_.Get(R"(/api/sessions/([^/]+)/stations/(\d+)/(dslr|rgb|depth))", [this](const Req& req, Res& res) { SessionImage(req, res); });
  server_.Get(R"(/api/sessions/([^/]+)/auto-strands)", [this](const Req& req, Res& res) { AutoStrands(req.matches[1], res); });
  server_.Get(R"(/api/annotations/([^/]+))", [this](const Req& req, Res& res) { GetAnnotations(req.matches[1], res); });
  server_.Put(R"(/api/annotations/([^/]+))", [this](const Req& req, Res& res) { PutAnnotations(req.matches[1], req, res); });
  server_.Get("/api/jobs", [this](const Req&, Res& res) { Jobs(res); });
  server_.Get(R"(/api/jobs/([^/]+))", [this](const Req& req, Res& res) { Job(req.matches[1], false, res); });
  server_.Post(R"(/api/jobs/([^/]+)/cancel)", [this](const Req& req, Res& res) { Job(req.matches[1], true, res); });
  server_.Get(R"(/api/jobs/([^/]+)/files/(.+))", [this](const Req& req, Res& res) { JobFile(req.matches[1], req.matches[2], res); });
  server_.Post("/api/calibrate", [this](const Req& req, Res& res) { Calibrate(req, res); });
  server_.Post("/api/reconstruct", [this](const Req& req, Res& res) { Reconstruct(req, res); });
  server_.set_exception_handler([](const Req& req, Res& res, std::exception_ptr e) {
    std::string what = "unknown exception";
    try {
      std::rethrow_exception(e);
    } catch (const std::exception& x) {
      what = x.what();
    } catch (...) {
    }
    spdlog::error("console: {} {}: {}", req.method, req.path, what);
    SendError(res, Internal("the console hit an internal error on " + req.method + " " + req.path + " (see the server's log)"));
  });
  // httplib's own refusals (a body over max_body_bytes, a bad range) come without a body: give
  // them the API's JSON error shape.
  server_.set_error_handler(httplib::Server::HandlerWithResponse([this](const Req& req, Res& res) {
    if (!res.body.empty() || !req.path.starts_with("/api/")) return httplib::Server::HandlerResponse::Unhandled;
    const std::string why = res.status == 413 ? "the request body is larger than " + std::to_string(o_.max_body_bytes) + " bytes"
                                              : "HTTP " + std::to_string(res.status) + " on " + req.method + " " + req.path;
    SendJson(res, {{"ok", false}, {"error", why}}, res.status);
    return httplib::Server::HandlerResponse::Handled;
  }));
}

void WebConsole::Impl::Stations(httplib::Response& res) {
  auto r = client_.ListStations();
  if (!r.ok()) return SendError(res, r.status());
  json st = service::StationsJson(*r);
  for (auto& s : st) {
    const int id = s["station"];
    for (auto [kind, name] : {std::pair{net::DeviceKind::kDepth, "depth"}, std::pair{net::DeviceKind::kKinectRgb, "rgb"}}) {
      auto p = previews_ ? previews_->Latest(id, kind) : std::nullopt;
      s["preview"][name] = p ? json{{"width", p->info.width}, {"height", p->info.height}, {"server_time_ns", p->info.server_time_ns}} : json(nullptr);
    }
  }
  SendJson(res, {{"ok", true}, {"stations", st}});
}

void WebConsole::Impl::Preview(const httplib::Request& req, httplib::Response& res) {
  const int id = std::stoi(req.matches[1]);
  const auto kind = req.matches[2] == "depth" ? net::DeviceKind::kDepth : net::DeviceKind::kKinectRgb;
  auto p = previews_ ? previews_->Latest(id, kind) : std::nullopt;
  if (!p) return SendError(res, NotFound("station " + std::to_string(id) + " has sent no " + std::string(req.matches[2]) + " preview"));
  res.set_header("Cache-Control", "no-store");
  res.set_content(p->jpeg, "image/jpeg");
}

void WebConsole::Impl::Capture(const httplib::Request& req, httplib::Response& res) {
  auto c = CaptureRequestFromJson(req);
  if (!c.ok()) return SendError(res, c.status());
  auto r = client_.Capture(*c);
  if (!r.ok()) return SendError(res, r.status());
  json j = service::CaptureJson(*r);
  j["ok"] = true;
  j["name"] = fs::path(r->session_path).filename().string();
  SendJson(res, j);
}

void WebConsole::Impl::Sessions(httplib::Response& res) {
  auto r = client_.ListSessions();
  if (!r.ok()) return SendError(res, r.status());
  json ss = service::SessionsJson(*r);
  std::error_code ec;
  for (auto& s : ss) {
    json stations = json::array();
    if (auto m = ReadManifest(s["path"].get<std::string>()); m.ok()) {
      s["label"] = m->label;
      for (const auto& st : m->stations) {
        const fs::path dir = fs::path(s["path"].get<std::string>()) / ("station-" + std::to_string(st.station_id));
        stations.push_back({{"station", st.station_id},
                            {"present", st.present},
                            {"missing_reason", st.missing_reason},
                            {"max_skew_ms", st.max_skew_ms},
                            {"dslr", fs::exists(dir / "dslr.jpg", ec)}});
      }
    }
    s["stations"] = stations;
    s["annotated"] = fs::exists(o_.annotation_root / (s["name"].get<std::string>() + ".json"), ec);
  }
  SendJson(res, {{"ok", true}, {"sessions", ss}});
}

Result<fs::path> WebConsole::Impl::SessionDir(const std::string& name) const {
  if (!PlainName(name)) return InvalidArgument("'" + name + "' is not a session name");
  HAIR_ASSIGN_OR_RETURN(const fs::path dir, PathInside(o_.session_root, name, "session"));
  std::error_code ec;
  if (!fs::exists(dir / "manifest.json", ec)) return NotFound("no session '" + name + "' in the store");
  return dir;
}

void WebConsole::Impl::Session(const std::string& name, httplib::Response& res) {
  auto dir = SessionDir(name);
  if (!dir.ok()) return SendError(res, dir.status());
  auto text = ReadFileText(*dir / "manifest.json");
  if (!text.ok()) return SendError(res, text.status());
  json manifest = json::parse(*text, nullptr, false);
  if (manifest.is_discarded()) return SendError(res, DataLoss("the manifest of '" + name + "' is not JSON"));
  SendJson(res, {{"ok", true}, {"name", name}, {"path", fs::absolute(*dir).string()}, {"manifest", manifest}});
}

void WebConsole::Impl::SessionImage(const httplib::Request& req, httplib::Response& res) {
  auto dir = SessionDir(req.matches[1]);
  if (!dir.ok()) return SendError(res, dir.status());
  const std::string what = req.matches[3];
  const fs::path file = *dir / ("station-" + std::string(req.matches[2])) /
                        (what == "dslr"  ? "dslr.jpg"
                         : what == "rgb" ? "kinect_rgb.png"
                                         : "depth.png");
  int width = 0;
  if (req.has_param("width")) width = std::clamp(std::atoi(req.get_param_value("width").c_str()), 16, 8192);
  auto jpeg = SessionImageJpeg(file, what == "depth", width);
  if (!jpeg.ok()) return SendError(res, jpeg.status());
  res.set_header("Cache-Control", "private, max-age=3600");
  res.set_content(*jpeg, "image/jpeg");
}

void WebConsole::Impl::Jobs(httplib::Response& res) {
  auto r = client_.ListJobs();
  if (!r.ok()) return SendError(res, r.status());
  SendJson(res, {{"ok", true}, {"jobs", service::JobsJson(*r)}});
}

void WebConsole::Impl::Job(const std::string& id, bool cancel, httplib::Response& res) {
  auto r = cancel ? client_.CancelJob(id) : client_.JobStatus(id);
  if (!r.ok()) return SendError(res, r.status());
  json j = service::JobJson(*r);
  j["ok"] = true;
  // What a person opens when the job is done: its report and images.
  json files = json::array();
  std::error_code ec;
  if (!r->result_path.empty() && fs::is_directory(r->result_path, ec)) {
    for (auto it = fs::recursive_directory_iterator(r->result_path, ec); !ec && it != fs::recursive_directory_iterator(); it.increment(ec)) {
      const fs::path rel = fs::relative(it->path(), r->result_path, ec);
      if (rel.string().starts_with(".") || !it->is_regular_file(ec)) continue;
      const std::string e = rel.extension().string();
      if (e == ".html" || e == ".png" || e == ".jpg") files.push_back(rel.string());
    }
    std::sort(files.begin(), files.end());
  }
  j["files"] = files;
  SendJson(res, j);
}

void WebConsole::Impl::JobFile(const std::string& id, const std::string& file, httplib::Response& res) {
  auto r = client_.JobStatus(id);
  if (!r.ok()) return SendError(res, r.status());
  if (r->result_path.empty()) return SendError(res, NotFound("job " + id + " has no output folder yet"));
  auto p = FileInside(r->result_path, file);
  if (!p.ok()) return SendError(res, p.status());
  auto bytes = ReadFileText(*p);
  if (!bytes.ok()) return SendError(res, bytes.status());
  res.set_content(*bytes, ContentTypeOf(*p));
}

void WebConsole::Impl::Calibrate(const httplib::Request& req, httplib::Response& res) {
  auto c = CalibrateRequestFromJson(req);
  if (!c.ok()) return SendError(res, c.status());
  auto r = client_.Calibrate(*c);
  if (!r.ok()) return SendError(res, r.status());
  SendJson(res, {{"ok", true}, {"job_id", r->job_id}});
}

void WebConsole::Impl::Reconstruct(const httplib::Request& req, httplib::Response& res) {
  auto c = ReconstructRequestFromJson(req);
  if (!c.ok()) return SendError(res, c.status());
  auto r = client_.Reconstruct(*c);
  if (!r.ok()) return SendError(res, r.status());
  SendJson(res, {{"ok", true}, {"job_id", r->job_id}});
}

void WebConsole::Impl::GetAnnotations(const std::string& session, httplib::Response& res) {
  if (!PlainName(session)) return SendError(res, InvalidArgument("'" + session + "' is not a session name"));
  auto in_root = PathInside(o_.annotation_root, session + ".json", "annotations");
  if (!in_root.ok()) return SendError(res, in_root.status());
  const fs::path file = *in_root;
  std::error_code ec;
  if (!fs::exists(file, ec)) return SendError(res, NotFound("no annotations for '" + session + "' yet"));
  auto text = ReadFileText(file);
  if (!text.ok()) return SendError(res, text.status());
  auto a = ParseStrandAnnotations(*text);
  if (!a.ok()) return SendError(res, DataLoss(file.string() + ": " + a.status().message()));
  SendJson(res, {{"ok", true}, {"path", fs::absolute(file).string()}, {"annotations", json::parse(StrandAnnotationsToJson(*a))}});
}

void WebConsole::Impl::PutAnnotations(const std::string& session, const httplib::Request& req, httplib::Response& res) {
  auto dir = SessionDir(session);
  if (!dir.ok()) return SendError(res, dir.status());
  // The strand pipeline's own reader is the validator: what it refuses is not saved.
  auto a = ParseStrandAnnotations(req.body);
  if (!a.ok()) return SendError(res, InvalidArgument("annotations not saved: " + a.status().message()));
  if (a->session.empty()) a->session = session;
  if (a->session != session)
    return SendError(res, InvalidArgument("annotations not saved: they name session '" + a->session + "', not '" + session + "'"));
  std::error_code ec;
  for (const auto& v : a->views)
    if (!PlainName(fs::path(v.image).filename().string()) || !FileInside(*dir, v.image).ok())
      return SendError(
          res, InvalidArgument("annotations not saved: station " + std::to_string(v.station) + "'s image '" + v.image + "' is not in the session"));
  fs::create_directories(o_.annotation_root, ec);
  auto in_root = PathInside(o_.annotation_root, session + ".json", "annotations");
  if (!in_root.ok()) return SendError(res, InvalidArgument("annotations not saved: " + in_root.status().message()));
  const fs::path file = *in_root;
  if (Status s = WriteStrandAnnotations(file, *a); !s.ok()) return SendError(res, s);
  size_t strands = 0;
  for (const auto& v : a->views) strands += v.strands.size();
  spdlog::info("annotations of {} saved to {}: {} views, {} strands", session, file.string(), a->views.size(), strands);
  SendJson(res, {{"ok", true}, {"path", fs::absolute(file).string()}, {"views", a->views.size()}, {"strands", strands}});
}

void WebConsole::Impl::AutoStrands(const std::string& session, httplib::Response& res) {
  if (!PlainName(session)) return SendError(res, InvalidArgument("'" + session + "' is not a session name"));
  std::error_code ec;
  for (const fs::path& p : {o_.reconstruction_root / session / "strands2d.json", o_.reconstruction_root / session / "strands" / "strands2d.json"}) {
    if (!fs::exists(p, ec)) continue;
    auto a = ReadStrandAnnotations(p);
    if (!a.ok()) return SendError(res, a.status());
    return SendJson(res, {{"ok", true}, {"path", p.string()}, {"annotations", json::parse(StrandAnnotationsToJson(*a))}});
  }
  SendError(res, NotFound("no automatic strands for '" + session + "' yet: reconstruct it once, then load them"));
}

WebConsole::WebConsole(WebConsoleOptions options, service::OperatorClient client, const service::PreviewStore* previews)
    : impl_(std::make_unique<Impl>(std::move(options), std::move(client), previews)) {}
WebConsole::~WebConsole() = default;
Status WebConsole::Start() { return impl_->Start(); }
int WebConsole::port() const { return impl_->port(); }
void WebConsole::Stop() { impl_->Stop(); }

}  // namespace hair::web
