// The merged measured cloud: region-of-interest filter, voxel-centroid downsampling, x-y grid.
#include "ess/check/check.hpp"

#include <algorithm>
#include <cmath>
#include <numeric>

namespace ess::check {

MeasuredCloud::MeasuredCloud(std::vector<Eigen::Vector3f> pts, double cell_m) {
  cell_ = static_cast<float>(cell_m);
  if (pts.empty()) {
    cell_start_.assign(1, 0);
    return;
  }
  Eigen::Vector2f lo(pts[0].x(), pts[0].y()), hi = lo;
  for (const auto& p : pts) {
    lo = lo.cwiseMin(p.head<2>());
    hi = hi.cwiseMax(p.head<2>());
  }
  origin_ = lo;
  nx_ = static_cast<int>(std::floor((hi.x() - lo.x()) / cell_)) + 1;
  ny_ = static_cast<int>(std::floor((hi.y() - lo.y()) / cell_)) + 1;
  auto cellOf = [&](const Eigen::Vector3f& p) {
    const int i = std::min(nx_ - 1, static_cast<int>((p.x() - origin_.x()) / cell_));
    const int j = std::min(ny_ - 1, static_cast<int>((p.y() - origin_.y()) / cell_));
    return static_cast<std::size_t>(j) * nx_ + i;
  };
  cell_start_.assign(static_cast<std::size_t>(nx_) * ny_ + 1, 0);
  for (const auto& p : pts) ++cell_start_[cellOf(p) + 1];
  std::partial_sum(cell_start_.begin(), cell_start_.end(), cell_start_.begin());
  std::vector<std::uint32_t> fill(cell_start_.begin(), cell_start_.end() - 1);
  points_.resize(pts.size());
  for (const auto& p : pts) points_[fill[cellOf(p)]++] = p;
}

std::vector<std::uint32_t> MeasuredCloud::crop(const Eigen::Vector3f& lo, const Eigen::Vector3f& hi) const {
  std::vector<std::uint32_t> out;
  if (points_.empty()) return out;
  const int i0 = std::max(0, static_cast<int>(std::floor((lo.x() - origin_.x()) / cell_)));
  const int j0 = std::max(0, static_cast<int>(std::floor((lo.y() - origin_.y()) / cell_)));
  const int i1 = std::min(nx_ - 1, static_cast<int>(std::floor((hi.x() - origin_.x()) / cell_)));
  const int j1 = std::min(ny_ - 1, static_cast<int>(std::floor((hi.y() - origin_.y()) / cell_)));
  for (int j = j0; j <= j1; ++j)
    for (int i = i0; i <= i1; ++i) {
      const std::size_t c = static_cast<std::size_t>(j) * nx_ + i;
      for (std::uint32_t k = cell_start_[c]; k < cell_start_[c + 1]; ++k) {
        const auto& p = points_[k];
        if ((p.array() >= lo.array()).all() && (p.array() <= hi.array()).all()) out.push_back(k);
      }
    }
  return out;
}

// Open-addressing hash of voxel keys -> centroid sums.
struct MeasuredCloudBuilder::Impl {
  CheckConfig cfg;
  world::HallConfig hall;
  // Region of interest: an x-y grid whose cells hold the highest z a kept point may have (<0: none).
  Eigen::Vector2d roi_origin{0, 0};
  double roi_cell = 0.25;
  int roi_nx = 0, roi_ny = 0;
  std::vector<float> roi_zmax;
  // Voxel table: one slot holds the key (0 = empty) and the sum of the points' offsets from the
  // voxel's corner (small numbers: float is exact enough).
  struct Slot {
    std::uint64_t key;
    float sx, sy, sz;
    std::uint32_t n;
  };
  std::vector<Slot> slots;
  std::size_t used = 0;
  std::uint64_t mask = 0;

