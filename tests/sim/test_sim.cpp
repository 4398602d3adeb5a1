// Scanner simulation on Embree: exact ranges and labels on hand-made meshes (a unit cube, a box
// room with an object), range limits and occlusion, the noise models' statistics, seeding, the
// presets of Tab. 4.4, scan files (PLY / PCD with the pose), and the default factory.
#include "ess/common/error.hpp"
#include "ess/io/legacy_scan_io.hpp"
#include "ess/io/world_io.hpp"
#include "ess/sim/mesh_scene.hpp"
#include "ess/sim/scan_sim.hpp"
#include "ess/world/scene.hpp"
#include "../test_util.hpp"

#include <gtest/gtest.h>

#include <array>
#include <cmath>
#include <filesystem>
#include <map>
#include <random>
#include <set>

using namespace ess;
using namespace ess::sim;
using Eigen::Vector3d;
using Eigen::Vector3f;

namespace {

struct LabeledMesh {
  world::Mesh mesh;
  std::vector<std::int32_t> labels;

  void quad(const Vector3d& a, const Vector3d& b, const Vector3d& c, const Vector3d& d, std::int32_t label) {
    const int i = static_cast<int>(mesh.vertices.size());
    mesh.vertices.insert(mesh.vertices.end(), {a, b, c, d});
    mesh.faces.emplace_back(i, i + 1, i + 2);
    mesh.faces.emplace_back(i, i + 2, i + 3);
    labels.insert(labels.end(), 2, label);
  }
  /// An axis-aligned box, sides labelled -x, +x, -y, +y, -z, +z.
  void box(const Vector3d& lo, const Vector3d& hi, const std::array<std::int32_t, 6>& side) {
    auto P = [&](int x, int y, int z) { return Vector3d(x ? hi.x() : lo.x(), y ? hi.y() : lo.y(), z ? hi.z() : lo.z()); };
    quad(P(0, 0, 0), P(0, 1, 0), P(0, 1, 1), P(0, 0, 1), side[0]);
    quad(P(1, 0, 0), P(1, 1, 0), P(1, 1, 1), P(1, 0, 1), side[1]);
    quad(P(0, 0, 0), P(1, 0, 0), P(1, 0, 1), P(0, 0, 1), side[2]);
    quad(P(0, 1, 0), P(1, 1, 0), P(1, 1, 1), P(0, 1, 1), side[3]);
    quad(P(0, 0, 0), P(1, 0, 0), P(1, 1, 0), P(0, 1, 0), side[4]);
    quad(P(0, 0, 1), P(1, 0, 1), P(1, 1, 1), P(0, 1, 1), side[5]);
  }
  MeshScene scene() const { return MeshScene(mesh, labels); }
};

// The room: [-3, 3] x [-2, 2] x [0, 3] (labels -x 0, +x 1, -y 2, +y 3, floor 4, roof 5) with an
// object box [1, 1.5] x [-0.5, 0.5] x [0, 1] (labels 10..15 by side).
const Vector3d kRoomLo(-3, -2, 0), kRoomHi(3, 2, 3), kBoxLo(1, -0.5, 0), kBoxHi(1.5, 0.5, 1);

LabeledMesh room() {
  LabeledMesh m;
  m.box(kRoomLo, kRoomHi, {0, 1, 2, 3, 4, 5});
  m.box(kBoxLo, kBoxHi, {10, 11, 12, 13, 14, 15});
  return m;
}

// Plane (unit normal, offset) of a labelled side of the room or the box.
std::pair<Vector3d, double> planeOf(std::int32_t label) {
  const bool box = label >= 10;
  const int side = box ? label - 10 : label;
  const Vector3d& lo = box ? kBoxLo : kRoomLo;
  const Vector3d& hi = box ? kBoxHi : kRoomHi;
  const int axis = side / 2;
  Vector3d n = Vector3d::Zero();
  n[axis] = 1.0;
  return {n, side % 2 ? hi[axis] : lo[axis]};
}

ScanSpec noiseless(ScanSpec s) {
  s.noise = RangeNoise::none();
  return s;
}

// A small cone of directions around +x (h and v field of view `fov_deg`, step `res_deg`).
ScanSpec cone(ScanSpec s, double fov_deg, double res_deg) {
  s.model.h_fov_deg = fov_deg;
  s.model.v_fov_deg = fov_deg;
  s.model.h_res_deg = res_deg;
  s.model.v_res_deg = res_deg;
  return s;
}

// Mean and standard deviation.
std::pair<double, double> stats(const std::vector<double>& v) {
  double m = 0;
  for (double x : v) m += x;
  m /= static_cast<double>(v.size());
  double s = 0;
  for (double x : v) s += (x - m) * (x - m);
  return {m, std::sqrt(s / static_cast<double>(v.size() - 1))};
}

}  // namespace

