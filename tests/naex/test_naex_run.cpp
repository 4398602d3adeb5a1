// The Naex-like baseline on the simulated robot (issue #15 item 3): HuskySim, RendererNode,
// SlamNode, NavNode and NaexNode in-process over memq:// in the small hall. It explores until no
// reachable frontier is left and comes back to the start without contact; its 2 cm map lies on
// the true surfaces; the map is placed with the localization pose only (a scan's sensor_position,
// the simulator's truth, is ignored) and the explorer never subscribes to GROUND_TRUTH_POSE.
#include "lcm/scene_util.hpp"
#include "navigation/nav_rig.hpp"

#include "ess/bridge/convert.hpp"
#include "ess/msgs/channels.hpp"
#include "ess/naex_job/naex_job.hpp"
#include "ess/nodes/app.hpp"
#include "ess/nodes/naex_node.hpp"
#include "ess/world/primitives.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>

using namespace ess;

namespace {

// The small hall (10 x 8 x 4 m) with its box in the middle, [1, 2] x [-1, 1] x [0, 1.5]: room on
// every side.
world::Scene hall() {
  auto s = test::smallHall(false);
  world::PlacedObject o;
  o.id = 0;
  o.name = "box";
  o.mesh = world::prim::boxMinMax(Eigen::Vector3d(1, -1, 0), Eigen::Vector3d(2, 1, 1.5));
  o.bounds = o.mesh.bounds();
  o.footprint = world::footprintOf(o.mesh);
  s.objects.push_back(o);
  return s;
}

// The distance of a point to the hall's surfaces: the shell (floor, roof, walls) and the box.
double surfaceDistance(const Eigen::Vector3f& p) {
  const double x = p.x(), y = p.y(), z = p.z();
  double d = std::min({std::abs(z), std::abs(4 - z), std::abs(x + 5), std::abs(5 - x), std::abs(y + 4), std::abs(4 - y)});
  // The box [1, 2] x [-1, 1] x [0, 1.5]: distance to its surface.
  const double dx = std::max({1 - x, 0.0, x - 2}), dy = std::max({-1 - y, 0.0, y - 1}), dz = std::max({0 - z, 0.0, z - 1.5});
  double box = std::sqrt(dx * dx + dy * dy + dz * dz);
  if (box == 0) box = std::min({x - 1, 2 - x, y + 1, 1 - y, 1.5 - z});  // inside
  return std::min(d, box);
}

nodes::NodesParams smallHallParams() {
  auto P = nodes::readNodesParams(std::string(ESS_SOURCE_DIR) + "/params/deploy/nodes.ini");
  P.sensors.lidar.h_res_deg = 1.0;  // a coarse LiDAR: the test runs in seconds
  P.sensors.lidar.v_res_deg = 2.0;
  P.start_x_m = -3.5;
  P.start_y_m = 0.0;
  P.naex.explorer.max_time_s = 0;
  P.naex.explorer.max_path_m = 0;
  P.naex.explorer.goal_timeout_s = 30;
  return P;
}

}  // namespace

