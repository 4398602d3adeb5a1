#include "bench_nav.hpp"

#include "ess/navigation/planner.hpp"
#include "ess/navigation/reactive.hpp"
#include "ess/nodes/app.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <functional>
#include <limits>
#include <queue>
#include <stdexcept>

namespace ess::bench {
namespace {
using Clock = std::chrono::steady_clock;
double ms(Clock::time_point a, Clock::time_point b) { return std::chrono::duration<double, std::milli>(b - a).count(); }

// The previous planner (before the field was kept between plans): the clearance by a Dijkstra
// transform on a priority queue and the A* on doubles, both per plan. Only the baseline.
navigation::PlanResult previousPlanPath(const navigation::Grid& grid, const Eigen::Vector2d& start, const Eigen::Vector2d& goal,
                                        const navigation::PlannerConfig& cfg) {
  using navigation::Cell;
  navigation::PlanResult r;
  const double margin = cfg.robot_radius_m + cfg.extra_margin_m + 0.5 * grid.resolution();
  const int nx = grid.nx(), ny = grid.ny();
  std::vector<float> field(static_cast<std::size_t>(nx) * ny, static_cast<float>(margin + cfg.cost_distance_m + grid.resolution()));
  {
    using Item = std::pair<float, int>;
    std::priority_queue<Item, std::vector<Item>, std::greater<Item>> q;
    for (int j = 0; j < ny; ++j)
      for (int i = 0; i < nx; ++i)
        if (grid.at(i, j) == Cell::Obstacle) {
          field[static_cast<std::size_t>(j) * nx + i] = 0.f;
          q.push({0.f, j * nx + i});
        }
    const float res = static_cast<float>(grid.resolution()), diag = res * std::sqrt(2.f);
    while (!q.empty()) {
      const auto [dc, c] = q.top();
      q.pop();
      if (dc > field[static_cast<std::size_t>(c)]) continue;
      for (int dy = -1; dy <= 1; ++dy)
        for (int dx = -1; dx <= 1; ++dx) {
          const int a = c % nx + dx, b = c / nx + dy;
          if ((!dx && !dy) || a < 0 || b < 0 || a >= nx || b >= ny) continue;
          const float nd = dc + ((dx && dy) ? diag : res);
          float& t = field[static_cast<std::size_t>(b) * nx + a];
          if (nd < t) {
            t = nd;
            q.push({nd, b * nx + a});
          }
        }
    }
  }
  const int s = grid.iy(start.y()) * nx + grid.ix(start.x()), g = grid.iy(goal.y()) * nx + grid.ix(goal.x());
  const double res = grid.resolution();
  auto h = [&](int c) {
    const double dx = std::abs(c % nx - g % nx) * res, dy = std::abs(c / nx - g / nx) * res;
    return std::max(dx, dy) + (std::sqrt(2.0) - 1.0) * std::min(dx, dy);
  };
  std::vector<double> cost(field.size(), std::numeric_limits<double>::infinity());
  std::vector<int> parent(field.size(), -1);
  using Item = std::pair<double, int>;
  std::priority_queue<Item, std::vector<Item>, std::greater<Item>> q;
  cost[static_cast<std::size_t>(s)] = 0;
  q.push({h(s), s});
  while (!q.empty()) {
    const auto [f, c] = q.top();
    q.pop();
    const double cc = cost[static_cast<std::size_t>(c)];
    if (f > cc + h(c) + 1e-9) continue;
    ++r.expanded;
    if (c == g) { r.status = navigation::PlanStatus::Ok; break; }
    const float cl_here = field[static_cast<std::size_t>(c)];
    for (int dy = -1; dy <= 1; ++dy)
      for (int dx = -1; dx <= 1; ++dx) {
        const int a = c % nx + dx, b = c / nx + dy;
        if ((!dx && !dy) || a < 0 || b < 0 || a >= nx || b >= ny) continue;
        const int n = b * nx + a;
        const float cl = field[static_cast<std::size_t>(n)];
        if (cl <= 0.f || (cl < margin && !(cl_here < margin && cl >= cl_here))) continue;
        const double t = std::clamp(1.0 - (cl - margin) / cfg.cost_distance_m, 0.0, 1.0);
        const double nc = cc + ((dx && dy) ? res * std::sqrt(2.0) : res) * (1.0 + cfg.cost_weight * t);
        if (nc < cost[static_cast<std::size_t>(n)]) {
          cost[static_cast<std::size_t>(n)] = nc;
          parent[static_cast<std::size_t>(n)] = c;
          q.push({nc + h(n), n});
        }
      }
  }
  if (!r.ok()) return r;
  std::vector<int> cells;
  for (int c = g; c != -1; c = parent[static_cast<std::size_t>(c)]) cells.push_back(c);
  std::reverse(cells.begin(), cells.end());
  r.path.push_back(start);
  for (std::size_t k = 1; k + 1 < cells.size(); ++k) r.path.push_back(grid.centre(cells[k] % nx, cells[k] / nx));
  r.path.push_back(goal);
  for (std::size_t k = 1; k < r.path.size(); ++k) r.length_m += (r.path[k] - r.path[k - 1]).norm();
  return r;
}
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
  // Ours: the planner keeps its clearance field and step costs between plans (computed once per
  // map, then where the map changed); the plan itself is the A* search alone.
  navigation::Planner planner(ours), dijkstra(plain);
  auto best5 = [](const auto& f) {
    double b = 1e18;
    for (int k = 0; k < 5; ++k) {
      const auto t0 = Clock::now();
      f();
      b = std::min(b, ms(t0, Clock::now()));
    }
    return b;
  };
  const double t_field = best5([&] { planner.setMap(grid); planner.refresh(grid); });
  // A local grid's update (a scan merged: its 8 m window around the start changed).
  const int kr = 80, si = grid.ix(start.x()), sj = grid.iy(start.y());
  const navigation::CellWindow local{std::max(0, si - kr), std::max(0, sj - kr), std::min(grid.nx() - 1, si + kr), std::min(grid.ny() - 1, sj + kr)};
  const std::size_t before = planner.cellsRecomputed();
  const double t_update = best5([&] { planner.mapChanged(local); planner.refresh(grid); });
  const double update_cells = static_cast<double>(planner.cellsRecomputed() - before) / 5.0;
  navigation::PlanResult r_ours, r_plain, r_prev;
  const double t_ours = best5([&] { r_ours = planner.plan(grid, start, goal); });
  dijkstra.refresh(grid);
  const double t_plain = best5([&] { r_plain = dijkstra.plan(grid, start, goal); });
  // The previous implementation (the clearance by a Dijkstra transform and the A* on doubles, both
  // per plan), kept here as the baseline.
  const double t_prev = best5([&] { r_prev = previousPlanPath(grid, start, goal, ours); });
  if (!r_ours.ok() || !r_plain.ok() || !r_prev.ok()) throw std::runtime_error("bench nav: no path: " + r_ours.reason + r_plain.reason + r_prev.reason);
  auto minClear = [&](const navigation::PlanResult& r) {
    double m = 1e9;
    for (const auto& p : r.path) m = std::min(m, navigation::clearanceAt(grid, field, p));
    return m;
  };
  // The reactive step along our path, a kinematic robot at 10 Hz: ours (the obstacle cells'
  // boundary, no clearance diagram) and the previous setting (every obstacle cell, MRPT's exact
  // clearance) in the same run.
  struct Drive {
    std::vector<double> step_ms;
    double points = 0, driven_m = 0, min_clear_m = 1e9;
    bool reached = false;
  };
  auto drive = [&](bool previous) {
    Drive d;
    navigation::ReactiveConfig rc;
    rc.evaluate_clearance = previous;
    navigation::ReactiveFollower f(rc);
    f.follow(r_ours.path, 0.3);
    Eigen::Vector3d pose(start.x(), start.y(), 0);
    double v = 0, w = 0;
    const double dt = 0.1;
    navigation::ReactiveInput in;
    for (int k = 0; k < 600; ++k) {
      in.time_s = k * dt;
      in.pose = pose;
      in.v_mps = v;
      in.w_radps = w;
      if (previous) {
        in.obstacles.clear();
        const double c = std::cos(pose.z()), s = std::sin(pose.z()), R = rc.ref_distance_m;
        const int kk = static_cast<int>(R / grid.resolution()), i0 = grid.ix(pose.x()), j0 = grid.iy(pose.y());
        for (int j = std::max(0, j0 - kk); j <= std::min(grid.ny() - 1, j0 + kk); ++j)
          for (int i = std::max(0, i0 - kk); i <= std::min(grid.nx() - 1, i0 + kk); ++i)
            if (grid.at(i, j) == navigation::Cell::Obstacle) {
              const Eigen::Vector2d dd = grid.centre(i, j) - pose.head<2>();
              if (dd.norm() < R) in.obstacles.emplace_back(c * dd.x() + s * dd.y(), -s * dd.x() + c * dd.y());
            }
      }
      const auto t0 = Clock::now();
      if (!previous) navigation::obstaclesAround(grid, pose, rc.ref_distance_m, in.obstacles);  // (timed: it is ours)
      const auto out = f.step(in);
      d.step_ms.push_back(ms(t0, Clock::now()));
      d.points += static_cast<double>(in.obstacles.size());
      if (out.state != navigation::ReactiveState::Navigating) {
        d.reached = out.state == navigation::ReactiveState::Reached;
        break;
      }
      v = out.v_mps;
      w = out.w_radps;
      pose.z() += w * dt;
      pose.x() += v * std::cos(pose.z()) * dt;
      pose.y() += v * std::sin(pose.z()) * dt;
      d.driven_m += std::abs(v) * dt;
      if (grid.inside(pose.head<2>())) d.min_clear_m = std::min(d.min_clear_m, navigation::clearanceAt(grid, field, pose.head<2>()));
    }
    d.points /= static_cast<double>(std::max<std::size_t>(1, d.step_ms.size()));
    return d;
  };
  auto mean = [](const std::vector<double>& x) {
    double m = 0;
    for (double v : x) m += v;
    return m / static_cast<double>(std::max<std::size_t>(1, x.size()));
  };
  auto p95 = [](std::vector<double> x) {
    std::sort(x.begin(), x.end());
    return x.empty() ? 0.0 : x[x.size() * 95 / 100];
  };
  const Drive d_ours = drive(false), d_prev = drive(true);
  Json j = Json::object();
  j["nav.grid_cells"] = static_cast<double>(grid.nx()) * grid.ny();
  j["nav.plan_ms"] = t_ours;
  j["nav.plan_target_ms"] = 100.0;
  j["nav.plan_expanded"] = static_cast<double>(r_ours.expanded);
  j["nav.clearance_full_ms"] = t_field;
  j["nav.clearance_update_ms"] = t_update;
  j["nav.clearance_update_cells"] = update_cells;
  j["nav.plan_fresh_map_ms"] = t_field + t_ours;
  j["nav.baseline_dijkstra_ms"] = t_plain;
  j["nav.baseline_dijkstra_expanded"] = static_cast<double>(r_plain.expanded);
  j["nav.baseline_previous_plan_ms"] = t_prev;
  j["nav.previous_path_length_m"] = r_prev.length_m;
  j["nav.path_length_m"] = r_ours.length_m;
  j["nav.shortest_length_m"] = r_plain.length_m;
  j["nav.length_ratio"] = r_ours.length_m / r_plain.length_m;
  j["nav.path_min_clearance_m"] = minClear(r_ours);
  j["nav.shortest_min_clearance_m"] = minClear(r_plain);
  j["nav.straight_line_m"] = (goal - start).norm();
  j["nav.reactive_steps"] = static_cast<double>(d_ours.step_ms.size());
  j["nav.reactive_step_ms"] = mean(d_ours.step_ms);
  j["nav.reactive_step_p95_ms"] = p95(d_ours.step_ms);
  j["nav.reactive_step_target_ms"] = 5.0;
  j["nav.reactive_obstacle_points"] = d_ours.points;
  j["nav.reactive_driven_m"] = d_ours.driven_m;
  j["nav.reactive_min_clearance_m"] = d_ours.min_clear_m;
  j["nav.baseline_reactive_steps"] = static_cast<double>(d_prev.step_ms.size());
  j["nav.baseline_reactive_step_ms"] = mean(d_prev.step_ms);
  j["nav.baseline_reactive_step_p95_ms"] = p95(d_prev.step_ms);
  j["nav.baseline_reactive_obstacle_points"] = d_prev.points;
  j["nav.baseline_reactive_driven_m"] = d_prev.driven_m;
  j["nav.baseline_reactive_min_clearance_m"] = d_prev.min_clear_m;
  return j;
}

}  // namespace ess::bench
