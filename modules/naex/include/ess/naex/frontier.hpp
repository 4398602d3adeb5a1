#pragma once
// Frontiers of the traversability grid (Sec. 2.6, Naex): a frontier cell is a Free cell with an
// Unknown 4-neighbour; frontier cells are clustered (8-connected). The robot's reach is a Dijkstra
// over Free cells with at least the planner's margin of clearance (Unknown and tight cells are not
// entered); a cluster's goal is the reachable cell within goal_search_m of one of its cells that is
// nearest to the cluster's centroid. Its reward is its size (cells: the expected new area seen
// there), its cost the path to the goal; the chosen cluster maximizes
// reward^reward_exponent / (path_m + cost_offset_m). Cells within ignore_radius_m of a place in
// `ignore` (goals visited or failed) are no frontier.

#include "ess/navigation/grid.hpp"

#include <Eigen/Core>

#include <vector>

namespace ess::naex {

struct FrontierConfig {
  int min_cluster_cells = 4;     ///< smaller clusters are noise
  double margin_m = 0.75;        ///< clearance a reachable cell needs (the planner's: robot radius + margin + half a cell)
  double goal_search_m = 1.5;    ///< a cluster's goal lies within this of one of its cells
  double cost_offset_m = 2.0;    ///< added to the path cost (a near cluster does not win by its distance alone)
  double reward_exponent = 1.0;  ///< reward = cells^this
  double ignore_radius_m = 1.5;  ///< frontier cells this near a visited or failed goal are dropped
  double min_goal_distance_m = 0.5;  ///< a goal nearer than this to the robot is not taken (nothing to gain by it)
  void checkValid() const;
};

struct FrontierCluster {
  std::vector<int> cells;               ///< cell indices (iy * nx + ix)
  Eigen::Vector2d centroid{Eigen::Vector2d::Zero()};
  bool reachable = false;
  Eigen::Vector2d goal{Eigen::Vector2d::Zero()};
  double path_m = 0;                    ///< the Dijkstra distance to the goal
  double reward = 0, score = 0;
};

struct FrontierResult {
  std::vector<FrontierCluster> clusters;  ///< every cluster of at least min_cluster_cells
  int best = -1;                          ///< index of the chosen one (-1: no reachable frontier)
  std::size_t frontier_cells = 0;         ///< before the size filter
  std::size_t reachable_cells = 0;
  const FrontierCluster* chosen() const { return best < 0 ? nullptr : &clusters[static_cast<std::size_t>(best)]; }
};

/// Clearance field: navigation::clearance(grid, cap) (cap >= margin_m).
FrontierResult findFrontiers(const navigation::Grid& grid, const std::vector<float>& clearance, const Eigen::Vector2d& robot_xy,
                             const FrontierConfig& cfg, const std::vector<Eigen::Vector2d>& ignore = {});

/// The Dijkstra distances (m) from `from` over the cells findFrontiers may enter (inf: not
/// reachable); the start cell is entered whatever its clearance, and from a cell inside the
/// margin any non-obstacle neighbour with at least its clearance (leaving an obstacle, as the
/// planner allows).
std::vector<float> reachDistances(const navigation::Grid& grid, const std::vector<float>& clearance, const Eigen::Vector2d& from,
                                  double margin_m);

}  // namespace ess::naex
