// An obstacle seen from afar (an overhang) is not cleared by floor seen from close by, where the
// LiDAR's vertical field of view does not reach the obstacle band above the cell; it is cleared
// by floor seen from farther away (the object moved), and unknown cells become free at any range.
#include "ess/navigation/grid.hpp"

#include <gtest/gtest.h>

using namespace ess::navigation;

TEST(GridClearing, FloorSeenFromCloseByDoesNotClearAKnownObstacle) {
  Grid g(-5, 5, -5, 5, 0.1);
  TraversabilityConfig cfg;
  cfg.clear_min_range_m = 1.5;
  const Eigen::Vector2d cell(1.05, 0.05);
  // From 4 m away: the arm at 1.8 m above the cell (and floor around it) -> obstacle.
  std::vector<Eigen::Vector3f> far{{1.05f, 0.05f, 1.8f}, {1.15f, 0.05f, 0.0f}, {0.95f, 0.05f, 0.0f}, {1.05f, 0.15f, 0.0f}, {1.05f, -0.05f, 0.0f}};
  merge(g, localTraversability(g, far, {-3.0, 0.0}, cfg));
  ASSERT_EQ(g.atPoint(cell), Cell::Obstacle);
  // From 0.8 m: only the floor under it is in view.
  std::vector<Eigen::Vector3f> near{{1.05f, 0.05f, 0.0f}, {2.05f, 0.05f, 0.0f}};
  merge(g, localTraversability(g, near, {0.25, 0.0}, cfg));
  EXPECT_EQ(g.atPoint(cell), Cell::Obstacle);
  EXPECT_EQ(g.atPoint({2.05, 0.05}), Cell::Free);  // unknown -> free, however near
  // From 3 m: floor only -> the obstacle has gone.
  merge(g, localTraversability(g, near, {-2.0, 0.0}, cfg));
  EXPECT_EQ(g.atPoint(cell), Cell::Free);
  // With 0 every floor view clears (the old behaviour).
  merge(g, localTraversability(g, far, {-3.0, 0.0}, cfg));
  cfg.clear_min_range_m = 0;
  merge(g, localTraversability(g, near, {0.25, 0.0}, cfg));
  EXPECT_EQ(g.atPoint(cell), Cell::Free);
}
