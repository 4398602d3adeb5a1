// Scan registration (issue #13): disturbed poses recovered on the cell world, a scan without
// overlap reported, a corridor pair flagged degenerate, shifted objects not pulling the anchoring.
#include "sim_scans.hpp"

#include "ess/io/world_io.hpp"
#include "ess/world/primitives.hpp"
#include "ess/world/scene.hpp"

#include <gtest/gtest.h>

#include <chrono>
#include <cstdio>
#include <memory>

using namespace ess;
using registration::LinkStatus;
using registration::ScanStatus;

namespace {

std::string src(const std::string& p) { return std::string(ESS_SOURCE_DIR) + "/" + p; }

// Free scanning positions of the cell world.
const std::vector<Eigen::Vector2d> kSps = {{-5.95, -4.45}, {5.5, -4.3}, {5.5, 4.0}, {-5.5, 3.5}, {-2.2, 0.0}, {2.2, 0.0}};

registration::RegistrationConfig testConfig() {
  registration::RegistrationConfig c;
  c.num_threads = 2;
  return c;
}

struct Cell {
  io::WorldFiles files;
  world::Scene prior;
};

Cell loadCell() {
  Cell c;
  c.files = io::loadWorld(src("datasets/worlds/cell"));
  c.prior = world::buildScene(c.files.hall, c.files.layout, c.files.templates, c.files.layout_path);
  return c;
}

// Scans of `truth` at kSps, estimated poses disturbed by `e` (seed `seed`).
std::vector<test::SimScan> scansOf(const world::Scene& truth, const test::PoseErrors& e, std::uint64_t seed) {
  const auto mesh = sim::MeshScene::fromScene(truth);
  const auto spec = sim::ScanSpec::terrestrial(0.25, 1.0);
  Rng rng(seed);
  std::vector<test::SimScan> out;
  for (std::size_t k = 0; k < kSps.size(); ++k) {
    const auto pose = spec.sensorPose(kSps[k].x(), kSps[k].y(), 0.3 * static_cast<double>(k));
    out.push_back(test::simulate(mesh, spec, pose, test::disturb(pose, e, rng), 500 + k, "scan_" + std::to_string(k + 1)));
  }
  return out;
}

std::vector<registration::PreparedScan> prepare(const std::vector<test::SimScan>& scans,
                                                const registration::RegistrationConfig& c) {
  std::vector<registration::PreparedScan> out;
  for (std::size_t k = 0; k < scans.size(); ++k)
    out.emplace_back(scans[k].name, scans[k].points_scanner, scans[k].estimate, c, k + 1);
  return out;
}

// What a registration did, per link and per scan (against the truth), for the test log.
void printResult(const registration::RegistrationResult& r, const std::vector<test::SimScan>& scans) {
  for (const auto& l : r.links)
    std::printf("  link %zu-%zu %-10s overlap %.2f rms %.2f mm inl %.2f eig %.4f it %d graph %.2f mm %.4f deg %s\n", l.from,
                l.to, toString(l.status), l.overlap, l.residual_rms_m * 1000, l.inlier_fraction, l.min_eigenvalue,
                l.iterations, l.graph_error_m * 1000, l.graph_error_rad * 180 / M_PI, l.reason.c_str());
  for (std::size_t k = 0; k < r.scans.size(); ++k) {
    const Eigen::Isometry3d E = scans[k].truth.inverse() * r.scans[k].pose;
    const Eigen::Vector3d ypr = E.rotation().eulerAngles(2, 1, 0);
    auto wrap = [](double a) { return std::remainder(a, M_PI) * 180 / M_PI; };
    std::printf("  scan %zu %s err %.2f mm (%.2f %.2f %.2f) rot %.4f deg (y %.4f p %.4f r %.4f)\n", k,
                toString(r.scans[k].status), test::translationError(r.scans[k].pose, scans[k].truth) * 1000,
                E.translation().x() * 1000, E.translation().y() * 1000, E.translation().z() * 1000,
                test::angleErrorDeg(r.scans[k].pose, scans[k].truth), wrap(ypr(0)), wrap(ypr(1)), wrap(ypr(2)));
  }
  std::printf("  anchor: %zu points, %zu inliers, rms %.2f mm, eig %.4f, correction %.1f mm %.3f deg\n", r.anchor.points,
              r.anchor.inliers, r.anchor.residual_rms_m * 1000, r.anchor.min_eigenvalue, r.anchor.correction_m * 1000,
              r.anchor.correction_rad * 180 / M_PI);
}

std::vector<const registration::PreparedScan*> ptrs(const std::vector<registration::PreparedScan>& v) {
  std::vector<const registration::PreparedScan*> p;
  for (const auto& s : v) p.push_back(&s);
  return p;
}

// The cell world's scans, simulated once for the suite.
class CellScans : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    cell_ = std::make_unique<Cell>(loadCell());
    scans_ = std::make_unique<std::vector<test::SimScan>>(scansOf(cell_->prior, test::PoseErrors{}, 13));
  }
  static void TearDownTestSuite() {
    cell_.reset();
    scans_.reset();
  }
  static std::unique_ptr<Cell> cell_;
  static std::unique_ptr<std::vector<test::SimScan>> scans_;
};
std::unique_ptr<Cell> CellScans::cell_;
std::unique_ptr<std::vector<test::SimScan>> CellScans::scans_;

}  // namespace

