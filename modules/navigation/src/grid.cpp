#include "ess/navigation/grid.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <stdexcept>
#include <unordered_map>

namespace ess::navigation {

void TraversabilityConfig::checkValid() const {
  auto pos = [](double v, const char* n) {
    if (!(std::isfinite(v) && v > 0)) throw std::invalid_argument(std::string("traversability: ") + n + " must be > 0");
  };
  pos(resolution_m, "resolution_m");
  pos(max_step_m, "max_step_m");
  pos(max_obstacle_z_m, "max_obstacle_z_m");
  pos(max_range_m, "max_range_m");
  if (!(std::isfinite(floor_tolerance_m) && floor_tolerance_m >= 0)) throw std::invalid_argument("traversability: floor_tolerance_m must be >= 0");
  if (!(std::isfinite(clear_min_range_m) && clear_min_range_m >= 0)) throw std::invalid_argument("traversability: clear_min_range_m must be >= 0");
  if (!std::isfinite(floor_z_m)) throw std::invalid_argument("traversability: floor_z_m must be finite");
}

Grid::Grid(double x_min_m, double x_max_m, double y_min_m, double y_max_m, double resolution_m)
    : x0_(x_min_m), y0_(y_min_m), res_(resolution_m) {
  if (!(resolution_m > 0) || !(x_max_m > x_min_m) || !(y_max_m > y_min_m)) throw std::invalid_argument("Grid: empty extent or bad resolution");
  const double cells = std::ceil((x_max_m - x_min_m) / res_) * std::ceil((y_max_m - y_min_m) / res_);
  if (cells > 1e8) throw std::invalid_argument("Grid: more than 1e8 cells");
  nx_ = static_cast<int>(std::ceil((x_max_m - x_min_m) / res_));
  ny_ = static_cast<int>(std::ceil((y_max_m - y_min_m) / res_));
  cells_.assign(static_cast<std::size_t>(nx_) * ny_, Cell::Unknown);
}

bool Grid::inside(const Eigen::Vector2d& p) const {
  return std::isfinite(p.x()) && std::isfinite(p.y()) && p.x() >= x0_ && p.y() >= y0_ && p.x() < xMax() && p.y() < yMax();
}

Cell Grid::atPoint(const Eigen::Vector2d& p) const { return inside(p) ? at(ix(p.x()), iy(p.y())) : Cell::Unknown; }

void Grid::clear() { std::fill(cells_.begin(), cells_.end(), Cell::Unknown); }

std::size_t Grid::count(Cell c) const { return static_cast<std::size_t>(std::count(cells_.begin(), cells_.end(), c)); }

void Grid::fillRect(double xa, double ya, double xb, double yb, Cell c) {
  const int i0 = std::max(0, static_cast<int>(std::floor((xa - x0_) / res_))), i1 = std::min(nx_ - 1, static_cast<int>(std::floor((xb - x0_) / res_)));
  const int j0 = std::max(0, static_cast<int>(std::floor((ya - y0_) / res_))), j1 = std::min(ny_ - 1, static_cast<int>(std::floor((yb - y0_) / res_)));
  for (int j = j0; j <= j1; ++j)
    for (int i = i0; i <= i1; ++i) set(i, j, c);
}

LocalGrid localTraversability(const Grid& grid, const std::vector<Eigen::Vector3f>& points_world, const Eigen::Vector2d& sensor_xy,
                              const TraversabilityConfig& cfg) {
  LocalGrid out;
  // The highest point of every observed cell, in a window around the sensor.
  const int r = static_cast<int>(std::ceil(cfg.max_range_m / grid.resolution())) + 1;
  const int cx = grid.ix(sensor_xy.x()), cy = grid.iy(sensor_xy.y());
  const int w = 2 * r + 1;
  std::vector<float> top(static_cast<std::size_t>(w) * w, -std::numeric_limits<float>::infinity());
  const float floor_low = static_cast<float>(cfg.floor_z_m - cfg.floor_tolerance_m);
  const float high = static_cast<float>(cfg.floor_z_m + cfg.max_obstacle_z_m);
  const double r2 = cfg.max_range_m * cfg.max_range_m;
  for (const auto& p : points_world) {
    if (!p.allFinite()) continue;
    if (p.z() < floor_low) { ++out.reflections_dropped; continue; }
    if (p.z() > high) { ++out.above_dropped; continue; }
    const Eigen::Vector2d q(p.x(), p.y());
    if ((q - sensor_xy).squaredNorm() > r2 || !grid.inside(q)) continue;
    const int lx = grid.ix(q.x()) - cx + r, ly = grid.iy(q.y()) - cy + r;
    if (lx < 0 || ly < 0 || lx >= w || ly >= w) continue;
    float& t = top[static_cast<std::size_t>(ly) * w + lx];
    t = std::max(t, p.z());
    ++out.points_used;
  }
  const float step = static_cast<float>(cfg.max_step_m), floor_z = static_cast<float>(cfg.floor_z_m);
  for (int ly = 0; ly < w; ++ly)
    for (int lx = 0; lx < w; ++lx) {
      const float h = top[static_cast<std::size_t>(ly) * w + lx];
      if (!std::isfinite(h)) continue;
      const int gx = lx + cx - r, gy = ly + cy - r;
      if (gx < 0 || gy < 0 || gx >= grid.nx() || gy >= grid.ny()) continue;
      bool obstacle = h - floor_z > step;
      for (int dy = -1; dy <= 1 && !obstacle; ++dy)
        for (int dx = -1; dx <= 1 && !obstacle; ++dx) {
          const int nx = lx + dx, ny = ly + dy;
          if ((dx == 0 && dy == 0) || nx < 0 || ny < 0 || nx >= w || ny >= w) continue;
          const float hn = top[static_cast<std::size_t>(ny) * w + nx];
          if (std::isfinite(hn) && h - hn > step) obstacle = true;
        }
      const bool clears = (grid.centre(gx, gy) - sensor_xy).squaredNorm() >= cfg.clear_min_range_m * cfg.clear_min_range_m;
      out.cells.push_back({gx, gy, obstacle ? Cell::Obstacle : Cell::Free, clears});
    }
  return out;
}

void CellWindow::add(int i, int j) {
  if (empty()) {
    i0 = i1 = i;
    j0 = j1 = j;
    return;
  }
  i0 = std::min(i0, i);
  i1 = std::max(i1, i);
  j0 = std::min(j0, j);
  j1 = std::max(j1, j);
}

void CellWindow::add(const CellWindow& w) {
  if (w.empty()) return;
  add(w.i0, w.j0);
  add(w.i1, w.j1);
}

CellWindow merge(Grid& grid, const LocalGrid& local) {
  CellWindow changed;
  for (const auto& c : local.cells)
    if (grid.at(c.ix, c.iy) != c.cell && !(c.cell == Cell::Free && !c.clears && grid.at(c.ix, c.iy) == Cell::Obstacle)) {
      grid.set(c.ix, c.iy, c.cell);
      changed.add(c.ix, c.iy);
    }
  return changed;
}

}  // namespace ess::navigation
