// Unit tests of ess::check: pose recovery, neighbours, partial views, classification arithmetic.
#include "ess/check/check.hpp"
#include "ess/check/classify.hpp"
#include "ess/world/scene.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <random>

using namespace ess;

namespace {

const world::TemplateLibrary& library() {
  static const world::TemplateLibrary lib = world::proceduralLibrary();
  return lib;
}

world::HallConfig smallHall() {
  world::HallConfig h;
  h.x_min_m = -6;
  h.x_max_m = 6;
  h.y_min_m = -5;
  h.y_max_m = 5;
  h.start_xy = {-5, -4};
  return h;
}

world::Scene sceneOf(const std::vector<world::LayoutObject>& objs) {
  world::Layout l;
  l.objects = objs;
  return world::buildScene(smallHall(), l, library(), "test");
}

world::LayoutObject obj(const std::string& name, const std::string& tmpl, double x, double y, double yaw = 0) {
  world::LayoutObject o;
  o.name = name;
  o.filename = tmpl;
  o.xyz = {x, y, 0};
  o.rpy = {0, 0, yaw};
  return o;
}

// The measured cloud of `truth`'s objects: their outer surfaces sampled at 1 / cm^2 plus isotropic noise;
// `keep(p)` selects the points a scanner would see.
template <class Keep>
check::MeasuredCloud measure(const world::Scene& prior, const world::Scene& truth, double sigma_m, Keep keep,
                             const check::CheckConfig& cfg, bool outer_only = true) {
  std::mt19937_64 rng(7);
  std::normal_distribution<float> n(0.f, static_cast<float>(sigma_m));
  std::vector<Eigen::Vector3f> pts;
  for (const auto& o : truth.objects) {
    // The outer surface only: a scanner never sees the faces inside the solid (a body behind its door).
    auto s = check::sampleWithNormals(o.mesh, 10000, 11 + static_cast<std::uint64_t>(o.id));
    if (outer_only) s = check::exteriorSamples(o.mesh, s);
    for (const auto& p : s.points)
      if (keep(p)) pts.push_back(p + Eigen::Vector3f(n(rng), n(rng), n(rng)));
  }
  check::MeasuredCloudBuilder b(prior, cfg);
  b.add(pts);
  return b.build();
}

check::MeasuredCloud measure(const world::Scene& prior, const world::Scene& truth, double sigma_m,
                             const check::CheckConfig& cfg) {
  return measure(prior, truth, sigma_m, [](const Eigen::Vector3f&) { return true; }, cfg);
}

check::CheckConfig config() {
  check::CheckConfig c;
  c.num_threads = 2;
  return c;
}

}  // namespace

TEST(CheckPose, RecoversRigidShiftAndRotationToOneMillimetre) {
  const auto prior = sceneOf({obj("robot", "kuka_type2", 0.5, -0.5, 0.3)});
  // The truth: 4 cm and -3 cm in x-y, 5 mm up, 2 deg of yaw, 0.3 deg of roll.
  auto moved = obj("robot", "kuka_type2", 0.54, -0.53, 0.3 + 2.0 * M_PI / 180);
  moved.xyz.z() = 0.005;
  moved.rpy.x() = 0.3 * M_PI / 180;
  const auto truth = sceneOf({moved});
  const auto cfg = config();
  const auto cloud = measure(prior, truth, 0.001, cfg);
  const auto r = check::registerObjects(prior, cloud, cfg);
  ASSERT_EQ(r.size(), 1u);
  EXPECT_EQ(r[0].status, check::ObjectStatus::Ok) << r[0].reason;
  EXPECT_NEAR(r[0].dx_m, 0.04, 0.001);
  EXPECT_NEAR(r[0].dy_m, -0.03, 0.001);
  EXPECT_NEAR(r[0].dz_m, 0.005, 0.001);
  EXPECT_NEAR(r[0].dyaw_rad, 2.0 * M_PI / 180, 0.1 * M_PI / 180);
  EXPECT_NEAR(r[0].droll_rad, 0.3 * M_PI / 180, 0.1 * M_PI / 180);
  EXPECT_GT(r[0].fitness, 0.9);
  EXPECT_GT(r[0].seen_fraction, 0.7);  // of the outer surface; the base's underside stands on the floor
}

