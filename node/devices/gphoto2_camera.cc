#include "node/devices/gphoto2_camera.h"

#include <gphoto2/gphoto2.h>

#include <algorithm>
#include <cctype>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>

#include "node/devices/jpeg_info.h"

namespace hair::node {
namespace {

constexpr const char* kDirectoryModel = "Directory Browse";

std::string Trim(std::string_view s) {
  size_t b = 0, e = s.size();
  while (b < e && std::isspace(static_cast<unsigned char>(s[b]))) ++b;
  while (e > b && std::isspace(static_cast<unsigned char>(s[e - 1]))) --e;
  return std::string(s.substr(b, e - b));
}

std::string Lower(std::string s) {
  for (char& c : s) c = char(std::tolower(static_cast<unsigned char>(c)));
  return s;
}

// The whole of `s` as a positive decimal number, or nothing.
bool ParsePositive(const std::string& s, double* out) {
  if (s.empty() || !(std::isdigit(static_cast<unsigned char>(s[0])) || s[0] == '.')) return false;
  char* end = nullptr;
  double v = std::strtod(s.c_str(), &end);
  if (end != s.c_str() + s.size() || !(v > 0) || !std::isfinite(v)) return false;
  *out = v;
  return true;
}

std::string FormatG(double v) {
  char buf[32];
  std::snprintf(buf, sizeof(buf), "%g", v);
  return buf;
}

bool IsGenericDriver(const std::string& model) {
  return model == "USB PTP Class Camera" || model == "Mass Storage Camera" || model == "USB Mass Storage";
}

}  // namespace

Result<Gphoto2Detected> ChooseGphoto2Camera(const std::vector<Gphoto2Detected>& detected, const std::string& port) {
  auto listing = [&] {
    if (detected.empty()) return std::string("none");
    std::string s;
    for (const auto& d : detected) s += (s.empty() ? "" : ", ") + d.model + " at " + d.port;
    return s;
  };
  const std::string want = port.empty() && !detected.empty() ? detected.front().port : port;
  if (want.empty()) return NotFound("no camera attached: gphoto2 autodetect found none");
  const Gphoto2Detected* best = nullptr;
  for (const auto& d : detected) {
    if (d.port != want) continue;
    if (!best || (IsGenericDriver(best->model) && !IsGenericDriver(d.model))) best = &d;
  }
  if (best) return *best;
  if (want.rfind("disk:", 0) == 0) {
    if (want.size() == 5) return InvalidArgument("gphoto2 port 'disk:' names no folder; use disk:/path/to/folder");
    return Gphoto2Detected{kDirectoryModel, want};
  }
  return NotFound("no camera at gphoto2 port '" + want + "'; autodetect found: " + listing());
}

const std::vector<std::string>& Gphoto2WidgetNames(std::string_view setting) {
  static const std::vector<std::string> kIso = {"iso", "isospeed"};
  static const std::vector<std::string> kShutter = {"shutterspeed", "shutterspeed2", "exposuretime"};
  static const std::vector<std::string> kAperture = {"aperture", "f-number"};
  static const std::vector<std::string> kSerial = {"serialnumber", "eosserialnumber"};
  static const std::vector<std::string> kNone;
  if (setting == "iso") return kIso;
  if (setting == "shutter") return kShutter;
  if (setting == "aperture") return kAperture;
  if (setting == "serial") return kSerial;
  return kNone;
}

std::string ChooseGphoto2Widget(std::string_view setting, const std::vector<std::string>& camera_widgets) {
  for (const auto& name : Gphoto2WidgetNames(setting))
    if (std::find(camera_widgets.begin(), camera_widgets.end(), name) != camera_widgets.end()) return name;
  return "";
}

std::string NormalizeAperture(std::string_view value) {
  const std::string t = Trim(value);
  std::string s = t;
  if (!s.empty() && (s[0] == 'f' || s[0] == 'F')) s.erase(0, 1);
  if (!s.empty() && s[0] == '/') s.erase(0, 1);
  double n = 0;
  if (!ParsePositive(Trim(s), &n)) return t;
  return "f/" + FormatG(n);
}

std::string NormalizeShutter(std::string_view value) {
  const std::string t = Trim(value);
  std::string s = t;
  while (!s.empty() && (s.back() == 's' || s.back() == '"' || std::isspace(static_cast<unsigned char>(s.back())))) s.pop_back();
  double seconds = 0;
  if (size_t slash = s.find('/'); slash != std::string::npos) {
    double num = 0, den = 0;
    if (!ParsePositive(Trim(s.substr(0, slash)), &num) || !ParsePositive(Trim(s.substr(slash + 1)), &den)) return t;
    seconds = num / den;
  } else if (!ParsePositive(s, &seconds)) {
    return t;
  }
  if (seconds < 1) {
    // Cameras step in thirds of a stop, so the reciprocals of fast speeds are whole numbers;
    // 1% covers a value the camera rounded to a few decimals ("0.0080" for 1/125).
    const double den = 1 / seconds;
    if (std::abs(den - std::round(den)) <= 0.01 * den) return "1/" + FormatG(std::round(den));
  }
  return FormatG(seconds);
}

std::string NormalizeIso(std::string_view value) {
  const std::string t = Trim(value);
  const std::string l = Lower(t);
  if (l.find("auto") != std::string::npos) return "auto";
  std::string s = l.rfind("iso", 0) == 0 ? Trim(l.substr(3)) : l;
  if (!s.empty() && std::all_of(s.begin(), s.end(), [](char c) { return std::isdigit(static_cast<unsigned char>(c)); })) return s;
  return t;
}

Status Gphoto2Error(std::string_view call, int rc, std::string_view what) {
  std::string m(call);
  if (!what.empty()) m += " on " + std::string(what);
  m += " failed: " + std::string(gp_result_as_string(rc)) + " (gphoto2 error " + std::to_string(rc) + ")";
  switch (rc) {
    case GP_ERROR_MODEL_NOT_FOUND:
    case GP_ERROR_FILE_NOT_FOUND:
    case GP_ERROR_DIRECTORY_NOT_FOUND:
    case GP_ERROR_IO_USB_FIND: return NotFound(m);
    case GP_ERROR_CAMERA_BUSY:
    case GP_ERROR_IO_USB_CLAIM:
    case GP_ERROR_IO_LOCK:
    case GP_ERROR_TIMEOUT:
    case GP_ERROR_IO:
    case GP_ERROR_IO_INIT:
    case GP_ERROR_IO_READ:
    case GP_ERROR_IO_WRITE:
    case GP_ERROR_IO_UPDATE:
    case GP_ERROR_IO_USB_CLEAR_HALT: return Status(StatusCode::kUnavailable, m);
    case GP_ERROR_NOT_SUPPORTED:
    case GP_ERROR_IO_SUPPORTED_SERIAL:
    case GP_ERROR_IO_SUPPORTED_USB:
    case GP_ERROR_NO_SPACE: return FailedPrecondition(m);
    case GP_ERROR_BAD_PARAMETERS:
    case GP_ERROR_UNKNOWN_PORT:
    case GP_ERROR_PATH_NOT_ABSOLUTE: return InvalidArgument(m);
    case GP_ERROR_CORRUPTED_DATA: return DataLoss(m);
    default: return IoError(m);
  }
}

struct Gphoto2Camera::Impl {
  GPContext* context = nullptr;
  Camera* camera = nullptr;
  CameraAbilities abilities{};
  bool initialized = false;
  // What the driver reported through the context since the last call; appended to errors.
  std::string context_errors;