  void rehash(std::size_t cap) {
    std::vector<Slot> old = std::move(slots);
    slots.assign(cap, Slot{0, 0, 0, 0, 0});
    mask = cap - 1;
    used = 0;
    for (const auto& o : old)
      if (o.key) {
        slots[slot(o.key)] = o;
        ++used;
      }
  }
  static std::uint64_t mix(std::uint64_t k) {
    k ^= k >> 33;
    k *= 0xff51afd7ed558ccdULL;
    k ^= k >> 33;
    return k;
  }
  std::size_t slot(std::uint64_t key) const {
    std::size_t s = mix(key) & mask;
    while (slots[s].key != 0 && slots[s].key != key) s = (s + 1) & mask;
    return s;
  }
  bool keep(const Eigen::Vector3f& p) const {
    if (!p.allFinite() || p.z() < cfg.floor_band_m) return false;
    const int i = static_cast<int>(std::floor((p.x() - roi_origin.x()) / roi_cell));
    const int j = static_cast<int>(std::floor((p.y() - roi_origin.y()) / roi_cell));
    if (i < 0 || j < 0 || i >= roi_nx || j >= roi_ny) return false;
    if (p.z() > roi_zmax[static_cast<std::size_t>(j) * roi_nx + i]) return false;
    const double b = cfg.shell_band_m;
    if (p.x() < hall.x_min_m + b || p.x() > hall.x_max_m - b || p.y() < hall.y_min_m + b || p.y() > hall.y_max_m - b)
      return false;
    const double h = 0.5 * hall.pillar_size_m + b;
    for (const auto& c : hall.pillars)
      if (std::abs(p.x() - c.x()) < h && std::abs(p.y() - c.y()) < h) return false;
    return true;
  }
};

MeasuredCloudBuilder::MeasuredCloudBuilder(const world::Scene& prior, const CheckConfig& config)
    : impl_(std::make_unique<Impl>()) {
  config.checkValid();
  auto& I = *impl_;
  I.cfg = config;
  I.hall = prior.hall;
  world::Aabb all;
  for (const auto& o : prior.objects) all.extend(o.bounds);
  if (!all.empty()) {
    const double m = config.crop_margin_m;
    I.roi_origin = all.min.head<2>() - Eigen::Vector2d::Constant(m);
    I.roi_nx = static_cast<int>(std::ceil((all.max.x() - all.min.x() + 2 * m) / I.roi_cell)) + 1;
    I.roi_ny = static_cast<int>(std::ceil((all.max.y() - all.min.y() + 2 * m) / I.roi_cell)) + 1;
    I.roi_zmax.assign(static_cast<std::size_t>(I.roi_nx) * I.roi_ny, -1.f);
    for (const auto& o : prior.objects) {
      const int i0 = static_cast<int>(std::floor((o.bounds.min.x() - m - I.roi_origin.x()) / I.roi_cell));
      const int j0 = static_cast<int>(std::floor((o.bounds.min.y() - m - I.roi_origin.y()) / I.roi_cell));
      const int i1 = static_cast<int>(std::floor((o.bounds.max.x() + m - I.roi_origin.x()) / I.roi_cell));
      const int j1 = static_cast<int>(std::floor((o.bounds.max.y() + m - I.roi_origin.y()) / I.roi_cell));
      const float z = static_cast<float>(o.bounds.max.z() + config.crop_margin_z_m);
      for (int j = std::max(0, j0); j <= std::min(I.roi_ny - 1, j1); ++j)
        for (int i = std::max(0, i0); i <= std::min(I.roi_nx - 1, i1); ++i) {
          float& zz = I.roi_zmax[static_cast<std::size_t>(j) * I.roi_nx + i];
          zz = std::max(zz, z);
        }
    }
  }
  I.rehash(1u << 20);
}

MeasuredCloudBuilder::~MeasuredCloudBuilder() = default;

bool MeasuredCloudBuilder::keeps(const Eigen::Vector3f& p) const { return impl_->keep(p); }

void MeasuredCloudBuilder::add(const std::vector<Eigen::Vector3f>& pts) {
  std::vector<Eigen::Vector3f> kept;
  for (const auto& p : pts)
    if (impl_->keep(p)) kept.push_back(p);
  addKept(kept, pts.size());
}

void MeasuredCloudBuilder::addKept(const std::vector<Eigen::Vector3f>& pts, std::size_t received) {
  auto& I = *impl_;
  received_ += received;
  kept_ += pts.size();
  const double v = I.cfg.voxel_m, inv = 1.0 / v;
  for (const auto& p : pts) {
    const double fx = std::floor(p.x() * inv), fy = std::floor(p.y() * inv), fz = std::floor(p.z() * inv);
    const std::int64_t ix = static_cast<std::int64_t>(fx) + (1 << 20);
    const std::int64_t iy = static_cast<std::int64_t>(fy) + (1 << 20);
    const std::int64_t iz = static_cast<std::int64_t>(fz) + (1 << 20);
    const std::uint64_t key = (static_cast<std::uint64_t>(ix & 0x1fffff) << 42) |
                              (static_cast<std::uint64_t>(iy & 0x1fffff) << 21) |
                              static_cast<std::uint64_t>(iz & 0x1fffff) | (1ULL << 63);
    std::size_t s = I.slot(key);
    if (I.slots[s].key == 0) {
      if (10 * (I.used + 1) > 7 * I.slots.size()) {
        I.rehash(2 * I.slots.size());
        s = I.slot(key);
      }
      I.slots[s].key = key;
      ++I.used;
    }
    auto& sl = I.slots[s];
    sl.sx += static_cast<float>(p.x() - fx * v);
    sl.sy += static_cast<float>(p.y() - fy * v);
    sl.sz += static_cast<float>(p.z() - fz * v);
    ++sl.n;
  }
}

std::size_t MeasuredCloudBuilder::voxels() const { return impl_->used; }

MeasuredCloud MeasuredCloudBuilder::build() const {
  const auto& I = *impl_;
  std::vector<Eigen::Vector3f> pts;
  pts.reserve(I.used);
  const double v = I.cfg.voxel_m;
  for (const auto& s : I.slots)
    if (s.key) {
      const auto c = [&](int shift) {
        return static_cast<double>(static_cast<std::int64_t>((s.key >> shift) & 0x1fffff) - (1 << 20)) * v;
      };
      const double n = s.n;
      pts.emplace_back(static_cast<float>(c(42) + s.sx / n), static_cast<float>(c(21) + s.sy / n),
                       static_cast<float>(c(0) + s.sz / n));
    }
  return MeasuredCloud(std::move(pts), 0.5);
}

}  // namespace ess::check
