#include "ess/sim/mesh_scene.hpp"

#include "mesh_scene_impl.hpp"

#include <stdexcept>
#include <string>

namespace ess::sim {
namespace {

void checkDevice(RTCDevice device, const char* what) {
  const RTCError e = rtcGetDeviceError(device);
  if (e != RTC_ERROR_NONE)
    throw std::runtime_error(std::string("MeshScene: Embree error ") + std::to_string(static_cast<int>(e)) +
                             " while " + what);
}

}  // namespace

MeshScene::MeshScene(const world::Mesh& mesh, const std::vector<std::int32_t>& face_labels)
    : impl_(std::make_unique<Impl>()) {
  const std::size_t nv = mesh.vertices.size(), nf = mesh.faces.size();
  if (face_labels.size() != nf)
    throw std::invalid_argument("MeshScene: " + std::to_string(face_labels.size()) + " labels for " +
                                std::to_string(nf) + " faces");
  for (std::size_t v = 0; v < nv; ++v)
    if (!mesh.vertices[v].allFinite())
      throw std::invalid_argument("MeshScene: vertex " + std::to_string(v) + " is not finite");
  for (std::size_t f = 0; f < nf; ++f)
    for (int c = 0; c < 3; ++c)
      if (mesh.faces[f][c] < 0 || static_cast<std::size_t>(mesh.faces[f][c]) >= nv)
        throw std::invalid_argument("MeshScene: face " + std::to_string(f) + " indexes a missing vertex");
  if (nf > 0xFFFFFFF0u) throw std::invalid_argument("MeshScene: too many faces");

  Impl& im = *impl_;
  im.labels = face_labels;
  for (const auto& v : mesh.vertices) im.bounds.extend(v);
  im.planes.resize(nf);
  for (std::size_t f = 0; f < nf; ++f) {
    const Eigen::Vector3d& a = mesh.vertices[static_cast<std::size_t>(mesh.faces[f][0])];
    const Eigen::Vector3d& b = mesh.vertices[static_cast<std::size_t>(mesh.faces[f][1])];
    const Eigen::Vector3d& c = mesh.vertices[static_cast<std::size_t>(mesh.faces[f][2])];
    Eigen::Vector3d n = (b - a).cross(c - a);
    const double len = n.norm();
    if (len > 1e-300 && std::isfinite(len)) n /= len; else n.setZero();
    im.planes[f] << n, n.dot(a);
  }

  // One thread: the BVH build and every trace stay on the caller's core (honest single-core figures).
  im.device = rtcNewDevice("threads=1");
  if (!im.device)
    throw std::runtime_error("MeshScene: cannot create an Embree device (error " +
                             std::to_string(static_cast<int>(rtcGetDeviceError(nullptr))) + ")");
  im.scene = rtcNewScene(im.device);
  rtcSetSceneBuildQuality(im.scene, RTC_BUILD_QUALITY_HIGH);
  rtcSetSceneFlags(im.scene, RTC_SCENE_FLAG_NONE);
  if (nf > 0) {
    RTCGeometry geom = rtcNewGeometry(im.device, RTC_GEOMETRY_TYPE_TRIANGLE);
    rtcSetGeometryBuildQuality(geom, RTC_BUILD_QUALITY_HIGH);
    auto* vb = static_cast<float*>(rtcSetNewGeometryBuffer(geom, RTC_BUFFER_TYPE_VERTEX, 0, RTC_FORMAT_FLOAT3,
                                                           3 * sizeof(float), nv));
    auto* ib = static_cast<unsigned*>(rtcSetNewGeometryBuffer(geom, RTC_BUFFER_TYPE_INDEX, 0, RTC_FORMAT_UINT3,
                                                              3 * sizeof(unsigned), nf));
    if (!vb || !ib) {
      rtcReleaseGeometry(geom);
      checkDevice(im.device, "allocating the mesh buffers");
      throw std::runtime_error("MeshScene: cannot allocate the mesh buffers");
    }
    for (std::size_t v = 0; v < nv; ++v)
      for (int c = 0; c < 3; ++c) vb[3 * v + static_cast<std::size_t>(c)] = static_cast<float>(mesh.vertices[v][c]);
    for (std::size_t f = 0; f < nf; ++f)
      for (int c = 0; c < 3; ++c) ib[3 * f + static_cast<std::size_t>(c)] = static_cast<unsigned>(mesh.faces[f][c]);
    rtcCommitGeometry(geom);
    rtcAttachGeometry(im.scene, geom);
    rtcReleaseGeometry(geom);
  }
  rtcCommitScene(im.scene);
  checkDevice(im.device, "building the BVH");
}

MeshScene MeshScene::fromScene(const world::Scene& scene) {
  world::Mesh mesh = scene.shell;
  std::vector<std::int32_t> labels(scene.shell.faces.size(), kShellLabel);
  for (const auto& o : scene.objects) {
    mesh.append(o.mesh);
    labels.insert(labels.end(), o.mesh.faces.size(), static_cast<std::int32_t>(o.id));
  }
  return MeshScene(mesh, labels);
}

MeshScene::~MeshScene() = default;
MeshScene::MeshScene(MeshScene&&) noexcept = default;
MeshScene& MeshScene::operator=(MeshScene&&) noexcept = default;

std::size_t MeshScene::numTriangles() const { return impl_->planes.size(); }
const Eigen::AlignedBox3d& MeshScene::bounds() const { return impl_->bounds; }

std::int32_t MeshScene::faceLabel(std::size_t face) const { return impl_->labels.at(face); }

Hit MeshScene::intersect(const Eigen::Vector3d& origin, const Eigen::Vector3d& direction, double tnear_m,
                         double tfar_m) const {
  Hit h;
  const double len = direction.norm();
  if (!(len > 0.0) || !std::isfinite(len) || !origin.allFinite() || impl_->planes.empty()) return h;
  const Eigen::Vector3d d = direction / len;
  RTCIntersectContext ctx;
  rtcInitIntersectContext(&ctx);
  RTCRayHit rh;
  rh.ray.org_x = static_cast<float>(origin.x());
  rh.ray.org_y = static_cast<float>(origin.y());
  rh.ray.org_z = static_cast<float>(origin.z());
  rh.ray.dir_x = Impl::rayComponent(d.x());
  rh.ray.dir_y = Impl::rayComponent(d.y());
  rh.ray.dir_z = Impl::rayComponent(d.z());
  rh.ray.tnear = static_cast<float>(tnear_m);
  rh.ray.tfar = Impl::widenedTfar(tfar_m);
  rh.ray.time = 0.f;
  rh.ray.mask = 0xFFFFFFFFu;
  rh.ray.id = 0;
  rh.ray.flags = 0;
  rh.hit.geomID = RTC_INVALID_GEOMETRY_ID;
  rh.hit.primID = RTC_INVALID_GEOMETRY_ID;
  rh.hit.instID[0] = RTC_INVALID_GEOMETRY_ID;
  rtcIntersect1(impl_->scene, &ctx, &rh);
  if (rh.hit.geomID == RTC_INVALID_GEOMETRY_ID) return h;
  const double r = impl_->refine(rh.hit.primID, origin, d, rh.ray.tfar);
  if (r > tfar_m) return h;
  h.hit = true;
  h.face = rh.hit.primID;
  h.label = impl_->labels[h.face];
  h.range_m = r;
  h.point = origin + d * h.range_m;
  return h;
}

std::vector<Hit> MeshScene::intersectMany(const Eigen::Vector3d& origin, const std::vector<Eigen::Vector3d>& directions,
                                          double tnear_m, double tfar_m) const {
  std::vector<Hit> out(directions.size());
  std::vector<Eigen::Vector3d> unit(directions.size());
  for (std::size_t i = 0; i < directions.size(); ++i) {
    const double len = directions[i].norm();
    unit[i] = len > 0.0 && std::isfinite(len) ? Eigen::Vector3d(directions[i] / len) : Eigen::Vector3d::Zero();
  }
  impl_->traceFan(origin, directions.size(), tnear_m, tfar_m, [&](std::size_t i) { return unit[i]; },
                  [&](std::size_t i, const Eigen::Vector3d& d, double r, std::uint32_t f, std::int32_t label) {
                    Hit& h = out[i];
                    if (!std::isfinite(r) || d.isZero()) return;
                    h.hit = true;
                    h.range_m = r;
                    h.label = label;
                    h.face = f;
                    h.point = origin + d * r;
                  });
  return out;
}

void MeshScene::intersectFan(const Eigen::Vector3d& origin_world, const Eigen::Matrix3d& rotation_world,
                             const Eigen::Vector3f* directions, std::size_t count, double tnear_m, double tfar_m,
                             double* range_m, std::int32_t* label) const {
  impl_->traceFan(
      origin_world, count, tnear_m, tfar_m,
      [&](std::size_t i) { return (rotation_world * directions[i].cast<double>()).normalized().eval(); },
      [&](std::size_t i, const Eigen::Vector3d&, double r, std::uint32_t, std::int32_t l) {
        range_m[i] = r;
        if (label) label[i] = l;
      });
}

}  // namespace ess::sim
