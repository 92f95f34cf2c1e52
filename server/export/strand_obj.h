// strands.obj (issue 14 item 2): the strands as Wavefront OBJ polylines, one `v` record per point
// and one `l` record per strand (root to tip), in metres, that MeshLab, CloudCompare and Blender
// open. The reader reads what the writer writes (and any OBJ of `v` and `l` records).
#pragma once

#include <filesystem>
#include <string>
#include <vector>

#include "common/core/status.h"
#include "common/core/types.h"

namespace hair {

// The OBJ text: a comment header (`# ` + each line of `comment`), then every point, then one
// polyline per strand of two or more points. Strands of fewer than two points are left out.
std::string StrandObjText(const std::vector<Strand>& strands, const std::string& comment);

// Writes StrandObjText atomically.
Status WriteStrandObj(const std::filesystem::path& path, const std::vector<Strand>& strands, const std::string& comment);

// Every `l` record as a strand (1-based and negative, relative, indices both). Errors: an index
// out of range, a malformed `v` or `l` record (the line named).
Result<std::vector<Strand>> ParseStrandObj(const std::string& text, const std::string& where);
Result<std::vector<Strand>> ReadStrandObj(const std::filesystem::path& path);

}  // namespace hair
