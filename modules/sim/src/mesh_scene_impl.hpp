#pragma once
// MeshScene's implementation (Embree 3), shared by the module's sources only.

#include "ess/sim/mesh_scene.hpp"

#include <embree3/rtcore.h>

#include <Eigen/Core>
#include <cmath>
#include <cstdint>
#include <limits>
#include <vector>

namespace ess::sim {

struct MeshScene::Impl {
  RTCDevice device = nullptr;
  RTCScene scene = nullptr;
  std::vector<Eigen::Vector4d> planes;  ///< per face: unit normal n and n . a (n = 0: degenerate)
  std::vector<std::int32_t> labels;     ///< per face
  Eigen::AlignedBox3d bounds;           ///< of the vertices

  Impl() = default;
  Impl(const Impl&) = delete;
  Impl& operator=(const Impl&) = delete;
  ~Impl() {
    if (scene) rtcReleaseScene(scene);
    if (device) rtcReleaseDevice(device);
  }

  /// The exact range along unit `d` from `o` to the plane of `face`, starting from Embree's
  /// single-precision `t_embree` (kept for a degenerate face or a grazing ray).
  double refine(std::uint32_t face, const Eigen::Vector3d& o, const Eigen::Vector3d& d, double t_embree) const {
    const Eigen::Vector4d& p = planes[face];
    const Eigen::Vector3d n = p.head<3>();
    const double nd = n.dot(d);
    if (std::abs(nd) < 1e-9) return t_embree;
    const double t = (p[3] - n.dot(o)) / nd;
    if (!std::isfinite(t) || std::abs(t - t_embree) > 1e-4 + 1e-5 * std::abs(t_embree)) return t_embree;
    return t;
  }

  /// A direction component for Embree: magnitudes below 1e-12 become exactly 0. Embree 3.13's
  /// coherent packet traversal loses the whole packet when a component is a tiny non-zero (below
  /// ~1e-18, e.g. sin(-pi) * sin(phi) of a direction set); zero is handled.
  static float rayComponent(double c) { return std::abs(c) < 1e-12 ? 0.f : static_cast<float>(c); }

  /// Embree's tfar, a little beyond `tfar_m` so that a surface at exactly tfar_m is found despite
  /// single precision; the exact (refined) range is then compared with tfar_m itself.
  static float widenedTfar(double tfar_m) {
    if (!std::isfinite(tfar_m)) return std::numeric_limits<float>::infinity();
    return static_cast<float>(tfar_m + 1e-6 * std::abs(tfar_m) + 1e-6);
  }

  /// Traces `n` rays from `o` along unit directions dir(i) (Eigen::Vector3d), in coherent
  /// packets of 16 (dir(i) for the 16 rays i of a packet, base = 16 k, before on_ray for any of
  /// them: simulateScan keeps the packet's directions by i & 15); calls on_ray(i, dir, range_m,
  /// face, label) in order, range_m = +inf and
  /// label = kNoHitLabel on a miss. The exact range is <= tfar_m; tnear_m is applied in
  /// single precision (a surface within ~1e-7 relative of tnear_m may be found or not).
  template <class DirFn, class OnRay>
  void traceFan(const Eigen::Vector3d& o, std::size_t n, double tnear_m, double tfar_m, DirFn&& dir,
                OnRay&& on_ray) const {
    constexpr std::size_t K = 16;
    constexpr double kInf = std::numeric_limits<double>::infinity();
    if (planes.empty()) {
      for (std::size_t i = 0; i < n; ++i) on_ray(i, dir(i), kInf, 0u, kNoHitLabel);
      return;
    }
    RTCIntersectContext ctx;
    rtcInitIntersectContext(&ctx);
    ctx.flags = RTC_INTERSECT_CONTEXT_FLAG_COHERENT;
    RTCRayHit16 rh;  // 64-byte aligned by its declaration
    alignas(64) int valid[K];
    Eigen::Vector3d dw[K];
    const float ox = static_cast<float>(o.x()), oy = static_cast<float>(o.y()), oz = static_cast<float>(o.z());
    const float tn = static_cast<float>(tnear_m);
    const float tf = widenedTfar(tfar_m);
    for (std::size_t base = 0; base < n; base += K) {
      const std::size_t m = std::min(K, n - base);
      for (std::size_t k = 0; k < K; ++k) {
        const bool on = k < m;
        valid[k] = on ? -1 : 0;
        const Eigen::Vector3d d = on ? dir(base + k) : Eigen::Vector3d::UnitZ();
        dw[k] = d;
        rh.ray.org_x[k] = ox;
        rh.ray.org_y[k] = oy;
        rh.ray.org_z[k] = oz;
        rh.ray.dir_x[k] = rayComponent(d.x());
        rh.ray.dir_y[k] = rayComponent(d.y());
        rh.ray.dir_z[k] = rayComponent(d.z());
        rh.ray.tnear[k] = tn;
        rh.ray.tfar[k] = tf;
        rh.ray.time[k] = 0.f;
        rh.ray.mask[k] = 0xFFFFFFFFu;
        rh.ray.id[k] = static_cast<unsigned>(k);
        rh.ray.flags[k] = 0;
        rh.hit.geomID[k] = RTC_INVALID_GEOMETRY_ID;
        rh.hit.primID[k] = RTC_INVALID_GEOMETRY_ID;
        rh.hit.instID[0][k] = RTC_INVALID_GEOMETRY_ID;
      }
      rtcIntersect16(valid, scene, &ctx, &rh);
      for (std::size_t k = 0; k < m; ++k) {
        if (rh.hit.geomID[k] == RTC_INVALID_GEOMETRY_ID) {
          on_ray(base + k, dw[k], kInf, 0u, kNoHitLabel);
        } else {
          const std::uint32_t f = rh.hit.primID[k];
          const double r = refine(f, o, dw[k], rh.ray.tfar[k]);
          if (r <= tfar_m) on_ray(base + k, dw[k], r, f, labels[f]);
          else on_ray(base + k, dw[k], kInf, 0u, kNoHitLabel);
        }
      }
    }
  }
};

}  // namespace ess::sim
