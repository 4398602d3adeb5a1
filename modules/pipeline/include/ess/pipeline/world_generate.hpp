#pragma once
// `ess-world generate`: a world directory -> mesh, reference cloud, voxel model, OctoMap,
// 2D projection, pictures and manifest.json, written atomically into one output directory.

#include "ess/common/params.hpp"
#include "ess/common/json.hpp"
#include "ess/common/progress.hpp"
#include "ess/io/world_io.hpp"

#include <cstdint>
#include <functional>
#include <string>

namespace ess::pipeline {

struct GenerateOptions {
  double resolution_m = 0.1;           ///< voxel edge, m (thesis: 0.1 factory, 0.02 cell)
  double density_per_m2 = 10000.0;     ///< reference cloud density, points / m^2 (1 / cm^2)
  double projection_z_min_m = 0.1;     ///< 2D projection band, m (Sec. 3.3.1)
  double projection_z_max_m = 0.9;
  std::uint64_t seed = 1;              ///< surface sampling seed
  bool write_cloud_ply = true;         ///< also write the reference cloud as PLY (PCD always)
  bool skip_hidden_bottoms = true;     ///< do not sample downward faces resting on the floor
  bool overwrite = false;              ///< replace an existing output directory

  /// Throws std::invalid_argument for a value out of its declared range, an empty z band.
  void checkValid() const;
};

/// Declares [generate] (params/world.ini).
void declare(params::Schema& s, GenerateOptions& o);

/// Progress of a named step.
using StepProgress = std::function<void(const std::string& step, std::size_t done, std::size_t total)>;

/// Generates every output of a world into `out_dir` (created atomically: on any failure nothing
/// is left behind). Returns the manifest that was written as manifest.json.
Json generateWorld(const io::WorldFiles& world, const std::string& out_dir, const GenerateOptions& opt,
                   const StepProgress& progress = {});

}  // namespace ess::pipeline

namespace ess::pipeline {
/// Reads the [generate] section of an INI file (params/world.ini) over `defaults`. Throws
/// ess::ParseError naming the file for a value that is not a number, and std::invalid_argument
/// (through checkValid) for out-of-range values.
GenerateOptions readGenerateOptions(const std::string& ini_path, GenerateOptions defaults = {});
}  // namespace ess::pipeline