TEST(MeshScene, UnitCubeGivesExactRangesAndLabels) {
  LabeledMesh m;
  m.box(Vector3d::Zero(), Vector3d::Ones(), {10, 11, 12, 13, 14, 15});
  const MeshScene s = m.scene();
  EXPECT_EQ(s.numTriangles(), 12u);
  const Vector3d c(0.5, 0.5, 0.5);
  for (int axis = 0; axis < 3; ++axis)
    for (int sign : {-1, 1}) {
      Vector3d d = Vector3d::Zero();
      d[axis] = sign;
      const Hit h = s.intersect(c, d, 0.0, 100.0);
      ASSERT_TRUE(h.hit);
      EXPECT_NEAR(h.range_m, 0.5, 1e-6);
      EXPECT_EQ(h.label, 10 + 2 * axis + (sign > 0));
      EXPECT_LT((h.point - (c + 0.5 * d)).norm(), 1e-6);
    }
  // Oblique: from the centre towards (1, 0.75, 0.6) on the +x face, direction not normalised.
  const Vector3d d(0.5, 0.25, 0.1);
  const Hit h = s.intersect(c, d, 0.0, 100.0);
  ASSERT_TRUE(h.hit);
  EXPECT_NEAR(h.range_m, d.norm(), 1e-6);
  EXPECT_EQ(h.label, 11);
  EXPECT_LT((h.point - Vector3d(1, 0.75, 0.6)).norm(), 1e-6);
  // From outside: the near face, the far face beyond tnear, nothing before tfar, nothing behind.
  const Vector3d o(-2, 0.3, 0.7);
  const Hit near = s.intersect(o, Vector3d::UnitX(), 0.0, 100.0);
  ASSERT_TRUE(near.hit);
  EXPECT_NEAR(near.range_m, 2.0, 1e-6);
  EXPECT_EQ(near.label, 10);
  const Hit far = s.intersect(o, Vector3d::UnitX(), 2.5, 100.0);
  ASSERT_TRUE(far.hit);
  EXPECT_NEAR(far.range_m, 3.0, 1e-6);
  EXPECT_EQ(far.label, 11);
  EXPECT_FALSE(s.intersect(o, Vector3d::UnitX(), 0.0, 1.9).hit);
  EXPECT_FALSE(s.intersect(o, -Vector3d::UnitX(), 0.0, 100.0).hit);
}

