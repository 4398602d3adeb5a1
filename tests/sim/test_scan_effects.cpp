// The terrestrial scanner's effects (issue #13 item 2): pointing error, grazing and dark-surface
// losses, mixed pixels at depth edges, intensity, the organised grid - statistics on simple scenes.
#include "ess/sim/mesh_scene.hpp"
#include "ess/sim/scan_sim.hpp"

#include <gtest/gtest.h>

#include <cmath>

using namespace ess;
using namespace ess::sim;
using Eigen::Vector3d;

namespace {
struct Quads {
  world::Mesh mesh;
  std::vector<std::int32_t> labels;
  void quad(const Vector3d& a, const Vector3d& b, const Vector3d& c, const Vector3d& d, std::int32_t label) {
    const int i = static_cast<int>(mesh.vertices.size());
    mesh.vertices.insert(mesh.vertices.end(), {a, b, c, d});
    mesh.faces.emplace_back(i, i + 1, i + 2);
    mesh.faces.emplace_back(i, i + 2, i + 3);
    labels.insert(labels.end(), 2, label);
  }
  MeshScene scene() const { return MeshScene(mesh, labels); }
};

// Exact terrestrial scanner over a cone of `fov` deg around +x (or the whole sphere).
ScanSpec exact(double fov_deg, double res_deg) {
  ScanSpec s = ScanSpec::terrestrial(res_deg, 1.0);
  s.noise = RangeNoise::none();
  s.effects = ScanEffects::none();
  s.model.h_fov_deg = fov_deg;
  s.model.v_fov_deg = fov_deg;
  return s;
}

std::pair<double, double> meanSd(const std::vector<double>& v) {
  double m = 0, q = 0;
  for (double x : v) m += x;
  m /= static_cast<double>(v.size());
  for (double x : v) q += (x - m) * (x - m);
  return {m, std::sqrt(q / static_cast<double>(v.size() - 1))};
}
}  // namespace

TEST(ScanEffects, PointingErrorSpreadsAnInclinedWallByRangeTimesSigma) {
  // The wall x - y = 10 (45 deg to the beams around +x): a beam off by a across the beam meets it
  // d * a farther or nearer, d = 10 / sqrt 2; the point is reported along the nominal direction.
  Quads q;
  q.quad(Vector3d(5, -5, -5), Vector3d(15, 5, -5), Vector3d(15, 5, 5), Vector3d(5, -5, 5), 1);
  const MeshScene scene = q.scene();
  ScanSpec spec = exact(4.0, 0.02);
  const Vector3d n = Vector3d(1, -1, 0).normalized();
  const double d = 10.0 / std::sqrt(2.0);
  auto residuals = [&](double sigma_deg) {
    spec.effects.angular_sigma_deg = sigma_deg;
    const auto s = simulateScan(scene, spec, Eigen::Isometry3d::Identity(), 5);
    std::vector<double> r;
    for (const auto& p : s.points_world) r.push_back(n.dot(p.cast<double>()) - d);
    return r;
  };
  const auto [m0, sd0] = meanSd(residuals(0.0));
  EXPECT_LT(sd0, 1e-5);
  // 0.1 deg: the beam's length after the error by its series; 1 deg: by 1 / sqrt(1 + q).
  for (const double sigma : {0.1, 1.0}) {
    const auto [m, sd] = meanSd(residuals(sigma));
    EXPECT_NEAR(sd, d * sigma * M_PI / 180.0, 0.1 * d * sigma * M_PI / 180.0) << sigma << " deg";  // 12.3 mm at 0.1
    EXPECT_NEAR(m, 0.0, 0.1 * sd) << sigma << " deg";
  }
}

