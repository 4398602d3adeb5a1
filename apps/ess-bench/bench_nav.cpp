#include "bench_nav.hpp"

#include "ess/navigation/planner.hpp"
#include "ess/navigation/reactive.hpp"
#include "ess/nodes/app.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <stdexcept>

namespace ess::bench {
namespace {
using Clock = std::chrono::steady_clock;
double ms(Clock::time_point a, Clock::time_point b) { return std::chrono::duration<double, std::milli>(b - a).count(); }
}  // namespace

Json benchNav(const std::string& source_dir) {
  const auto scene = nodes::loadScene(source_dir + "/datasets/worlds/factory");
  const auto map = nodes::CollisionMap::fromScene(scene, 2.5);
  navigation::Grid grid(scene.hall.x_min_m - 0.5, scene.hall.x_max_m + 0.5, scene.hall.y_min_m - 0.5, scene.hall.y_max_m + 0.5, 0.1);
  for (int j = 0; j < grid.ny(); ++j)
    for (int i = 0; i < grid.nx(); ++i)
      grid.set(i, j, map.collision(grid.centre(i, j), 0.0).empty() ? navigation::Cell::Free : navigation::Cell::Obstacle);
  const Eigen::Vector2d start = scene.hall.start_xy;
  navigation::PlannerConfig ours;
  ours.robot_radius_m = 0.45;
  navigation::PlannerConfig plain = ours;
  plain.cost_weight = 0;
  plain.use_heuristic = false;
  // The goal: the free place nearest to the corner opposite the start.
  const auto field = navigation::clearance(grid, 2.0);
  const Eigen::Vector2d corner(start.x() < 0 ? scene.hall.x_max_m - 1.5 : scene.hall.x_min_m + 1.5,
                               start.y() < 0 ? scene.hall.y_max_m - 1.5 : scene.hall.y_min_m + 1.5);
  Eigen::Vector2d goal = corner;
  double best = 1e18;
  for (int j = 0; j < grid.ny(); ++j)
    for (int i = 0; i < grid.nx(); ++i) {
      const auto c = grid.centre(i, j);
      if (field[static_cast<std::size_t>(j) * grid.nx() + i] < 1.0) continue;
      if ((c - corner).norm() < best) { best = (c - corner).norm(); goal = c; }
    }
  auto timed = [&](const navigation::PlannerConfig& cfg, navigation::PlanResult& out) {
    double best_ms = 1e18;
    for (int k = 0; k < 5; ++k) {
      const auto t0 = Clock::now();
      out = navigation::planPath(grid, start, goal, cfg);
      best_ms = std::min(best_ms, ms(t0, Clock::now()));
    }
    if (!out.ok()) throw std::runtime_error("bench nav: no path: " + out.reason);
    return best_ms;
  };
  navigation::PlanResult r_ours, r_plain;
  const double t_ours = timed(ours, r_ours), t_plain = timed(plain, r_plain);
  auto minClear = [&](const navigation::PlanResult& r) {
    double m = 1e9;
    for (const auto& p : r.path) m = std::min(m, navigation::clearanceAt(grid, field, p));
    return m;
  };
  // The reactive step along our path, a kinematic robot at 10 Hz.
  navigation::ReactiveConfig rc;
  navigation::ReactiveFollower f(rc);
  f.follow(r_ours.path, 0.3);
  Eigen::Vector3d pose(start.x(), start.y(), 0);
  double v = 0, w = 0;
  std::vector<double> step_ms;
  std::size_t obstacle_points = 0;
  const double dt = 0.1;
  for (int k = 0; k < 600; ++k) {
    navigation::ReactiveInput in;
    in.time_s = k * dt;
    in.pose = pose;
    in.v_mps = v;
    in.w_radps = w;
    const double c = std::cos(pose.z()), s = std::sin(pose.z()), R = rc.ref_distance_m;
    const int kk = static_cast<int>(R / grid.resolution()), i0 = grid.ix(pose.x()), j0 = grid.iy(pose.y());
    for (int j = std::max(0, j0 - kk); j <= std::min(grid.ny() - 1, j0 + kk); ++j)
      for (int i = std::max(0, i0 - kk); i <= std::min(grid.nx() - 1, i0 + kk); ++i)
        if (grid.at(i, j) == navigation::Cell::Obstacle) {
          const Eigen::Vector2d d = grid.centre(i, j) - pose.head<2>();
          if (d.norm() < R) in.obstacles.emplace_back(c * d.x() + s * d.y(), -s * d.x() + c * d.y());
        }
    obstacle_points += in.obstacles.size();
    const auto t0 = Clock::now();
    const auto out = f.step(in);
    step_ms.push_back(ms(t0, Clock::now()));
    if (out.state != navigation::ReactiveState::Navigating) break;
    v = out.v_mps;
    w = out.w_radps;
    pose.z() += w * dt;
    pose.x() += v * std::cos(pose.z()) * dt;
    pose.y() += v * std::sin(pose.z()) * dt;
  }
  std::vector<double> sorted = step_ms;
  std::sort(sorted.begin(), sorted.end());
  double mean = 0;
  for (double x : step_ms) mean += x;
  mean /= static_cast<double>(std::max<std::size_t>(1, step_ms.size()));
  Json j = Json::object();
  j["nav.grid_cells"] = static_cast<double>(grid.nx()) * grid.ny();
  j["nav.plan_ms"] = t_ours;
  j["nav.plan_target_ms"] = 100.0;
  j["nav.plan_expanded"] = static_cast<double>(r_ours.expanded);
  j["nav.baseline_dijkstra_ms"] = t_plain;
  j["nav.path_length_m"] = r_ours.length_m;
  j["nav.shortest_length_m"] = r_plain.length_m;
  j["nav.length_ratio"] = r_ours.length_m / r_plain.length_m;
  j["nav.path_min_clearance_m"] = minClear(r_ours);
  j["nav.shortest_min_clearance_m"] = minClear(r_plain);
  j["nav.straight_line_m"] = (goal - start).norm();
  j["nav.reactive_steps"] = static_cast<double>(step_ms.size());
  j["nav.reactive_step_ms"] = mean;
  j["nav.reactive_step_p95_ms"] = sorted.empty() ? 0.0 : sorted[sorted.size() * 95 / 100];
  j["nav.reactive_step_target_ms"] = 5.0;
  j["nav.reactive_obstacle_points"] = static_cast<double>(obstacle_points) / static_cast<double>(std::max<std::size_t>(1, step_ms.size()));
  j["nav.reactive_driven_m"] = (pose.head<2>() - start).norm();
  return j;
}

}  // namespace ess::bench