TEST(NaexRunTest, ExploresTheSmallHallToNoFrontierAndReturnsWithItsMapOnTheSurfaces) {
  const auto scene = hall();
  const auto P = smallHallParams();
  const auto run = naexjob::simulateNaex(scene, scene, P, 600, "");
  const std::string summary = run.summary.dump(1);
  EXPECT_TRUE(run.done) << summary;
  EXPECT_EQ(run.stats.end_reason, "no reachable frontier") << summary;
  EXPECT_TRUE(run.stats.returned) << summary;
  ASSERT_FALSE(run.truth.empty());
  EXPECT_LT((run.truth.back().pose.translation().head<2>() - Eigen::Vector2d(-3.5, 0)).norm(), 0.8) << summary;
  EXPECT_EQ(run.collisions, 0u) << summary;
  EXPECT_GE(run.stats.goals, 2) << summary;
  EXPECT_GT(run.stats.path_m, 5.0) << summary;
  // The map: on the true surfaces within a few cm (localization error, range noise, 2 cm voxels).
  ASSERT_GT(run.map.size(), 5000u) << summary;
  std::vector<double> d;
  for (const auto& p : run.map) d.push_back(surfaceDistance(p));
  std::sort(d.begin(), d.end());
  EXPECT_LT(d[d.size() / 2], 0.015) << summary;
  EXPECT_LT(d[d.size() * 95 / 100], 0.04) << summary;
  // The box is mapped on all four sides (the far one seen only by going round it).
  int sides[4] = {0, 0, 0, 0};
  for (const auto& p : run.map) {
    if (p.z() < 0.1 || p.z() > 1.4 || surfaceDistance(p) > 0.03) continue;
    if (std::abs(p.x() - 1) < 0.03 && std::abs(p.y()) < 0.9) ++sides[0];
    if (std::abs(p.x() - 2) < 0.03 && std::abs(p.y()) < 0.9) ++sides[1];
    if (std::abs(p.y() + 1) < 0.03 && p.x() > 1.1 && p.x() < 1.9) ++sides[2];
    if (std::abs(p.y() - 1) < 0.03 && p.x() > 1.1 && p.x() < 1.9) ++sides[3];
  }
  for (int k = 0; k < 4; ++k) EXPECT_GT(sides[k], 20) << "side " << k << "\n" << summary;
  // Nobody but the evaluation read the ground truth.
  for (const auto* ch : {&run.explorer_channels, &run.nav_channels, &run.slam_channels}) {
    EXPECT_EQ(std::count(ch->begin(), ch->end(), std::string(msgs::kGroundTruthPose)), 0);
    EXPECT_EQ(std::count(ch->begin(), ch->end(), std::string(msgs::kLidarScan)), 1);
  }
  EXPECT_EQ(std::count(run.explorer_channels.begin(), run.explorer_channels.end(), std::string(msgs::kLocalizationPose)), 1);
}

TEST(NaexRunTest, ScansArePlacedAtTheLocalizationPoseOfTheirTimeNotAtTheirTruthPose) {
  lcm::LCM lcm("memq://");
  nodes::Bus bus(lcm, "test");
  nodes::SimClock clock(bus, {});
  auto P = smallHallParams();
  auto cfg = P.naex;
  cfg.map_x_min_m = -6, cfg.map_x_max_m = 6, cfg.map_y_min_m = -5, cfg.map_y_max_m = 5;
  nodes::NaexNode node(bus, cfg, {-2, 1});
  clock.publishTick();
  bus.drain();
  // A scan whose sensor_position (the simulator's truth) says (+3, -3): a wall 1.5 m ahead.
  auto scanAt = [](std::int64_t utime) { return test::wallAheadScan(1.5f, utime); };
  auto poseAt = [&](std::int64_t utime, double x, double y) { test::publishLocalizationPose(bus, utime, x, y); };
  // The scan first, then the localization's answer for its time (SlamNode's order), then a pose
  // of a later time that must not be used for it.
  bus.publish(msgs::kLidarScan, bridge::toLcm(scanAt(100000)));
  bus.drain();
  EXPECT_EQ(node.scansPlaced(), 0u);  // waits for its pose
  poseAt(100000, -2, 1);
  poseAt(200000, 0, 0);
  ASSERT_EQ(node.scansPlaced(), 1u);
  ASSERT_GT(node.map().size(), 5u);
  for (const auto& p : node.map().points()) {
    EXPECT_NEAR(p.x(), -0.5, 0.05);  // 1.5 m ahead of the localization pose (-2, 1)
    EXPECT_NEAR(p.y(), 1.0, 0.35);  // the wall seen over +-12 deg
  }
  // A scan between two poses is placed at the pose interpolated to its time (ScanPoseMatch:
  // (-1, 0.5) at 150 ms); one with no pose near its time (poses 0.7 s apart) is dropped.
  bus.publish(msgs::kLidarScan, bridge::toLcm(scanAt(150000)));
  bus.drain();
  EXPECT_EQ(node.scansPlaced(), 2u);
  poseAt(900000, 2, 2);
  bus.publish(msgs::kLidarScan, bridge::toLcm(scanAt(550000)));
  bus.drain();
  EXPECT_EQ(node.scansPlaced(), 2u);
  EXPECT_EQ(node.scansDropped(), 1u);
  const auto& ch = bus.subscribedChannels();
  EXPECT_EQ(std::count(ch.begin(), ch.end(), std::string(msgs::kGroundTruthPose)), 0);
  for (const auto& c : nodes::NaexNode::channels()) EXPECT_NE(c, msgs::kGroundTruthPose);
}
