#pragma once
// The simulated platform for the navigation tests, in-process over memq://: the clock, the exact
// Husky (its collisions counted), the Embree LiDAR through ess-renderer's node, a localization
// stand-in (a TEST FIXTURE: the Husky's pose plus seeded noise republished as LOCALIZATION_POSE,
// standing in for issue #12's localization), ess-nav's node, and recorders of what it answers.

#include "../lcm/rigs.hpp"
#include "ess/bridge/convert.hpp"
#include "ess/common/rng.hpp"
#include "ess/msgs/channels.hpp"
#include "ess/nodes/app.hpp"
#include "ess/nodes/nav.hpp"
#include "ess/nodes/renderer.hpp"
#include "ess/sensors/embree_lidar.hpp"
#include "ess/world/primitives.hpp"

#include <ess_msgs/nav_goal_t.hpp>
#include <ess_msgs/nav_status_t.hpp>
#include <ess_msgs/velocity_cmd_t.hpp>

#include <functional>
#include <memory>

namespace ess::test {

/// A 3 x 90 LiDAR sweep that sees a wall `range_m` ahead (7 columns around azimuth 0) and whose
/// sensor_position (the simulator's truth) says (+3, -3): where a node that read the truth would
/// put the wall.
inline sensors::RangeImage wallAheadScan(float range_m, std::int64_t utime = 0) {
  sensors::RangeImage r;
  r.utime = utime;
  r.rows = 3;
  r.cols = 90;
  r.elevation_rad = {-0.1f, 0.0f, 0.1f};
  r.range_m.assign(270, 0.f);
  for (int row = 0; row < 3; ++row)
    for (int col = -3; col <= 3; ++col) {
      const int c = (col + 90) % 90;
      r.range_m[static_cast<std::size_t>(row) * 90 + c] = range_m / std::cos(r.elevation_rad[row]) / std::cos(c * 2 * M_PI / 90);
    }
  r.sensor_pose_world = bridge::fromPlanar(3, -3, 1.0, 0.8);
  return r;
}

/// Publishes a LOCALIZATION_POSE at (x, y), heading 0, stamped `utime`, and handles it.
inline void publishLocalizationPose(nodes::Bus& bus, std::int64_t utime, double x, double y) {
  bridge::PoseWithCov p;
  p.utime = utime;
  p.pose = bridge::fromPlanar(x, y, 0);
  bus.publish(msgs::kLocalizationPose, bridge::toLcm(p));
  bus.drain();
}

/// TEST FIXTURE standing in for the localization (issue #12): GROUND_TRUTH_POSE + N(0, 1 cm) in
/// x, y and N(0, 0.2 deg) in yaw, published as LOCALIZATION_POSE. `paused`: nothing is published
/// (a localization that stopped: the pose goes stale).
class LocalizationStandIn {
 public:
  explicit LocalizationStandIn(nodes::Bus& bus, std::uint64_t seed = 7) : bus_(bus), rng_(seed) {
    bus_.subscribe<ess_msgs::pose_cov_t>(msgs::kGroundTruthPose, [this](const ess_msgs::pose_cov_t& m) {
      if (paused) return;
      bridge::PoseWithCov p = *bridge::fromLcm(m);
      const Eigen::Vector3d xyz = bridge::toPlanar(p.pose);
      p.pose = bridge::fromPlanar(xyz.x() + 0.01 * rng_.normal(), xyz.y() + 0.01 * rng_.normal(), xyz.z() + 0.0035 * rng_.normal());
      p.covariance.setZero();
      p.covariance.diagonal() << 1e-4, 1e-4, 1e-4, 1e-4, 1e-4, 1.2e-5;
      bus_.publish(msgs::kLocalizationPose, bridge::toLcm(p));
    });
  }
  bool paused = false;

 private:
  nodes::Bus& bus_;
  Rng rng_;
};

/// A LiDAR that renders one of two scenes (a corridor open, then blocked).
class SwitchableLidar : public sensors::LidarSource {
 public:
  SwitchableLidar(sensors::LidarSource& a, sensors::LidarSource& b) : a_(a), b_(b) {}
  void render(const Eigen::Isometry3d& pose, sensors::RangeImage& out) override { (second ? b_ : a_).render(pose, out); }
  int rows() const override { return a_.rows(); }
  int cols() const override { return a_.cols(); }
  bool second = false;