TEST(CheckPose, LargeShiftNeedsAndGetsTheCoarseSearch) {
  const auto prior = sceneOf({obj("lifter", "lifter", 0, 0)});
  const auto truth = sceneOf({obj("lifter", "lifter", 0.25, -0.18, 0.1)});
  const auto cfg = config();
  const auto r = check::registerObjects(prior, measure(prior, truth, 0.001, cfg), cfg);
  EXPECT_EQ(r[0].status, check::ObjectStatus::Ok) << r[0].reason;
  EXPECT_NEAR(r[0].dx_m, 0.25, 0.002);
  EXPECT_NEAR(r[0].dy_m, -0.18, 0.002);
  EXPECT_NEAR(r[0].dyaw_rad, 0.1, 0.005);
}

TEST(CheckPose, FarMoveIsFoundByTheWideSearch) {
  // A 'medium'-preset move (0.9 m), beyond the prior crop's margin; a neighbour stays in place.
  const auto prior = sceneOf({obj("cab", "control_cabinet_double", 0, 0), obj("other", "closet_small", -3, 2.5)});
  const auto truth = sceneOf({obj("cab", "control_cabinet_double", 0.9, -0.6), obj("other", "closet_small", -3, 2.5)});
  const auto cfg = config();
  const auto r = check::registerObjects(prior, measure(prior, truth, 0.001, cfg), cfg);
  ASSERT_EQ(r[0].status, check::ObjectStatus::Ok) << r[0].reason;
  EXPECT_NEAR(r[0].dx_m, 0.9, 0.003);
  EXPECT_NEAR(r[0].dy_m, -0.6, 0.003);
  EXPECT_TRUE(r[0].coarse_search);
  EXPECT_NEAR(r[1].dx_m, 0.0, 0.002);
}

TEST(CheckPose, ShiftedClosetInARowOfIdenticalOnesIsAttributedToTheRightOne) {
  // Five identical closets side by side, 4 cm apart; the middle one moved 6 cm out of the row and
  // 3 cm along it (towards no neighbour: the gap to its left grows).
  const auto& m = library().at("closet_small").mesh;
  const double w = m.bounds().size().x() + 0.04;
  std::vector<world::LayoutObject> row, moved;
  for (int k = 0; k < 5; ++k) {
    row.push_back(obj("closet_" + std::to_string(k), "closet_small", (k - 2) * w, 2.0));
    moved.push_back(row.back());
  }
  moved[2].xyz += Eigen::Vector3d(0.0, -0.06, 0);
  moved[3].xyz += Eigen::Vector3d(0.03, 0, 0);  // the right neighbour too, away from the middle one
  moved[4].xyz += Eigen::Vector3d(0.03, 0, 0);
  const auto prior = sceneOf(row), truth = sceneOf(moved);
  const auto cfg = config();
  // Seen from the front (-y side) and above, as from an aisle.
  const auto cloud = measure(prior, truth, 0.001, [&](const Eigen::Vector3f& p) { return p.y() < 2.0 + 0.2; }, cfg);
  const auto r = check::registerObjects(prior, cloud, cfg);
  ASSERT_EQ(r.size(), 5u);
  for (int k = 0; k < 5; ++k) {
    ASSERT_EQ(r[k].status, check::ObjectStatus::Ok) << r[k].name << ": " << r[k].reason;
    const Eigen::Vector3d want = moved[k].xyz - row[k].xyz;
    EXPECT_NEAR(r[k].dx_m, want.x(), 0.003) << r[k].name;
    EXPECT_NEAR(r[k].dy_m, want.y(), 0.003) << r[k].name;
  }
  EXPECT_TRUE(check::isShifted(r[2].dx_m, r[2].dy_m, 0.02));
  EXPECT_FALSE(check::isShifted(r[1].dx_m, r[1].dy_m, 0.02));
  EXPECT_FALSE(check::isShifted(r[0].dx_m, r[0].dy_m, 0.02));
}

