#include "ess/naex_job/naex_job.hpp"

#include "ess/bridge/convert.hpp"
#include "ess/check_job/check_job.hpp"
#include "ess/check_job/check_report.hpp"
#include "ess/common/error.hpp"
#include "ess/io/cloud_io.hpp"
#include "ess/io/fs.hpp"
#include "ess/msgs/channels.hpp"
#include "ess/nodes/app.hpp"
#include "ess/nodes/husky.hpp"
#include "ess/nodes/nav.hpp"
#include "ess/nodes/naex_node.hpp"
#include "ess/nodes/renderer.hpp"
#include "ess/nodes/slam_node.hpp"
#include "ess/sensors/embree_lidar.hpp"
#include "ess/sim/mesh_scene.hpp"

#include <ess_msgs/pose_cov_t.hpp>

#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include <chrono>
#include <cmath>
#include <filesystem>
#include <iomanip>
#include <sstream>

namespace fs = std::filesystem;

namespace ess::naexjob {
namespace {

using Clock = std::chrono::steady_clock;

std::string tum(const std::vector<localization::StampedPose>& t) { return nodes::formatTum(t); }

// The path over the plan: the prior's footprints, the explorer's grid, the goals, the path.
void drawPath(const std::string& path, const world::Scene& prior, const navigation::Grid& grid,
              const std::vector<localization::StampedPose>& est, const naex::Explorer& ex, const Eigen::Vector2d& start,
              const std::string& title) {
  const auto& h = prior.hall;
  const double ppm = std::clamp(1400.0 / std::max(1.0, h.x_max_m - h.x_min_m), 10.0, 60.0);
  const int top = 44;
  const int W = std::max(700, static_cast<int>((h.x_max_m - h.x_min_m) * ppm) + 1);
  const int H = static_cast<int>((h.y_max_m - h.y_min_m) * ppm) + 1 + top;
  cv::Mat im(H, W, CV_8UC3, cv::Scalar(255, 255, 255));
  auto px = [&](const Eigen::Vector2d& p) { return cv::Point(static_cast<int>((p.x() - h.x_min_m) * ppm), top + static_cast<int>((h.y_max_m - p.y()) * ppm)); };
  // The explorer's grid: unknown light blue, obstacles dark grey (free stays white).
  for (int j = 0; j < grid.ny(); ++j)
    for (int i = 0; i < grid.nx(); ++i) {
      const auto c = grid.at(i, j);
      if (c == navigation::Cell::Free) continue;
      const Eigen::Vector2d p = grid.centre(i, j), d(grid.resolution() / 2, grid.resolution() / 2);
      cv::rectangle(im, px(p - d), px(p + d), c == navigation::Cell::Obstacle ? cv::Scalar(90, 90, 90) : cv::Scalar(245, 225, 200), cv::FILLED);
    }
  // The plan (prior footprints), outlined.
  for (const auto& o : prior.objects) {
    std::vector<cv::Point> poly;
    for (const auto& v : o.footprint) poly.push_back(px(v));
    if (poly.size() >= 3) cv::polylines(im, poly, true, cv::Scalar(0, 150, 0), 1, cv::LINE_AA);
  }
  cv::rectangle(im, px({h.x_min_m, h.y_min_m}), px({h.x_max_m, h.y_max_m}), cv::Scalar(0, 0, 0), 1);
  for (std::size_t k = 1; k < est.size(); ++k)
    cv::line(im, px(est[k - 1].pose.translation().head<2>()), px(est[k].pose.translation().head<2>()), cv::Scalar(200, 60, 0), 2, cv::LINE_AA);
  for (const auto& [g, ph] : ex.goalsSent())
    cv::circle(im, px(g), 4, ph == naex::Phase::BackingUp ? cv::Scalar(0, 140, 255) : ph == naex::Phase::Returning ? cv::Scalar(0, 160, 0) : cv::Scalar(0, 0, 220), 2, cv::LINE_AA);
  cv::drawMarker(im, px(start), cv::Scalar(0, 160, 0), cv::MARKER_STAR, 16, 2);
  cv::putText(im, title, cv::Point(5, 17), cv::FONT_HERSHEY_SIMPLEX, 0.5, cv::Scalar(0, 0, 0), 1, cv::LINE_AA);
  cv::putText(im, "blue: path (localization); red: frontier goals; orange: backups; green star: start; green outlines: the plan; "
                  "grey: obstacles, light blue: unknown",
              cv::Point(5, 36), cv::FONT_HERSHEY_SIMPLEX, 0.4, cv::Scalar(0, 0, 0), 1, cv::LINE_AA);
  std::vector<std::uint8_t> png;
  cv::imencode(".png", im, png);
  io::writeFileAtomic(path, std::string(png.begin(), png.end()));
}

}  // namespace

NaexRun simulateNaex(const world::Scene& prior, const world::Scene& truth, const nodes::NodesParams& P, double max_sim_s,
                     const std::string& out_dir, const std::function<void(const std::string&)>& log) {
  auto say = [&](const std::string& s) {
    if (log) log(s);
  };
  const auto t0 = Clock::now();
  const auto mesh = sim::MeshScene::fromScene(truth);
  lcm::LCM lcm("memq://");
  // One bus per process (their subscriptions are theirs), all over one in-process LCM.
  nodes::Bus sim_bus(lcm, "husky"), render_bus(lcm, "renderer"), slam_bus(lcm, "slam"), nav_bus(lcm, "nav"), naex_bus(lcm, "naex"),
      eval_bus(lcm, "evaluation");
  nodes::SimClock clock(sim_bus, P.clock);
  auto hc = P.husky;
  hc.start_pose = P.startPose(prior.hall.start_xy);
  const Eigen::Vector2d start = hc.start_pose.head<2>();
  nodes::HuskySim husky(sim_bus, hc, nodes::CollisionMap::fromScene(truth));
  sensors::EmbreeLidar lidar(mesh, sim::lidarSpec(P.sensors), P.sensors.lidar_noise, P.renderer_seed);
  auto rc = P.renderer;
  rc.camera_period_us = 0;
  rc.map_period_us = 0;
  nodes::RendererNode renderer(render_bus, rc, lidar);
  // The localization starts from the known start pose (where the operator put the robot).
  nodes::SlamCore core(P.localizer(), {}, bridge::fromPlanar(start.x(), start.y(), hc.start_pose.z()), P.slam);
  nodes::SlamNode slam(slam_bus, core);
  auto nc = P.nav;
  nc.map_x_min_m = prior.hall.x_min_m - 0.5;
  nc.map_x_max_m = prior.hall.x_max_m + 0.5;
  nc.map_y_min_m = prior.hall.y_min_m - 0.5;
  nc.map_y_max_m = prior.hall.y_max_m + 0.5;
  nodes::NavNode nav(nav_bus, nc);
  auto xc = P.naex;
  xc.map_x_min_m = nc.map_x_min_m;
  xc.map_x_max_m = nc.map_x_max_m;
  xc.map_y_min_m = nc.map_y_min_m;
  xc.map_y_max_m = nc.map_y_max_m;
  nodes::NaexNode naex(naex_bus, xc, start);
  NaexRun run;
  // The evaluation's view of the truth (never the explorer's).
  eval_bus.subscribe<ess_msgs::pose_cov_t>(msgs::kGroundTruthPose, [&](const ess_msgs::pose_cov_t& m) {
    const auto p = bridge::fromLcm(m);
    if (p) run.truth.push_back({static_cast<double>(p->utime) * 1e-6, p->pose});
  });
  std::ostringstream hello;
  hello << "naex: exploring from (" << start.x() << ", " << start.y() << ")";
  say(hello.str());
  const std::int64_t end_us = static_cast<std::int64_t>(max_sim_s * 1e6);
  double next_log_s = 60;
  while (!naex.done() && clock.nowUs() < end_us) {
    clock.publishTick();
    sim_bus.drain();
    const double t = static_cast<double>(clock.nowUs()) * 1e-6;
    if (t >= next_log_s) {
      next_log_s += 60;
      std::ostringstream o;
      o.precision(4);
      o << "naex: " << t << " s simulated, " << naex.explorer().stats().path_m << " m, " << naex.map().size() << " map points, "
        << naex::toString(naex.explorer().phase()) << ", wall " << std::chrono::duration<double>(Clock::now() - t0).count() << " s";
      say(o.str());
    }
  }
  const double sim_s = static_cast<double>(clock.nowUs()) * 1e-6;
  const double wall_s = std::chrono::duration<double>(Clock::now() - t0).count();
  const auto& st = naex.explorer().stats();
  run.stats = st;
  run.done = naex.done();
  run.collisions = husky.collisions();
  run.explorer_channels = naex_bus.subscribedChannels();
  run.nav_channels = nav_bus.subscribedChannels();
  run.slam_channels = slam_bus.subscribedChannels();
  for (const auto& s : naex.trajectory()) run.estimate.push_back({s.t_s, s.pose});
  run.map = naex.map().points();
  const auto err = localization::compareTrajectories(run.estimate, run.truth, 0.011, 1.0);

  Json& s = run.summary;
  s = Json::object();
  s["naex.path_m"] = st.path_m;
  s["naex.sim_s"] = sim_s;
  s["naex.explore_wall_s"] = wall_s;
  s["naex.map_points"] = static_cast<unsigned long>(run.map.size());
  s["naex.map_voxel_m"] = xc.map_voxel_m;
  s["naex.points_mapped"] = static_cast<unsigned long>(naex.map().pointsAdded());
  s["naex.scans_placed"] = static_cast<unsigned long>(naex.scansPlaced());
  s["naex.scans_dropped"] = static_cast<unsigned long>(naex.scansDropped());
  s["naex.goals"] = st.goals;
  s["naex.reached"] = st.reached;
  s["naex.failed"] = st.failed;
  s["naex.timeouts"] = st.timeouts;
  s["naex.stuck"] = st.stuck;
  s["naex.backups"] = st.backups;
  s["naex.switches"] = st.switches;
  s["naex.end_reason"] = st.end_reason.empty() ? std::string(run.done ? "done" : "safety stop (max_sim_s)") : st.end_reason;
  s["naex.returned"] = st.returned;
  s["naex.phase_final"] = naex::toString(naex.explorer().phase());
  s["naex.collisions"] = static_cast<unsigned long>(run.collisions);
  s["naex.max_path_m"] = xc.explorer.max_path_m;
  s["naex.max_time_s"] = xc.explorer.max_time_s;
  s["naex.localization_ate_xy_m"] = err.ate_xy_rmse_m;
  s["naex.localization_ate_xy_max_m"] = err.ate_xy_max_m;
  s["naex.localization_ate_yaw_deg"] = err.ate_yaw_rmse_deg;
  s["naex.grid_unknown_cells"] = static_cast<unsigned long>(naex.grid().count(navigation::Cell::Unknown));
  s["naex.grid_free_cells"] = static_cast<unsigned long>(naex.grid().count(navigation::Cell::Free));
  std::ostringstream title;
  title.precision(4);
  title << "Naex-like exploration: " << st.path_m << " m in " << sim_s << " s, " << run.map.size() << " map points ("
        << xc.map_voxel_m * 100 << " cm), " << st.goals << " goals, ended: " << s["naex.end_reason"].get<std::string>()
        << (st.returned ? ", back at the start" : "");
  say(title.str());
  if (!out_dir.empty()) {
    fs::create_directories(out_dir);
    world::LabeledCloud cloud;
    cloud.points = run.map;
    cloud.labels.assign(cloud.points.size(), -1);
    io::writePcd(out_dir + "/map.pcd", cloud);
    io::writeFileAtomic(out_dir + "/trajectory.tum", tum(run.estimate));
    io::writeFileAtomic(out_dir + "/trajectory_truth.tum", tum(run.truth));
    drawPath(out_dir + "/path.png", prior, naex.grid(), run.estimate, naex.explorer(), start, title.str());
    io::writeFileAtomic(out_dir + "/summary.json", s.dump(2) + "\n");
  }
  return run;
}

Json runNaexJob(const NaexJobOptions& opt, const nodes::NodesParams& P, const checkjob::CheckParams& cp,
                const std::function<void(const std::string&)>& log) {
  auto say = [&](const std::string& s) {
    if (log) log(s);
  };
  if (fs::exists(opt.out_dir)) {
    if (!opt.overwrite) throw IoError(opt.out_dir + ": exists (overwrite to replace it)");
    fs::remove_all(opt.out_dir);
  }
  const auto t0 = Clock::now();
  const world::Scene prior = nodes::loadScene(opt.prior_dir);
  const world::Scene truth = nodes::loadScene(opt.truth_dir);  // the simulator's world
  NaexRun run = simulateNaex(prior, truth, P, opt.max_sim_s, opt.out_dir, log);
  Json s = run.summary;
  s["naex.world"] = opt.truth_dir;
  s["naex.prior"] = opt.prior_dir;
  if (opt.run_check) {
    const auto tc = Clock::now();
    checkjob::CheckJobOptions co;
    co.cloud = opt.out_dir + "/map.pcd";
    co.prior_dir = opt.prior_dir;
    co.truth = opt.truth_dir;
    co.out_dir = opt.out_dir + "/check";
    co.overwrite = true;
    const auto r = checkjob::runCheckJob(co, cp, say, false);
    const Json cs = checkjob::summaryJson(r);  // (iterating a temporary's items() dangles)
    for (const auto& [k, v] : cs.items()) s[k] = v;
    s["naex.check_wall_s"] = std::chrono::duration<double>(Clock::now() - tc).count();
  }
  s["naex.wall_s"] = std::chrono::duration<double>(Clock::now() - t0).count();
  io::writeFileAtomic(opt.out_dir + "/summary.json", s.dump(2) + "\n");
  return s;
}

}  // namespace ess::naexjob
