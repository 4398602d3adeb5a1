// Issue #17: the check on a hall that differs from its twin, on synthetic terrestrial scans of a
// small scene simulated through ess::sim (Embree): a manipulator in another joint configuration
// with its base in place, one re-posed and shifted by 6 cm, a removed object the scanners see
// through, a removed one they never see, and an added 0.5 m box.
#include "ess/check/check.hpp"
#include "ess/check/classify.hpp"
#include "ess/check/evidence.hpp"
#include "ess/sim/mesh_scene.hpp"
#include "ess/sim/scan_sim.hpp"
#include "ess/world/primitives.hpp"
#include "ess/world/scene.hpp"

#include <gtest/gtest.h>

#include <cmath>

using namespace ess;

namespace {

world::HallConfig hall() {
  world::HallConfig h;
  h.x_min_m = -6;
  h.x_max_m = 6;
  h.y_min_m = -5;
  h.y_max_m = 5;
  h.height_m = 4;
  h.start_xy = {0, -1.5};
  return h;
}

world::LayoutObject row(const std::string& name, const std::string& tmpl, double x, double y, double yaw = 0) {
  world::LayoutObject o;
  o.name = name;
  o.filename = tmpl;
  o.xyz = {x, y, 0};
  o.rpy = {0, 0, yaw};
  return o;
}

world::TemplateModel boxTemplate(const std::string& name, double sx, double sy, double sz) {
  world::Mesh m = world::prim::box(Eigen::Vector3d(sx, sy, sz), Eigen::Vector3d(0, 0, 0.5 * sz));
  world::normalizeTemplate(m);
  return world::TemplateModel{name, "test", m, {}};
}

struct Fixture {
  world::Scene prior, truth;
  std::vector<check::ObjectResult> results;
  std::vector<check::UnexpectedCluster> unexpected;
  int index(const std::string& name) const {
    for (std::size_t i = 0; i < results.size(); ++i)
      if (results[i].name == name) return static_cast<int>(i);
    return -1;
  }
};

// Prior: two manipulators, an open-standing closet, a closet in a walled corner (two 3 m walls
// and the hall's), the walls. Truth: both manipulators re-posed, the second shifted (+0.06, 0);
// both closets removed; a 0.5 m box added. Two 0.2-degree scans.
const Fixture& fixture() {
  static const Fixture f = [] {
    Fixture f;
    world::TemplateLibrary lib = world::proceduralLibrary();
    for (auto t : {boxTemplate("wall_x", 2.4, 0.2, 3.0), boxTemplate("wall_y", 0.2, 1.6, 3.0), boxTemplate("added_box", 0.5, 0.5, 0.5)})
      lib[t.name] = t;
    world::JointPose q;
    q.a1_rad = 0.9;
    q.a2_rad = -0.25;
    q.a3_rad = 0.4;
    q.a5_rad = 0.5;
    lib["kuka_type2_posed"] = world::reposedManipulator("kuka_type2", q, "kuka_type2_posed");
    q.a1_rad = -0.7;
    lib["kuka_type5_posed"] = world::reposedManipulator("kuka_type5", q, "kuka_type5_posed");
    world::Layout p;
    p.objects = {row("robot_in_place", "kuka_type2", -2.5, 1.5), row("robot_shifted", "kuka_type5", 2.5, 1.5),
                 row("closet_seen", "closet_small", 0.5, -3.2), row("closet_hidden", "closet_small", 5.1, -4.4),
                 row("wall_a", "wall_x", 4.8, -3.4), row("wall_b", "wall_y", 3.7, -4.2)};
    world::Layout t;
    t.objects = {row("robot_in_place", "kuka_type2_posed", -2.5, 1.5), row("robot_shifted", "kuka_type5_posed", 2.56, 1.5),
                 p.objects[4], p.objects[5], row("box", "added_box", -3.0, -3.0, 0.3)};
    f.prior = world::buildScene(hall(), p, lib, "prior");
    f.truth = world::buildScene(hall(), t, lib, "truth");
    const sim::MeshScene mesh = sim::MeshScene::fromScene(f.truth);
    const sim::ScanSpec spec = sim::ScanSpec::terrestrial(0.2, 1.0);
    check::CheckConfig cfg;
    check::MeasuredCloudBuilder builder(f.prior, cfg);
    check::RayEvidence rays(f.prior, cfg);
    check::HallOccupancy occ(f.prior.hall, cfg);
    int k = 0;
    for (const auto& xy : {Eigen::Vector2d(0.0, -1.2), Eigen::Vector2d(-0.5, 3.8)}) {
      const auto scan = sim::simulateScan(mesh, spec, spec.sensorPose(xy.x(), xy.y()), 100 + k++);
      builder.add(scan.points_world);  // labels (the truth) are never used
      std::vector<Eigen::Vector3f> sampled, loose;
      for (std::size_t i = 0; i < scan.points_world.size(); ++i) {
        const auto& pt = scan.points_world[i];
        if ((i + 1) % static_cast<std::size_t>(cfg.ray_stride) == 0) sampled.push_back(pt);
        if ((i + 1) % static_cast<std::size_t>(cfg.unexpected_stride) == 0 && occ.keeps(pt)) loose.push_back(pt);
      }
      rays.addScan(scan.sensor_pose_world.translation(), sampled);
      occ.add(loose);
    }
    f.results = check::registerObjects(f.prior, builder.build(), cfg);
    check::applyRayEvidence(f.results, rays.counts(), cfg);
    f.unexpected = check::findUnexpected(f.prior, f.results, occ, cfg);
    return f;
  }();
  return f;
}

TEST(CheckReal, ManipulatorInAnotherConfigurationWithItsBaseInPlaceIsInPlaceConfigurationDiffers) {
  const auto& f = fixture();
  const int i = f.index("robot_in_place");
  ASSERT_GE(i, 0);
  const auto& r = f.results[static_cast<std::size_t>(i)];
  ASSERT_EQ(r.status, check::ObjectStatus::Ok) << r.reason;
  EXPECT_TRUE(r.articulated);
  EXPECT_TRUE(r.by_base);
  EXPECT_FALSE(check::isShifted(r.dx_m, r.dy_m, 0.02)) << r.dx_m << " " << r.dy_m;
  EXPECT_LT(std::hypot(r.dx_m, r.dy_m), 0.002);
  EXPECT_TRUE(r.configuration_differs) << r.deviating_fraction << " of " << r.upper_points;
  EXPECT_GT(r.deviating_fraction, 0.2);
}

TEST(CheckReal, ReposedManipulatorWhoseBaseMoved6cmIsShiftedWithItsOffsets) {
  const auto& f = fixture();
  const auto& r = f.results[static_cast<std::size_t>(f.index("robot_shifted"))];
  ASSERT_EQ(r.status, check::ObjectStatus::Ok) << r.reason;
  EXPECT_TRUE(r.by_base);
  EXPECT_TRUE(check::isShifted(r.dx_m, r.dy_m, 0.02));
  EXPECT_NEAR(r.dx_m, 0.06, 0.002);
  EXPECT_NEAR(r.dy_m, 0.0, 0.002);
  EXPECT_TRUE(r.configuration_differs) << r.deviating_fraction;
}

TEST(CheckReal, RemovedObjectSeenThroughIsMissingOneNeverInViewIsNotEnoughData) {
  const auto& f = fixture();
  const auto& seen = f.results[static_cast<std::size_t>(f.index("closet_seen"))];
  EXPECT_EQ(seen.status, check::ObjectStatus::Missing) << seen.reason << " through " << seen.rays_through;
  EXPECT_GE(static_cast<int>(seen.rays_through), check::CheckConfig{}.missing_min_rays);
  EXPECT_NE(seen.reason.find("rays passed through"), std::string::npos) << seen.reason;
  const auto& hidden = f.results[static_cast<std::size_t>(f.index("closet_hidden"))];
  EXPECT_EQ(hidden.status, check::ObjectStatus::NotEnoughData) << hidden.reason;
  EXPECT_LT(static_cast<int>(hidden.rays_through), check::CheckConfig{}.missing_min_rays);
  // The walls in front of it stand where the prior says.
  EXPECT_EQ(f.results[static_cast<std::size_t>(f.index("wall_a"))].status, check::ObjectStatus::Ok);
}

TEST(CheckReal, AddedHalfMetreBoxIsUnexpectedWithItsFootprint) {
  const auto& f = fixture();
  ASSERT_EQ(f.unexpected.size(), 1u);  // nothing else: not the re-posed arms, not the shifted base
  const auto& u = f.unexpected[0];
  EXPECT_NEAR(u.centre.x(), -3.0, 0.05);
  EXPECT_NEAR(u.centre.y(), -3.0, 0.05);
  EXPECT_NEAR(std::max(u.size_x_m, u.size_y_m), 0.5, 0.05);
  EXPECT_NEAR(std::min(u.size_x_m, u.size_y_m), 0.5, 0.05);
  EXPECT_NEAR(u.z_max_m, 0.5, 0.05);
  EXPECT_NEAR(std::remainder(u.yaw_rad - 0.3, M_PI / 2), 0.0, 0.1);  // a square: any side
  EXPECT_GT(u.points, 100u);
  // Against the truth the evaluation finds it.
  const auto m = check::matchUnexpected(f.unexpected, {check::TruthAdded{"box", -3.0, -3.0, 0.3, 0.5, 0.5, 0.5}});
  ASSERT_EQ(m.size(), 1u);
  EXPECT_EQ(m[0].cluster, 1);
  EXPECT_LT(m[0].size_error_m, 0.05);
}

TEST(CheckReal, EvaluationCountsTheNewClasses) {
  const auto& f = fixture();
  std::map<std::string, check::TruthOffset> truth;
  for (const auto& o : f.prior.objects) truth[o.name] = {};
  truth["closet_seen"].removed = truth["closet_hidden"].removed = true;
  truth["robot_in_place"].reposed = truth["robot_shifted"].reposed = true;
  truth["robot_shifted"].dx_m = 0.06;
  truth["robot_shifted"].shifted = true;
  const auto miss = check::classifyMissing(f.results, truth);
  EXPECT_EQ(miss.tp, 1);
  EXPECT_EQ(miss.fn, 1);  // the hidden one: not enough data, never "in place"
  EXPECT_EQ(miss.fp, 0);
  const auto cfgs = check::classifyConfiguration(f.results, truth);
  EXPECT_EQ(cfgs.tp, 2);
  EXPECT_EQ(cfgs.fp + cfgs.fn, 0);
  const auto c = check::classify(f.results, truth, 0.02, 0.02);
  EXPECT_EQ(c.matrix.tp, 1);
  EXPECT_EQ(c.matrix.fp, 0);
  EXPECT_EQ(c.missing, 1);
  EXPECT_EQ(c.not_enough_data, 1);
}

TEST(CheckReal, ReposedTemplateKeepsTheBaseWhereTheCatalogueHasIt) {
  const world::TemplateLibrary lib = world::proceduralLibrary();
  const auto& home = lib.at("kuka_type3");
  ASSERT_TRUE(home.parts.articulated());
  world::JointPose q;
  q.a1_rad = 1.0;
  q.a3_rad = 0.3;
  const auto posed = world::reposedManipulator("kuka_type3", q, "x");
  world::Aabb a, b;
  for (const auto& v : home.mesh.vertices)
    if (v.z() <= home.parts.base_max_z_m) a.extend(v);
  for (const auto& v : posed.mesh.vertices)
    if (v.z() <= home.parts.base_max_z_m) b.extend(v);
  EXPECT_LT((a.min - b.min).norm() + (a.max - b.max).norm(), 1e-9);
  EXPECT_GT((home.mesh.bounds().max - posed.mesh.bounds().max).norm(), 0.05);  // the arm moved
  EXPECT_THROW(world::reposedManipulator("closet_small", q, "y"), std::invalid_argument);
}

// compressor_3 of the `real` factory (seed 1): removed, but the wide search fitted its template to
// other geometry 1.8 m away (fitness 0.67, 10 % seen) while 98 % of the rays crossed its place.
// Such a fit is no new place: the object is missing. A moved object found by a strong fit stays.
TEST(CheckReal, AWeakFitElsewhereOfAnObjectWhosePlaceIsSeenThroughIsMissing) {
  check::CheckConfig cfg;
  auto make = [](double dx, double fitness, double seen) {
    check::ObjectResult r;
    r.status = check::ObjectStatus::Ok;
    r.dx_m = dx;
    r.fitness = fitness;
    r.seen_fraction = seen;
    return r;
  };
  std::vector<check::ObjectResult> r = {make(-1.75, 0.67, 0.10), make(0.25, 0.90, 0.46), make(0.0, 0.70, 0.50),
                                        make(0.0, 0.95, 0.05)};
  const std::vector<check::RayCounts> counts = {{4170, 73}, {6900, 498}, {10, 2870}, {4000, 80}};
  check::applyRayEvidence(r, counts, cfg);
  EXPECT_EQ(r[0].status, check::ObjectStatus::Missing);
  EXPECT_NE(r[0].reason.find("4170 scan rays passed through"), std::string::npos) << r[0].reason;
  EXPECT_NE(r[0].reason.find("too weak"), std::string::npos) << r[0].reason;
  EXPECT_EQ(r[1].status, check::ObjectStatus::Ok);       // moved 0.25 m, strong fit: shifted, not missing
  EXPECT_EQ(r[2].status, check::ObjectStatus::Ok);       // weak fit, but its place is not seen through
  EXPECT_EQ(r[3].status, check::ObjectStatus::Missing);  // seen through, fit sees 5 % of the surface
  EXPECT_EQ(r[1].rays_through, 6900u);
  EXPECT_EQ(r[1].rays_hit, 498u);
  cfg.relocated_min_fitness = 0.6;
  cfg.relocated_min_seen_fraction = 0.05;
  std::vector<check::ObjectResult> again = {make(-1.75, 0.67, 0.10)};
  check::applyRayEvidence(again, {counts[0]}, cfg);
  EXPECT_EQ(again[0].status, check::ObjectStatus::Ok);  // the thresholds are what decides
}

}  // namespace