TEST(CheckPose, HalfSeenObjectRegistersUnseenOneIsNotEnoughData) {
  const auto prior = sceneOf({obj("cabinet", "control_cabinet", -2, 0), obj("pallet", "pallet_with_boxes", 2, 0)});
  const auto truth = sceneOf({obj("cabinet", "control_cabinet", -2 + 0.03, 0.02), obj("pallet", "pallet_with_boxes", 2, 0)});
  const auto cfg = config();
  // Only the half of the cabinet facing -x and -y is seen; the pallet not at all.
  const auto cloud = measure(prior, truth, 0.001, [](const Eigen::Vector3f& p) { return p.x() < 0 && p.x() < -1.97 + 0.0 && p.y() < 0.02 + 0.05; }, cfg);
  const auto r = check::registerObjects(prior, cloud, cfg);
  ASSERT_EQ(r.size(), 2u);
  EXPECT_EQ(r[0].status, check::ObjectStatus::Ok) << r[0].reason;
  EXPECT_NEAR(r[0].dx_m, 0.03, 0.002);
  EXPECT_NEAR(r[0].dy_m, 0.02, 0.002);
  EXPECT_LT(r[0].seen_fraction, 0.6);
  EXPECT_EQ(r[1].status, check::ObjectStatus::NotEnoughData);
  EXPECT_FALSE(r[1].reason.empty());
}

TEST(CheckPose, EmptyCloudGivesNotEnoughDataForEveryObject) {
  const auto prior = sceneOf({obj("a", "barrel", 0, 0), obj("b", "table", 2, 2)});
  const auto cfg = config();
  check::MeasuredCloudBuilder b(prior, cfg);
  const auto r = check::registerObjects(prior, b.build(), cfg);
  for (const auto& o : r) EXPECT_EQ(o.status, check::ObjectStatus::NotEnoughData);
  const auto d = check::computeDensity(prior, b.build(), cfg);
  EXPECT_DOUBLE_EQ(d.overall.unseen, 1.0);
}

TEST(CheckDensity, DistancesOfAFullySampledObjectAreSmall) {
  const auto prior = sceneOf({obj("c", "closet_small", 0, 0)});
  const auto cfg = config();
  // Every face sampled, as the density step's reference cloud is (App. A.3: the whole template).
  const auto d = check::computeDensity(prior, measure(prior, prior, 0.0, [](const Eigen::Vector3f&) { return true; }, cfg, false), cfg);
  ASSERT_EQ(d.per_object.size(), 1u);
  EXPECT_LT(d.per_object[0].median_m, 0.006);
  EXPECT_GT(d.overall.points, 1000u);
  std::size_t total = 0;
  for (auto c : d.histogram) total += c;
  EXPECT_EQ(total, d.overall.points);
}

TEST(CheckMeasured, BuilderDropsFloorAndWallsAndDownsamples) {
  const auto prior = sceneOf({obj("c", "closet_small", 0, 0)});
  auto cfg = config();
  check::MeasuredCloudBuilder b(prior, cfg);
  std::vector<Eigen::Vector3f> pts = {{0, 0, 0.005f}, {0, 0, 0.5f}, {0.001f, 0.001f, 0.501f}, {5.99f, 0, 0.5f}, {0, 4, 0.5f}};
  b.add(pts);
  EXPECT_EQ(b.pointsReceived(), 5u);
  EXPECT_EQ(b.pointsKept(), 2u);  // the floor point, the wall point and the far point dropped
  const auto c = b.build();
  ASSERT_EQ(c.size(), 1u);  // the two kept points share a 5 mm voxel
  EXPECT_NEAR(c.points()[0].z(), 0.5005f, 1e-4);
  EXPECT_EQ(c.crop({-1, -1, 0}, {1, 1, 1}).size(), 1u);
  EXPECT_TRUE(c.crop({1, 1, 0}, {2, 2, 1}).empty());
}