TEST(MeshScene, RandomRaysInsideTheCubeMatchTheSlabsAndTheBatchMatchesSingleRays) {
  LabeledMesh m;
  m.box(Vector3d::Zero(), Vector3d::Ones(), {10, 11, 12, 13, 14, 15});
  const MeshScene s = m.scene();
  std::mt19937_64 g(7);
  std::uniform_real_distribution<double> u(0.05, 0.95), n(-1.0, 1.0);
  const Vector3d o(u(g), u(g), u(g));
  std::vector<Vector3d> dirs;
  for (int i = 0; i < 1000; ++i) dirs.push_back(Vector3d(n(g), n(g), n(g)).normalized());
  const std::vector<Hit> many = s.intersectMany(o, dirs, 0.0, 10.0);
  ASSERT_EQ(many.size(), dirs.size());
  for (std::size_t i = 0; i < dirs.size(); ++i) {
    const Vector3d& d = dirs[i];
    double best = 1e9;
    int label = -1;
    for (int a = 0; a < 3; ++a) {
      if (d[a] == 0.0) continue;
      const double t = ((d[a] > 0 ? 1.0 : 0.0) - o[a]) / d[a];
      if (t < best) { best = t; label = 10 + 2 * a + (d[a] > 0); }
    }
    const Hit h = s.intersect(o, d, 0.0, 10.0);
    ASSERT_TRUE(h.hit) << i;
    EXPECT_NEAR(h.range_m, best, 1e-6) << i;
    EXPECT_EQ(h.label, label) << i;
    ASSERT_TRUE(many[i].hit) << i;
    EXPECT_NEAR(many[i].range_m, h.range_m, 1e-12) << i;
    EXPECT_EQ(many[i].label, h.label) << i;
    EXPECT_EQ(many[i].face, h.face) << i;
  }
  // The fan (float sensor directions, a rotation) agrees too; misses are +inf / kNoHitLabel.
  std::vector<Vector3f> f(dirs.size());
  for (std::size_t i = 0; i < dirs.size(); ++i) f[i] = dirs[i].cast<float>();
  const Eigen::Matrix3d R = Eigen::AngleAxisd(0.4, Vector3d(1, 2, 3).normalized()).toRotationMatrix();
  std::vector<double> r(f.size());
  std::vector<std::int32_t> l(f.size());
  s.intersectFan(o, R, f.data(), f.size(), 0.0, 10.0, r.data(), l.data());
  for (std::size_t i = 0; i < f.size(); ++i) {
    const Hit h = s.intersect(o, R * f[i].cast<double>(), 0.0, 10.0);
    EXPECT_NEAR(r[i], h.range_m, 1e-12);
    EXPECT_EQ(l[i], h.label);
  }
  s.intersectFan(o, R, f.data(), f.size(), 0.0, 1e-3, r.data(), l.data());
  EXPECT_TRUE(std::isinf(r[0]));
  EXPECT_EQ(l[0], kNoHitLabel);
}

TEST(MeshScene, RejectsBadMeshesAndMoves) {
  LabeledMesh m;
  m.box(Vector3d::Zero(), Vector3d::Ones(), {0, 1, 2, 3, 4, 5});
  auto fewer = m.labels;
  fewer.pop_back();
  EXPECT_THROW(MeshScene(m.mesh, fewer), std::invalid_argument);
  auto bad = m.mesh;
  bad.faces[3][1] = 99;
  EXPECT_THROW(MeshScene(bad, m.labels), std::invalid_argument);
  bad = m.mesh;
  bad.vertices[0].x() = std::nan("");
  EXPECT_THROW(MeshScene(bad, m.labels), std::invalid_argument);
  const MeshScene empty(world::Mesh{}, {});
  EXPECT_FALSE(empty.intersect(Vector3d::Zero(), Vector3d::UnitX(), 0.0, 1e9).hit);
  MeshScene a = m.scene();
  MeshScene b = std::move(a);
  EXPECT_NEAR(b.intersect(Vector3d(0.5, 0.5, 0.5), Vector3d::UnitZ(), 0, 10).range_m, 0.5, 1e-9);
  a = std::move(b);
  EXPECT_EQ(a.faceLabel(11), 5);
}

