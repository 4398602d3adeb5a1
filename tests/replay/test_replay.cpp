// Issue #16 item 1: the replay datasets (datasets/replay/*) through ess-slam's core and
// ess-planner's node in lockstep (ess::replay), against their golden outputs; a changed planner
// parameter makes the comparison fail with a readable difference; the comparison's tolerances;
// the trimming of a recording; and the replay's estimates never read GROUND_TRUTH_POSE.
#include "ess/io/fs.hpp"
#include "ess/io/lcm_log.hpp"
#include "ess/msgs/channels.hpp"
#include "ess/replay/replay.hpp"
#include "test_util.hpp"

#include <ess_msgs/pose_cov_t.hpp>

#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>

using namespace ess;
namespace fs = std::filesystem;

namespace {
const std::string kSrc = ESS_SOURCE_DIR;

std::string joined(const std::vector<std::string>& lines) {
  std::string s;
  for (const auto& l : lines) s += l + "\n";
  return s;
}

// A copy of the dataset `name` in `dir` whose log is `log` (the parameter files stay the
// repository's: their @include paths are relative to the dataset).
replay::Dataset datasetWithLog(const std::string& name, const std::string& log) {
  auto d = replay::readDataset(kSrc + "/datasets/replay/" + name);
  d.log = log;
  return d;
}
}  // namespace

TEST(ReplayTest, EveryDatasetReplaysToItsGoldenOutputs) {
  std::size_t n = 0;
  for (const auto& e : fs::directory_iterator(kSrc + "/datasets/replay")) {
    if (!fs::exists(e.path() / "dataset.ini")) continue;
    ++n;
    const auto d = replay::readDataset(e.path());
    EXPECT_LT(fs::file_size(d.log), 8'000'000u) << d.log << ": a committed file stays under 8 MB";
    const auto out = replay::runReplay(d);
    const auto golden = Json::parse(io::readFile(d.golden));
    const auto diffs = replay::compareReplay(golden, out, d);
    EXPECT_TRUE(diffs.empty()) << d.name << " differs from " << d.golden << " (scripts/replay-record --golden-only " << d.name
                               << " refreshes it when the change is meant):\n"
                               << joined(diffs);
    EXPECT_GE(out.at("planner").at("sps").size(), 2u);
    EXPECT_GT(out.at("slam").at("poses").get<long>(), 100);
    // A sanity bound: the replay has no camera images (no markers), and in the corridor's aisle
    // ICP slides (0.13 m there at the recording; 0.009 m in the cell).
    EXPECT_LT(out.at("slam").at("ate_xy_max_m").get<double>(), 0.3);
  }
  EXPECT_GE(n, 1u) << "no dataset in datasets/replay";
}

TEST(ReplayTest, AChangedPlannerParameterFailsWithAReadableDifference) {
  test::TempDir t;
  const auto d = replay::readDataset(kSrc + "/datasets/replay/cell");
  // The NBS candidates sampled in a 3 m neighbourhood instead of 6 m: another next best scan.
  test::writeText(t / "ess.ini", "@include " + d.ess_params + "\n[nbs]\nneighbourhood_m = 3\n");
  replay::ReplayOptions o;
  o.ess_params = t / "ess.ini";
  const auto out = replay::runReplay(d, o);
  const auto diffs = replay::compareReplay(Json::parse(io::readFile(d.golden)), out, d);
  ASSERT_FALSE(diffs.empty());
  const std::string text = joined(diffs);
  std::printf("the replay of cell with [nbs] neighbourhood_m = 3:\n%s", text.c_str());
  EXPECT_NE(text.find("planner reply 2 (request 5): golden GO (4.61, -2.52) \"next best scan, gain 7700"), std::string::npos) << text;
  EXPECT_NE(text.find(" m apart (tolerance 0.05 m)"), std::string::npos) << text;
  EXPECT_EQ(text.find("planner reply 1 "), std::string::npos) << "the PK SPs do not depend on [nbs]:\n" << text;
  EXPECT_EQ(text.find("planner SP 1"), std::string::npos) << "the PK SPs do not depend on [nbs]:\n" << text;
}

