#include "ess/navigation/planner.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <functional>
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

namespace {
constexpr float kSqrt2 = 1.41421356f;

/// The capped 8-connected chamfer distance to the nearest obstacle over the cells of `r`, into
/// `d` (row-major, r's width): a forward and a backward raster pass with the 3x3 mask (exact for
/// it: a shortest chamfer path can always be taken monotone, so one pass per half-plane suffices).
void chamfer(const Grid& grid, const CellWindow& r, float cap, std::vector<float>& d) {
  const int w = r.i1 - r.i0 + 1, h = r.j1 - r.j0 + 1;
  d.assign(static_cast<std::size_t>(w) * h, cap);
  for (int j = 0; j < h; ++j)
    for (int i = 0; i < w; ++i)
      if (grid.at(r.i0 + i, r.j0 + j) == Cell::Obstacle) d[static_cast<std::size_t>(j) * w + i] = 0.f;
  const float a = static_cast<float>(grid.resolution()), b = a * kSqrt2;
  for (int j = 0; j < h; ++j) {
    float* row = &d[static_cast<std::size_t>(j) * w];
    const float* up = j > 0 ? row - w : nullptr;
    for (int i = 0; i < w; ++i) {
      float v = row[i];
      if (v == 0.f) continue;
      if (i > 0) v = std::min(v, row[i - 1] + a);
      if (up) {
        v = std::min(v, up[i] + a);
        if (i > 0) v = std::min(v, up[i - 1] + b);
        if (i + 1 < w) v = std::min(v, up[i + 1] + b);
      }
      row[i] = v;
    }
  }
  for (int j = h - 1; j >= 0; --j) {
    float* row = &d[static_cast<std::size_t>(j) * w];
    const float* down = j + 1 < h ? row + w : nullptr;
    for (int i = w - 1; i >= 0; --i) {
      float v = row[i];
      if (v == 0.f) continue;
      if (i + 1 < w) v = std::min(v, row[i + 1] + a);
      if (down) {
        v = std::min(v, down[i] + a);
        if (i + 1 < w) v = std::min(v, down[i + 1] + b);
        if (i > 0) v = std::min(v, down[i - 1] + b);
      }
      row[i] = v;
    }
  }
}

CellWindow dilated(const CellWindow& w, int k, int nx, int ny) {
  return {std::max(0, w.i0 - k), std::max(0, w.j0 - k), std::min(nx - 1, w.i1 + k), std::min(ny - 1, w.j1 + k)};
}
}  // namespace

std::vector<float> clearance(const Grid& grid, double cap_m) {
  std::vector<float> d;
  chamfer(grid, CellWindow{0, 0, grid.nx() - 1, grid.ny() - 1}, static_cast<float>(cap_m), d);
  return d;
}

double clearanceAt(const Grid& grid, const std::vector<float>& field, const Eigen::Vector2d& p) {
  return field[static_cast<std::size_t>(grid.iy(p.y())) * grid.nx() + grid.ix(p.x())];
}

Planner::Planner(const PlannerConfig& cfg) : cfg_(cfg) { cfg_.checkValid(); }

double Planner::margin(const Grid& grid) const {
  // Half a cell more: an obstacle cell's centre may lie that far inside the obstacle's edge.
  return cfg_.robot_radius_m + cfg_.extra_margin_m + 0.5 * grid.resolution();
}

void Planner::setMap(const Grid&) { all_dirty_ = true; }

void Planner::mapChanged(const CellWindow& w) { dirty_.add(w); }

void Planner::recompute(const Grid& grid, const CellWindow& w) {
  const double margin = this->margin(grid);
  const float cap = static_cast<float>(margin + cfg_.cost_distance_m + grid.resolution());
  // A cell's capped clearance depends on the obstacles within cap of it: the cells within k of a
  // changed one may change, and they need the cells within 2k.
  const int k = static_cast<int>(std::ceil(cap / grid.resolution())) + 1;
  const CellWindow inner = dilated(w, k, nx_, ny_), outer = dilated(w, 2 * k, nx_, ny_);
  std::vector<float> d;
  chamfer(grid, outer, cap, d);
  recomputed_ += d.size();
  const int ow = outer.i1 - outer.i0 + 1;
  const bool weighted = cfg_.cost_weight > 0 && cfg_.cost_distance_m > 0;
  for (int j = inner.j0; j <= inner.j1; ++j)
    for (int i = inner.i0; i <= inner.i1; ++i) {
      const float cl = d[static_cast<std::size_t>(j - outer.j0) * ow + (i - outer.i0)];
      const std::size_t c = static_cast<std::size_t>(j) * nx_ + i;
      field_[c] = cl;
      float f = 1.f;
      if (cl <= 0.f) f = std::numeric_limits<float>::infinity();
      else if (weighted) f = static_cast<float>(1.0 + cfg_.cost_weight * std::clamp(1.0 - (cl - margin) / cfg_.cost_distance_m, 0.0, 1.0));
      factor_[c] = f;
    }
}

void Planner::refresh(const Grid& grid) {
  if (grid.nx() != nx_ || grid.ny() != ny_ || field_.size() != static_cast<std::size_t>(nx_) * ny_) {
    nx_ = grid.nx();
    ny_ = grid.ny();
    const std::size_t n = static_cast<std::size_t>(nx_) * ny_;
    field_.assign(n, 0.f);
    factor_.assign(n, 1.f);
    g_.assign(n, 0.f);
    parent_.assign(n, -1);
    seen_.assign(n, 0u);
    stamp_ = 0;
    all_dirty_ = true;
  }
  if (all_dirty_) recompute(grid, CellWindow{0, 0, nx_ - 1, ny_ - 1});
  else if (!dirty_.empty()) recompute(grid, dirty_);
  all_dirty_ = false;
  dirty_ = CellWindow{};
}