TEST(SimulateScan, NoiselessRoomScanHasExactPointsLabelsAndRotatedDirections) {
  const MeshScene s = room().scene();
  ScanSpec spec = noiseless(ScanSpec::terrestrial(2.0, 1.2));
  const Eigen::Isometry3d pose = spec.sensorPose(-1.0, 0.5, 0.7);
  EXPECT_NEAR(pose.translation().z(), 1.2, 1e-12);
  const auto dirs = raycast::directionSet(spec.model);
  const SimulatedScan scan = simulateScan(s, spec, pose, 1);
  EXPECT_EQ(scan.num_rays, dirs.size());
  EXPECT_EQ(scan.size(), dirs.size());  // a closed room, everything within 0.6-60 m
  ASSERT_EQ(scan.labels.size(), scan.size());
  ASSERT_EQ(scan.ray_index.size(), scan.size());
  const Vector3d o = pose.translation();
  std::set<std::int32_t> seen;
  for (std::size_t i = 0; i < scan.size(); ++i) {
    const Vector3d d = pose.linear() * dirs[scan.ray_index[i]].cast<double>();
    const Hit h = s.intersect(o, d, 0.0, 100.0);
    const Vector3d p = scan.points_world[i].cast<double>();
    ASSERT_TRUE(h.hit);
    EXPECT_LT((p - h.point).norm(), 1e-5);
    EXPECT_EQ(scan.labels[i], h.label);
    EXPECT_LT(((p - o).normalized() - d.normalized()).norm(), 1e-5);
    const auto [n, off] = planeOf(scan.labels[i]);
    EXPECT_LT(std::abs(n.dot(p) - off), 1e-5) << scan.labels[i];
    seen.insert(scan.labels[i]);
  }
  // Every room side and, from (-1, 0.5, 1.2), the box's -x side (its top is seen within a
  // 1-degree band only, between two 2-degree rows).
  for (std::int32_t l : {0, 1, 2, 3, 4, 5, 10}) EXPECT_TRUE(seen.count(l)) << l;
  for (std::int32_t l : {11, 12, 14}) EXPECT_FALSE(seen.count(l)) << l;
}

TEST(SimulateScan, KeepsOnlyTrueRangesWithinTheLimitsAndNearSurfacesOcclude) {
  const MeshScene s = room().scene();
  ScanSpec spec = noiseless(ScanSpec::terrestrial(2.0, 0.5));
  const Eigen::Isometry3d pose = spec.sensorPose(0.6, 0.0);  // the box's -x side 0.4 m away: < 0.6 m
  const auto dirs = raycast::directionSet(spec.model);
  for (double max_range : {60.0, 3.0}) {
    spec.model.max_range_m = max_range;
    const SimulatedScan scan = simulateScan(s, spec, pose, 3);
    std::vector<std::uint32_t> expected;
    std::size_t occluded = 0;  // the first surface is too near, a farther one would be in range
    for (std::size_t i = 0; i < dirs.size(); ++i) {
      const Hit h = s.intersect(pose.translation(), dirs[i].cast<double>(), 0.0, 1e3);
      if (h.hit && h.range_m >= spec.model.min_range_m && h.range_m <= max_range)
        expected.push_back(static_cast<std::uint32_t>(i));
      if (h.hit && h.range_m < spec.model.min_range_m)
        occluded += s.intersect(pose.translation(), dirs[i].cast<double>(), spec.model.min_range_m, max_range).hit;
    }
    EXPECT_GT(occluded, 0u);
    EXPECT_EQ(scan.ray_index, expected) << max_range;
    for (std::size_t i = 0; i < std::min(scan.size(), expected.size()); ++i)
      if (scan.ray_index[i] != expected[i]) {
        const Hit h = s.intersect(pose.translation(), dirs[expected[i]].cast<double>(), 0.0, 1e3);
        ADD_FAILURE() << i << " " << scan.ray_index[i] << " " << expected[i] << " " << h.range_m << " " << h.label;
        break;
      }
    EXPECT_LT(scan.size(), dirs.size());
    for (std::size_t i = 0; i < scan.size(); ++i) {
      const double r = (scan.points_world[i].cast<double>() - pose.translation()).norm();
      EXPECT_GE(r, spec.model.min_range_m - 1e-5);
      EXPECT_LE(r, max_range + 1e-5);
    }
  }
}

