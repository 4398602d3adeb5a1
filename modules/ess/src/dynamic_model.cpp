// Dynamic model integration (thesis Sec. 3.4.3).
//
// One pass over the points classifies them (invalid, operator sector, min range, beyond max range,
// endpoint) and marks every endpoint voxel with a transient state byte kFresh = 3 (binary 11:
// Occupied's bit plus Unknown's bit, never seen outside integrateScan). The byte is the dedup: a
// point whose voxel already reads kFresh adds no ray (dedup_endpoints). A second pass carves the
// rays with forEachVoxelOnSegment, writing the bytes directly:
//   ordinary scans: b = b & -(b & 1)   (Occupied and kFresh kept, Free and Unknown -> Free)
//   eraser scans:   b = b == kFresh ? kFresh : Free   (old Occupied voxels in front of a
//                   currently gathered point are erased; this scan's endpoints are kept)
// and a last pass turns the kFresh bytes into Occupied. Marking first makes the result independent
// of the point order (a ray never frees another endpoint of the same scan).
//
// Rays not ending in a grid voxel (endpoints outside the grid, rays truncated at max range) are
// deduplicated by the voxel of their (truncated) end with a sort; there are few of them.
#include "ess/nbs/dynamic_model.hpp"

#include "ess/raycast/ray_caster.hpp"

#include <algorithm>
#include <array>
#include <cstring>
#include <cmath>
#include <limits>
#include <stdexcept>