TEST_F(CellScans, RecoversDisturbedPosesToTwoMillimetres) {
  const auto c = testConfig();
  const auto prepared = prepare(*scans_, c);
  const auto shell = registration::HallShell::fromScene(cell_->prior, c);
  const auto r = registration::registerScans(ptrs(prepared), shell, c);
  printResult(r, *scans_);
  ASSERT_EQ(r.scans.size(), scans_->size());
  double before = 0;
  for (std::size_t k = 0; k < r.scans.size(); ++k) {
    const auto& s = r.scans[k];
    const auto& t = (*scans_)[k];
    before = std::max(before, test::translationError(t.estimate, t.truth));
    ASSERT_EQ(s.status, ScanStatus::Registered) << s.name << ": " << s.reason;
    EXPECT_LT(test::translationError(s.pose, t.truth), 0.002) << s.name;
    EXPECT_LT(test::angleErrorDeg(s.pose, t.truth), 0.01) << s.name;
    EXPECT_GT(s.links, 0);
    EXPECT_GT(s.correction_m, 0.0);
  }
  EXPECT_GT(before, 0.03);  // the estimates were really off
  EXPECT_TRUE(r.anchor.ok) << r.anchor.reason;
  EXPECT_FALSE(r.anchor.degenerate);
  int ok = 0;
  for (const auto& l : r.links) {
    ok += l.status == LinkStatus::Ok;
    if (l.status == LinkStatus::Ok) {
      EXPECT_GT(l.overlap, 0.25);
      EXPECT_LT(l.residual_rms_m, 0.004);
      EXPECT_GT(l.information.trace(), 0.0);
    }
  }
  EXPECT_GE(ok, static_cast<int>(scans_->size()) - 1);
}

TEST_F(CellScans, ScanWithoutOverlapIsReportedAndNeverPlaced) {
  const auto c = testConfig();
  auto scans = *scans_;
  // The last scan's estimate is 200 m away: it overlaps nothing.
  scans.back().estimate.translation() += Eigen::Vector3d(200, 0, 0);
  const auto prepared = prepare(scans, c);
  const auto shell = registration::HallShell::fromScene(cell_->prior, c);
  const auto r = registration::registerScans(ptrs(prepared), shell, c);
  const auto& lost = r.scans.back();
  EXPECT_EQ(lost.status, ScanStatus::Failed);
  EXPECT_NE(lost.reason.find("joins no other scan"), std::string::npos) << lost.reason;
  EXPECT_TRUE(lost.pose.isApprox(scans.back().estimate));  // keeps no registered pose
  bool warned = false;
  for (const auto& w : r.warnings) warned |= w.find(lost.name) != std::string::npos && w.find("joins no other") != std::string::npos;
  EXPECT_TRUE(warned);
  for (std::size_t k = 0; k + 1 < r.scans.size(); ++k) {
    EXPECT_EQ(r.scans[k].status, ScanStatus::Registered) << r.scans[k].reason;
    EXPECT_LT(test::translationError(r.scans[k].pose, scans[k].truth), 0.002);
  }
  EXPECT_EQ(r.registered(), scans.size() - 1);
}