TEST(SimulateScan, NoiseSigmaMatchesTheModelsAt1m10mAnd50m) {
  struct Case { ScanSpec spec; double wall_x_m, sigma_m; };
  const std::vector<Case> cases = {
      {cone(ScanSpec::terrestrial(), 4.0, 0.02), 10.0, 0.004},
      {cone(ScanSpec::lidar(), 4.0, 0.02), 1.0, 0.015},
      {cone(ScanSpec::lidar(), 4.0, 0.02), 49.5, 0.05 - 0.035 * 0.5 / 49.0},
  };
  for (const auto& c : cases) {
    LabeledMesh m;
    m.quad(Vector3d(c.wall_x_m, -5, -5), Vector3d(c.wall_x_m, 5, -5), Vector3d(c.wall_x_m, 5, 5),
           Vector3d(c.wall_x_m, -5, 5), 1);
    const MeshScene s = m.scene();
    const auto scan = simulateScan(s, c.spec, Eigen::Isometry3d::Identity(), 11);
    ASSERT_EQ(scan.size(), scan.num_rays);
    ASSERT_GT(scan.size(), 30000u);
    std::vector<double> res, normalised;
    for (const auto& p : scan.points_world) {
      const Vector3d q = p.cast<double>();
      const double measured = q.norm();
      const double truth = c.wall_x_m * measured / q.x();  // along the same direction
      res.push_back(measured - truth);
      normalised.push_back((measured - truth) / c.spec.noise.sigmaM(truth));
    }
    const auto [mean, sd] = stats(res);
    EXPECT_NEAR(sd, c.sigma_m, 0.1 * c.sigma_m) << c.wall_x_m;
    EXPECT_NEAR(mean, 0.0, 0.05 * c.sigma_m) << c.wall_x_m;
    EXPECT_NEAR(stats(normalised).second, 1.0, 0.1) << c.wall_x_m;
  }
}

TEST(SimulateScan, SameSeedSameScanOtherSeedOtherNoise) {
  const MeshScene s = room().scene();
  const ScanSpec spec = ScanSpec::terrestrial(1.0);
  const auto pose = spec.sensorPose(0.0, 0.0);
  const auto a = simulateScan(s, spec, pose, 42), b = simulateScan(s, spec, pose, 42), c = simulateScan(s, spec, pose, 43);
  EXPECT_EQ(a.points_world, b.points_world);
  EXPECT_EQ(a.labels, b.labels);
  EXPECT_EQ(a.ray_index, c.ray_index);
  EXPECT_EQ(a.labels, c.labels);
  std::size_t differ = 0;
  for (std::size_t i = 0; i < a.size(); ++i) differ += a.points_world[i] != c.points_world[i];
  EXPECT_GT(differ, a.size() * 99 / 100);
}

TEST(SimulateScan, NoisyPointsLieOnTheTrueSurfacesWithinFourSigma) {
  const MeshScene s = room().scene();
  for (const ScanSpec& spec : {ScanSpec::terrestrial(0.5), ScanSpec::lidar(0.5, 0.5)}) {
    const auto pose = spec.sensorPose(-0.5, 0.7, 0.3);
    const auto scan = simulateScan(s, spec, pose, 5);
    ASSERT_GT(scan.size(), 10000u);
    std::size_t beyond4 = 0;
    for (std::size_t i = 0; i < scan.size(); ++i) {
      const Vector3d p = scan.points_world[i].cast<double>();
      const auto [n, off] = planeOf(scan.labels[i]);
      const double sigma = spec.noise.sigmaM((p - pose.translation()).norm());
      const double dist = std::abs(n.dot(p) - off);
      beyond4 += dist >= 4.0 * sigma;
      ASSERT_LT(dist, 6.0 * sigma) << spec.model.name << " point " << i;
    }
    // A normal exceeds 4 sigma with probability 6e-5; the distance to the plane is at most the
    // range error.
    EXPECT_LE(beyond4, scan.size() / 2000) << spec.model.name;
  }
}