// The beam off by the pointing error stays a unit vector: on the wall x = D in front of the
// scanner a beam off by (a, b) across it meets the wall at the range D sqrt(1 + a^2 + b^2), which
// is reported along the nominal direction (x about D (1 + (a^2 + b^2) / 2)), so the points'
// mean x exceeds D by D sigma^2 (sigma in radians). A beam left unnormalised would measure D.
TEST(ScanEffects, PointingErrorKeepsTheBeamAUnitVector) {
  Quads q;
  const double D = 10.0;
  q.quad(Vector3d(D, -5, -5), Vector3d(D, 5, -5), Vector3d(D, 5, 5), Vector3d(D, -5, 5), 1);
  const MeshScene scene = q.scene();
  ScanSpec spec = exact(2.0, 0.02);
  for (const double sigma_deg : {0.1, 1.0}) {  // the series of 1 / sqrt(1 + q), then the root
    spec.effects.angular_sigma_deg = sigma_deg;
    const auto s = simulateScan(scene, spec, Eigen::Isometry3d::Identity(), 11);
    ASSERT_GT(s.size(), 9000u);
    double excess = 0;
    for (const auto& p : s.points_sensor) excess += p.x() - D;
    excess /= static_cast<double>(s.size());
    const double sigma = sigma_deg * M_PI / 180.0;
    EXPECT_NEAR(excess, D * sigma * sigma, 0.1 * D * sigma * sigma) << sigma_deg << " deg";  // 3.05 mm at 1 deg
  }
}

TEST(ScanEffects, GrazingReturnsAreLostBeyondTheIncidenceLimit) {
  // The floor z = 0 seen from 1 m: incidence atan(horizontal distance / 1 m).
  Quads q;
  q.quad(Vector3d(-40, -40, 0), Vector3d(40, -40, 0), Vector3d(40, 40, 0), Vector3d(-40, 40, 0), -1);
  const MeshScene scene = q.scene();
  ScanSpec spec = exact(360.0, 0.5);
  spec.model.v_fov_deg = 300.0;
  const Eigen::Isometry3d pose = spec.sensorPose(0, 0);
  auto farthest = [&](double max_inc) {
    spec.effects.max_incidence_deg = max_inc;
    const auto s = simulateScan(scene, spec, pose, 1);
    double far = 0;
    for (const auto& p : s.points_world) far = std::max(far, p.head<2>().cast<double>().norm());
    return std::make_pair(far, s.size());
  };
  const auto [far90, n90] = farthest(90.0);
  const auto [far80, n80] = farthest(80.0);
  EXPECT_GT(far90, 30.0);
  EXPECT_LT(far80, std::tan(80.0 * M_PI / 180.0) + 0.01);
  EXPECT_GT(far80, std::tan(79.0 * M_PI / 180.0));
  EXPECT_LT(n80, n90);
}

TEST(ScanEffects, DarkSurfacesAreLostFarAwayAndIntensityFollowsReflectivity) {
  // Two walls at 30 m: object 7 (dark, 0.05) above z = 1, object 8 (0.5) below.
  Quads q;
  q.quad(Vector3d(30, -10, 1), Vector3d(30, 10, 1), Vector3d(30, 10, 10), Vector3d(30, -10, 10), 7);
  q.quad(Vector3d(30, -10, -10), Vector3d(30, 10, -10), Vector3d(30, 10, 1), Vector3d(30, -10, 1), 8);
  const MeshScene scene = q.scene();
  ScanSpec spec = exact(10.0, 0.1);
  spec.effects.dark_objects = {7};
  auto count = [&](double min_signal, std::int32_t label, double* mean_intensity) {
    spec.effects.min_signal = min_signal;
    const auto s = simulateScan(scene, spec, Eigen::Isometry3d::Identity(), 2);
    std::size_t n = 0;
    double sum = 0;
    for (std::size_t k = 0; k < s.size(); ++k)
      if (s.labels[k] == label) {
        ++n;
        sum += s.intensity[k];
      }
    if (mean_intensity) *mean_intensity = n ? sum / static_cast<double>(n) : 0;
    return n;
  };
  double i_dark = 0, i_bright = 0;
  EXPECT_GT(count(0.0, 7, &i_dark), 1000u);
  EXPECT_GT(count(0.0, 8, &i_bright), 1000u);
  EXPECT_NEAR(i_bright / i_dark, 10.0, 1.0);  // 0.5 / 0.05 at the same incidence
  EXPECT_NEAR(i_bright, 255 * 0.5, 3.0);      // near-normal incidence
  // min_signal 0.01: the dark wall gives 0.05 * (10/30)^2 = 0.0056 (lost), the bright one 0.056.
  EXPECT_EQ(count(0.01, 7, nullptr), 0u);
  EXPECT_EQ(count(0.01, 8, nullptr), count(0.0, 8, nullptr));
}

