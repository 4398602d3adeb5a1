#pragma once
// The Prior-Knowledge phase of ESS (Sec. 3.3): from the digital twin to an ordered list of
// scanning positions. Pure computation: no files, no clock, no printing.

#include "ess/common/params.hpp"
#include "ess/common/progress.hpp"
#include "ess/pk/grid2d_ops.hpp"
#include "ess/pk/ordering.hpp"
#include "ess/pk/visibility.hpp"
#include "ess/raycast/scanner_model.hpp"
#include "ess/raycast/state_grid.hpp"

#include <cstdint>
#include <string>
#include <vector>

namespace ess::pk {

enum class VisibilityMode {
  TwoD,           ///< Sec. 3.3.2 on the 2D projection
  ThreeDForward,  ///< Sec. 3.3.3, rays of the scanner's direction set
  ThreeDExact,    ///< Sec. 3.3.3, the terrestrial scanner's exact voxel-to-SP special case
};
enum class FirstSp { Start, Best };

/// All PK parameters; defaults follow the thesis (Tab. 4.6) where it gives them.
struct PkConfig {
  // 2D projection and robot (Sec. 3.3.1)
  double projection_z_min_m = 0.1;   ///< m, lowest obstacle height projected
  double projection_z_max_m = 0.9;   ///< m, highest (robot height)
  double robot_radius_m = 0.6;       ///< m, footprint radius (Husky 0.99 x 0.67 m: half-diagonal 0.6)
  double inflation_margin_m = 0.1;   ///< m, safety margin added to the radius
  // candidates (SPCs)
  double candidate_step_m = 1.0;     ///< m, subsampling step
  double candidate_offset_m = 0.5;   ///< m, random offset in [-offset, offset] on each axis
  int candidate_retries = 5;         ///< disturbance attempts per sample
  std::uint64_t seed = 1;
  Eigen::Vector2d start_xy{Eigen::Vector2d::Zero()};  ///< m, robot start position
  // visibility
  VisibilityMode visibility = VisibilityMode::ThreeDForward;
  raycast::ScannerModel scanner = raycast::ScannerModel::terrestrial(0.1, 1.0);
  double forward_res_deg = 1.0;      ///< deg, direction-set step of ThreeDForward (eq. 3.6)
  int threads = 0;                   ///< workers of the 3D visibility, one candidate each (0: all cores)
  CircleMethod circle = CircleMethod::AngleIncrement;
  double circle_res_deg = 0.25;      ///< deg, angle increment of the 2D circle
  double count_z_min_m = -1e9;       ///< m, voxels counted for 3D coverage: centre z band
  double count_z_max_m = 1e9;
  // selection (Sec. 3.3.4) and division (Sec. 3.4.7)
  FirstSp first_sp = FirstSp::Start;
  int max_sps = 15;                  ///< in all (or per part when divided)
  std::size_t min_contribution = 1;  ///< stop when the best new cells/voxels are fewer
  int parts_x = 1, parts_y = 1;      ///< model division into parts_x * parts_y parts
  // ordering (Sec. 3.3.5)
  bool two_opt = true;

  /// Throws std::invalid_argument naming the parameter (the ranges of declare()).
  void checkValid() const;
};

/// Declares [pk]. The footprint radius ([robot]), the scanner ([scanner.terrestrial] and the
/// [robot] mount) and the start (the world's, or the plan's options) are set by the caller.
void declare(params::Schema& s, PkConfig& c);

enum class PkStatus {
  Ok,
  EmptyModel,        ///< the prior model has no occupied voxel
  StartOutside,      ///< the start lies outside the model
  StartOccupied,     ///< the start cell is an obstacle
  StartUnreachable,  ///< the start is free but inside the inflated obstacles (no room to drive)
  NoCandidates,      ///< no free reachable candidate was found
};
const char* toString(PkStatus s);

struct Candidate {
  Eigen::Vector2d xy{Eigen::Vector2d::Zero()};  ///< m
  Eigen::Vector2i cell{Eigen::Vector2i::Zero()};
  int part = 0;
  bool is_start = false;
};

struct ScanningPosition {
  int candidate = -1;         ///< index in PkResult::candidates
  Eigen::Vector2d xy{Eigen::Vector2d::Zero()};
  int selection_rank = 0;     ///< 0 = chosen first
  int order = 0;              ///< position in the final (2-opt or greedy) path, 0 = first
  std::size_t new_elements = 0;   ///< cells/voxels it adds to the union in selection order
  double cumulative_coverage = 0; ///< fraction of the universe covered after it, in path order
};

struct PkResult {
  PkStatus status = PkStatus::Ok;
  std::string message;  ///< human-readable reason when status != Ok
  Grid2D projection, inflated;
  std::vector<std::uint8_t> reachable;  ///< on `inflated`
  std::vector<Candidate> candidates;
  std::vector<BitSet> visibility;       ///< per candidate
  std::size_t universe = 0;             ///< cells (2D) or counted occupied voxels (3D)
  std::vector<ScanningPosition> sps;    ///< in path order
  std::vector<int> order_greedy, order_2opt;  ///< indices into the selected SPs (selection order)
  double path_length_greedy_m = 0, path_length_2opt_m = 0;
  std::vector<std::vector<Eigen::Vector2i>> path_cells;  ///< between consecutive SPs of `sps`
  double predicted_coverage = 0;        ///< |union| / universe
  BitSet covered;                       ///< the union
};

/// What the visibility step reports: (done, total) candidates.
/// `prior`: the prior model (occupied voxels; free elsewhere). Throws std::invalid_argument for an
/// invalid config; every planning failure is a status, not an exception.
/// `caster` (optional) replaces the dense ray caster for 3D visibility, e.g. OctoMap's castRay to
/// compare; it must cast in `prior`'s geometry.
PkResult runPkPhase(const raycast::StateGrid& prior, const PkConfig& config, const ProgressFn& progress = {},
                    const raycast::RayCaster* caster = nullptr);

/// Greedy maximum-coverage selection over candidate sets (exposed for tests): first the given
/// `first` (or the largest set when first < 0), then the largest contribution until `max_count`
/// or a contribution below `min_contribution`. Returns (candidate, contribution) pairs.
std::vector<std::pair<int, std::size_t>> selectGreedy(const std::vector<BitSet>& sets, int first, int max_count,
                                                      std::size_t min_contribution,
                                                      const std::vector<int>& allowed = {});

}  // namespace ess::pk
