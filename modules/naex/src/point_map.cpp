#include "ess/naex/point_map.hpp"

#include <algorithm>
#include <cmath>
#include <stdexcept>

namespace ess::naex {
namespace {
constexpr std::int64_t kHalf = 1 << 20;  // 21 bits per axis: +-2^20 voxels
constexpr std::uint64_t kMask = (1ULL << 21) - 1;
inline std::size_t slotOf(std::uint64_t key, int shift) { return static_cast<std::size_t>((key * 0x9E3779B97F4A7C15ULL) >> shift); }
}  // namespace

PointMap::PointMap(double voxel_m) : voxel_(voxel_m), inv_(1.0 / voxel_m) {
  if (!(voxel_m > 0) || !std::isfinite(voxel_m)) throw std::invalid_argument("naex: map voxel_m must be > 0");
  slots_.resize(1 << 16);
  shift_ = 64 - 16;
}

void PointMap::grow() {
  std::vector<Slot> old;
  old.swap(slots_);
  slots_.assign(old.size() * 2, Slot{});
  --shift_;
  const std::size_t mask = slots_.size() - 1;
  for (const auto& s : old) {
    if (!s.key) continue;
    std::size_t i = slotOf(s.key, shift_);
    while (slots_[i].key) i = (i + 1) & mask;
    slots_[i] = s;
  }
}

void PointMap::add(const Eigen::Vector3f& p) {
  const double x = p.x(), y = p.y(), z = p.z();
  if (!std::isfinite(x) || !std::isfinite(y) || !std::isfinite(z)) return;
  const double fx = std::floor(x * inv_), fy = std::floor(y * inv_), fz = std::floor(z * inv_);
  const std::int64_t i = static_cast<std::int64_t>(fx) + kHalf, j = static_cast<std::int64_t>(fy) + kHalf,
                     k = static_cast<std::int64_t>(fz) + kHalf;
  if (i < 0 || j < 0 || k < 0 || i >= 2 * kHalf || j >= 2 * kHalf || k >= 2 * kHalf) return;
  const std::uint64_t key = ((static_cast<std::uint64_t>(i) << 42) | (static_cast<std::uint64_t>(j) << 21) | static_cast<std::uint64_t>(k)) + 1;
  const std::size_t mask = slots_.size() - 1;
  std::size_t s = slotOf(key, shift_);
  while (slots_[s].key && slots_[s].key != key) s = (s + 1) & mask;
  Slot& a = slots_[s];
  if (!a.key) {
    a.key = key;
    ++size_;
  }
  a.sx += static_cast<float>(x - fx * voxel_);
  a.sy += static_cast<float>(y - fy * voxel_);
  a.sz += static_cast<float>(z - fz * voxel_);
  ++a.n;
  ++added_;
  if (2 * size_ > slots_.size()) grow();
}

void PointMap::add(const std::vector<Eigen::Vector3f>& points_world) {
  // In batches: the keys first, their slots prefetched, then the inserts (a map of millions of
  // voxels misses the cache on nearly every insert).
  constexpr std::size_t kBatch = 32;
  std::uint64_t keys[kBatch];
  float off[kBatch][3];
  for (std::size_t b = 0; b < points_world.size(); b += kBatch) {
    const std::size_t n = std::min(kBatch, points_world.size() - b);
    while (2 * (size_ + n) > slots_.size()) grow();
    std::size_t m = 0;
    for (std::size_t q = 0; q < n; ++q) {
      const auto& p = points_world[b + q];
      const double x = p.x(), y = p.y(), z = p.z();
      if (!std::isfinite(x) || !std::isfinite(y) || !std::isfinite(z)) continue;
      const double fx = std::floor(x * inv_), fy = std::floor(y * inv_), fz = std::floor(z * inv_);
      const std::int64_t i = static_cast<std::int64_t>(fx) + kHalf, j = static_cast<std::int64_t>(fy) + kHalf,
                         k = static_cast<std::int64_t>(fz) + kHalf;
      if (i < 0 || j < 0 || k < 0 || i >= 2 * kHalf || j >= 2 * kHalf || k >= 2 * kHalf) continue;
      keys[m] = ((static_cast<std::uint64_t>(i) << 42) | (static_cast<std::uint64_t>(j) << 21) | static_cast<std::uint64_t>(k)) + 1;
      off[m][0] = static_cast<float>(x - fx * voxel_);
      off[m][1] = static_cast<float>(y - fy * voxel_);
      off[m][2] = static_cast<float>(z - fz * voxel_);
      __builtin_prefetch(&slots_[slotOf(keys[m], shift_)], 1);
      ++m;
    }
    const std::size_t mask = slots_.size() - 1;
    for (std::size_t q = 0; q < m; ++q) {
      std::size_t s = slotOf(keys[q], shift_);
      while (slots_[s].key && slots_[s].key != keys[q]) s = (s + 1) & mask;
      Slot& a = slots_[s];
      if (!a.key) {
        a.key = keys[q];
        ++size_;
      }
      a.sx += off[q][0];
      a.sy += off[q][1];
      a.sz += off[q][2];
      ++a.n;
      ++added_;
    }
  }
}

std::vector<Eigen::Vector3f> PointMap::points() const {
  std::vector<const Slot*> used;
  used.reserve(size_);
  for (const auto& s : slots_)
    if (s.key) used.push_back(&s);
  std::sort(used.begin(), used.end(), [](const Slot* a, const Slot* b) { return a->key < b->key; });
  std::vector<Eigen::Vector3f> out;
  out.reserve(used.size());
  for (const Slot* s : used) {
    const std::uint64_t key = s->key - 1;
    const double x0 = (static_cast<double>(static_cast<std::int64_t>(key >> 42) - kHalf)) * voxel_;
    const double y0 = (static_cast<double>(static_cast<std::int64_t>((key >> 21) & kMask) - kHalf)) * voxel_;
    const double z0 = (static_cast<double>(static_cast<std::int64_t>(key & kMask) - kHalf)) * voxel_;
    const double n = s->n;
    out.emplace_back(static_cast<float>(x0 + s->sx / n), static_cast<float>(y0 + s->sy / n), static_cast<float>(z0 + s->sz / n));
  }
  return out;
}

}  // namespace ess::naex