TEST(ScanSpec, PresetsNoiseModelsAndAngCombsOfTab44) {
  const auto t = ScanSpec::terrestrial(0.1, 0.8);
  EXPECT_DOUBLE_EQ(t.model.min_range_m, 0.6);
  EXPECT_DOUBLE_EQ(t.model.max_range_m, 60.0);
  EXPECT_DOUBLE_EQ(t.model.h_fov_deg, 360.0);
  EXPECT_DOUBLE_EQ(t.model.v_fov_deg, 300.0);
  EXPECT_DOUBLE_EQ(t.model.sensor_height_m, 0.8);
  EXPECT_NEAR(t.noise.sigmaM(10.0), 0.004, 1e-12);
  EXPECT_NEAR(t.noise.sigmaM(20.0), 0.008, 1e-12);
  EXPECT_NEAR(t.noise.sigmaM(1.0), 0.001, 1e-12);  // the floor
  // 360 deg around x 300 deg vertical covers each direction once as 360 x 150 deg from the zenith
  // (raycast::directionSet): 3600 x 1501 rays at 0.1 deg.
  EXPECT_EQ(raycast::directionSet(ScanSpec::terrestrial(0.1).model).size(), 3600u * 1501u);
  const auto l = ScanSpec::lidar(0.2, 0.7, 1.0);
  EXPECT_DOUBLE_EQ(l.model.min_range_m, 0.3);
  EXPECT_DOUBLE_EQ(l.model.max_range_m, 50.0);
  EXPECT_DOUBLE_EQ(l.model.v_fov_deg, 90.0);
  EXPECT_NEAR(l.noise.sigmaM(0.5), 0.015, 1e-12);
  EXPECT_NEAR(l.noise.sigmaM(1.0), 0.015, 1e-12);
  EXPECT_NEAR(l.noise.sigmaM(25.5), 0.0325, 1e-12);
  EXPECT_NEAR(l.noise.sigmaM(50.0), 0.05, 1e-12);
  EXPECT_EQ(raycast::directionSet(ScanSpec::os0_128().model).size(), 2048u * 128u);
  EXPECT_EQ(RangeNoise::none().sigmaM(30.0), 0.0);

  const double expected[3][4] = {{0.1, 0.1, 0.2, 0.7}, {0.1, 0.1, 1.0, 1.0}, {0.2, 0.7, 1.0, 1.0}};
  for (int i = 0; i < 3; ++i) {
    const AngComb c = angComb(i, 0.8);
    EXPECT_EQ(c.index, i);
    EXPECT_DOUBLE_EQ(c.terrestrial.model.h_res_deg, expected[i][0]) << i;
    EXPECT_DOUBLE_EQ(c.terrestrial.model.v_res_deg, expected[i][1]) << i;
    EXPECT_DOUBLE_EQ(c.lidar.model.h_res_deg, expected[i][2]) << i;
    EXPECT_DOUBLE_EQ(c.lidar.model.v_res_deg, expected[i][3]) << i;
    EXPECT_DOUBLE_EQ(c.terrestrial.model.max_range_m, 60.0);
    EXPECT_DOUBLE_EQ(c.lidar.model.max_range_m, 50.0);
    EXPECT_DOUBLE_EQ(c.lidar.model.sensor_height_m, 0.8);
  }
  EXPECT_THROW(angComb(3), std::invalid_argument);
}