  ~Impl() {
    if (camera) {
      if (initialized) gp_camera_exit(camera, context);
      gp_camera_unref(camera);
    }
    if (context) gp_context_unref(context);
  }
  static void OnError(GPContext*, const char* text, void* self) {
    auto* im = static_cast<Impl*>(self);
    if (!im->context_errors.empty()) im->context_errors += "; ";
    im->context_errors += Trim(text ? text : "");
  }
  Status Fail(std::string_view call, int rc, const std::string& what) {
    Status s = Gphoto2Error(call, rc, what);
    if (!context_errors.empty()) s = Status(s.code(), s.message() + "; the driver said: " + context_errors);
    context_errors.clear();
    return s;
  }
};

namespace {

template <typename T, int (*Free)(T*)>
struct GpDeleter {
  void operator()(T* p) const {
    if (p) Free(p);
  }
};
using ListPtr = std::unique_ptr<CameraList, GpDeleter<CameraList, gp_list_free>>;
using FilePtr = std::unique_ptr<CameraFile, GpDeleter<CameraFile, gp_file_unref>>;
using WidgetPtr = std::unique_ptr<CameraWidget, GpDeleter<CameraWidget, gp_widget_free>>;
using AbilitiesListPtr = std::unique_ptr<CameraAbilitiesList, GpDeleter<CameraAbilitiesList, gp_abilities_list_free>>;
using PortListPtr = std::unique_ptr<GPPortInfoList, GpDeleter<GPPortInfoList, gp_port_info_list_free>>;

// A widget's value as text; "" for widgets that hold none (sections, buttons).
std::string WidgetValue(CameraWidget* w) {
  CameraWidgetType type;
  if (gp_widget_get_type(w, &type) != GP_OK) return "";
  switch (type) {
    case GP_WIDGET_TEXT:
    case GP_WIDGET_RADIO:
    case GP_WIDGET_MENU: {
      const char* v = nullptr;
      return gp_widget_get_value(w, &v) == GP_OK && v ? std::string(v) : std::string();
    }
    case GP_WIDGET_RANGE: {
      float v = 0;
      return gp_widget_get_value(w, &v) == GP_OK ? FormatG(v) : std::string();
    }
    case GP_WIDGET_TOGGLE:
    case GP_WIDGET_DATE: {
      int v = 0;
      return gp_widget_get_value(w, &v) == GP_OK ? std::to_string(v) : std::string();
    }
    default: return "";
  }
}

void CollectWidgetNames(CameraWidget* w, std::vector<std::string>* names) {
  const char* name = nullptr;
  if (gp_widget_get_name(w, &name) == GP_OK && name && *name) names->push_back(name);
  const int n = gp_widget_count_children(w);
  for (int i = 0; i < n; ++i) {
    CameraWidget* child = nullptr;
    if (gp_widget_get_child(w, i, &child) == GP_OK && child) CollectWidgetNames(child, names);
  }
}

std::string JoinPath(const std::string& folder, const std::string& name) {
  return folder.empty() || folder.back() == '/' ? folder + name : folder + "/" + name;
}

}  // namespace

Result<std::unique_ptr<Gphoto2Camera>> Gphoto2Camera::Open(const std::string& port) {
  std::unique_ptr<Gphoto2Camera> cam(new Gphoto2Camera());
  cam->impl_ = std::make_unique<Impl>();
  Impl& im = *cam->impl_;
  im.context = gp_context_new();
  if (!im.context) return Internal("gp_context_new returned no context");
  gp_context_set_error_func(im.context, &Impl::OnError, &im);

  CameraList* raw_list = nullptr;
  if (int rc = gp_list_new(&raw_list); rc < GP_OK) return im.Fail("gp_list_new", rc, "");
  ListPtr list(raw_list);
  if (int rc = gp_camera_autodetect(list.get(), im.context); rc < GP_OK) return im.Fail("gp_camera_autodetect", rc, "");
  std::vector<Gphoto2Detected> detected;
  for (int i = 0, n = gp_list_count(list.get()); i < n; ++i) {
    const char* model = nullptr;
    const char* path = nullptr;
    if (gp_list_get_name(list.get(), i, &model) == GP_OK && gp_list_get_value(list.get(), i, &path) == GP_OK && model && path)
      detected.push_back({model, path});
  }
  HAIR_ASSIGN_OR_RETURN(cam->detected_, ChooseGphoto2Camera(detected, port));
  const std::string what = cam->detected_.model + " at " + cam->detected_.port;
  // The directory driver takes any path and fails later, file by file; say it here instead.
  if (const std::string& p = cam->detected_.port; p.rfind("disk:", 0) == 0) {
    std::error_code ec;
    if (!std::filesystem::is_directory(p.substr(5), ec)) return NotFound("gphoto2 port '" + p + "': no such folder");
  }

  CameraAbilitiesList* raw_abilities = nullptr;
  if (int rc = gp_abilities_list_new(&raw_abilities); rc < GP_OK) return im.Fail("gp_abilities_list_new", rc, what);
  AbilitiesListPtr abilities(raw_abilities);
  if (int rc = gp_abilities_list_load(abilities.get(), im.context); rc < GP_OK) return im.Fail("gp_abilities_list_load", rc, what);
  const int model_index = gp_abilities_list_lookup_model(abilities.get(), cam->detected_.model.c_str());
  if (model_index < GP_OK) return im.Fail("gp_abilities_list_lookup_model", model_index, what);
  if (int rc = gp_abilities_list_get_abilities(abilities.get(), model_index, &im.abilities); rc < GP_OK)
    return im.Fail("gp_abilities_list_get_abilities", rc, what);

  GPPortInfoList* raw_ports = nullptr;
  if (int rc = gp_port_info_list_new(&raw_ports); rc < GP_OK) return im.Fail("gp_port_info_list_new", rc, what);
  PortListPtr ports(raw_ports);
  if (int rc = gp_port_info_list_load(ports.get()); rc < GP_OK) return im.Fail("gp_port_info_list_load", rc, what);
  const int port_index = gp_port_info_list_lookup_path(ports.get(), cam->detected_.port.c_str());
  if (port_index < GP_OK) return im.Fail("gp_port_info_list_lookup_path", port_index, what);
  GPPortInfo port_info;
  if (int rc = gp_port_info_list_get_info(ports.get(), port_index, &port_info); rc < GP_OK) return im.Fail("gp_port_info_list_get_info", rc, what);

  if (int rc = gp_camera_new(&im.camera); rc < GP_OK) return im.Fail("gp_camera_new", rc, what);
  if (int rc = gp_camera_set_abilities(im.camera, im.abilities); rc < GP_OK) return im.Fail("gp_camera_set_abilities", rc, what);
  if (int rc = gp_camera_set_port_info(im.camera, port_info); rc < GP_OK) return im.Fail("gp_camera_set_port_info", rc, what);
  if (int rc = gp_camera_init(im.camera, im.context); rc < GP_OK) return im.Fail("gp_camera_init", rc, what);
  im.initialized = true;
  return cam;
}

Gphoto2Camera::~Gphoto2Camera() = default;

std::string Gphoto2Camera::Describe() const { return "gphoto2 " + detected_.model + " at " + detected_.port; }

Result<DslrStill> Gphoto2Camera::Capture() {
  const std::string what = detected_.model + " at " + detected_.port;
  CameraFilePath path{};
  if (int rc = gp_camera_capture(impl_->camera, GP_CAPTURE_IMAGE, &path, impl_->context); rc < GP_OK)
    return impl_->Fail("gp_camera_capture", rc, what);
  return Download(path.folder, path.name, /*delete_from_camera=*/true);
}

Result<std::vector<std::string>> Gphoto2Camera::ListFiles(const std::string& folder) {
  CameraList* raw = nullptr;
  if (int rc = gp_list_new(&raw); rc < GP_OK) return impl_->Fail("gp_list_new", rc, "");
  ListPtr list(raw);
  if (int rc = gp_camera_folder_list_files(impl_->camera, folder.c_str(), list.get(), impl_->context); rc < GP_OK)
    return impl_->Fail("gp_camera_folder_list_files", rc, "folder '" + folder + "' of " + detected_.model + " at " + detected_.port);
  std::vector<std::string> names;
  for (int i = 0, n = gp_list_count(list.get()); i < n; ++i) {
    const char* name = nullptr;
    if (gp_list_get_name(list.get(), i, &name) == GP_OK && name) names.push_back(name);
  }
  return names;
}

Result<DslrStill> Gphoto2Camera::Download(const std::string& folder, const std::string& name, bool delete_from_camera) {
  const std::string what = std::string("'") + JoinPath(folder, name) + "' of " + detected_.model + " at " + detected_.port;
  CameraFile* raw = nullptr;
  if (int rc = gp_file_new(&raw); rc < GP_OK) return impl_->Fail("gp_file_new", rc, what);
  FilePtr file(raw);
  if (int rc = gp_camera_file_get(impl_->camera, folder.c_str(), name.c_str(), GP_FILE_TYPE_NORMAL, file.get(), impl_->context); rc < GP_OK)
    return impl_->Fail("gp_camera_file_get", rc, what);
  const char* data = nullptr;
  unsigned long size = 0;
  if (int rc = gp_file_get_data_and_size(file.get(), &data, &size); rc < GP_OK) return impl_->Fail("gp_file_get_data_and_size", rc, what);

  DslrStill still;
  still.jpeg.assign(reinterpret_cast<const uint8_t*>(data), reinterpret_cast<const uint8_t*>(data) + size);
  file.reset();
  auto info = ReadJpegInfo(still.jpeg);
  if (!info.ok()) return info.status().WithContext(what);
  if (!info->has_end_marker)
    return DataLoss(what + ": the JPEG ends without an EOI marker after " + std::to_string(still.jpeg.size()) + " bytes (download cut short?)");
  still.width = info->width;
  still.height = info->height;

  still.settings["model"] = detected_.model;
  // Reads a setting through gp_camera_get_single_config, falling back to the whole config tree
  // for drivers without single-widget access. "" when the camera has no such widget, which is
  // not an error: not every body has every widget.
  bool single_supported = true, tree_loaded = false;
  WidgetPtr window;
  std::vector<std::string> all_widgets;
  auto read = [&](std::string_view setting) -> std::string {
    for (size_t i = 0; single_supported && i < Gphoto2WidgetNames(setting).size(); ++i) {
      CameraWidget* w = nullptr;
      const int rc = gp_camera_get_single_config(impl_->camera, Gphoto2WidgetNames(setting)[i].c_str(), &w, impl_->context);
      if (rc == GP_OK && w) {
        WidgetPtr owned(w);
        return WidgetValue(w);
      }
      if (rc == GP_ERROR_NOT_SUPPORTED) single_supported = false;
    }
    impl_->context_errors.clear();
    if (single_supported) return "";
    if (!tree_loaded) {
      tree_loaded = true;
      CameraWidget* w = nullptr;
      if (gp_camera_get_config(impl_->camera, &w, impl_->context) == GP_OK && w) {
        window.reset(w);
        CollectWidgetNames(w, &all_widgets);
      }
      impl_->context_errors.clear();
    }
    const std::string chosen = ChooseGphoto2Widget(setting, all_widgets);
    CameraWidget* child = nullptr;
    if (chosen.empty() || gp_widget_get_child_by_name(window.get(), chosen.c_str(), &child) != GP_OK || !child) return "";
    return WidgetValue(child);
  };
  const std::string iso = read("iso"), shutter = read("shutter"), aperture = read("aperture"), serial = read("serial");
  still.settings["iso"] = iso.empty() ? "unknown" : NormalizeIso(iso);
  still.settings["shutter"] = shutter.empty() ? "unknown" : NormalizeShutter(shutter);
  still.settings["aperture"] = aperture.empty() ? "unknown" : NormalizeAperture(aperture);
  if (!Trim(serial).empty()) still.settings["serial"] = Trim(serial);

  if (delete_from_camera && (impl_->abilities.file_operations & GP_FILE_OPERATION_DELETE)) {
    gp_camera_file_delete(impl_->camera, folder.c_str(), name.c_str(), impl_->context);
    impl_->context_errors.clear();
  }
  return still;
}

Result<std::unique_ptr<DslrSource>> OpenGphoto2Camera(const std::string& port) {
  HAIR_ASSIGN_OR_RETURN(std::unique_ptr<Gphoto2Camera> cam, Gphoto2Camera::Open(port));
  return std::unique_ptr<DslrSource>(std::move(cam));
}

}  // namespace hair::node