namespace ess::nbs {

namespace {

constexpr std::uint8_t kFree = static_cast<std::uint8_t>(raycast::VoxelState::Free);
constexpr std::uint8_t kOcc = static_cast<std::uint8_t>(raycast::VoxelState::Occupied);
constexpr std::uint8_t kUnk = static_cast<std::uint8_t>(raycast::VoxelState::Unknown);
constexpr std::uint8_t kFresh = 3;

constexpr std::uint64_t kTruncatedBit = 1ULL << 63;

// A voxel (any integers, clamped to +-2^20) as a sortable 63-bit key.
std::uint64_t voxelKey(const Eigen::Vector3i& v) {
  std::uint64_t k = 0;
  for (int a = 2; a >= 0; --a) {
    const long c = std::clamp(static_cast<long>(v[a]), -(1L << 20), (1L << 20) - 1) + (1L << 20);
    k = (k << 21) | static_cast<std::uint64_t>(c);
  }
  return k;
}

// The counters of pass 2; `mask` (or null: every voxel walked) the blocks carving may change.
struct Carve {
  std::uint8_t* data;
  const BlockMask* mask = nullptr;
  std::size_t freed = 0, erased = 0, steps = 0;
};

// The blocks where pass 2 may change a voxel: those with an Unknown voxel (Free and Unknown ->
// Free, Occupied and kFresh kept), on eraser scans also those with an Occupied one. 8 voxels of a
// row at a time: for bytes 0..3, b == 2 is bit 1 and not bit 0; b in {1, 2} is bit 0 xor bit 1.
void markBlocks(const raycast::StateGrid& grid, bool eraser, BlockMask& m) {
  constexpr std::uint64_t kLow = 0x0101010101010101ULL;
  const std::uint8_t* const data = grid.data().data();
  m.markWhere(grid.geometry(), [data, eraser](std::size_t at, long n) {
    const std::uint64_t w = BlockMask::loadVoxels(data + at, n);
    return eraser ? (w ^ (w >> 1)) & kLow : (w >> 1) & ~w & kLow;
  });
}

// One ray of pass 2: ordinary scans b = b & -(b & 1) (Occupied and kFresh kept, Free and Unknown
// -> Free); eraser scans b = b == kFresh ? kFresh : Free. The counters of the walk are locals of
// this function (registers), not stores through the lambda's references at every voxel.
template <bool kErase>
void carveSegment(const world::GridGeometry& g, const Eigen::Vector3d& a, const Eigen::Vector3d& b, Carve& c) {
  std::uint8_t* const data = c.data;
  std::size_t freed = 0, erased = 0;
  const auto visit = [&freed, &erased, data](std::size_t idx) {
    const std::uint8_t v = data[idx];
    freed += v == kUnk;
    if constexpr (kErase) {
      erased += v == kOcc;
      data[idx] = v == kFresh ? kFresh : kFree;
    } else {
      data[idx] = static_cast<std::uint8_t>(v & static_cast<std::uint8_t>(-(v & 1)));
    }
  };
  const std::size_t n = c.mask ? forEachVoxelOnSegmentIn(g, *c.mask, a, b, false, visit)
                               : forEachVoxelOnSegment(g, a, b, false, visit);
  c.freed += freed;
  c.erased += erased;
  c.steps += n;
}

}  // namespace

void detail::sortKeyedByIncreasingIndex(std::vector<std::pair<std::uint64_t, std::uint32_t>>& v,
                                        std::vector<std::pair<std::uint64_t, std::uint32_t>>& scratch) {
  const std::size_t n = v.size();
  if (n < 2) return;
  std::uint64_t varying = 0;
  const std::uint64_t k0 = v[0].first;
  for (const auto& e : v) varying |= e.first ^ k0;
  // Histograms of the varying bytes, in one pass.
  int bytes[8], nb = 0;
  for (int b = 0; b < 8; ++b)
    if ((varying >> (8 * b)) & 0xFF) bytes[nb++] = b;
  if (nb == 0) return;  // one key: the indices already increase
  std::array<std::array<std::uint32_t, 256>, 8> hist{};
  for (const auto& e : v)
    for (int j = 0; j < nb; ++j) ++hist[static_cast<std::size_t>(j)][(e.first >> (8 * bytes[j])) & 0xFF];
  scratch.resize(n);
  auto* src = &v;
  auto* dst = &scratch;
  for (int j = 0; j < nb; ++j) {
    std::array<std::uint32_t, 256>& h = hist[static_cast<std::size_t>(j)];
    std::uint32_t sum = 0;
    for (auto& c : h) {
      const std::uint32_t c0 = c;
      c = sum;
      sum += c0;
    }
    const int shift = 8 * bytes[j];
    auto* out = dst->data();
    for (const auto& e : *src) out[h[(e.first >> shift) & 0xFF]++] = e;  // stable
    std::swap(src, dst);
  }
  if (src != &v) v.swap(scratch);
}

bool BlockMask::prepareSkipping() {
  std::size_t n = 0;
  for (const std::uint8_t b : marked) n += b;
  if (!(static_cast<double>(n) < kSkipBelowMarkedFraction * static_cast<double>(marked.size()))) return false;
  setDistances();
  return true;
}

void BlockMask::setDistances() {
  const long nx = blocks[0], ny = blocks[1], nz = blocks[2];
  distance.resize(marked.size());
  for (std::size_t i = 0; i < marked.size(); ++i) distance[i] = marked[i] ? 0 : 255;
  const auto at = [&](long x, long y, long z) -> std::uint8_t& {
    return distance[static_cast<std::size_t>((z * ny + y) * nx + x)];
  };
  // Forward: the 13 neighbours before (x, y, z) in raster order; backward: the 13 after.
  for (const int dir : {1, -1}) {
    const long x0 = dir > 0 ? 0 : nx - 1, y0 = dir > 0 ? 0 : ny - 1, z0 = dir > 0 ? 0 : nz - 1;
    // Away from the faces the 13 neighbours are at fixed index offsets (the same minimum, without
    // the bounds tests).
    long off[13];
    int no = 0;
    for (int dz = -1; dz <= 1; ++dz)
      for (int dy = -1; dy <= 1; ++dy)
        for (int dx = -1; dx <= 1; ++dx)
          if (((static_cast<long>(dz) * 3 + dy) * 3 + dx) * dir < 0) off[no++] = (dz * ny + dy) * nx + dx;
    for (long z = z0; z >= 0 && z < nz; z += dir)
      for (long y = y0; y >= 0 && y < ny; y += dir)
        for (long x = x0; x >= 0 && x < nx; x += dir) {
          std::uint8_t& d = at(x, y, z);
          if (d == 0) continue;
          if (x > 0 && y > 0 && z > 0 && x + 1 < nx && y + 1 < ny && z + 1 < nz) {
            const std::uint8_t* const p = &d;
            int best = d;
            for (int k = 0; k < 13; ++k) best = std::min(best, p[off[k]] + 1);
            d = static_cast<std::uint8_t>(std::min(best, 255));
            continue;
          }
          int best = d;
          for (int dz = -1; dz <= 1; ++dz)
            for (int dy = -1; dy <= 1; ++dy)
              for (int dx = -1; dx <= 1; ++dx) {
                // Before (x, y, z) in this pass's order.
                const long before = (static_cast<long>(dz) * 3 + dy) * 3 + dx;
                if (before * dir >= 0) continue;
                const long qx = x + dx, qy = y + dy, qz = z + dz;
                if (qx < 0 || qy < 0 || qz < 0 || qx >= nx || qy >= ny || qz >= nz) continue;
                best = std::min(best, at(qx, qy, qz) + 1);
              }
          d = static_cast<std::uint8_t>(std::min(best, 255));
        }
  }
}

DynamicModel::DynamicModel(const world::GridGeometry& geometry) : grid_(geometry, raycast::VoxelState::Unknown) {}

void DynamicModel::restore(std::vector<std::uint8_t> states, std::size_t scan_count) {
  if (states.size() != grid_.data().size())
    throw std::invalid_argument("DynamicModel::restore: " + std::to_string(states.size()) + " states for a grid of " +
                                std::to_string(grid_.data().size()) + " voxels");
  for (const std::uint8_t v : states)
    if (v > static_cast<std::uint8_t>(raycast::VoxelState::Unknown))
      throw std::invalid_argument("DynamicModel::restore: a voxel state " + std::to_string(v) + " is not free, occupied or unknown");
  grid_.data() = std::move(states);
  scans_ = scan_count;
}

std::unique_ptr<octomap::OcTree> DynamicModel::exportOctree() const { return raycast::toOctree(grid_); }

IntegrateStats DynamicModel::integrateScan(const Eigen::Isometry3d& pose, const std::vector<Eigen::Vector3f>& points,
                                           const IntegrateOptions& opt) {
  IntegrateStats st;
  st.scan_index = ++scans_;
  st.eraser_ran = opt.eraser_period > 0 && scans_ % static_cast<std::size_t>(opt.eraser_period) == 0;
  st.points_in = points.size();
  const world::GridGeometry& g = grid_.geometry();
  std::uint8_t* const data = grid_.data().data();
  const Eigen::Vector3d o = pose.translation();

  // Operator filter: the rear unit vector in x-y.
  const Eigen::Vector3d hx = pose.linear().col(0);
  const double hn = std::hypot(hx.x(), hx.y());
  const bool filter = opt.operator_filter && hn > 1e-12 && opt.operator_range_m > 0.0 && opt.operator_sector_deg > 0.0;
  const double rear_x = filter ? -hx.x() / hn : 0.0, rear_y = filter ? -hx.y() / hn : 0.0;
  const double cos_half = std::cos(0.5 * opt.operator_sector_deg * M_PI / 180.0);
  const double op_r2 = opt.operator_range_m * opt.operator_range_m;
  const double min_r2 = opt.min_range_m > 0.0 ? opt.min_range_m * opt.min_range_m : 0.0;
  const double max_r = opt.max_range_m;
  const double max_r2 = max_r * max_r;
  const bool dedup = opt.dedup_endpoints;

  reps_.clear();
  far_.clear();
  rep_voxels_.clear();

  // Pass 1: classify, mark endpoint voxels kFresh.
  if (points.size() > std::numeric_limits<std::uint32_t>::max())
    throw std::invalid_argument("DynamicModel::integrateScan: more than 2^32 - 1 points in one scan");
  const std::uint32_t n_points = static_cast<std::uint32_t>(points.size());
  // In chunks: the classification of chunk c + 1 (which prefetches its endpoint voxels) runs
  // before the endpoints of chunk c are marked, so that the grid bytes are in cache by then. The
  // rays keep their point order in reps_ and far_, as in one loop.
  constexpr std::uint32_t kChunkPts = 64;
  struct Endpoints {
    std::uint32_t n = 0;
    std::uint32_t point[kChunkPts];
    std::size_t idx[kChunkPts];
  } chunk[2];
  const auto classify = [&](std::uint64_t first, Endpoints& e) {
    e.n = 0;
    const std::uint64_t last = std::min<std::uint64_t>(n_points, first + kChunkPts);
    for (std::uint32_t i = static_cast<std::uint32_t>(first); i < last; ++i) {
      const Eigen::Vector3d p = points[i].cast<double>();
      if (!p.allFinite()) {
        ++st.points_invalid;
        continue;
      }
      const Eigen::Vector3d dv = p - o;
      if (filter) {
        const double dxy2 = dv.x() * dv.x() + dv.y() * dv.y();
        if (dxy2 < op_r2 && dxy2 > 0.0) {
          const double dot = dv.x() * rear_x + dv.y() * rear_y;
          if (dot >= std::sqrt(dxy2) * cos_half) {
            ++st.points_operator;
            continue;
          }
        }
      }
      const double r2 = dv.squaredNorm();
      if (r2 == 0.0 || r2 < min_r2) {
        ++st.points_min_range;
        continue;
      }
      if (r2 > max_r2) {
        ++st.points_max_range;
        const Eigen::Vector3d end = o + dv * (max_r / std::sqrt(r2));
        far_.emplace_back(voxelKey(g.voxelOf(end)) | kTruncatedBit, i);
        continue;
      }
      ++st.points_used;
      const Eigen::Vector3i v = g.voxelOf(p);
      if (!g.contains(v)) {
        ++st.points_outside_grid;
        far_.emplace_back(voxelKey(v), i);
        continue;
      }
      const std::size_t idx = g.index(v);
      __builtin_prefetch(data + idx, 1);
      e.point[e.n] = i;
      e.idx[e.n++] = idx;
    }
  };
  const auto mark = [&](const Endpoints& e) {
    for (std::uint32_t k = 0; k < e.n; ++k) {
      const std::size_t idx = e.idx[k];
      const std::uint8_t b = data[idx];
      if (b == kFresh) {
        if (!dedup) reps_.push_back(e.point[k]);
        continue;
      }
      st.voxels_occupied += b != kOcc;
      data[idx] = kFresh;
      rep_voxels_.push_back(idx);
      reps_.push_back(e.point[k]);
    }
  };
  if (n_points > 0) classify(0, chunk[0]);
  std::uint32_t cur = 0;
  for (std::uint64_t first = 0; first < n_points; first += kChunkPts, cur ^= 1) {
    if (first + kChunkPts < n_points) classify(first + kChunkPts, chunk[cur ^ 1]);
    mark(chunk[cur]);
  }
  if (dedup && !far_.empty()) {
    detail::sortKeyedByIncreasingIndex(far_, far_scratch_);
    far_.erase(std::unique(far_.begin(), far_.end(), [](const auto& a, const auto& b) { return a.first == b.first; }),
               far_.end());
  }

  // Pass 2: carve (skipping the blocks it cannot change, marked after pass 1).
  const bool eraser = st.eraser_ran;
  Carve c{data};
  if (opt.skip_settled_blocks) {
    markBlocks(grid_, eraser, mask_);
    if (mask_.prepareSkipping()) c.mask = &mask_;
  }
  for (const std::uint32_t i : reps_) {
    const Eigen::Vector3d p = points[i].cast<double>();
    eraser ? carveSegment<true>(g, o, p, c) : carveSegment<false>(g, o, p, c);
  }
  for (const auto& [key, i] : far_) {
    const Eigen::Vector3d p = points[i].cast<double>();
    if (key & kTruncatedBit) {
      const Eigen::Vector3d dv = p - o;
      const Eigen::Vector3d end = o + dv * (max_r / std::sqrt(dv.squaredNorm()));
      carveSegment<false>(g, o, end, c);
    } else {
      eraser ? carveSegment<true>(g, o, p, c) : carveSegment<false>(g, o, p, c);
    }
  }
  const std::size_t freed = c.freed, erased = c.erased, steps = c.steps;

  // Pass 3: this scan's endpoints become Occupied.
  for (const std::size_t idx : rep_voxels_) data[idx] = kOcc;

  st.endpoint_voxels = rep_voxels_.size();
  st.rays_cast = reps_.size() + far_.size();
  st.voxel_steps = steps;
  st.voxels_freed = freed;
  st.voxels_erased = erased;
  return st;
}

}  // namespace ess::nbs
