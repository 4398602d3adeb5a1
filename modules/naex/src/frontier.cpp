#include "ess/naex/frontier.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <queue>
#include <stdexcept>

namespace ess::naex {

using navigation::Cell;

void FrontierConfig::checkValid() const {
  if (min_cluster_cells < 1) throw std::invalid_argument("naex: min_cluster_cells must be >= 1");
  if (!(margin_m >= 0) || !(goal_search_m > 0) || !(cost_offset_m > 0) || !(reward_exponent > 0) || !(ignore_radius_m >= 0) ||
      !(min_goal_distance_m >= 0))
    throw std::invalid_argument("naex: margin_m, ignore_radius_m, min_goal_distance_m must be >= 0; goal_search_m, cost_offset_m, reward_exponent > 0");
}

std::vector<float> reachDistances(const navigation::Grid& grid, const std::vector<float>& clearance, const Eigen::Vector2d& from,
                                  double margin_m) {
  const int nx = grid.nx(), ny = grid.ny();
  const float inf = std::numeric_limits<float>::infinity();
  std::vector<float> d(static_cast<std::size_t>(nx) * ny, inf);
  if (!grid.inside(from) || clearance.size() != d.size()) return d;
  const float margin = static_cast<float>(margin_m);
  auto enterable = [&](int c) { return grid.at(c % nx, c / nx) == Cell::Free && clearance[static_cast<std::size_t>(c)] >= margin; };
  const int s = grid.iy(from.y()) * nx + grid.ix(from.x());
  using Item = std::pair<float, int>;
  std::priority_queue<Item, std::vector<Item>, std::greater<Item>> q;
  d[static_cast<std::size_t>(s)] = 0.f;
  q.push({0.f, s});
  const float res = static_cast<float>(grid.resolution()), diag = res * std::sqrt(2.f);
  while (!q.empty()) {
    const auto [dc, c] = q.top();
    q.pop();
    if (dc > d[static_cast<std::size_t>(c)]) continue;
    const int ci = c % nx, cj = c / nx;
    for (int dy = -1; dy <= 1; ++dy)
      for (int dx = -1; dx <= 1; ++dx) {
        if (!dx && !dy) continue;
        const int a = ci + dx, b = cj + dy;
        if (a < 0 || b < 0 || a >= nx || b >= ny) continue;
        const int n = b * nx + a;
        // Enterable, or (from a cell inside the margin: the robot pressed against an obstacle)
        // leaving toward more clearance, as the planner lets it.
        const float here = clearance[static_cast<std::size_t>(c)];
        const bool escape = here < margin && grid.at(a, b) != Cell::Obstacle && clearance[static_cast<std::size_t>(n)] >= here;
        if (!enterable(n) && !escape) continue;
        const float nd = dc + ((dx && dy) ? diag : res);
        if (nd < d[static_cast<std::size_t>(n)]) {
          d[static_cast<std::size_t>(n)] = nd;
          q.push({nd, n});
        }
      }
  }
  return d;
}

FrontierResult findFrontiers(const navigation::Grid& grid, const std::vector<float>& clearance, const Eigen::Vector2d& robot_xy,
                             const FrontierConfig& cfg, const std::vector<Eigen::Vector2d>& ignore) {
  cfg.checkValid();
  FrontierResult r;
  const int nx = grid.nx(), ny = grid.ny();
  const std::size_t N = static_cast<std::size_t>(nx) * ny;
  const double res = grid.resolution();
  // Frontier cells.
  std::vector<std::uint8_t> frontier(N, 0);
  const double ig2 = cfg.ignore_radius_m * cfg.ignore_radius_m;
  for (int j = 0; j < ny; ++j)
    for (int i = 0; i < nx; ++i) {
      if (grid.at(i, j) != Cell::Free) continue;
      const bool f = (i > 0 && grid.at(i - 1, j) == Cell::Unknown) || (i + 1 < nx && grid.at(i + 1, j) == Cell::Unknown) ||
                     (j > 0 && grid.at(i, j - 1) == Cell::Unknown) || (j + 1 < ny && grid.at(i, j + 1) == Cell::Unknown);
      if (!f) continue;
      const Eigen::Vector2d c = grid.centre(i, j);
      bool skip = false;
      for (const auto& g : ignore)
        if ((c - g).squaredNorm() <= ig2) {
          skip = true;
          break;
        }
      if (skip) continue;
      frontier[static_cast<std::size_t>(j) * nx + i] = 1;
      ++r.frontier_cells;
    }
  if (r.frontier_cells == 0) return r;
  const std::vector<float> dist = reachDistances(grid, clearance, robot_xy, cfg.margin_m);
  for (float v : dist) r.reachable_cells += std::isfinite(v);
  // Clusters (8-connected), in raster order of their first cell.
  std::vector<std::uint8_t> seen(N, 0);
  const int w = static_cast<int>(std::ceil(cfg.goal_search_m / res));
  const double gs2 = cfg.goal_search_m * cfg.goal_search_m, mg2 = cfg.min_goal_distance_m * cfg.min_goal_distance_m;
  for (std::size_t s = 0; s < N; ++s) {
    if (!frontier[s] || seen[s]) continue;
    FrontierCluster cl;
    std::vector<int> stack{static_cast<int>(s)};
    seen[s] = 1;
    while (!stack.empty()) {
      const int c = stack.back();
      stack.pop_back();
      cl.cells.push_back(c);
      const int ci = c % nx, cj = c / nx;
      for (int dy = -1; dy <= 1; ++dy)
        for (int dx = -1; dx <= 1; ++dx) {
          const int a = ci + dx, b = cj + dy;
          if (a < 0 || b < 0 || a >= nx || b >= ny) continue;
          const std::size_t n = static_cast<std::size_t>(b) * nx + a;
          if (frontier[n] && !seen[n]) {
            seen[n] = 1;
            stack.push_back(static_cast<int>(n));
          }
        }
    }
    if (static_cast<int>(cl.cells.size()) < cfg.min_cluster_cells) continue;
    std::sort(cl.cells.begin(), cl.cells.end());
    for (int c : cl.cells) cl.centroid += grid.centre(c % nx, c / nx);
    cl.centroid /= static_cast<double>(cl.cells.size());
    // The goal: the reachable cell within goal_search_m of a cluster cell nearest to the centroid.
    double best = std::numeric_limits<double>::infinity();
    for (int c : cl.cells) {
      const int ci = c % nx, cj = c / nx;
      const Eigen::Vector2d cc = grid.centre(ci, cj);
      for (int b = std::max(0, cj - w); b <= std::min(ny - 1, cj + w); ++b)
        for (int a = std::max(0, ci - w); a <= std::min(nx - 1, ci + w); ++a) {
          const std::size_t n = static_cast<std::size_t>(b) * nx + a;
          if (!std::isfinite(dist[n])) continue;
          const Eigen::Vector2d p = grid.centre(a, b);
          if ((p - cc).squaredNorm() > gs2 || (p - robot_xy).squaredNorm() < mg2) continue;
          const double k = (p - cl.centroid).squaredNorm();
          if (k < best || (k == best && dist[n] < cl.path_m)) {
            best = k;
            cl.goal = p;
            cl.path_m = dist[n];
            cl.reachable = true;
          }
        }
    }
    cl.reward = std::pow(static_cast<double>(cl.cells.size()), cfg.reward_exponent);
    cl.score = cl.reachable ? cl.reward / (cl.path_m + cfg.cost_offset_m) : 0.0;
    r.clusters.push_back(std::move(cl));
  }
  double best = 0;
  for (std::size_t k = 0; k < r.clusters.size(); ++k)
    if (r.clusters[k].reachable && r.clusters[k].score > best) {
      best = r.clusters[k].score;
      r.best = static_cast<int>(k);
    }
  return r;
}

}  // namespace ess::naex
