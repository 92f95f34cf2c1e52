// Strand annotation file (v1): 2D strands drawn on the DSLR photos, root to tip, per station (thesis
// §4.3 manual path); also the form of `hair-strands trace`'s strands2d.json.
//
// Points are DSLR pixels: x right, y down, (0,0) the centre of the top-left pixel, so a point lies
// in the image when -0.5 <= x <= width - 0.5 and -0.5 <= y <= height - 0.5. Keys the parser does
// not know (for example "truth", written by `hair-eval annotate`) are ignored.
#pragma once

#include <array>
#include <filesystem>
#include <optional>
#include <string>
#include <vector>

#include "common/core/status.h"

namespace hair {

inline constexpr const char* kStrandAnnotationsFormat = "hair-rig strand annotations";
inline constexpr int kStrandAnnotationsVersion = 1;

struct AnnotatedStrand {
  int id = 0;                                    // unique within its view
  std::vector<std::array<double, 2>> points_px;  // DSLR pixels, root to tip, at least 2
};

struct AnnotationView {
  int station = 0;    // station id, >= 1, unique in the file
  std::string image;  // the photo, relative to the session folder ("station-1/dslr.jpg")
  int width = 0;      // photo size, pixels
  int height = 0;
  // Region the operator worked in: x, y, w, h in pixels, inside the photo. None: the whole photo.
  std::optional<std::array<int, 4>> crop_box;
  std::vector<AnnotatedStrand> strands;
};

struct StrandAnnotations {
  int version = kStrandAnnotationsVersion;
  std::string session;  // session name, may be empty
  std::vector<AnnotationView> views;
  // The view of a station, or nullptr.
  const AnnotationView* View(int station) const;
};

// Parses and validates; errors name the station, strand (index and id) and point (index).
Result<StrandAnnotations> ParseStrandAnnotations(const std::string& json_text);
// The checks ParseStrandAnnotations makes, on annotations built in memory.
Status ValidateStrandAnnotations(const StrandAnnotations& annotations);
std::string StrandAnnotationsToJson(const StrandAnnotations& annotations);
Result<StrandAnnotations> ReadStrandAnnotations(const std::filesystem::path& path);
// Validates, then writes atomically (file_util.h WriteFileAtomic).
Status WriteStrandAnnotations(const std::filesystem::path& path, const StrandAnnotations& annotations);

}  // namespace hair
