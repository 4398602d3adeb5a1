#include "ess/pk/grid2d_ops.hpp"

#include <cmath>
#include <deque>
#include <limits>
#include <queue>

namespace ess::pk {

Grid2D inflate(const Grid2D& g, double radius_m) {
  Grid2D out = g;
  const int r = static_cast<int>(std::floor(radius_m / g.resolution + 1e-9));
  if (r <= 0) return out;
  std::vector<Eigen::Vector2i> disk;
  for (int dy = -r; dy <= r; ++dy)
    for (int dx = -r; dx <= r; ++dx)
      if ((dx * dx + dy * dy) * g.resolution * g.resolution <= radius_m * radius_m + 1e-12) disk.emplace_back(dx, dy);
  for (int j = 0; j < g.height; ++j)
    for (int i = 0; i < g.width; ++i) {
      if (!g.at(i, j)) continue;
      // Only boundary cells of obstacles need spreading.
      bool interior = true;
      for (int k = 0; k < 4 && interior; ++k) {
        const int ni = i + (k == 0) - (k == 1), nj = j + (k == 2) - (k == 3);
        interior = g.contains(ni, nj) && g.at(ni, nj);
      }
      if (interior) continue;
      for (const auto& d : disk) {
        const int ni = i + d.x(), nj = j + d.y();
        if (g.contains(ni, nj)) out.at(ni, nj) = 1;
      }
    }
  return out;
}

namespace {
constexpr int kDx[8] = {1, -1, 0, 0, 1, 1, -1, -1};
constexpr int kDy[8] = {0, 0, 1, -1, 1, -1, 1, -1};

inline bool free(const Grid2D& g, int i, int j) { return g.contains(i, j) && !g.at(i, j); }
// A diagonal step may not cut an obstacle's corner.
inline bool canStep(const Grid2D& g, int i, int j, int k) {
  const int ni = i + kDx[k], nj = j + kDy[k];
  if (!free(g, ni, nj)) return false;
  if (k >= 4) return free(g, i + kDx[k], j) && free(g, i, j + kDy[k]);
  return true;
}
}  // namespace

std::vector<std::uint8_t> reachableFrom(const Grid2D& g, const Eigen::Vector2i& s) {
  std::vector<std::uint8_t> seen(g.cells.size(), 0);
  if (!free(g, s.x(), s.y())) return seen;
  std::deque<Eigen::Vector2i> q{s};
  seen[static_cast<std::size_t>(s.y()) * g.width + s.x()] = 1;
  while (!q.empty()) {
    const auto c = q.front();
    q.pop_front();
    for (int k = 0; k < 8; ++k) {
      if (!canStep(g, c.x(), c.y(), k)) continue;
      const int ni = c.x() + kDx[k], nj = c.y() + kDy[k];
      auto& m = seen[static_cast<std::size_t>(nj) * g.width + ni];
      if (m) continue;
      m = 1;
      q.emplace_back(ni, nj);
    }
  }
  return seen;
}

ShortestPaths dijkstra(const Grid2D& g, const Eigen::Vector2i& s) {
  ShortestPaths sp;
  const std::size_t n = g.cells.size();
  sp.dist.assign(n, std::numeric_limits<double>::infinity());
  sp.parent.assign(n, -1);
  if (!free(g, s.x(), s.y())) return sp;
  using Item = std::pair<double, std::int32_t>;
  std::priority_queue<Item, std::vector<Item>, std::greater<Item>> pq;
  const auto src = static_cast<std::int32_t>(s.y() * g.width + s.x());
  sp.dist[src] = 0;
  pq.emplace(0.0, src);
  const double diag = std::sqrt(2.0);
  while (!pq.empty()) {
    const auto [d, idx] = pq.top();
    pq.pop();
    if (d > sp.dist[idx]) continue;
    const int i = idx % g.width, j = idx / g.width;
    for (int k = 0; k < 8; ++k) {
      if (!canStep(g, i, j, k)) continue;
      const auto nidx = static_cast<std::int32_t>((j + kDy[k]) * g.width + (i + kDx[k]));
      const double nd = d + (k < 4 ? 1.0 : diag);
      if (nd < sp.dist[nidx]) {
        sp.dist[nidx] = nd;
        sp.parent[nidx] = idx;
        pq.emplace(nd, nidx);
      }
    }
  }
  return sp;
}

std::vector<Eigen::Vector2i> extractPath(const Grid2D& g, const ShortestPaths& sp, const Eigen::Vector2i& t) {
  std::vector<Eigen::Vector2i> path;
  if (!g.contains(t.x(), t.y())) return path;
  std::int32_t idx = t.y() * g.width + t.x();
  if (!std::isfinite(sp.dist[idx])) return path;
  while (idx >= 0) {
    path.emplace_back(idx % g.width, idx / g.width);
    idx = sp.parent[idx];
  }
  std::reverse(path.begin(), path.end());
  return path;
}

}  // namespace ess::pk
