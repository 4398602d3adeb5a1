#include "ess/replay/replay.hpp"

#include "ess/bridge/convert.hpp"
#include "ess/check_job/check_job.hpp"
#include "ess/check_job/check_params.hpp"
#include "ess/common/error.hpp"
#include "ess/common/params.hpp"
#include "ess/io/fs.hpp"
#include "ess/io/lcm_log.hpp"
#include "ess/io/params_file.hpp"
#include "ess/io/scan_io.hpp"
#include "ess/localization/localizer.hpp"
#include "ess/msgs/channels.hpp"
#include "ess/nodes/app.hpp"
#include "ess/nodes/planner.hpp"
#include "ess/nodes/slam_node.hpp"
#include "ess/pipeline/ess_params.hpp"
#include "ess/pipeline/offline.hpp"
#include "ess/pipeline/pk_plan.hpp"

#include <ess_msgs/next_sp_reply_t.hpp>
#include <ess_msgs/pose_cov_t.hpp>

#include <cmath>
#include <cstdio>
#include <filesystem>
#include <map>
#include <regex>
#include <sstream>
#include <unistd.h>

namespace ess::replay {
namespace fs = std::filesystem;

namespace {

struct DatasetKeys {
  Dataset d;
  std::string world = "../../worlds/cell", log = "mission.lcm", nodes = "nodes.ini", ess = "ess.ini", golden = "golden.json";
  std::string scans, truth, check = "../../../params/check.ini", disturb;
  std::uint64_t disturb_seed = 1;
};

void declare(params::Schema& s, DatasetKeys& k) {
  s.section("dataset", "A replay dataset (docs/replay.md): a recorded mission and what replaying it must give.");
  s.text("name", k.d.name, "the dataset's name (default: its directory's)");
  s.text("description", k.d.description, "what was recorded, how, and what was cut");
  s.text("world", k.world, "the prior world directory (relative to the dataset): the planner's twin and the start pose");
  s.text("log", k.log, "the LCM log (relative to the dataset)");
  s.text("params", k.nodes, "the processes' parameters (relative; @include of params/deploy/*.ini plus the recording's)");
  s.text("mission_params", k.ess, "the mission's parameters (relative; @include of params/ess.ini plus the recording's)");
  s.text("golden", k.golden, "the golden outputs (relative), written by scripts/replay-record");
  s.text("scans", k.scans, "the mission's terrestrial scans (a directory, relative; empty: no check in the replay)");
  s.text("truth", k.truth, "the disturbed world (or ground_truth.csv) the hall was, relative: the check's evaluation only");
  s.text("check_params", k.check, "the installation check's parameters (relative)");
  s.text("disturb", k.disturb,
         "scripts/replay-record: the hall the mission flies in is the world disturbed with this ess-world disturb preset "
         "(nine, small, ...; empty: the hall is the twin); its ground_truth.csv is then the dataset's truth");
  s.count("disturb_seed", k.disturb_seed, "", "scripts/replay-record: the disturbance's seed");
  s.section("tolerances", "How far a replay may be from the golden outputs.");
  s.number("pose_m", k.d.pose_m, "m", params::nonNegative(), "the trajectory's positions (at each golden time) and the ATE");
  s.number("yaw_deg", k.d.yaw_deg, "deg", params::nonNegative(), "the trajectory's headings");
  s.number("sp_m", k.d.sp_m, "m", params::nonNegative(), "the SPs' positions");
  s.number("count_fraction", k.d.count_fraction, "fraction", params::fraction(), "counts: poses, map points, model voxels");
  s.number("trajectory_step_s", k.d.trajectory_step_s, "s", params::positive(), "the golden trajectory keeps one pose per this much time");
  s.number("offset_m", k.d.offset_m, "m", params::nonNegative(), "the check's estimated offsets of each object (dx, dy)");
}

double wrapDeg(double a) { return std::remainder(a, 360.0); }

std::string fmt(double v, int prec = 2) {
  char b[64];
  std::snprintf(b, sizeof b, "%.*f", prec, v);
  return b;
}

}  // namespace

Dataset readDataset(const std::string& dir) {
  const std::string ini = dir + "/dataset.ini";
  if (!fs::exists(ini)) throw IoError(ini + ": no such file (a replay dataset has a dataset.ini)");
  const DatasetKeys k = io::readParams<DatasetKeys>(ini);
  Dataset d = k.d;
  const fs::path base = fs::absolute(dir).lexically_normal();
  d.dir = base.string();
  if (d.name.empty()) d.name = base.filename().string();
  auto at = [&](const std::string& p) { return (base / p).lexically_normal().string(); };
  d.world_dir = at(k.world);
  d.log = at(k.log);
  d.nodes_params = at(k.nodes);
  d.ess_params = at(k.ess);
  d.golden = at(k.golden);
  d.scans = k.scans.empty() ? "" : at(k.scans);
  d.truth = k.truth.empty() ? "" : at(k.truth);
  d.check_params = at(k.check);
  return d;
}

std::string printDataset(const std::string& dir) { return io::printParams<DatasetKeys>(dir + "/dataset.ini"); }

namespace {

// The pose of `poses` (time-sorted) at or just before `t_s` (the robot stands still while it scans).
const localization::StampedPose* poseAt(const std::vector<localization::StampedPose>& poses, double t_s) {
  const localization::StampedPose* best = nullptr;
  for (const auto& p : poses)
    if (p.t_s <= t_s + 1e-6) best = &p;
  return best ? best : (poses.empty() ? nullptr : &poses.front());
}

// The installation check on the dataset's scans, each moved to the replayed localization's pose:
// the scan's mount on the base is the recorded scan pose against the recorded localization pose
// at its time, and the replayed base pose at that time carries it. Per object: the verdict and the
// estimated offset; with a truth, the headline accuracy (at the report border and threshold).
Json replayCheck(const Dataset& d, const std::string& check_params, const std::vector<localization::StampedPose>& recorded,
                 const std::vector<localization::StampedPose>& replayed) {
  const fs::path tmp = fs::temp_directory_path() / ("ess-replay-check-" + std::to_string(::getpid()) + "-" + d.name);
  fs::remove_all(tmp);
  fs::create_directories(tmp / "scans");
  struct Cleanup {
    fs::path p;
    ~Cleanup() {
      std::error_code ec;
      fs::remove_all(p, ec);
    }
  } cleanup{tmp};
  Json scans = Json::array();
  for (const auto& f : checkjob::listScans(d.scans)) {
    io::Scan sc = io::readScan(f);
    const auto it = sc.meta.find("utime");
    if (it == sc.meta.end()) throw IoError(f + ": the scan has no utime meta (not one of ess-leica's)");
    const double t = std::stod(it->second) * 1e-6;
    const auto* rec = poseAt(recorded, t);
    const auto* now = poseAt(replayed, t);
    if (!rec || !now) throw IoError(f + ": no localization pose at the scan's time " + fmt(t, 2) + " s");
    const Eigen::Isometry3d mount = rec->pose.inverse() * sc.pose;
    const Eigen::Isometry3d moved = now->pose * mount;
    scans.push_back({{"file", fs::path(f).filename().string()}, {"t_s", std::round(t * 1e3) / 1e3},
                     {"moved_m", std::round((moved.translation() - sc.pose.translation()).norm() * 1e4) / 1e4}});
    sc.pose = moved;
    io::writeScan((tmp / "scans" / fs::path(f).filename()).string(), sc);
  }
  checkjob::CheckJobOptions o;
  o.run_dirs = {tmp.string()};
  o.prior_dir = d.world_dir;
  o.truth = d.truth;
  o.use_estimated_poses = true;
  const auto params = checkjob::readCheckParams(check_params);
  const auto r = checkjob::computeCheck(o, params, {}, false);
  Json objects = Json::array();
  for (const auto& ob : r.objects)
    objects.push_back({{"name", ob.name}, {"status", check::toString(ob.status)}, {"shifted", r.shifted(ob)},
                       {"dx", std::round(ob.dx_m * 1e4) / 1e4}, {"dy", std::round(ob.dy_m * 1e4) / 1e4}});
  Json c = Json::object();
  c["scans"] = scans;
  c["objects"] = objects;
  c["shifted"] = r.shifted_at_report_threshold;
  c["not_enough_data"] = r.not_enough_data;
  c["missing"] = r.missing;
  c["measured_voxels"] = r.measured ? r.measured->size() : 0;
  if (r.have_truth && r.report_border_index < r.classification.size())
    for (const auto& cl : r.classification[r.report_border_index])
      if (std::abs(cl.threshold_m - params.report_threshold_m) < 1e-9) c["accuracy"] = cl.matrix.accuracy();
  return c;
}

}  // namespace

Json runReplay(const Dataset& d, const ReplayOptions& opt) {
  const std::string nodes_file = opt.nodes_params.empty() ? d.nodes_params : opt.nodes_params;
  const std::string ess_file = opt.ess_params.empty() ? d.ess_params : opt.ess_params;
  const auto P = nodes::readNodesParams(nodes_file);
  const auto O = pipeline::readEssParams(ess_file).offline();
  const auto mission = pipeline::missionConfigOf(O, pipeline::offlineScanners(O));
  auto pcfg = P.planner;
  pcfg.lidar_spacing_m = O.lidar_spacing_m;
  const auto prior = pipeline::loadPrior(d.world_dir, O.resolution_m);
  const Eigen::Vector3d start = P.startPose(prior.start_xy);

  lcm::LCM lcm("memq://");
  if (!lcm.good()) throw IoError("memq:// LCM: cannot start");
  nodes::Bus bus(lcm, "ess-replay");
  auto sc = P.slam;
  sc.use_camera = false;  // the datasets hold no camera images (their size): ICP and odometry only
  nodes::SlamCore slam(P.localizer(), {}, bridge::fromPlanar(start.x(), start.y(), start.z()), sc);
  nodes::SlamNode slam_node(bus, slam);
  // Decision times are wall-clock seconds: not part of the outputs (they differ by machine).
  nodes::PlannerNode planner(bus, pcfg, *prior.grid, start.head<2>(), mission, "", [] { return 0.0; });
  std::vector<localization::StampedPose> truth, estimate;
  bus.subscribe<ess_msgs::pose_cov_t>(msgs::kLocalizationPose, [&](const ess_msgs::pose_cov_t& m) {
    localization::StampedPose p;
    p.t_s = static_cast<double>(m.utime) * 1e-6;
    p.pose = *bridge::poseFromArrays(m.position, m.orientation);
    estimate.push_back(p);
  });
  Json live = Json::array();  // the recorded replies (what the live planner said), for reference
  std::vector<localization::StampedPose> recorded;  // the live localization (the scans' poses were its)
  long events = 0, fed = 0, lidar = 0, odometry = 0;
  io::LcmLogReader reader(d.log);
  io::LcmLogEvent ev;
  while (reader.next(ev)) {
    ++events;
    if (ev.channel == msgs::kGroundTruthPose) {  // the evaluation's, never fed
      ess_msgs::pose_cov_t m;
      if (m.decode(ev.data.data(), 0, static_cast<int>(ev.data.size())) > 0) {
        localization::StampedPose p;
        p.t_s = static_cast<double>(m.utime) * 1e-6;
        p.pose = *bridge::poseFromArrays(m.position, m.orientation);
        truth.push_back(p);
      }
      continue;
    }
    if (ev.channel == msgs::kNextSpReply) {
      ess_msgs::next_sp_reply_t m;
      if (m.decode(ev.data.data(), 0, static_cast<int>(ev.data.size())) > 0)
        live.push_back({{"request_id", m.request_id}, {"status", m.status == m.GO ? "GO" : "DONE"}, {"x", m.x_m}, {"y", m.y_m}});
      continue;
    }
    if (ev.channel == msgs::kLocalizationPose) {
      ess_msgs::pose_cov_t m;
      if (m.decode(ev.data.data(), 0, static_cast<int>(ev.data.size())) > 0)
        recorded.push_back({static_cast<double>(m.utime) * 1e-6, *bridge::poseFromArrays(m.position, m.orientation)});
      continue;
    }
    if (ev.channel == msgs::kCameraImage) continue;
    lidar += ev.channel == msgs::kLidarScan;
    odometry += ev.channel == msgs::kOdometry;
    ++fed;
    lcm.publish(ev.channel, ev.data.data(), static_cast<unsigned>(ev.data.size()));
    while (lcm.handleTimeout(0) > 0) {}
  }

  Json out;
  out["format"] = "ess-replay 1";
  out["dataset"] = d.name;
  out["log"] = {{"events", events}, {"fed", fed}, {"lidar", lidar}, {"odometry", odometry}};
  const auto err = localization::compareTrajectories(estimate, truth, 0.011);
  Json traj = Json::array();
  double next_t = -1e300;
  for (const auto& p : estimate)
    if (p.t_s >= next_t) {
      const Eigen::Vector3d t = p.pose.translation();
      const double yaw = std::atan2(p.pose.rotation()(1, 0), p.pose.rotation()(0, 0)) * 180 / M_PI;
      traj.push_back({std::round(p.t_s * 1e3) / 1e3, std::round(t.x() * 1e4) / 1e4, std::round(t.y() * 1e4) / 1e4, std::round(yaw * 1e3) / 1e3});
      next_t = p.t_s + d.trajectory_step_s - 1e-9;
    }
  Json sl = Json::object();
  sl["poses"] = estimate.size();
  sl["ate_xy_rmse_m"] = err.ate_xy_rmse_m;
  sl["ate_xy_max_m"] = err.ate_xy_max_m;
  sl["map_planar_points"] = slam.planarMap().size();
  sl["keyframes"] = slam.counters().keyframes;
  sl["trajectory"] = traj;
  out["slam"] = sl;
  Json sps = Json::array();
  for (const auto& s : planner.sps())
    sps.push_back({{"index", s.index}, {"phase", s.phase}, {"x", std::round(s.xy.x() * 1e4) / 1e4}, {"y", std::round(s.xy.y() * 1e4) / 1e4},
                   {"gain", s.gain}, {"status", s.status}, {"reason", s.reason}});
  Json replies = Json::array();
  for (const auto& r : planner.replies())
    replies.push_back({{"request_id", r.request_id}, {"status", r.status == r.GO ? "GO" : "DONE"}, {"x", std::round(r.x_m * 1e4) / 1e4},
                       {"y", std::round(r.y_m * 1e4) / 1e4}, {"reason", r.reason}});
  const auto& g = planner.core().dynamicModel();
  const auto& n = planner.counters();
  Json model = Json::object();
  model["occupied"] = g.count(raycast::VoxelState::Occupied);
  model["free"] = g.count(raycast::VoxelState::Free);
  model["unknown"] = g.count(raycast::VoxelState::Unknown);
  Json pl = Json::object();
  pl["sps"] = sps;
  pl["replies"] = replies;
  pl["stop_reason"] = planner.stopReason();
  pl["lidar_integrated"] = n.lidar_integrated;
  pl["model"] = model;
  out["planner"] = pl;
  out["recorded_replies"] = live;
  if (!d.scans.empty()) out["check"] = replayCheck(d, opt.check_params.empty() ? d.check_params : opt.check_params, recorded, estimate);
  return out;
}

std::vector<std::string> compareReplay(const Json& golden, const Json& now, const Dataset& d) {
  std::vector<std::string> diffs;
  auto count = [&](const std::string& what, double a, double b) {
    const double tol = d.count_fraction * std::max(std::abs(a), 1.0);
    if (std::abs(a - b) > tol)
      diffs.push_back(what + ": golden " + fmt(a, 0) + ", now " + fmt(b, 0) + " (" + fmt(100 * (b - a) / std::max(std::abs(a), 1.0), 1) +
                      " %, tolerance " + fmt(100 * d.count_fraction, 1) + " %)");
  };
  const Json& gs = golden.at("slam");
  const Json& ns = now.at("slam");
  count("slam poses", gs.at("poses").get<double>(), ns.at("poses").get<double>());
  count("slam planar map points", gs.at("map_planar_points").get<double>(), ns.at("map_planar_points").get<double>());
  if (std::abs(gs.at("ate_xy_rmse_m").get<double>() - ns.at("ate_xy_rmse_m").get<double>()) > d.pose_m)
    diffs.push_back("slam ATE x-y rmse: golden " + fmt(gs.at("ate_xy_rmse_m").get<double>(), 3) + " m, now " +
                    fmt(ns.at("ate_xy_rmse_m").get<double>(), 3) + " m (tolerance " + fmt(d.pose_m, 3) + " m)");
  // The trajectory at the golden times: the replayed pose nearest in time.
  const Json& gt = gs.at("trajectory");
  const Json& nt = ns.at("trajectory");
  std::size_t off = 0, j = 0;
  std::string first;
  for (const auto& p : gt) {
    const double t = p[0].get<double>();
    while (j + 1 < nt.size() && std::abs(nt[j + 1][0].get<double>() - t) <= std::abs(nt[j][0].get<double>() - t)) ++j;
    if (nt.empty() || std::abs(nt[j][0].get<double>() - t) > d.trajectory_step_s) {
      ++off;
      if (first.empty()) first = "no replayed pose near t = " + fmt(t, 2) + " s";
      continue;
    }
    const double dxy = std::hypot(nt[j][1].get<double>() - p[1].get<double>(), nt[j][2].get<double>() - p[2].get<double>());
    const double dyaw = std::abs(wrapDeg(nt[j][3].get<double>() - p[3].get<double>()));
    if (dxy > d.pose_m || dyaw > d.yaw_deg) {
      ++off;
      if (first.empty())
        first = "t = " + fmt(t, 2) + " s: golden (" + fmt(p[1].get<double>(), 3) + ", " + fmt(p[2].get<double>(), 3) + ", " +
                fmt(p[3].get<double>(), 1) + " deg), now (" + fmt(nt[j][1].get<double>(), 3) + ", " + fmt(nt[j][2].get<double>(), 3) + ", " +
                fmt(nt[j][3].get<double>(), 1) + " deg): " + fmt(dxy, 3) + " m, " + fmt(dyaw, 2) + " deg apart";
    }
  }
  if (off)
    diffs.push_back("slam trajectory: " + std::to_string(off) + " of " + std::to_string(gt.size()) + " golden poses beyond " +
                    fmt(d.pose_m, 3) + " m / " + fmt(d.yaw_deg, 1) + " deg; the first: " + first);
  // The SPs, in the order they were settled.
  const Json& gp = golden.at("planner");
  const Json& np = now.at("planner");
  auto spText = [](const Json& s) {
    return "(" + fmt(s.at("x").get<double>()) + ", " + fmt(s.at("y").get<double>()) + ") " + s.at("status").get<std::string>() +
           (s.at("reason").get<std::string>().empty() ? "" : " [" + s.at("reason").get<std::string>() + "]");
  };
  const Json& ga = gp.at("sps");
  const Json& na = np.at("sps");
  for (std::size_t i = 0; i < std::max(ga.size(), na.size()); ++i) {
    const std::string label = "planner SP " + std::to_string(i + 1);
    if (i >= na.size()) {
      diffs.push_back(label + " (" + ga[i].at("phase").get<std::string>() + "): golden " + spText(ga[i]) + ", now none");
      continue;
    }
    if (i >= ga.size()) {
      diffs.push_back(label + " (" + na[i].at("phase").get<std::string>() + "): golden none, now " + spText(na[i]));
      continue;
    }
    const double dxy = std::hypot(na[i].at("x").get<double>() - ga[i].at("x").get<double>(), na[i].at("y").get<double>() - ga[i].at("y").get<double>());
    if (dxy > d.sp_m || na[i].at("status") != ga[i].at("status") || na[i].at("phase") != ga[i].at("phase") ||
        na[i].at("reason") != ga[i].at("reason"))
      diffs.push_back(label + ": golden " + ga[i].at("phase").get<std::string>() + " " + spText(ga[i]) + ", now " +
                      na[i].at("phase").get<std::string>() + " " + spText(na[i]) + ": " + fmt(dxy) + " m apart (tolerance " +
                      fmt(d.sp_m) + " m)");
  }
  // The decisions: each reply to the controller's requests (GO x, y or DONE), by request id.
  auto replyText = [](const Json& r) {
    return r.at("status").get<std::string>() == "GO" ? "GO (" + fmt(r.at("x").get<double>()) + ", " + fmt(r.at("y").get<double>()) + ")"
                                                    : "DONE";
  };
  const Json& gr = gp.at("replies");
  const Json& nr = np.at("replies");
  for (std::size_t i = 0; i < std::max(gr.size(), nr.size()); ++i) {
    const std::string label = "planner reply " + std::to_string(i + 1);
    if (i >= nr.size()) {
      diffs.push_back(label + " (request " + std::to_string(gr[i].at("request_id").get<long>()) + "): golden " + replyText(gr[i]) + ", now none");
      continue;
    }
    if (i >= gr.size()) {
      diffs.push_back(label + " (request " + std::to_string(nr[i].at("request_id").get<long>()) + "): golden none, now " + replyText(nr[i]));
      continue;
    }
    const double dxy = std::hypot(nr[i].at("x").get<double>() - gr[i].at("x").get<double>(), nr[i].at("y").get<double>() - gr[i].at("y").get<double>());
    if (dxy > d.sp_m || nr[i].at("status") != gr[i].at("status") || nr[i].at("request_id") != gr[i].at("request_id"))
      diffs.push_back(label + " (request " + std::to_string(gr[i].at("request_id").get<long>()) + "): golden " + replyText(gr[i]) + " \"" +
                      gr[i].at("reason").get<std::string>() + "\", now " + replyText(nr[i]) + " \"" + nr[i].at("reason").get<std::string>() +
                      "\": " + fmt(dxy) + " m apart (tolerance " + fmt(d.sp_m) + " m)");
  }
  if (gp.at("stop_reason") != np.at("stop_reason"))
    diffs.push_back("planner stop reason: golden \"" + gp.at("stop_reason").get<std::string>() + "\", now \"" +
                    np.at("stop_reason").get<std::string>() + "\"");
  for (const char* k : {"occupied", "free", "unknown"})
    count(std::string("planner dynamic model ") + k + " voxels", gp.at("model").at(k).get<double>(), np.at("model").at(k).get<double>());
  count("planner LiDAR sweeps integrated", gp.at("lidar_integrated").get<double>(), np.at("lidar_integrated").get<double>());
  // The check: every object's verdict exactly, its offset within offset_m; the counts.
  if (golden.contains("check") != now.contains("check")) {
    diffs.push_back(std::string("check: golden ") + (golden.contains("check") ? "has" : "has no") + " check results, now " +
                    (now.contains("check") ? "some" : "none"));
  } else if (golden.contains("check")) {
    const Json& gc = golden.at("check");
    const Json& nc = now.at("check");
    std::map<std::string, const Json*> by_name;
    for (const auto& o : nc.at("objects")) by_name[o.at("name").get<std::string>()] = &o;
    for (const auto& g : gc.at("objects")) {
      const std::string name = g.at("name").get<std::string>();
      const auto it = by_name.find(name);
      if (it == by_name.end()) {
        diffs.push_back("check " + name + ": golden " + g.at("status").get<std::string>() + ", now not checked");
        continue;
      }
      const Json& n = *it->second;
      auto verdict = [](const Json& o) {
        return o.at("status").get<std::string>() + (o.at("shifted").get<bool>() ? " (shifted)" : "") + " by (" +
               fmt(o.at("dx").get<double>(), 4) + ", " + fmt(o.at("dy").get<double>(), 4) + ") m";
      };
      const double dd = std::hypot(n.at("dx").get<double>() - g.at("dx").get<double>(), n.at("dy").get<double>() - g.at("dy").get<double>());
      // The offsets of an object not judged (not enough data, missing) are no estimate: not compared.
      const bool judged = g.at("status").get<std::string>() == "ok";
      if (n.at("status") != g.at("status") || n.at("shifted") != g.at("shifted") || (judged && dd > d.offset_m))
        diffs.push_back("check " + name + ": golden " + verdict(g) + ", now " + verdict(n) + ": offsets " + fmt(dd, 4) +
                        " m apart (tolerance " + fmt(d.offset_m, 4) + " m)");
    }
    for (const char* k : {"shifted", "not_enough_data", "missing"})
      if (gc.at(k) != nc.at(k))
        diffs.push_back(std::string("check ") + k + ": golden " + gc.at(k).dump() + ", now " + nc.at(k).dump());
    count("check measured voxels", gc.at("measured_voxels").get<double>(), nc.at("measured_voxels").get<double>());
    if (gc.contains("accuracy") && std::abs(gc.at("accuracy").get<double>() - nc.value("accuracy", -1.0)) > 1e-9)
      diffs.push_back("check accuracy: golden " + fmt(gc.at("accuracy").get<double>(), 3) + ", now " +
                      (nc.contains("accuracy") ? fmt(nc.at("accuracy").get<double>(), 3) : std::string("none")));
  }
  return diffs;
}

TrimReport trimLog(const std::vector<std::string>& in, const std::string& out, const TrimOptions& opt) {
  if (opt.lidar_every < 1) throw std::invalid_argument("trim: lidar_every must be >= 1");
  const std::regex keep(opt.channels);
  TrimReport r;
  io::LcmLogWriter w(out);
  for (const auto& f : in) {
    io::LcmLogReader reader(f);
    io::LcmLogEvent ev;
    while (reader.next(ev)) {
      ++r.events_in;
      if (!std::regex_match(ev.channel, keep)) continue;
      if (ev.channel == msgs::kLidarScan && r.lidar_in++ % opt.lidar_every != 0) continue;
      r.lidar_out += ev.channel == msgs::kLidarScan;
      w.write(ev.timestamp_us, ev.channel, ev.data.data(), ev.data.size());
      ++r.events_out;
    }
  }
  w.close();
  r.bytes_out = fs::file_size(out);
  return r;
}

}  // namespace ess::replay
