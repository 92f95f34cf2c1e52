// report.html (issue 14 item 4): one self-contained page a person opens in a browser, written
// from plain data: text, tables, images already encoded (JPEG/PNG, embedded as base64) and a
// point cloud for a small drag-to-rotate canvas viewer. No external links, scripts or fonts.
#pragma once

#include <Eigen/Core>
#include <array>
#include <cstdint>
#include <span>
#include <string>
#include <vector>

namespace hair {

struct ReportImage {
  std::string caption;        // under the image
  std::string mime;           // "image/jpeg" or "image/png"
  std::vector<uint8_t> data;  // the encoded file
};

struct ReportTable {
  std::string caption;
  std::vector<std::string> header;
  std::vector<std::vector<std::string>> rows;
};

// A block of a section: a station's pictures side by side, with its notes.
struct ReportGroup {
  std::string title;  // "Station 1"
  std::vector<std::string> notes;
  std::vector<ReportImage> images;
};

struct ReportSection {
  std::string id;                       // HTML anchor ("stations", "cloud", ...)
  std::string title;                    // heading
  std::vector<std::string> paragraphs;  // plain text, escaped
  std::vector<std::string> missing;     // "not available" notes, shown highlighted
  std::vector<ReportGroup> groups;
  std::vector<ReportTable> tables;
  bool cloud_viewer = false;  // draw ReportPage::cloud's canvas viewer here
  std::vector<ReportImage> images;
};

struct ReportPage {
  std::string title;
  std::vector<std::string> lead;  // lines under the title
  std::vector<ReportSection> sections;
  // The viewer's points (any frame, metres) and colours (empty: grey).
  std::vector<Eigen::Vector3f> cloud_points;
  std::vector<std::array<uint8_t, 3>> cloud_colors;
};

// The page, with a table of contents, every section in order, images as data: URIs.
std::string ReportHtml(const ReportPage& page);

// RFC 4648 base64 (OpenSSL's encoder).
std::string Base64(std::span<const uint8_t> bytes);

// Text made safe inside HTML elements and attributes.
std::string HtmlEscape(const std::string& text);

}  // namespace hair
