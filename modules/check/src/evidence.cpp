// Missing and unexpected equipment: ray evidence through the prior surfaces, and clusters of the
// hall-wide occupancy that no object explains (issue #17).
#include "ess/check/evidence.hpp"
#include "ess/common/kdtree.hpp"
#include "ess/common/parallel.hpp"

#include "ess/sim/mesh_scene.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <deque>
#include <mutex>
#include <unordered_map>

namespace ess::check {

// ---------------------------------------------------------------------------------------------
// Ray evidence

struct RayEvidence::Impl {
  CheckConfig cfg;
  sim::MeshScene scene;
  std::vector<RayCounts> counts;
  std::size_t rays = 0;
  static sim::MeshScene build(const world::Scene& prior) {
    world::Mesh all;
    std::vector<std::int32_t> labels;
    for (std::size_t i = 0; i < prior.objects.size(); ++i) {
      all.append(prior.objects[i].mesh);
      labels.resize(all.faces.size(), static_cast<std::int32_t>(i));
    }
    return sim::MeshScene(all, labels);
  }
  Impl(const world::Scene& prior, const CheckConfig& c) : cfg(c), scene(build(prior)), counts(prior.objects.size()) {}
};

RayEvidence::RayEvidence(const world::Scene& prior, const CheckConfig& config)
    : impl_(std::make_unique<Impl>(prior, config)) {}
RayEvidence::~RayEvidence() = default;
const std::vector<RayCounts>& RayEvidence::counts() const { return impl_->counts; }
std::size_t RayEvidence::rays() const { return impl_->rays; }

void RayEvidence::addScan(const Eigen::Vector3d& origin, const std::vector<Eigen::Vector3f>& points) {
  auto& I = *impl_;
  const std::size_t chunk = 4096;
  const std::size_t nchunks = (points.size() + chunk - 1) / chunk;
  std::mutex m;
  const double tol = I.cfg.ray_tolerance_m;
  ess::parallelFor(nchunks, I.cfg.num_threads, [&](std::size_t c) {
    const std::size_t b = c * chunk, e = std::min(points.size(), b + chunk);
    std::vector<Eigen::Vector3d> dirs;
    std::vector<double> range;
    dirs.reserve(e - b);
    range.reserve(e - b);
    for (std::size_t k = b; k < e; ++k) {
      const Eigen::Vector3d d = points[k].cast<double>() - origin;
      const double r = d.norm();
      if (r < 0.2) continue;
      dirs.push_back(d / r);
      range.push_back(r);
    }
    const auto hits = I.scene.intersectMany(origin, dirs, 0.05, 1e9);
    std::vector<std::pair<std::int32_t, bool>> local;  // (object, through)
    for (std::size_t k = 0; k < hits.size(); ++k) {
      const auto& h = hits[k];
      if (!h.hit || h.label < 0) continue;
      if (range[k] > h.range_m + tol) local.emplace_back(h.label, true);         // returned beyond its surface
      else if (range[k] >= h.range_m - tol) local.emplace_back(h.label, false);  // ended on it
      // else: something in front of it stopped the ray (no evidence)
    }
    std::lock_guard<std::mutex> l(m);
    for (const auto& [o, through] : local) (through ? I.counts[o].through : I.counts[o].hit)++;
    I.rays += dirs.size();
  });
}

void applyRayEvidence(std::vector<ObjectResult>& results, const std::vector<RayCounts>& counts, const CheckConfig& cfg) {
  for (std::size_t i = 0; i < results.size() && i < counts.size(); ++i) {
    auto& r = results[i];
    r.rays_through = counts[i].through;
    r.rays_hit = counts[i].hit;
    const std::size_t reached = r.rays_through + r.rays_hit;
    const bool seen_through = static_cast<int>(r.rays_through) >= cfg.missing_min_rays &&
                              static_cast<double>(r.rays_through) >= cfg.missing_through_fraction * static_cast<double>(reached);
    if (!seen_through) continue;
    char buf[320];
    if (r.status == ObjectStatus::NotEnoughData) {
      std::snprintf(buf, sizeof buf, "%zu scan rays passed through where its surface should be, %zu ended on it (%s)",
                    r.rays_through, r.rays_hit, r.reason.c_str());
    } else if (r.status == ObjectStatus::Ok &&
               (r.fitness < cfg.relocated_min_fitness || r.seen_fraction < cfg.relocated_min_seen_fraction)) {
      // Its place is empty and the best fit elsewhere is weak: the search fitted the template to
      // other geometry, so the object is not there either.
      std::snprintf(buf, sizeof buf,
                    "%zu scan rays passed through where its surface should be, %zu ended on it; the best fit elsewhere "
                    "(offset %.2f, %.2f m, fitness %.2f, %.0f %% of the surface seen) is too weak to be its new place",
                    r.rays_through, r.rays_hit, r.dx_m, r.dy_m, r.fitness, 100.0 * r.seen_fraction);
    } else {
      continue;
    }
    r.status = ObjectStatus::Missing;
    r.reason = buf;
  }
}

// ---------------------------------------------------------------------------------------------
// Hall-wide occupancy

namespace {
std::uint64_t voxelKey(int ix, int iy, int iz) {
  return (static_cast<std::uint64_t>(ix + (1 << 20)) & 0x1fffff) << 42 |
         (static_cast<std::uint64_t>(iy + (1 << 20)) & 0x1fffff) << 21 | (static_cast<std::uint64_t>(iz + (1 << 20)) & 0x1fffff);
}
void voxelIndex(std::uint64_t k, int& ix, int& iy, int& iz) {
  ix = static_cast<int>((k >> 42) & 0x1fffff) - (1 << 20);
  iy = static_cast<int>((k >> 21) & 0x1fffff) - (1 << 20);
  iz = static_cast<int>(k & 0x1fffff) - (1 << 20);
}
struct Acc {
  double sx = 0, sy = 0, sz = 0;
  std::uint32_t n = 0;
};
}  // namespace

struct HallOccupancy::Impl {
  world::HallConfig hall;
  CheckConfig cfg;
  std::unordered_map<std::uint64_t, Acc> cells;
};

HallOccupancy::HallOccupancy(const world::HallConfig& hall, const CheckConfig& config) : impl_(std::make_unique<Impl>()) {
  impl_->hall = hall;
  impl_->cfg = config;
  impl_->cells.reserve(1u << 20);
}
HallOccupancy::~HallOccupancy() = default;

bool HallOccupancy::keeps(const Eigen::Vector3f& p) const {
  const auto& H = impl_->hall;
  const double b = impl_->cfg.unexpected_shell_band_m;
  if (!p.allFinite() || p.z() < impl_->cfg.unexpected_floor_band_m || p.z() > H.height_m - b) return false;
  if (p.x() < H.x_min_m + b || p.x() > H.x_max_m - b || p.y() < H.y_min_m + b || p.y() > H.y_max_m - b) return false;
  const double h = 0.5 * H.pillar_size_m + b;
  for (const auto& c : H.pillars)
    if (std::abs(p.x() - c.x()) < h && std::abs(p.y() - c.y()) < h) return false;
  return true;
}

void HallOccupancy::add(const std::vector<Eigen::Vector3f>& points) {
  auto& I = *impl_;
  const double inv = 1.0 / I.cfg.unexpected_voxel_m;
  for (const auto& p : points) {
    auto& a = I.cells[voxelKey(static_cast<int>(std::floor(p.x() * inv)), static_cast<int>(std::floor(p.y() * inv)),
                               static_cast<int>(std::floor(p.z() * inv)))];
    a.sx += p.x();
    a.sy += p.y();
    a.sz += p.z();
    ++a.n;
  }
}

std::vector<HallOccupancy::Voxel> HallOccupancy::voxels() const {
  std::vector<Voxel> out;
  out.reserve(impl_->cells.size());
  for (const auto& [k, a] : impl_->cells)
    out.push_back(Voxel{Eigen::Vector3f(static_cast<float>(a.sx / a.n), static_cast<float>(a.sy / a.n),
                                        static_cast<float>(a.sz / a.n)),
                        a.n});
  return out;
}

// ---------------------------------------------------------------------------------------------
// Unexpected clusters

void minAreaRectangle(const world::Polygon2& hull, Eigen::Vector2d& centre, double& sx, double& sy, double& yaw) {
  centre.setZero();
  sx = sy = yaw = 0;
  if (hull.empty()) return;
  double best = std::numeric_limits<double>::infinity();
  const std::size_t n = hull.size();
  for (std::size_t i = 0; i < std::max<std::size_t>(n, 1); ++i) {
    Eigen::Vector2d e = n >= 2 ? Eigen::Vector2d(hull[(i + 1) % n] - hull[i]) : Eigen::Vector2d(1, 0);
    if (e.norm() < 1e-9) continue;
    e.normalize();
    const Eigen::Vector2d f(-e.y(), e.x());
    double a0 = 1e300, a1 = -1e300, b0 = 1e300, b1 = -1e300;
    for (const auto& p : hull) {
      a0 = std::min(a0, p.dot(e));
      a1 = std::max(a1, p.dot(e));
      b0 = std::min(b0, p.dot(f));
      b1 = std::max(b1, p.dot(f));
    }
    const double area = (a1 - a0) * (b1 - b0);
    if (area < best - 1e-12) {
      best = area;
      centre = 0.5 * (a0 + a1) * e + 0.5 * (b0 + b1) * f;
      sx = a1 - a0;
      sy = b1 - b0;
      yaw = std::atan2(e.y(), e.x());
    }
  }
  // yaw in (-pi/2, pi/2]
  while (yaw > M_PI / 2 + 1e-12) yaw -= M_PI;
  while (yaw <= -M_PI / 2 + 1e-12) yaw += M_PI;
}

std::vector<UnexpectedCluster> findUnexpected(const world::Scene& prior, const std::vector<ObjectResult>& results,
                                              const HallOccupancy& occupancy, const CheckConfig& cfg) {
  // The surfaces that explain a point: every object but the missing ones, where it was judged to be.
  std::vector<Eigen::Vector3f> surf;
  struct Envelope {
    Eigen::Vector2d axis;
    double reach, top;
  };
  std::vector<Envelope> envelopes;
  for (std::size_t i = 0; i < prior.objects.size(); ++i) {
    const auto& o = prior.objects[i];
    const ObjectResult* r = i < results.size() ? &results[i] : nullptr;
    if (r && r->status == ObjectStatus::Missing) continue;
    const Eigen::Isometry3f m = (r && r->status == ObjectStatus::Ok ? r->motion : Eigen::Isometry3d::Identity()).cast<float>();
    const auto s = sampleWithNormals(o.mesh, 400.0, cfg.seed * 31 + i);
    for (const auto& p : s.points) surf.push_back(m * p);
    if (r && r->configuration_differs && o.parts.articulated()) {
      world::Aabb base;
      const Eigen::Isometry3d inv = o.pose.inverse();
      for (const auto& v : o.mesh.vertices)
        if ((inv * v).z() <= o.parts.base_max_z_m) base.extend(v);
      if (base.empty()) continue;
      const Eigen::Vector3d c = r->motion * base.center();
      envelopes.push_back({c.head<2>(), o.parts.reach_m, o.bounds.max.z() + 1.0});
    }
  }
  const KdTree3f tree(surf);
  const auto vox = occupancy.voxels();
  const double inv = 1.0 / cfg.unexpected_voxel_m;
  const float d2 = static_cast<float>(cfg.unexpected_distance_m * cfg.unexpected_distance_m);
  std::vector<char> loose(vox.size(), 0);
  ess::parallelFor(vox.size(), cfg.num_threads, [&](std::size_t k) {
    const auto& p = vox[k].centroid;
    for (const auto& e : envelopes)
      if (p.z() <= e.top && (p.head<2>().cast<double>() - e.axis).norm() <= e.reach) return;
    if (tree.empty() || tree.nearestWithin(p, d2).second >= d2) loose[k] = 1;
  });
  std::unordered_map<std::uint64_t, std::uint32_t> index;
  for (std::size_t k = 0; k < vox.size(); ++k)
    if (loose[k]) {
      const auto& p = vox[k].centroid;
      index.emplace(voxelKey(static_cast<int>(std::floor(p.x() * inv)), static_cast<int>(std::floor(p.y() * inv)),
                             static_cast<int>(std::floor(p.z() * inv))),
                    static_cast<std::uint32_t>(k));
    }
  // 26-connected components.
  std::vector<char> done(vox.size(), 0);
  std::vector<UnexpectedCluster> out;
  // Deterministic order: by key.
  std::vector<std::pair<std::uint64_t, std::uint32_t>> seeds(index.begin(), index.end());
  std::sort(seeds.begin(), seeds.end());
  for (const auto& [key0, k0] : seeds) {
    if (done[k0]) continue;
    std::vector<std::uint32_t> members;
    std::deque<std::uint64_t> q{key0};
    done[k0] = 1;
    while (!q.empty()) {
      const std::uint64_t key = q.front();
      q.pop_front();
      members.push_back(index.at(key));
      int ix, iy, iz;
      voxelIndex(key, ix, iy, iz);
      for (int a = -1; a <= 1; ++a)
        for (int b = -1; b <= 1; ++b)
          for (int c = -1; c <= 1; ++c) {
            const auto it = index.find(voxelKey(ix + a, iy + b, iz + c));
            if (it == index.end() || done[it->second]) continue;
            done[it->second] = 1;
            q.push_back(it->first);
          }
    }
    UnexpectedCluster u;
    world::Mesh hullpts;
    u.z_min_m = 1e300;
    u.z_max_m = -1e300;
    for (auto m : members) {
      const auto& v = vox[m];
      u.points += v.points;
      hullpts.vertices.push_back(v.centroid.cast<double>());
      u.z_min_m = std::min(u.z_min_m, static_cast<double>(v.centroid.z()));
      u.z_max_m = std::max(u.z_max_m, static_cast<double>(v.centroid.z()));
    }
    u.voxels = members.size();
    if (static_cast<int>(u.points) < cfg.unexpected_min_points) continue;
    u.hull = world::footprintOf(hullpts);
    minAreaRectangle(u.hull, u.centre, u.size_x_m, u.size_y_m, u.yaw_rad);
    const double extent = std::max({u.size_x_m, u.size_y_m, u.z_max_m - std::min(u.z_min_m, 0.0)});
    if (extent < cfg.unexpected_min_size_m) continue;
    out.push_back(std::move(u));
  }
  std::sort(out.begin(), out.end(), [](const UnexpectedCluster& a, const UnexpectedCluster& b) {
    return a.points != b.points ? a.points > b.points : a.centre.x() < b.centre.x();
  });
  for (std::size_t k = 0; k < out.size(); ++k) out[k].id = static_cast<int>(k + 1);
  return out;
}

}  // namespace ess::check