TEST(Registration, CorridorPairIsFlaggedDegenerate) {
  // A corridor 3 m wide, 3 m high and 400 m long, seen 20 m far: nothing fixes its axis (x).
  world::Mesh m = world::prim::boxMinMax({-200, -1.6, -0.1}, {200, 1.6, 0.0});  // floor
  m.append(world::prim::boxMinMax({-200, 1.5, 0}, {200, 1.6, 3}));
  m.append(world::prim::boxMinMax({-200, -1.6, 0}, {200, -1.5, 3}));
  const sim::MeshScene mesh(m, std::vector<std::int32_t>(m.faces.size(), -1));
  auto spec = sim::ScanSpec::terrestrial(0.25, 1.0);
  spec.model.max_range_m = 20;
  Rng rng(3);
  test::PoseErrors e;
  std::vector<test::SimScan> scans;
  for (int k = 0; k < 2; ++k) {
    const auto pose = spec.sensorPose(4.0 * k, 0.2 * k, 0.1 * k);
    scans.push_back(test::simulate(mesh, spec, pose, test::disturb(pose, e, rng), 900 + k, "corridor_" + std::to_string(k)));
  }
  auto c = testConfig();
  const auto prepared = prepare(scans, c);
  const auto link = registration::registerPair(prepared[0], prepared[1], 0, 1, c);
  EXPECT_EQ(link.status, LinkStatus::Degenerate) << toString(link.status) << " " << link.reason;
  EXPECT_LT(link.min_eigenvalue, c.degenerate_min_eigenvalue);
  EXPECT_NE(link.reason.find("does not constrain"), std::string::npos);
  // Registered as a whole, neither scan is placed by the degenerate link.
  const auto shell = registration::HallShell(m, 100, 1);
  const auto r = registration::registerScans(ptrs(prepared), shell, c);
  ASSERT_EQ(r.links.size(), 1u);
  EXPECT_FALSE(r.links[0].in_graph);
  EXPECT_EQ(r.registered(), 0u);
  bool warned = false;
  for (const auto& w : r.warnings) warned |= w.find("degenerate") != std::string::npos;
  EXPECT_TRUE(warned);
}

TEST(Registration, ShiftedObjectsDoNotPullTheAnchoring) {
  // The truth: the manipulators moved as the 'nine' preset moves them (0.10-0.20 m), the big
  // car-body holder 6 mm (within every pairing distance); the prior is the layout. The block is
  // anchored on the prior's shell only, so the poses stay where the scans were taken.
  Cell cell = loadCell();
  auto moved = cell.files.layout;
  int n = 0;
  for (auto& o : moved.objects) {
    if (o.name.rfind("kuka", 0) == 0) o.xyz += Eigen::Vector3d(n % 2 ? 0.15 : -0.12, n % 3 ? 0.10 : 0.0, 0), ++n;
    if (o.name == "car_body_holder") o.xyz.x() += 0.006, ++n;
  }
  ASSERT_GE(n, 5);
  const auto truth = world::buildScene(cell.files.hall, moved, cell.files.templates, cell.files.layout_path);
  const auto scans = scansOf(truth, test::PoseErrors{}, 29);
  const auto c = testConfig();
  const auto prepared = prepare(scans, c);
  const auto r = registration::registerScans(ptrs(prepared), registration::HallShell::fromScene(cell.prior, c), c);
  printResult(r, scans);
  for (std::size_t k = 0; k < scans.size(); ++k) {
    ASSERT_EQ(r.scans[k].status, ScanStatus::Registered) << r.scans[k].reason;
    EXPECT_LT(test::translationError(r.scans[k].pose, scans[k].truth), 0.002) << r.scans[k].name;
    EXPECT_LT(test::angleErrorDeg(r.scans[k].pose, scans[k].truth), 0.01) << r.scans[k].name;
  }
  EXPECT_TRUE(r.anchor.ok);
}