TEST(CheckClassify, ConfusionMatrixArithmetic) {
  // Estimates and truths chosen to land in each cell at threshold 0.02 and border 0.02.
  std::vector<check::ObjectResult> r(6);
  std::map<std::string, check::TruthOffset> t;
  const double est[6][2] = {{0.001, 0}, {0.03, 0}, {0.005, 0.0}, {0, -0.1}, {0, 0}, {0.3, 0}};
  const double tru[6][2] = {{0, 0}, {0, 0}, {0.05, 0}, {0, -0.1}, {0, 0}, {0.3, 0}};
  for (int i = 0; i < 6; ++i) {
    r[i].name = "o" + std::to_string(i);
    r[i].status = check::ObjectStatus::Ok;
    r[i].dx_m = est[i][0];
    r[i].dy_m = est[i][1];
    t[r[i].name] = {tru[i][0], tru[i][1], 0, 0, tru[i][0] != 0 || tru[i][1] != 0};
  }
  r[4].status = check::ObjectStatus::NotEnoughData;  // left out
  r.push_back(r[0]);
  r.back().name = "no_truth";
  const auto c = check::classify(r, t, 0.02, 0.02);
  EXPECT_EQ(c.matrix.tn, 1);  // o0
  EXPECT_EQ(c.matrix.fp, 1);  // o1
  EXPECT_EQ(c.matrix.fn, 1);  // o2
  EXPECT_EQ(c.matrix.tp, 2);  // o3, o5
  EXPECT_EQ(c.not_enough_data, 1);
  EXPECT_EQ(c.no_truth, 1);
  EXPECT_DOUBLE_EQ(c.matrix.accuracy(), 3.0 / 5.0);
  EXPECT_DOUBLE_EQ(c.matrix.sensitivity(), 2.0 / 3.0);
  EXPECT_DOUBLE_EQ(c.matrix.specificity(), 0.5);
  // Border 0.05 makes o2 (true 0.05, not above it) a negative; threshold 0.001 keeps o0 (0.001, not
  // above it) a negative prediction.
  const auto c2 = check::classify(r, t, 0.001, 0.05);
  EXPECT_EQ(c2.matrix.tn, 1);  // o0
  EXPECT_EQ(c2.matrix.fp, 2);  // o1, o2
  EXPECT_EQ(c2.matrix.fn, 0);
  EXPECT_EQ(c2.matrix.tp, 2);  // o3, o5
}

TEST(CheckClassify, EmptyMatrixAndQuantiles) {
  check::Confusion c;
  EXPECT_DOUBLE_EQ(c.accuracy(), 1.0);
  EXPECT_DOUBLE_EQ(c.sensitivity(), 1.0);
  EXPECT_NEAR(check::quantile({1, 2, 3, 4}, 0.5), 2.5, 1e-12);
  EXPECT_NEAR(check::quantile({5}, 0.9), 5, 1e-12);
  EXPECT_TRUE(std::isnan(check::quantile({}, 0.5)));
}

TEST(CheckConfig, RejectsBadValues) {
  check::CheckConfig c;
  EXPECT_NO_THROW(c.checkValid());
  c.voxel_m = 0;
  EXPECT_THROW(c.checkValid(), std::invalid_argument);
  c = {};
  c.thresholds_m.clear();
  EXPECT_THROW(c.checkValid(), std::invalid_argument);
  c = {};
  c.icp_min_correspondence_m = 1;
  EXPECT_THROW(c.checkValid(), std::invalid_argument);
}

// A closet's door (2 cm thick) is mounted on its body: the body's front face behind the door and
// the door's back face are inside the solid. Sampled, they are a plane 2 cm behind the door's face
// onto which ICP can slide the door (a false 2 cm "shift" along the door's normal).
TEST(CheckModel, ExteriorSamplesOfAClosetLeaveOutTheFacesBehindItsDoorAndKeepTheOuterSurface) {
  const auto& mesh = library().at("closet_small").mesh;
  const auto b = mesh.bounds();
  const double y_door = b.min.y() + 0.04, y_body = b.min.y() + 0.06;  // 4 cm handle, 2 cm door
  const auto all = check::sampleWithNormals(mesh, 2500, 5);
  const auto ext = check::exteriorSamples(mesh, all);
  auto count = [&](const check::SurfaceSamples& s, auto pred) {
    std::size_t n = 0;
    for (std::size_t k = 0; k < s.points.size(); ++k) n += pred(s.points[k].cast<double>()) ? 1 : 0;
    return n;
  };
  const double xd = 0.5 * b.size().x() - 0.03;  // inside the door's outline (2 cm rim), 1 cm margin
  auto behind_door = [&](const Eigen::Vector3d& p) {
    return std::abs(p.y() - y_body) < 1e-4 && std::abs(p.x() - b.center().x()) < xd && p.z() > 0.16 && p.z() < 1.64;
  };
  auto door_face = [&](const Eigen::Vector3d& p) {  // less the handle's footprint (inside the solid too)
    const bool handle = std::abs(p.x() - b.center().x() - 0.28) < 0.025 && p.z() > 0.85 && p.z() < 1.05;
    return std::abs(p.y() - y_door) < 1e-4 && !handle;
  };
  auto outer_box = [&](const Eigen::Vector3d& p) {  // sides, back and top of the body
    return std::abs(std::abs(p.x() - b.center().x()) - 0.5 * b.size().x()) < 1e-4 || std::abs(p.y() - b.max.y()) < 1e-4 ||
           std::abs(p.z() - b.max.z()) < 1e-4;
  };
  ASSERT_GT(count(all, behind_door), 3000u);  // both coplanar faces, 2 x 0.74 m x 1.48 m at 2500 / m^2
  EXPECT_EQ(count(ext, behind_door), 0u);
  EXPECT_EQ(count(ext, door_face), count(all, door_face));
  EXPECT_GT(count(all, door_face), 2000u);
  EXPECT_EQ(count(ext, outer_box), count(all, outer_box));
  // Winding does not matter: the same samples with flipped normals.
  auto flipped = all;
  for (auto& n : flipped.normals) n = -n;
  EXPECT_EQ(check::exteriorSamples(mesh, flipped).points.size(), ext.points.size());
  // A box (convex) loses nothing.
  world::Mesh box;
  for (int k = 0; k < 8; ++k) box.vertices.emplace_back(k & 1 ? 0.6 : -0.6, k & 2 ? 0.4 : -0.4, k & 4 ? 1.5 : 0.0);
  for (const auto& q : std::vector<Eigen::Vector4i>{{0, 2, 3, 1}, {4, 5, 7, 6}, {0, 1, 5, 4}, {2, 6, 7, 3}, {0, 4, 6, 2}, {1, 3, 7, 5}}) {
    box.faces.emplace_back(q[0], q[1], q[2]);
    box.faces.emplace_back(q[0], q[2], q[3]);
  }
  const auto cs = check::sampleWithNormals(box, 2500, 5);
  ASSERT_GT(cs.points.size(), 15000u);
  EXPECT_EQ(check::exteriorSamples(box, cs).points.size(), cs.points.size());
}

