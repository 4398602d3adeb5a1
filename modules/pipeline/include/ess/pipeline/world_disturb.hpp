#pragma once
// `ess-world disturb`: a world directory -> a disturbed world directory (layout, world.ini,
// templates) and its ground-truth deviation CSV.

#include "ess/io/world_io.hpp"
#include "ess/world/disturb.hpp"

#include <string>

namespace ess::pipeline {

struct DisturbSummary {
  std::size_t num_objects = 0, num_selected = 0, num_shifted = 0, num_failed = 0;
  std::size_t num_removed = 0, num_reposed = 0, num_added = 0;  ///< the 'real' preset
  double max_offset_m = 0;
};

/// Writes out_dir/{layout.tsv, world.ini, templates/, ground_truth.csv, disturb.json} atomically;
/// the 'real' preset also the re-posed and unknown templates, ground_truth.csv's removed and
/// reposed columns, added.csv and reposed.csv (docs/world-format.md).
DisturbSummary disturbWorld(const io::WorldFiles& world, const world::DisturbConfig& cfg,
                            const std::string& out_dir, bool overwrite);

}  // namespace ess::pipeline
