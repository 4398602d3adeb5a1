#include "ess/navigation/planner.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <queue>
#include <stdexcept>

namespace ess::navigation {

void PlannerConfig::checkValid() const {
  if (!(std::isfinite(robot_radius_m) && robot_radius_m >= 0)) throw std::invalid_argument("planner: robot_radius_m must be >= 0");
  if (!(std::isfinite(extra_margin_m) && extra_margin_m >= 0)) throw std::invalid_argument("planner: extra_margin_m must be >= 0");
  if (!(std::isfinite(cost_distance_m) && cost_distance_m >= 0)) throw std::invalid_argument("planner: cost_distance_m must be >= 0");
  if (!(std::isfinite(cost_weight) && cost_weight >= 0)) throw std::invalid_argument("planner: cost_weight must be >= 0");
}

const char* toString(PlanStatus s) {
  switch (s) {
    case PlanStatus::Ok: return "ok";
    case PlanStatus::StartOutside: return "start outside the map";
    case PlanStatus::GoalOutside: return "goal outside the map";
    case PlanStatus::StartBlocked: return "start inside an obstacle";
    case PlanStatus::GoalBlocked: return "goal inside an obstacle";
    case PlanStatus::Unreachable: return "no path";
  }
  return "?";
}

std::vector<float> clearance(const Grid& grid, double cap_m) {
  const int nx = grid.nx(), ny = grid.ny();
  const float inf = static_cast<float>(cap_m);
  std::vector<float> d(static_cast<std::size_t>(nx) * ny, inf);
  using Item = std::pair<float, int>;
  std::priority_queue<Item, std::vector<Item>, std::greater<Item>> q;
  for (int j = 0; j < ny; ++j)
    for (int i = 0; i < nx; ++i)
      if (grid.at(i, j) == Cell::Obstacle) {
        d[static_cast<std::size_t>(j) * nx + i] = 0.f;
        q.push({0.f, j * nx + i});
      }
  const float res = static_cast<float>(grid.resolution()), diag = res * std::sqrt(2.f);
  while (!q.empty()) {
    const auto [dc, c] = q.top();
    q.pop();
    if (dc > d[static_cast<std::size_t>(c)]) continue;
    const int i = c % nx, j = c / nx;
    for (int dy = -1; dy <= 1; ++dy)
      for (int dx = -1; dx <= 1; ++dx) {
        if (!dx && !dy) continue;
        const int a = i + dx, b = j + dy;
        if (a < 0 || b < 0 || a >= nx || b >= ny) continue;
        const float nd = dc + ((dx && dy) ? diag : res);
        float& t = d[static_cast<std::size_t>(b) * nx + a];
        if (nd < t) {
          t = nd;
          q.push({nd, b * nx + a});
        }
      }
  }
  return d;
}

double clearanceAt(const Grid& grid, const std::vector<float>& field, const Eigen::Vector2d& p) {
  return field[static_cast<std::size_t>(grid.iy(p.y())) * grid.nx() + grid.ix(p.x())];
}

PlanResult planPath(const Grid& grid, const Eigen::Vector2d& start, const Eigen::Vector2d& goal, const PlannerConfig& cfg) {
  PlanResult r;
  auto fail = [&](PlanStatus s) {
    r.status = s;
    r.reason = toString(s);
    return r;
  };
  if (!grid.inside(start)) return fail(PlanStatus::StartOutside);
  if (!grid.inside(goal)) return fail(PlanStatus::GoalOutside);
  // Half a cell more: an obstacle cell's centre may lie that far inside the obstacle's edge.
  const double margin = cfg.robot_radius_m + cfg.extra_margin_m + 0.5 * grid.resolution();
  const auto field = clearance(grid, margin + cfg.cost_distance_m + grid.resolution());
  const int nx = grid.nx(), ny = grid.ny();
  const int s = grid.iy(start.y()) * nx + grid.ix(start.x()), g = grid.iy(goal.y()) * nx + grid.ix(goal.x());
  if (grid.at(s % nx, s / nx) == Cell::Obstacle) return fail(PlanStatus::StartBlocked);
  if (field[static_cast<std::size_t>(g)] < margin) return fail(PlanStatus::GoalBlocked);
  const double res = grid.resolution();
  auto stepCost = [&](int c, double len) {
    const double cl = field[static_cast<std::size_t>(c)];
    if (cfg.cost_weight <= 0 || cfg.cost_distance_m <= 0) return len;
    const double t = std::clamp(1.0 - (cl - margin) / cfg.cost_distance_m, 0.0, 1.0);
    return len * (1.0 + cfg.cost_weight * t);
  };
  auto h = [&](int c) {
    if (!cfg.use_heuristic) return 0.0;
    const double dx = std::abs(c % nx - g % nx) * res, dy = std::abs(c / nx - g / nx) * res;
    return std::max(dx, dy) + (std::sqrt(2.0) - 1.0) * std::min(dx, dy);
  };
  std::vector<double> cost(static_cast<std::size_t>(nx) * ny, std::numeric_limits<double>::infinity());
  std::vector<int> parent(static_cast<std::size_t>(nx) * ny, -1);
  using Item = std::pair<double, int>;
  std::priority_queue<Item, std::vector<Item>, std::greater<Item>> q;
  cost[static_cast<std::size_t>(s)] = 0;
  q.push({h(s), s});
  bool found = false;
  while (!q.empty()) {
    const auto [f, c] = q.top();
    q.pop();
    const double cc = cost[static_cast<std::size_t>(c)];
    if (f > cc + h(c) + 1e-9) continue;
    ++r.expanded;
    if (c == g) { found = true; break; }
    const int i = c % nx, j = c / nx;
    const float cl_here = field[static_cast<std::size_t>(c)];
    for (int dy = -1; dy <= 1; ++dy)
      for (int dx = -1; dx <= 1; ++dx) {
        if (!dx && !dy) continue;
        const int a = i + dx, b = j + dy;
        if (a < 0 || b < 0 || a >= nx || b >= ny) continue;
        const int n = b * nx + a;
        const float cl = field[static_cast<std::size_t>(n)];
        if (cl <= 0.f) continue;
        // Inside the margin only toward more clearance (leaving it), never into it.
        if (cl < margin && !(cl_here < margin && cl >= cl_here)) continue;
        const double nc = cc + stepCost(n, (dx && dy) ? res * std::sqrt(2.0) : res);
        if (nc < cost[static_cast<std::size_t>(n)]) {
          cost[static_cast<std::size_t>(n)] = nc;
          parent[static_cast<std::size_t>(n)] = c;
          q.push({nc + h(n), n});
        }
      }
  }
  if (!found) return fail(PlanStatus::Unreachable);
  std::vector<int> cells;
  for (int c = g; c != -1; c = parent[static_cast<std::size_t>(c)]) cells.push_back(c);
  std::reverse(cells.begin(), cells.end());
  r.path.push_back(start);
  for (std::size_t k = 1; k + 1 < cells.size(); ++k) r.path.push_back(grid.centre(cells[k] % nx, cells[k] / nx));
  r.path.push_back(goal);
  for (std::size_t k = 1; k < r.path.size(); ++k) r.length_m += (r.path[k] - r.path[k - 1]).norm();
  r.status = PlanStatus::Ok;
  return r;
}

}  // namespace ess::navigation