TEST(CheckModel, AClosetFitStartedTwoCentimetresOffAlongItsDoorReturnsWithTheOuterSurfaceModel) {
  // The closet as an aisle sees it: its front (door, rim, handle) and one side, 1 mm noise.
  const auto& mesh = library().at("closet_small").mesh;
  const auto b = mesh.bounds();
  const auto seen_all = check::exteriorSamples(mesh, check::sampleWithNormals(mesh, 10000, 21));
  std::mt19937_64 rng(3);
  std::normal_distribution<float> noise(0.f, 0.001f);
  std::vector<Eigen::Vector3f> pts;
  for (std::size_t k = 0; k < seen_all.points.size(); ++k) {
    const Eigen::Vector3f& p = seen_all.points[k];
    const bool front = seen_all.normals[k].y() < -0.5f, west = seen_all.normals[k].x() < -0.5f && p.x() < b.min.x() + 1e-3;
    if ((front || west) && p.z() > 0.02) pts.push_back(p + Eigen::Vector3f(noise(rng), noise(rng), noise(rng)));
  }
  ASSERT_GT(pts.size(), 5000u);
  check::CheckConfig cfg = config();
  const check::SurfaceModel full(check::sampleWithNormals(mesh, cfg.icp_reference_density_per_m2, 1));
  const check::SurfaceModel outer(check::exteriorSamples(mesh, full.samples()));
  Eigen::Isometry3d slid = Eigen::Isometry3d::Identity();
  slid.translation() = Eigen::Vector3d(0, 0.02, 0);  // measured -> model: the door's face on the plane behind it
  // The model with the hidden faces holds the slid fit (a local minimum with a fitness close to the truth's).
  const auto f_slid = full.icp(pts, slid, cfg), f_true = full.evaluate(pts, Eigen::Isometry3d::Identity(), cfg);
  EXPECT_GT(std::abs(f_slid.measured_to_model.translation().y()), 0.015);
  EXPECT_GT(f_slid.fitness, f_true.fitness - 0.25);
  // The outer-surface model: the slid pose fits poorly and ICP from it comes back to the pose.
  const auto o_slid = outer.evaluate(pts, slid, cfg), o_true = outer.evaluate(pts, Eigen::Isometry3d::Identity(), cfg);
  EXPECT_GT(o_true.fitness, 0.9);
  EXPECT_LT(o_slid.fitness, o_true.fitness - 0.4);
  const auto o_fit = outer.icp(pts, slid, cfg);
  // x-y (what the check judges; these faces do not constrain z)
  EXPECT_LT(o_fit.measured_to_model.translation().head<2>().norm(), 0.002) << o_fit.measured_to_model.translation().transpose();
}