PlanResult Planner::plan(const Grid& grid, const Eigen::Vector2d& start, const Eigen::Vector2d& goal) {
  PlanResult r;
  auto fail = [&](PlanStatus s) {
    r.status = s;
    r.reason = toString(s);
    return r;
  };
  if (!grid.inside(start)) return fail(PlanStatus::StartOutside);
  if (!grid.inside(goal)) return fail(PlanStatus::GoalOutside);
  refresh(grid);
  const float margin = static_cast<float>(this->margin(grid));
  const int nx = nx_, ny = ny_;
  const int s = grid.iy(start.y()) * nx + grid.ix(start.x()), g = grid.iy(goal.y()) * nx + grid.ix(goal.x());
  if (grid.at(s % nx, s / nx) == Cell::Obstacle) return fail(PlanStatus::StartBlocked);
  if (field_[static_cast<std::size_t>(g)] < margin) return fail(PlanStatus::GoalBlocked);
  const float res = static_cast<float>(grid.resolution()), diag = res * kSqrt2;
  const int gi = g % nx, gj = g / nx;
  const bool astar = cfg_.use_heuristic;
  auto h = [&](int i, int j) {
    if (!astar) return 0.f;
    const int dx = std::abs(i - gi), dy = std::abs(j - gj);
    return res * (static_cast<float>(std::max(dx, dy)) + (kSqrt2 - 1.f) * static_cast<float>(std::min(dx, dy)));
  };
  // The plan's stamp marks the cells it touched (odd: opened, +1: closed); no clearing per plan.
  if (stamp_ > 0xfffffff0u) {
    std::fill(seen_.begin(), seen_.end(), 0u);
    stamp_ = 0;
  }
  const std::uint32_t open = stamp_ + 1, closed = stamp_ + 2;
  stamp_ += 2;
  heap_.clear();
  // Ties of f (many, on an open floor) go to the entry nearer the goal (smaller h): fewer cells
  // expanded, the same cost (the heuristic stays admissible).
  auto later = [](const HeapItem& x, const HeapItem& y) { return x.f > y.f || (x.f == y.f && x.h > y.h); };
  auto push = [&](float f, float hh, int c) {
    heap_.push_back({f, hh, c});
    std::push_heap(heap_.begin(), heap_.end(), later);
  };
  g_[static_cast<std::size_t>(s)] = 0.f;
  parent_[static_cast<std::size_t>(s)] = -1;
  seen_[static_cast<std::size_t>(s)] = open;
  push(h(s % nx, s / nx), h(s % nx, s / nx), s);
  static constexpr int kDx[8] = {1, -1, 0, 0, 1, 1, -1, -1}, kDy[8] = {0, 0, 1, -1, 1, -1, 1, -1};
  bool found = false;
  while (!heap_.empty()) {
    std::pop_heap(heap_.begin(), heap_.end(), later);
    const int c = heap_.back().c;
    heap_.pop_back();
    const std::size_t cu = static_cast<std::size_t>(c);
    if (seen_[cu] == closed) continue;  // a stale entry (the cell was reached cheaper)
    seen_[cu] = closed;
    ++r.expanded;
    if (c == g) { found = true; break; }
    const int i = c % nx, j = c / nx;
    const float cl_here = field_[cu], gc = g_[cu];
    for (int k = 0; k < 8; ++k) {
      const int a = i + kDx[k], b = j + kDy[k];
      if (a < 0 || b < 0 || a >= nx || b >= ny) continue;
      const int n = b * nx + a;
      const std::size_t nu = static_cast<std::size_t>(n);
      if (seen_[nu] == closed) continue;
      const float cl = field_[nu];
      if (cl <= 0.f) continue;
      // Inside the margin only toward more clearance (leaving it), never into it.
      if (cl < margin && !(cl_here < margin && cl >= cl_here)) continue;
      const float nc = gc + (k < 4 ? res : diag) * factor_[nu];
      if (seen_[nu] != open || nc < g_[nu]) {
        seen_[nu] = open;
        g_[nu] = nc;
        parent_[nu] = c;
        const float hn = h(a, b);
        push(nc + hn, hn, n);
      }
    }
  }
  if (!found) return fail(PlanStatus::Unreachable);
  std::vector<int> cells;
  for (int c = g; c != -1; c = parent_[static_cast<std::size_t>(c)]) cells.push_back(c);
  std::reverse(cells.begin(), cells.end());
  r.path.push_back(start);
  for (std::size_t k = 1; k + 1 < cells.size(); ++k) r.path.push_back(grid.centre(cells[k] % nx, cells[k] / nx));
  r.path.push_back(goal);
  for (std::size_t k = 1; k < r.path.size(); ++k) r.length_m += (r.path[k] - r.path[k - 1]).norm();
  r.status = PlanStatus::Ok;
  return r;
}

PlanResult planPath(const Grid& grid, const Eigen::Vector2d& start, const Eigen::Vector2d& goal, const PlannerConfig& cfg) {
  Planner p(cfg);
  return p.plan(grid, start, goal);
}

}  // namespace ess::navigation