// The check is among the golden outputs: the cell dataset holds its 3 terrestrial scans, placed
// at the replayed localization's poses; objects judged, some shifted (the hall was the cell
// disturbed 'nine'), all right against the disturbance's truth; a stricter inlier count makes the
// comparison name the objects no longer judged.
TEST(ReplayTest, TheCheckOfTheReplayedScansIsAGoldenOutputAndAChangedCheckParameterFails) {
  test::TempDir t;
  const auto d = replay::readDataset(kSrc + "/datasets/replay/cell");
  ASSERT_FALSE(d.scans.empty());
  const Json golden = Json::parse(io::readFile(d.golden));
  const Json& gc = golden.at("check");
  EXPECT_EQ(gc.at("scans").size(), 3u);
  int judged = 0, shifted = 0;
  for (const auto& o : gc.at("objects")) {
    judged += o.at("status").get<std::string>() == "ok";
    shifted += o.at("shifted").get<bool>();
  }
  EXPECT_GE(judged, 8);
  EXPECT_GE(shifted, 2);
  EXPECT_DOUBLE_EQ(gc.at("accuracy").get<double>(), 1.0);
  for (const auto& s : gc.at("scans")) EXPECT_LT(s.at("moved_m").get<double>(), 0.02) << s.dump();  // replayed vs live poses
  test::writeText(t / "check.ini", "@include " + kSrc + "/params/check.ini\n[check]\nmin_inliers = 5000\n");
  replay::ReplayOptions o;
  o.check_params = t / "check.ini";
  const auto out = replay::runReplay(d, o);
  const std::string text = joined(replay::compareReplay(golden, out, d));
  std::printf("the replay of cell with [check] min_inliers = 5000:\n%s", text.c_str());
  EXPECT_NE(text.find(": golden ok"), std::string::npos) << text;
  EXPECT_NE(text.find(", now not_enough_data by"), std::string::npos) << text;
  EXPECT_EQ(text.find("planner"), std::string::npos) << "the check does not change the mission:\n" << text;
}

TEST(ReplayTest, TheComparisonKeepsItsTolerancesAndNamesWhatMoved) {
  replay::Dataset d;  // defaults: 0.05 m, 1 deg, 2 %
  Json g;
  g["slam"] = {{"poses", 100}, {"ate_xy_rmse_m", 0.01}, {"ate_xy_max_m", 0.02}, {"map_planar_points", 1000}, {"keyframes", 10},
               {"trajectory", Json::array({Json::array({0.0, 0.0, 0.0, 0.0}), Json::array({1.0, 1.0, 0.0, 10.0})})}};
  g["planner"] = {{"sps", Json::array({{{"index", 1}, {"phase", "pk"}, {"x", 1.0}, {"y", 2.0}, {"gain", 5}, {"status", "scanned"}, {"reason", ""}}})},
                  {"replies", Json::array({{{"request_id", 2}, {"status", "GO"}, {"x", 3.0}, {"y", 4.0}, {"reason", "PK SP 2 of 2"}}})},
                  {"stop_reason", "scan budget reached"},
                  {"lidar_integrated", 30},
                  {"model", {{"occupied", 1000}, {"free", 5000}, {"unknown", 300}}}};
  Json n = g;
  EXPECT_TRUE(replay::compareReplay(g, n, d).empty());
  n["planner"]["sps"][0]["x"] = 1.04;                 // within 0.05 m
  n["slam"]["trajectory"][1][1] = 1.03;               // within 0.05 m
  n["slam"]["poses"] = 101;                           // within 2 %
  EXPECT_TRUE(replay::compareReplay(g, n, d).empty()) << joined(replay::compareReplay(g, n, d));
  n["planner"]["sps"][0]["x"] = 1.5;
  n["slam"]["trajectory"][1][3] = 12.0;               // 2 deg
  n["planner"]["model"]["free"] = 4000;               // -20 %
  n["planner"]["stop_reason"] = "no gain";
  n["planner"]["replies"][0]["status"] = "DONE";
  const std::string text = joined(replay::compareReplay(g, n, d));
  EXPECT_NE(text.find("planner SP 1: golden pk (1.00, 2.00) scanned, now pk (1.50, 2.00) scanned: 0.50 m apart"), std::string::npos) << text;
  EXPECT_NE(text.find("slam trajectory: 1 of 2 golden poses"), std::string::npos) << text;
  EXPECT_NE(text.find("t = 1.00 s"), std::string::npos) << text;
  EXPECT_NE(text.find("planner dynamic model free voxels: golden 5000, now 4000 (-20.0 %"), std::string::npos) << text;
  EXPECT_NE(text.find("planner stop reason: golden \"scan budget reached\", now \"no gain\""), std::string::npos) << text;
  EXPECT_NE(text.find("planner reply 1 (request 2): golden GO (3.00, 4.00) \"PK SP 2 of 2\", now DONE"), std::string::npos) << text;
  n = g;
  n["planner"]["sps"].push_back(g["planner"]["sps"][0]);
  EXPECT_NE(joined(replay::compareReplay(g, n, d)).find("planner SP 2 (pk): golden none, now (1.00, 2.00) scanned"), std::string::npos);
}

