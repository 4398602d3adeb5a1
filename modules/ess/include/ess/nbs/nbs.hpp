#pragma once
// The Next-Best-Scan phase of ESS (Sec. 3.4.4-3.4.7) and a frontier baseline (Sec. 2.6, Naex):
// pure decisions over the models; the mission that scans and moves is ess::mission::MissionCore.

#include "ess/common/params.hpp"
#include "ess/common/rng.hpp"
#include "ess/pk/grid2d_ops.hpp"
#include "ess/raycast/scanner_model.hpp"
#include "ess/raycast/state_grid.hpp"

#include <Eigen/Core>
#include <vector>

namespace ess::nbs {

struct NbsConfig {
  double neighbourhood_m = 6.0;     ///< m, half-size of the square sampled around the current SP
  int target_samples = 64;          ///< samples per neighbourhood: the step scales with its size
  int min_candidates = 8;           ///< fewer valid candidates: the neighbourhood is enlarged
  double enlarge_factor = 1.5;      ///< neighbourhood growth per enlargement
  int max_enlargements = 4;
  std::size_t low_gain = 1500;       ///< best gain under this: also the enlarged ring is sampled (0: off)
  double screen_res_deg = 2.0;      ///< deg, > gain_res_deg: candidates screened by a coarse gain first
  int screen_keep = 8;              ///< screening: the exact gain only for this many best coarse ones
  double disturbance_sigma_m = 1.0; ///< m, N(0, sigma^2) added to each sample (Sec. 3.4.4: N(0, 1))
  int retries = 5;                  ///< disturbances tried per sample
  double min_distance_m = 1.5;      ///< m, from the current SP
  double robot_radius_m = 0.6;      ///< m, the footprint that must be known and free
  double band_z_min_m = 0.1;        ///< m, footprint check band (as the projection)
  double band_z_max_m = 0.9;
  double gain_res_deg = 1.0;        ///< deg, gain ray resolution (eq. 3.6)
  double gain_z_min_m = 0.15;       ///< m, unknown voxels counted only in this height band
  double gain_z_max_m = 4.0;
  std::size_t min_gain = 50;        ///< stop (return to the start) below this gain
  std::uint64_t seed = 1;

  void checkValid() const;  ///< the ranges of declare()
};

/// Declares [nbs]. The footprint radius comes from [robot] and the footprint band from [pk]'s
/// projection band (set by the caller).
void declare(params::Schema& s, NbsConfig& c);

/// A position the scanner could be placed at, with its gain.
struct NbsCandidate {
  Eigen::Vector2d xy{Eigen::Vector2d::Zero()};
  std::size_t gain = 0;         ///< eq. 3.6 gain (0 when not evaluated)
  std::size_t screen_gain = 0;  ///< gain at screen_res_deg (screening on)
  bool evaluated = false;       ///< the exact gain was computed
  double path_m = 0;  ///< path length from the current SP on the known free grid
};

struct NbsDecision {
  bool found = false;  ///< a candidate with gain >= min_gain exists
  NbsCandidate best;
  std::vector<NbsCandidate> candidates;  ///< every valid candidate evaluated
  int enlargements = 0;
  double neighbourhood_m = 0;
};

/// The grid the robot may drive on, from the dynamic model: a cell is traversable when its
/// column in the band has no occupied voxel and at least one known-free voxel, inflated by the
/// robot radius (unknown and occupied cells are obstacles).
pk::Grid2D traversableGrid(const raycast::StateGrid& dynamic, const NbsConfig& cfg);

/// Gain (Sec. 3.4.5): rays at gain_res_deg over the scanner's field of view from `origin` through
/// `model` (free passes, occupied stops); each ray's first unknown voxel counts when its centre z
/// lies in the gain band and it is beyond the minimum range. Voxels hit by several rays count once.
std::size_t gain(const raycast::StateGrid& model, const Eigen::Vector3d& origin,
                 const std::vector<Eigen::Vector3f>& directions, double min_range_m, double max_range_m,
                 double z_min_m, double z_max_m);

/// One NBS decision (Sec. 3.4.4-3.4.6): samples around `current_xy` in `traversable` (reachable
/// from the current cell), evaluates the gain of each candidate in `static_model`, returns the best.
/// Fewer than min_candidates valid candidates: the neighbourhood grows by enlarge_factor and is
/// sampled anew (at most max_enlargements times). With low_gain > 0, a best gain under low_gain
/// also grows it, sampling only the new ring, while enlargements remain; the best of all wins.
/// With screen_res_deg > gain_res_deg the candidates (of each neighbourhood or ring) get a coarse
/// gain first and only the screen_keep best an exact one; the next SP is the best exact gain.
/// `region` (optional, min/max corners) restricts candidates to a model part (Sec. 3.4.7).
NbsDecision decideNextScan(const raycast::StateGrid& static_model, const pk::Grid2D& traversable,
                           const Eigen::Vector2d& current_xy, const raycast::ScannerModel& scanner,
                           const NbsConfig& cfg, Rng& rng, const Eigen::Vector4d* region = nullptr);

/// Frontier baseline (Naex-like): frontier cells are traversable cells next to a cell whose band
/// column is still unknown in `dynamic`; they are clustered (8-connected), each cluster's reward
/// is its size (cells), its cost the path length from the current cell; the goal is the cluster
/// cell nearest to its centroid of the cluster maximizing reward / (cost + 1 m). Returns false when
/// no frontier is reachable.
bool frontierGoal(const raycast::StateGrid& dynamic, const pk::Grid2D& traversable, const Eigen::Vector2d& current_xy,
                  const NbsConfig& cfg, Eigen::Vector2d& goal, double& path_m);

}  // namespace ess::nbs