 private:
  sensors::LidarSource &a_, &b_;
};

inline nodes::NavConfig navConfig(const world::Scene& s) {
  nodes::NavConfig c;
  c.map_x_min_m = s.hall.x_min_m - 0.5;
  c.map_x_max_m = s.hall.x_max_m + 0.5;
  c.map_y_min_m = s.hall.y_min_m - 0.5;
  c.map_y_max_m = s.hall.y_max_m + 0.5;
  c.planner.robot_radius_m = 0.45;
  c.lidar_height_m = 0.8;
  c.goal_timeout_s = 120;
  return c;
}

/// A box object (a wall, a barrier) in a scene.
inline void addBox(world::Scene& s, const std::string& name, Eigen::Vector3d lo, Eigen::Vector3d hi) {
  world::PlacedObject o;
  o.id = static_cast<int>(s.objects.size());
  o.name = name;
  o.mesh = world::prim::boxMinMax(lo, hi);
  o.bounds = o.mesh.bounds();
  o.footprint = world::footprintOf(o.mesh);
  s.objects.push_back(o);
}

struct NavRig : Rig {
  world::Scene scene;
  std::unique_ptr<sim::MeshScene> mesh, mesh2;
  std::unique_ptr<sensors::EmbreeLidar> lidar, lidar2;
  std::unique_ptr<SwitchableLidar> switchable;
  nodes::CollisionMap map;
  std::unique_ptr<nodes::HuskySim> husky;
  std::unique_ptr<nodes::RendererNode> renderer;
  std::unique_ptr<LocalizationStandIn> loc;
  std::unique_ptr<nodes::NavNode> nav;
  std::vector<ess_msgs::nav_status_t> status;
  std::vector<ess_msgs::velocity_cmd_t> cmds;
  double min_margin_m = 1e9;  ///< the smallest clearance of the base's disc to the hall and objects
  /// With `wall_clock`: ess-nav's node runs on the wall clock (as in the field), read from wall_us
  /// (an injected clock, starting far from the simulated time), which step() advances by 10 ms a
  /// step (unless wall_frozen) and polls; the simulator keeps its SIM_CLOCK.
  bool wall_clock = false, wall_frozen = false;
  std::int64_t wall_us = 7'000'000'000;

  /// `blocked`: a second scene the LiDAR shows once switchable->second is set.
  NavRig(world::Scene s, Eigen::Vector3d start, const world::Scene* blocked = nullptr, std::function<void(nodes::CollisionMap&)> extra = {},
         bool on_wall_clock = false)
      : scene(std::move(s)), wall_clock(on_wall_clock) {
    mesh = std::make_unique<sim::MeshScene>(sim::MeshScene::fromScene(scene));
    lidar = std::make_unique<sensors::EmbreeLidar>(*mesh, sim::ScanSpec::lidar(2.0, 2.0), false, 1);
    sensors::LidarSource* src = lidar.get();
    if (blocked) {
      mesh2 = std::make_unique<sim::MeshScene>(sim::MeshScene::fromScene(*blocked));
      lidar2 = std::make_unique<sensors::EmbreeLidar>(*mesh2, sim::ScanSpec::lidar(2.0, 2.0), false, 1);
      switchable = std::make_unique<SwitchableLidar>(*lidar, *lidar2);
      src = switchable.get();
    }
    map = nodes::CollisionMap::fromScene(blocked ? *blocked : scene);
    if (extra) extra(map);
    auto hc = exactHusky(start);
    hc.cmd_timeout_us = 500000;
    husky = std::make_unique<nodes::HuskySim>(bus, hc, map);
    nodes::RendererConfig rc;
    rc.lidar_height_m = 0.8;
    renderer = std::make_unique<nodes::RendererNode>(bus, rc, *src);
    loc = std::make_unique<LocalizationStandIn>(bus);
    auto nc = navConfig(scene);
    if (wall_clock) nc.clock.source = nodes::ClockSource::Wall;
    nav = std::make_unique<nodes::NavNode>(bus, nc, [this] { return wall_us; });
    bus.subscribe<ess_msgs::nav_status_t>(msgs::kNavStatus, [this](const ess_msgs::nav_status_t& m) { status.push_back(m); });
    bus.subscribe<ess_msgs::velocity_cmd_t>(msgs::kCmdVel, [this](const ess_msgs::velocity_cmd_t& m) { cmds.push_back(m); });
  }
  void step(int n = 1) {
    for (int i = 0; i < n; ++i) {
      tick();
      if (wall_clock) {
        if (!wall_frozen) wall_us += 10000;
        nav->time().poll();
        bus.drain();
      }
      const auto& st = husky->base().state();
      for (double m = 0.0; m < 0.3; m += 0.01)
        if (!map.collision(st.gt_pose.head<2>(), 0.45 + m).empty()) {
          min_margin_m = std::min(min_margin_m, m);
          break;
        }
    }
  }
  void goal(std::int64_t id, double x, double y, double tol = 0.3) {
    ess_msgs::nav_goal_t g;
    g.version = g.kVersion;
    g.utime = clock.nowUs();
    g.goal_id = id;
    g.x_m = x;
    g.y_m = y;
    g.tolerance_m = tol;
    bus.publish(msgs::kNavGoal, g);
    bus.drain();
  }
  /// The last status of goal `id` (nullptr: none).
  const ess_msgs::nav_status_t* last(std::int64_t id) const {
    for (auto it = status.rbegin(); it != status.rend(); ++it)
      if (it->goal_id == id) return &*it;
    return nullptr;
  }
  /// Steps until goal `id` ends (REACHED, FAILED, CANCELLED) or `max_s` of simulated time pass.
  const ess_msgs::nav_status_t* runGoal(std::int64_t id, double max_s) {
    for (int k = 0; k < static_cast<int>(max_s * 100); ++k) {
      step();
      const auto* s = last(id);
      if (s && s->state != ess_msgs::nav_status_t::ACTIVE) return s;
    }
    return last(id);
  }
};

}  // namespace ess::test
