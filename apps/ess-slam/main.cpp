// ess-slam: the localization process (ICP-SLAM on the OS0 with AprilTag markers, ess::localization)
// live on LCM, or offline on a recorded LCM log or an MRPT rawlog; and the export of an LCM log
// as a rawlog for MRPT's tools.
#include "ess/bridge/convert.hpp"
#include "ess/common/cli.hpp"
#include "ess/common/error.hpp"
#include "ess/common/log.hpp"
#include "ess/io/params_file.hpp"
#include "ess/io/world_io.hpp"
#include "ess/msgs/channels.hpp"
#include "ess/nodes/app.hpp"
#include "ess/nodes/slam_node.hpp"
#include "ess/render/markers.hpp"

#include <filesystem>
#include <iostream>
#include <sstream>

namespace {
const char* kUsage = R"(usage: ess-slam [--run-dir DIR] [--world W] [--markers P] [--start X,Y,YAW_DEG] [--params FILE] [--url URL]
       ess-slam --lcm-log FILE --run-dir DIR [...]      (offline, in log order, no network)
       ess-slam --rawlog FILE --run-dir DIR [...]       (an MRPT rawlog with a 2D or 3D laser and odometry)
       ess-slam export-rawlog LOG OUT.rawlog [--2d]     (an LCM log for RawLogViewer / icp-slam)

Localization of the Husky (thesis Sec. 2.4, 5.3.2): subscribes LIDAR_SCAN, ODOMETRY and CAMERA_IMAGE
(never GROUND_TRUTH_POSE; the scans' and images' sensor poses, the simulator's truth, are discarded),
publishes LOCALIZATION_POSE (pose_cov_t, base_link in world, with covariance) for every LiDAR scan
used, and writes into DIR at the end (SIGINT/SIGTERM live): trajectory.tum (t x y z qx qy qz qw;
also every [slam] flush_every_s of sensor time, atomically), map.ply, map.png (occupancy, a scale;
map.yaml its resolution, origin), summary.json (rejections by reason, degenerate scans, markers).
Options:
  --run-dir DIR   where the outputs go (default: $ESS_RUN_DIR/slam live, required offline)
  --world W       a world directory or name: markers from params/markers/<name>.ini, start from its world.ini
  --markers P     a marker file or a directory of them (overrides --world's)
  --start X,Y,YAW initial pose (m, m, deg; default: with --world the simulated Husky's start, else [slam] start_*)
  --params FILE   parameters, sections [localization], [slam], [robot], [camera] (default params/deploy/nodes.ini)
  --url URL       LCM URL (default LCM_DEFAULT_URL, else udpm://239.255.76.67:7667?ttl=0)
  --2d            export-rawlog: 2D scans (per azimuth the nearest return 0.2-2 m above the floor)
Exit status: 0 done, 1 error (bad file: its name and why), 2 usage error.
)";

Eigen::Isometry3d startPose(const ess::Args& a, const ess::nodes::NodesParams& P, const std::string& world) {
  double x = P.slam.start_x_m, y = P.slam.start_y_m, yaw = P.slam.start_yaw_rad;
  if (!world.empty() && std::filesystem::is_directory(world)) {  // where the simulated Husky starts
    const Eigen::Vector3d s = P.startPose(ess::io::readHallIni(world + "/world.ini").start_xy);
    x = s.x(), y = s.y(), yaw = s.z();
  }
  if (a.has("start")) {
    std::string s = a.get("start", "");
    for (auto& c : s) c = c == ',' ? ' ' : c;
    std::istringstream in(s);
    double yaw_deg = 0;
    if (!(in >> x >> y >> yaw_deg)) throw ess::UsageError("--start wants X,Y,YAW_DEG");
    yaw = yaw_deg * M_PI / 180.0;
  }
  return ess::bridge::fromPlanar(x, y, yaw);
}

std::vector<ess::localization::MapMarker> markerMap(const ess::Args& a, const std::string& world) {
  std::string path = a.get("markers", "");
  if (path.empty() && !world.empty()) {
    const std::string name = std::filesystem::path(world).lexically_normal().filename().string();
    const std::string guess = ess::defaultParamsPath("markers/" + name + ".ini");
    if (std::filesystem::exists(guess)) path = guess;
  }
  std::vector<ess::localization::MapMarker> out;
  if (path.empty()) return out;
  for (const auto& m : ess::render::readMarkers(path)) out.push_back({m.id, m.size_m, m.pose});
  ess::log::info("ess-slam: ", out.size(), " markers from ", path);
  return out;
}

std::vector<ess::nodes::RawTag> detect(const std::vector<std::uint8_t>& g, int w, int h, double fx, double fy, double cx, double cy) {
  std::vector<ess::nodes::RawTag> out;
  for (const auto& d : ess::render::detectTag36h11(g, w, h, fx, fy, cx, cy, 1.0))
    out.push_back({d.id, d.hamming, d.decision_margin, d.center_px, d.tag_in_camera});
  return out;
}
}  // namespace

int main(int argc, char** argv) {
  try {
    ess::Args a(argc, argv, 1, {"help", "print-params", "2d"}, {"params", "url", "run-dir", "world", "markers", "start", "lcm-log", "rawlog"});
    if (a.flag("help")) { std::cout << kUsage; return 0; }
    const std::string params_file = a.get("params", ess::defaultParamsPath("deploy/nodes.ini"));
    if (a.flag("print-params")) { std::cout << ess::io::printParams<ess::nodes::NodesParams>(params_file); return 0; }
    const auto P = ess::nodes::readNodesParams(params_file);
    const auto& pos = a.positional();
    if (!pos.empty() && pos[0] == "export-rawlog") {
      if (pos.size() != 3) throw ess::UsageError("export-rawlog LOG OUT.rawlog");
      ess::nodes::ExportOptions opt;
      opt.planar = a.flag("2d");
      ess::nodes::LogReplay st;
      const auto recs = ess::nodes::lcmLogToRawlog(pos[1], P.localization.base_T_lidar, opt, &st);
      ess::io::writeRawlog(pos[2], recs, ess::io::rawlogTimeOffset(recs));
      ess::log::info("ess-slam: ", st.lidar, " scans, ", st.odometry, " odometry -> ", pos[2], " (", st.malformed, " rejected)");
      return 0;
    }
    if (!pos.empty()) throw ess::UsageError("unexpected argument '" + pos[0] + "'");
    const std::string world = a.get("world", ""), name = ess::nodes::processName("ess-slam");
    auto cfg = P.localization;
    std::vector<ess::io::RawlogRecord> rawlog;
    ess::io::RawlogReport rawrep;
    if (a.has("rawlog")) {
      rawlog = ess::io::readRawlog(a.get("rawlog", ""), &rawrep);
      for (const auto& m : rawrep.messages) ess::log::warn("ess-slam: rejected: ", m);
      ess::nodes::adaptToRawlog(cfg, rawlog);
    }
    const bool offline = a.has("lcm-log") || a.has("rawlog");
    const char* env_run = std::getenv("ESS_RUN_DIR");
    const std::string run_dir = a.get("run-dir", env_run && *env_run && !offline ? std::string(env_run) + "/slam" : "");
    if (run_dir.empty()) throw ess::UsageError("--run-dir DIR is required");
    ess::nodes::SlamStateFile state(offline ? "" : ess::nodes::processStateFile(name), name, P.slam.state_period_s, P.slam.map_state_period_s);
    ess::nodes::SlamCore core(cfg, markerMap(a, world), state.startPose(startPose(a, P, world)), P.slam, detect, run_dir);
    ess::Json extra;
    if (a.has("lcm-log")) {
      const auto r = ess::nodes::replayLcmLog(a.get("lcm-log", ""), core);
      extra["input"] = {{"lcm_log", a.get("lcm-log", "")}, {"lidar", r.lidar}, {"odometry", r.odometry}, {"images", r.images},
                        {"other", r.other}, {"malformed", r.malformed}, {"log_timestamps_back", r.log.timestamps_back},
                        {"log_timestamps_repeated", r.log.timestamps_repeated}};
    } else if (a.has("rawlog")) {
      ess::nodes::feedRawlog(rawlog, core);
      extra["input"] = {{"rawlog", rawrep.file}, {"lasers", rawrep.lasers}, {"odometry", rawrep.odometry}, {"other", rawrep.other},
                        {"rejected_nan", rawrep.rejected_nan}, {"rejected_out_of_order", rawrep.rejected_out_of_order},
                        {"rejected_repeated", rawrep.rejected_repeated}, {"rejected_empty", rawrep.rejected_empty},
                        {"nan_points", rawrep.nan_points}};
    } else {
      const std::string url = a.get("url", ess::msgs::lcmUrl());
      lcm::LCM lcm(url);
      if (!lcm.good()) throw ess::IoError("LCM " + url + ": cannot start");
      ess::nodes::Bus bus(lcm, name);
      ess::nodes::SlamNode node(bus, core, &state);  // under ess-launch a respawn resumes from the state file
      ess::nodes::Heartbeat hb(bus, name);
      ess::nodes::installStopSignals();
      ess::log::info(name, ": localizing, LCM ", url, ", outputs in ", run_dir);
      ess::nodes::runLoop(bus, hb, [&] { return core.estimate().utime; },
                          [&] { return ess::log::cat(core.counters().lidar_used, " scans used, ", node.published(), " poses"); });
      extra["input"] = {{"lcm_url", url}};
    }
    core.writeOutputs(run_dir, extra);
    ess::log::info("ess-slam: ", core.trajectory().size(), " poses, ", core.counters().markers_accepted, " markers used -> ", run_dir);
    return 0;
  } catch (const ess::UsageError& e) {
    std::cerr << "ess-slam: " << e.what() << "\n" << kUsage;
    return 2;
  } catch (const std::exception& e) {
    ess::log::error("ess-slam: ", e.what());
    return 1;
  }
}