TEST(ScanIo, PlyAndPcdRoundTripPointsLabelsPoseAndMeta) {
  test::TempDir dir;
  const MeshScene s = room().scene();
  const ScanSpec spec = ScanSpec::lidar(2.0, 2.0);
  Eigen::Isometry3d pose = Eigen::Isometry3d::Identity();
  pose.linear() = Eigen::AngleAxisd(0.3, Vector3d(1, 2, 3).normalized()).toRotationMatrix();
  pose.translation() = Vector3d(-0.95, 0.05, 1.3);
  const auto scan = simulateScan(s, spec, pose, 9);
  const std::map<std::string, std::string> meta = {{"sensor", "lidar"}, {"seed", "9"}, {"note", "a b c"}};
  for (const std::string name : {"s.ply", "s.pcd", "S.PCD"}) {
    io::legacy::writeScan(dir / name, scan.points_world, scan.labels, pose, meta);
    const io::legacy::ScanData back = io::legacy::readScan(dir / name);
    EXPECT_EQ(back.points_world, scan.points_world) << name;
    EXPECT_EQ(back.labels, scan.labels) << name;
    EXPECT_LT((back.sensor_pose_world.translation() - pose.translation()).norm(), 1e-12) << name;
    EXPECT_LT((back.sensor_pose_world.linear() - pose.linear()).cwiseAbs().maxCoeff(), 1e-12) << name;
    EXPECT_EQ(back.meta, meta) << name;
  }
  EXPECT_NE(test::slurp(dir / "s.ply").find("comment sensor_pose -0.9"), std::string::npos);
  EXPECT_NE(test::slurp(dir / "s.ply").find("comment points " + std::to_string(scan.size())), std::string::npos);
  EXPECT_NE(test::slurp(dir / "s.pcd").find("VIEWPOINT -0.9"), std::string::npos);
  // Empty scans are scans too; no temporary file is left behind.
  io::legacy::writeScan(dir / "e.ply", {}, {}, pose);
  EXPECT_EQ(io::legacy::readScan(dir / "e.ply").points_world.size(), 0u);
  for (const auto& e : std::filesystem::directory_iterator(dir.str()))
    EXPECT_EQ(e.path().string().find(".tmp"), std::string::npos) << e.path();
  EXPECT_THROW(io::legacy::writeScan(dir / "x.ply", {Vector3f::Zero()}, {}, pose), std::invalid_argument);
  EXPECT_THROW(io::legacy::writeScan(dir / "x.xyz", {}, {}, pose), IoError);
}

TEST(ScanIo, TruncatedOrMalformedScanFilesAreParseErrorsNamingTheFile) {
  test::TempDir dir;
  std::vector<Vector3f> pts;
  std::vector<std::int32_t> labels;
  for (int i = 0; i < 1000; ++i) {
    pts.emplace_back(0.01f * i, 1.f, -2.f);
    labels.push_back(i % 5 - 1);
  }
  for (const std::string name : {"t.ply", "t.pcd"}) {
    io::legacy::writeScan(dir / name, pts, labels, Eigen::Isometry3d::Identity());
    const std::string full = test::slurp(dir / name);
    test::writeText(dir / name, full.substr(0, full.size() - 5));
    try {
      io::legacy::readScan(dir / name);
      ADD_FAILURE() << name << " accepted";
    } catch (const ParseError& e) {
      EXPECT_NE(std::string(e.what()).find(dir / name), std::string::npos) << e.what();
      EXPECT_NE(std::string(e.what()).find("truncated"), std::string::npos) << e.what();
    }
    test::writeText(dir / name, full.substr(0, 40));  // inside the header
    EXPECT_THROW(io::legacy::readScan(dir / name), ParseError) << name;
    test::writeText(dir / name, "");
    EXPECT_THROW(io::legacy::readScan(dir / name), ParseError) << name;
  }
  // No pose; a point count that disagrees; a non-unit quaternion.
  const std::string ply_tail = "element vertex 0\nproperty float x\nproperty float y\nproperty float z\n"
                               "property int object_id\nend_header\n";
  test::writeText(dir / "np.ply", "ply\nformat binary_little_endian 1.0\n" + ply_tail);
  EXPECT_THROW(io::legacy::readScan(dir / "np.ply"), ParseError);
  test::writeText(dir / "nc.ply", "ply\nformat binary_little_endian 1.0\ncomment sensor_pose 0 0 0 0 0 0 1\n"
                                  "comment points 3\n" + ply_tail);
  EXPECT_THROW(io::legacy::readScan(dir / "nc.ply"), ParseError);
  test::writeText(dir / "nq.ply", "ply\nformat binary_little_endian 1.0\ncomment sensor_pose 0 0 0 0 0 0 2\n" + ply_tail);
  EXPECT_THROW(io::legacy::readScan(dir / "nq.ply"), ParseError);
  test::writeText(dir / "np.pcd", "VERSION 0.7\nFIELDS x y z label\nSIZE 4 4 4 4\nTYPE F F F I\nCOUNT 1 1 1 1\n"
                                  "WIDTH 0\nHEIGHT 1\nPOINTS 0\nDATA binary\n");
  EXPECT_THROW(io::legacy::readScan(dir / "np.pcd"), ParseError);
  EXPECT_THROW(io::legacy::readScan(dir / "missing.ply"), IoError);
}