TEST(ScanEffects, MixedPixelsAppearBetweenTheSurfacesOfADepthEdge) {
  // A post x in [5, 5.2], y in [-0.5, 0.5] in front of a wall at x = 10: returns between 5.2 and
  // 10 m along +x exist only as mixed pixels.
  Quads q;
  q.quad(Vector3d(10, -5, -5), Vector3d(10, 5, -5), Vector3d(10, 5, 5), Vector3d(10, -5, 5), 1);
  q.quad(Vector3d(5, -0.5, -5), Vector3d(5, 0.5, -5), Vector3d(5, 0.5, 5), Vector3d(5, -0.5, 5), 2);
  const MeshScene scene = q.scene();
  ScanSpec spec = exact(20.0, 0.1);
  auto between = [&](double prob, std::uint64_t seed) {
    spec.effects.mixed_pixel_probability = prob;
    const auto s = simulateScan(scene, spec, Eigen::Isometry3d::Identity(), seed);
    std::size_t n = 0;
    for (const auto& p : s.points_world) n += p.x() > 5.3f && p.x() < 9.9f;
    return n;
  };
  const std::size_t rows = static_cast<std::size_t>(std::lround(20.0 / 0.1)) + 1;  // both edges in every row
  EXPECT_EQ(between(0.0, 3), 0u);
  const std::size_t all = between(1.0, 3);
  EXPECT_GT(all, rows);            // two edges per row, less the few drawn near an end
  EXPECT_LE(all, 2 * rows);
  const double half = static_cast<double>(between(0.5, 3));
  EXPECT_NEAR(half / static_cast<double>(all), 0.5, 0.1);
}

TEST(ScanEffects, SameSeedSameScanAndTheGridHoldsEveryRay) {
  Quads q;
  q.quad(Vector3d(10, -5, -5), Vector3d(10, 5, -5), Vector3d(10, 5, 5), Vector3d(10, -5, 5), 1);
  const MeshScene scene = q.scene();
  ScanSpec spec = exact(20.0, 0.2);
  spec.noise = RangeNoise::terrestrialBlk360();
  spec.effects = ScanEffects::terrestrialBlk360();
  const auto a = simulateScan(scene, spec, Eigen::Isometry3d::Identity(), 42);
  const auto b = simulateScan(scene, spec, Eigen::Isometry3d::Identity(), 42);
  const auto c = simulateScan(scene, spec, Eigen::Isometry3d::Identity(), 43);
  EXPECT_EQ(a.points_sensor, b.points_sensor);
  EXPECT_NE(a.points_sensor, c.points_sensor);
  const ScanGrid g = toGrid(a, spec.model);
  EXPECT_EQ(g.cols, 100u);
  EXPECT_EQ(g.rows * g.cols, a.num_rays);
  std::size_t returns = 0;
  for (std::size_t i = 0; i < g.points_sensor.size(); ++i) {
    const bool hit = g.points_sensor[i].allFinite();
    returns += hit;
    EXPECT_EQ(g.labels[i] != -2, hit);
  }
  EXPECT_EQ(returns, a.size());
  // World points are the sensor points at the pose.
  EXPECT_LT((a.points_world[10] - a.points_sensor[10]).norm(), 1e-6);
}