TEST(ReplayTest, TrimKeepsTheChannelsAskedAndEveryNthLidarScan) {
  test::TempDir t;
  const auto d = replay::readDataset(kSrc + "/datasets/replay/cell");
  replay::TrimOptions o;
  o.channels = "LIDAR_SCAN|ODOMETRY";
  o.lidar_every = 2;
  const auto r = replay::trimLog({d.log}, t / "t.lcm", o);
  long lidar = 0, odo = 0, other = 0;
  for (const auto& e : io::readLcmLog(t / "t.lcm")) {
    lidar += e.channel == msgs::kLidarScan;
    odo += e.channel == msgs::kOdometry;
    other += e.channel != msgs::kLidarScan && e.channel != msgs::kOdometry;
  }
  EXPECT_EQ(other, 0);
  EXPECT_EQ(lidar, r.lidar_out);
  EXPECT_EQ(r.lidar_out, (r.lidar_in + 1) / 2);
  EXPECT_GT(odo, 100);
  EXPECT_EQ(r.events_out, lidar + odo);
  EXPECT_EQ(r.bytes_out, fs::file_size(t / "t.lcm"));
}

// Ground truth is for evaluation only: with GROUND_TRUTH_POSE moved 5 m, the replay's trajectory
// and SPs stay what they were; only the evaluation (the ATE) sees it.
// GROUND_TRUTH_POSE moved 5 m: the localization, the planner and the check give the same outputs;
// only the evaluation (the ATE) sees it.
TEST(ReplayTest, TheEstimatesAndDecisionsNeverReadTheGroundTruth) {
  test::TempDir t;
  const auto d = replay::readDataset(kSrc + "/datasets/replay/cell");
  {
    io::LcmLogWriter w(t / "moved.lcm");
    for (auto& e : io::readLcmLog(d.log)) {
      if (e.channel == msgs::kGroundTruthPose) {
        ess_msgs::pose_cov_t m;
        m.decode(e.data.data(), 0, static_cast<int>(e.data.size()));
        m.position[0] += 5.0;
        e.data.resize(static_cast<std::size_t>(m.getEncodedSize()));
        m.encode(e.data.data(), 0, static_cast<int>(e.data.size()));
      }
      w.write(e.timestamp_us, e.channel, e.data.data(), e.data.size());
    }
    w.close();
  }
  const auto a = replay::runReplay(d);
  const auto b = replay::runReplay(datasetWithLog("cell", t / "moved.lcm"));
  EXPECT_EQ(a.at("slam").at("trajectory"), b.at("slam").at("trajectory"));
  EXPECT_EQ(a.at("planner").at("sps"), b.at("planner").at("sps"));
  EXPECT_EQ(a.at("planner").at("model"), b.at("planner").at("model"));
  // The check places the scans at the replayed estimate, never at the truth: the same verdicts,
  // offsets and scan placements.
  ASSERT_TRUE(a.contains("check"));
  EXPECT_EQ(a.at("check").at("objects"), b.at("check").at("objects"));
  EXPECT_EQ(a.at("check").at("scans"), b.at("check").at("scans"));
  EXPECT_LT(a.at("slam").at("ate_xy_rmse_m").get<double>(), 0.1);
  EXPECT_GT(b.at("slam").at("ate_xy_rmse_m").get<double>(), 4.9);
}