TEST(FactoryScan, OneDegreeScanFromTheStartHitsSurfacesWithConsistentLabels) {
  const auto w = io::loadWorld(ESS_SOURCE_DIR "/datasets/worlds/factory");
  const world::Scene scene = world::buildScene(w.hall, w.layout, w.templates, w.layout_path);
  const MeshScene s = MeshScene::fromScene(scene);
  ASSERT_EQ(s.numTriangles(), scene.numTriangles());
  const ScanSpec spec = noiseless(ScanSpec::terrestrial(1.0, 1.0));
  const auto pose = spec.sensorPose(w.hall.start_xy.x(), w.hall.start_xy.y());
  ASSERT_LT((pose.translation() - Vector3d(-22.95, -14.95, 1.0)).norm(), 1e-9);
  const auto scan = simulateScan(s, spec, pose, 1);
  EXPECT_EQ(scan.num_rays, 360u * 151u);  // phi 0..150 deg
  EXPECT_EQ(scan.size(), scan.num_rays);  // a closed hall, every surface within 60 m
  std::map<int, const world::PlacedObject*> by_id;
  for (const auto& o : scene.objects) by_id[o.id] = &o;
  const world::Aabb shell = scene.shell.bounds();
  std::size_t floor = 0, objects = 0;
  std::set<int> objects_hit;
  auto inside = [](const world::Aabb& b, const Vector3d& p, double tol) {
    return (p.array() >= b.min.array() - tol).all() && (p.array() <= b.max.array() + tol).all();
  };
  for (std::size_t i = 0; i < scan.size(); ++i) {
    const Vector3d p = scan.points_world[i].cast<double>();
    const int label = scan.labels[i];
    if (label == kShellLabel) {
      EXPECT_TRUE(inside(shell, p, 1e-3)) << p.transpose();
      floor += std::abs(p.z()) < 1e-3;
    } else {
      ASSERT_TRUE(by_id.count(label)) << label;
      EXPECT_TRUE(inside(by_id[label]->bounds, p, 1e-3)) << by_id[label]->name << " " << p.transpose();
      ++objects;
      objects_hit.insert(label);
    }
  }
  EXPECT_GT(floor, 1000u);
  EXPECT_GT(objects, 100u);
  EXPECT_GE(objects_hit.size(), 5u);

  // Regression: Embree 3.13 drops a whole coherent packet when one direction has a component of
  // ~1e-19 (sin(-pi) * sin(phi) at theta = -180 deg in the 0.1-degree set); on this BVH the first
  // packet of rows 1-4 was lost from (0, 0, 1). The fan flushes such components to zero.
  const auto dirs = raycast::directionSet(ScanSpec::terrestrial(0.1).model);
  ASSERT_LT(std::abs(dirs[3600].y()), 1e-18f);
  ASSERT_NE(dirs[3600].y(), 0.f);
  std::vector<double> r(5 * 3600);
  s.intersectFan(Vector3d(0, 0, 1), Eigen::Matrix3d::Identity(), dirs.data(), r.size(), 0.0, 60.0, r.data(), nullptr);
  std::size_t missed = 0;
  for (double x : r) missed += !std::isfinite(x);
  EXPECT_EQ(missed, 0u);
}
