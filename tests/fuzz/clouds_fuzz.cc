// Fuzz target: the point cloud readers a user's files go through: PLY (common/io/ply.h) and PCD
// through PCL (server/export/point_cloud_file.h), both run on every input.
#include <cstddef>
#include <cstdint>

#include "common/io/ply.h"
#include "server/export/point_cloud_file.h"
#include "tests/fuzz/fuzz_support.h"

namespace {

void CheckCloud(const hair::PointCloud& c) {
  HAIR_FUZZ_CHECK(c.colors.empty() || c.colors.size() == c.size(), "colours are not one per point");
  HAIR_FUZZ_CHECK(c.normals.empty() || c.normals.size() == c.size(), "normals are not one per point");
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  if (auto ply = hair::ReadPly(hair::fuzz::WriteScratchFile("cloud.ply", {data, size})); ply.ok()) {
    CheckCloud(ply->cloud);
    for (const auto& t : ply->triangles)
      for (int v : t) HAIR_FUZZ_CHECK(v >= 0 && size_t(v) < ply->cloud.size(), "a face names a vertex the file does not have");
  }
  if (auto pcd = hair::ReadPointCloudFile(hair::fuzz::WriteScratchFile("cloud.pcd", {data, size})); pcd.ok()) {
    HAIR_FUZZ_CHECK(pcd->size() > 0, "an empty cloud was accepted");
    CheckCloud(*pcd);
  }
  return 0;
}
