#pragma once
// A triangle mesh with a per-face label, ready for exact ray tracing (an Embree BVH behind a
// pimpl: no Embree type in this header).

#include "ess/world/mesh.hpp"
#include "ess/world/scene.hpp"

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <cstdint>
#include <memory>
#include <vector>

namespace ess::sim {

/// Label of the hall shell (floor, walls, roof, pillars) in MeshScene::fromScene.
inline constexpr std::int32_t kShellLabel = -1;
/// Label reported by the batch functions for a ray that hits nothing.
inline constexpr std::int32_t kNoHitLabel = -2;

/// The first surface along a ray.
struct Hit {
  bool hit = false;
  double range_m = 0.0;        ///< distance from the origin to `point` (direction normalised)
  std::int32_t label = kNoHitLabel;  ///< label of the face hit
  std::uint32_t face = 0;      ///< index of the face hit in the source mesh
  Eigen::Vector3d point{Eigen::Vector3d::Zero()};  ///< origin + direction * range_m
};

/// A traced mesh. Embree finds the face along each ray (single precision); the range is then
/// recomputed in double precision against the face's plane from the double vertices, so ranges
/// and points are exact to ~1e-12 relative (not float-rounded). Faces are hit from both sides.
/// Built once (BVH, RTC_BUILD_QUALITY_HIGH, on an Embree device limited to one thread), then
/// immutable: every const member is thread-safe. Non-copyable, movable.
class MeshScene {
 public:
  /// `face_labels[f]` is the label of `mesh.faces[f]`. Throws std::invalid_argument when the
  /// sizes differ, a face indexes a missing vertex or a vertex is not finite; std::runtime_error
  /// when Embree fails. An empty mesh is allowed (every ray misses).
  MeshScene(const world::Mesh& mesh, const std::vector<std::int32_t>& face_labels);
  /// The shell (label kShellLabel = -1) and every object's mesh (label = object id), in that order.
  static MeshScene fromScene(const world::Scene& scene);

  ~MeshScene();
  MeshScene(MeshScene&&) noexcept;
  MeshScene& operator=(MeshScene&&) noexcept;
  MeshScene(const MeshScene&) = delete;
  MeshScene& operator=(const MeshScene&) = delete;

  std::size_t numTriangles() const;
  /// The axis-aligned box of every vertex (empty for an empty mesh).
  const Eigen::AlignedBox3d& bounds() const;
  std::int32_t faceLabel(std::size_t face) const;

  /// The first surface at a distance in [tnear_m, tfar_m] along `direction` (any length > 0; it is
  /// normalised) from `origin`. tfar_m is applied to the exact range; tnear_m in single precision.
  Hit intersect(const Eigen::Vector3d& origin, const Eigen::Vector3d& direction, double tnear_m,
                double tfar_m) const;
  /// One ray per direction from one origin (traced in coherent packets); same results as
  /// intersect() on each.
  std::vector<Hit> intersectMany(const Eigen::Vector3d& origin, const std::vector<Eigen::Vector3d>& directions,
                                 double tnear_m, double tfar_m) const;
  /// The fast path (no allocation): `count` rays from `origin_world` along
  /// normalise(rotation_world * directions[i]) (directions e.g. a sensor-frame direction set, in
  /// order so that neighbours are coherent), traced in packets of 16. Writes range_m[i] (+inf on a
  /// miss) and label[i] (kNoHitLabel on a miss); `label` may be null.
  void intersectFan(const Eigen::Vector3d& origin_world, const Eigen::Matrix3d& rotation_world,
                    const Eigen::Vector3f* directions, std::size_t count, double tnear_m, double tfar_m,
                    double* range_m, std::int32_t* label) const;

  /// Opaque implementation (defined in the module's sources).
  struct Impl;
  const Impl& impl() const { return *impl_; }

 private:
  std::unique_ptr<Impl> impl_;
};

}  // namespace ess::sim
