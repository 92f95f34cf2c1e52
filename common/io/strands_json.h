// strands.json: the pipeline's strands, per stage, with provenance (DESIGN §5). Metres.
#pragma once

#include <filesystem>
#include <map>
#include <string>
#include <vector>

#include "common/core/status.h"
#include "common/core/types.h"

namespace hair {

struct StrandRecord {
  int id = 0;
  int view = 0;            // station the strand came from, 0 for merged
  std::string provenance;  // "manual", "auto", "connected", ...
  Strand strand;
  // The strand's first this much arc length was extrapolated, not observed: the root's extension
  // onto the scalp (server/hair/roots.h). Metres, >= 0; written only when > 0.
  double extrapolated_root_m = 0;
};

struct StrandSet {
  // Stage name ("2d", "lifted", "connected", "smoothed", "final", ...) to strands, in pipeline order.
  std::vector<std::pair<std::string, std::vector<StrandRecord>>> stages;
  const std::vector<StrandRecord>* Stage(const std::string& name) const;
};

Status WriteStrandsJson(const std::filesystem::path& path, const StrandSet& set);
Result<StrandSet> ReadStrandsJson(const std::filesystem::path& path);

}  // namespace hair
