#pragma once
// `ess-world disturb`: a world directory -> a disturbed world directory (layout, world.ini,
// templates) and its ground-truth deviation CSV.

#include "ess/io/world_io.hpp"
#include "ess/world/disturb.hpp"

#include <string>

namespace ess::pipeline {

struct DisturbSummary {
  std::size_t num_objects = 0, num_selected = 0, num_shifted = 0, num_failed = 0;
  double max_offset_m = 0;
};

/// Writes out_dir/{layout.tsv, world.ini, templates/, ground_truth.csv, disturb.json} atomically.
DisturbSummary disturbWorld(const io::WorldFiles& world, const world::DisturbConfig& cfg,
                            const std::string& out_dir, bool overwrite);

}  // namespace ess::pipeline
