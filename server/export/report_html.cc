#include "server/export/report_html.h"

#include <openssl/evp.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <sstream>

namespace hair {
namespace {

constexpr const char* kStyle = R"css(
body { font-family: system-ui, -apple-system, "Segoe UI", Roboto, sans-serif; margin: 0; color: #1d1f23; background: #f6f6f4; line-height: 1.45; }
header, main { max-width: 1280px; margin: 0 auto; padding: 0 24px; }
header { padding-top: 24px; }
h1 { font-size: 1.7em; margin: 0 0 6px; }
h2 { font-size: 1.3em; margin: 32px 0 10px; padding-bottom: 4px; border-bottom: 2px solid #d8d8d2; }
h3 { font-size: 1.05em; margin: 18px 0 6px; }
p.lead { margin: 2px 0; color: #4a4d55; }
nav { margin: 14px 0 0; font-size: 0.95em; }
nav a { margin-right: 14px; color: #2856a3; text-decoration: none; }
.missing { background: #fff3cd; border-left: 4px solid #e0a800; padding: 6px 10px; margin: 6px 0; }
.note { color: #555; font-size: 0.92em; margin: 2px 0; }
.grid { display: grid; grid-template-columns: repeat(auto-fit, minmax(380px, 1fr)); gap: 12px; }
figure { margin: 0; background: #fff; border: 1px solid #ddd; padding: 6px; }
figure img { width: 100%; height: auto; display: block; }
figcaption { font-size: 0.88em; color: #444; margin-top: 4px; }
table { border-collapse: collapse; margin: 6px 0 16px; background: #fff; font-size: 0.9em; }
caption { text-align: left; font-weight: 600; padding: 4px 0; }
th, td { border: 1px solid #d0d0cc; padding: 3px 8px; text-align: right; vertical-align: top; }
th { background: #ecece8; }
td:first-child, th:first-child { text-align: left; }
td.text { text-align: left; max-width: 640px; }
#cloud-canvas { background: #181a1e; cursor: grab; width: 100%; max-width: 900px; height: auto; display: block; }
@media print { #cloud-canvas, nav { display: none; } .grid { grid-template-columns: 1fr 1fr; } }
)css";

// The viewer: decodes the base64 Int16 positions and RGB bytes, and draws them z-buffered into an
// ImageData; dragging turns the cloud, the wheel zooms.
constexpr const char* kViewer = R"js(
(function () {
  function bytes(id) {
    var s = atob(document.getElementById(id).textContent.trim()), u = new Uint8Array(s.length);
    for (var i = 0; i < s.length; i++) u[i] = s.charCodeAt(i);
    return u;
  }
  var P = new Int16Array(bytes('cloud-points').buffer), C = bytes('cloud-colors');
  var n = P.length / 3, cv = document.getElementById('cloud-canvas'), ctx = cv.getContext('2d');
  var W = cv.width, H = cv.height, img = ctx.createImageData(W, H), px = new Uint32Array(img.data.buffer);
  var zb = new Float32Array(W * H), yaw = 0, pitch = 0, zoom = 1, bg = 0xff1e1a18;
  function draw() {
    var cy = Math.cos(yaw), sy = Math.sin(yaw), cp = Math.cos(pitch), sp = Math.sin(pitch);
    var s = Math.min(W, H) * 0.46 * zoom / 32767;
    px.fill(bg); zb.fill(-1e30);
    for (var i = 0; i < n; i++) {
      var x = P[3 * i], y = P[3 * i + 1], z = P[3 * i + 2];
      var x1 = cy * x + sy * z, z1 = -sy * x + cy * z;
      var y2 = cp * y - sp * z1, z2 = sp * y + cp * z1;
      var u = Math.round(W / 2 + s * x1), v = Math.round(H / 2 - s * y2);
      var c = 0xff000000 | (C[3 * i + 2] << 16) | (C[3 * i + 1] << 8) | C[3 * i];
      for (var dv = 0; dv < 2; dv++) for (var du = 0; du < 2; du++) {
        var a = u + du, b = v + dv;
        if (a < 0 || b < 0 || a >= W || b >= H) continue;
        var k = b * W + a;
        if (z2 > zb[k]) { zb[k] = z2; px[k] = c; }
      }
    }
    ctx.putImageData(img, 0, 0);
  }
  var drag = null;
  cv.addEventListener('pointerdown', function (e) { drag = [e.clientX, e.clientY]; cv.setPointerCapture(e.pointerId); });
  cv.addEventListener('pointerup', function () { drag = null; });
  cv.addEventListener('pointermove', function (e) {
    if (!drag) return;
    yaw += (e.clientX - drag[0]) * 0.01; pitch += (e.clientY - drag[1]) * 0.01;
    pitch = Math.max(-1.5, Math.min(1.5, pitch)); drag = [e.clientX, e.clientY]; draw();
  });
  cv.addEventListener('wheel', function (e) { e.preventDefault(); zoom *= e.deltaY < 0 ? 1.1 : 1 / 1.1; draw(); }, { passive: false });
  draw();
})();
)js";

void WriteImage(std::ostringstream& o, const ReportImage& im) {
  o << "<figure><img alt=\"" << HtmlEscape(im.caption) << "\" src=\"data:" << im.mime << ";base64," << Base64(im.data) << "\">";
  if (!im.caption.empty()) o << "<figcaption>" << HtmlEscape(im.caption) << "</figcaption>";
  o << "</figure>\n";
}

void WriteTable(std::ostringstream& o, const ReportTable& t) {
  o << "<table>";
  if (!t.caption.empty()) o << "<caption>" << HtmlEscape(t.caption) << "</caption>";
  o << "<thead><tr>";
  for (const auto& h : t.header) o << "<th>" << HtmlEscape(h) << "</th>";
  o << "</tr></thead><tbody>\n";
  for (const auto& row : t.rows) {
    o << "<tr>";
    for (const auto& cell : row) {
      const bool text = cell.size() > 40;
      o << (text ? "<td class=\"text\">" : "<td>") << HtmlEscape(cell) << "</td>";
    }
    o << "</tr>\n";
  }
  o << "</tbody></table>\n";
}

// The cloud centred on its bounding box and quantised to Int16 over its largest half-extent.
void WriteCloud(std::ostringstream& o, const ReportPage& page) {
  const auto& pts = page.cloud_points;
  Eigen::Vector3f lo = Eigen::Vector3f::Constant(std::numeric_limits<float>::max()), hi = -lo;
  for (const auto& p : pts) lo = lo.cwiseMin(p), hi = hi.cwiseMax(p);
  const Eigen::Vector3f centre = 0.5f * (lo + hi);
  const float half = std::max(1e-6f, 0.5f * (hi - lo).maxCoeff());
  std::vector<uint8_t> pos(pts.size() * 6), col(pts.size() * 3, 170);
  for (size_t i = 0; i < pts.size(); ++i) {
    for (int c = 0; c < 3; ++c) {
      const auto q = int16_t(std::lround(std::clamp((pts[i][c] - centre[c]) / half, -1.0f, 1.0f) * 32767.0f));
      pos[6 * i + 2 * c] = uint8_t(uint16_t(q) & 0xff);  // little-endian, as Int16Array reads it
      pos[6 * i + 2 * c + 1] = uint8_t(uint16_t(q) >> 8);
    }
    if (page.cloud_colors.size() == pts.size())
      for (int c = 0; c < 3; ++c) col[3 * i + c] = page.cloud_colors[i][c];
  }
  o << "<canvas id=\"cloud-canvas\" width=\"900\" height=\"640\"></canvas>\n";
  o << "<p class=\"note\">" << pts.size() << " points; drag to turn, wheel to zoom.</p>\n";
  o << "<script type=\"application/octet-stream\" id=\"cloud-points\">" << Base64(pos) << "</script>\n";
  o << "<script type=\"application/octet-stream\" id=\"cloud-colors\">" << Base64(col) << "</script>\n";
  o << "<script>" << kViewer << "</script>\n";
}

}  // namespace

std::string Base64(std::span<const uint8_t> bytes) {
  std::string out(4 * ((bytes.size() + 2) / 3) + 1, '\0');
  const int n = EVP_EncodeBlock(reinterpret_cast<unsigned char*>(out.data()), bytes.data(), int(bytes.size()));
  out.resize(size_t(std::max(n, 0)));
  return out;
}

std::string HtmlEscape(const std::string& text) {
  std::string out;
  out.reserve(text.size());
  for (char c : text) {
    switch (c) {
      case '&': out += "&amp;"; break;
      case '<': out += "&lt;"; break;
      case '>': out += "&gt;"; break;
      case '"': out += "&quot;"; break;
      case '\'': out += "&#39;"; break;
      default: out += c;
    }
  }
  return out;
}

std::string ReportHtml(const ReportPage& page) {
  std::ostringstream o;
  o << "<!DOCTYPE html>\n<html lang=\"en\"><head><meta charset=\"utf-8\">\n<meta name=\"viewport\" content=\"width=device-width, initial-scale=1\">\n"
    << "<title>" << HtmlEscape(page.title) << "</title>\n<style>" << kStyle << "</style></head>\n<body>\n<header><h1>" << HtmlEscape(page.title)
    << "</h1>\n";
  for (const auto& l : page.lead) o << "<p class=\"lead\">" << HtmlEscape(l) << "</p>\n";
  o << "<nav>";
  for (const auto& s : page.sections) o << "<a href=\"#" << HtmlEscape(s.id) << "\">" << HtmlEscape(s.title) << "</a>";
  o << "</nav></header>\n<main>\n";
  for (const auto& s : page.sections) {
    o << "<section id=\"" << HtmlEscape(s.id) << "\"><h2>" << HtmlEscape(s.title) << "</h2>\n";
    for (const auto& p : s.paragraphs) o << "<p>" << HtmlEscape(p) << "</p>\n";
    for (const auto& m : s.missing) o << "<p class=\"missing\">" << HtmlEscape(m) << "</p>\n";
    for (const auto& g : s.groups) {
      o << "<h3>" << HtmlEscape(g.title) << "</h3>\n";
      for (const auto& n : g.notes) o << "<p class=\"note\">" << HtmlEscape(n) << "</p>\n";
      o << "<div class=\"grid\">\n";
      for (const auto& im : g.images) WriteImage(o, im);
      o << "</div>\n";
    }
    if (s.cloud_viewer && !page.cloud_points.empty()) WriteCloud(o, page);
    if (!s.images.empty()) {
      o << "<div class=\"grid\">\n";
      for (const auto& im : s.images) WriteImage(o, im);
      o << "</div>\n";
    }
    for (const auto& t : s.tables) WriteTable(o, t);
    o << "</section>\n";
  }
  o << "</main>\n</body></html>\n";
  return o.str();
}

}  // namespace hair
