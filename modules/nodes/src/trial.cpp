#include "ess/nodes/trial.hpp"

#include "ess/bridge/convert.hpp"
#include "ess/common/error.hpp"
#include "ess/io/fs.hpp"
#include "ess/io/lcm_log.hpp"
#include "ess/msgs/channels.hpp"
#include "ess/nodes/husky.hpp"
#include "ess/nodes/renderer.hpp"
#include "ess/nodes/slam_node.hpp"
#include "ess/sensors/embree_lidar.hpp"

#include <ess_msgs/pose_cov_t.hpp>

#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include <algorithm>
#include <cmath>
#include <iomanip>
#include <sstream>

namespace ess::nodes {
namespace {
constexpr double kDeg = M_PI / 180.0;

std::string b64(const std::vector<std::uint8_t>& in) {
  static const char* t = "ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
  std::string out;
  std::size_t i = 0;
  for (; i + 2 < in.size(); i += 3) {
    const unsigned v = (in[i] << 16) | (in[i + 1] << 8) | in[i + 2];
    out += {t[v >> 18], t[(v >> 12) & 63], t[(v >> 6) & 63], t[v & 63]};
  }
  if (i + 1 == in.size()) {
    const unsigned v = in[i] << 16;
    out += {t[v >> 18], t[(v >> 12) & 63], '=', '='};
  } else if (i + 2 == in.size()) {
    const unsigned v = (in[i] << 16) | (in[i + 1] << 8);
    out += {t[v >> 18], t[(v >> 12) & 63], t[(v >> 6) & 63], '='};
  }
  return out;
}

const cv::Scalar kColours[] = {{40, 40, 220}, {200, 120, 0}, {0, 160, 0}, {160, 0, 160}, {0, 140, 255}, {120, 120, 0}};
}  // namespace

std::vector<DriveLeg> parseDrive(const std::string& text) {
  std::vector<DriveLeg> out;
  std::string s = text;
  std::replace(s.begin(), s.end(), ';', '\n');
  std::istringstream in(s);
  std::string leg;
  while (std::getline(in, leg)) {
    if (leg.find_first_not_of(" \t") == std::string::npos) continue;
    std::replace(leg.begin(), leg.end(), ',', ' ');
    std::istringstream l(leg);
    DriveLeg d;
    if (!(l >> d.v_mps >> d.w_radps >> d.seconds) || !(d.seconds > 0) || !std::isfinite(d.v_mps) || !std::isfinite(d.w_radps))
      throw std::invalid_argument("a drive leg is 'v_mps,w_radps,seconds' (seconds > 0): '" + leg + "'");
    out.push_back(d);
  }
  if (out.empty()) throw std::invalid_argument("the drive has no leg");
  return out;
}

long recordDrive(const world::Scene& scene, const NodesParams& P, const std::vector<DriveLeg>& legs, const std::string& log_path) {
  const auto mesh = sim::MeshScene::fromScene(scene);
  lcm::LCM lcm("memq://");
  Bus bus(lcm, "ess-trial");
  SimClock clock(bus, P.clock);
  auto hc = P.husky;
  hc.start_pose = P.startPose(scene.hall.start_xy);
  hc.cmd_timeout_us = 1'000'000'000;
  HuskySim husky(bus, hc, CollisionMap::fromScene(scene));
  sensors::EmbreeLidar lidar(mesh, sim::lidarSpec(P.sensors), P.sensors.lidar_noise, P.renderer_seed);
  auto rc = P.renderer;
  rc.camera_period_us = 0;  // the images are the layouts' (runTrial)
  rc.map_period_us = 0;
  RendererNode node(bus, rc, lidar);
  struct Sink {
    io::LcmLogWriter* w;
    const SimClock* clock;
  };
  io::LcmLogWriter writer(log_path);
  Sink sink{&writer, &clock};
  auto* sub = lcm.subscribeFunction("^(LIDAR_SCAN|ODOMETRY|GROUND_TRUTH_POSE)$", +[](const lcm::ReceiveBuffer* rb, const std::string& ch, Sink* s) {
    s->w->write(s->clock->nowUs(), ch, rb->data, rb->data_size);
  }, &sink);
  clock.publishTick();
  bus.drain();
  for (const auto& leg : legs) {
    bridge::VelocityCommand c;
    c.v_mps = leg.v_mps;
    c.w_radps = leg.w_radps;
    bus.publish(msgs::kCmdVel, bridge::toLcm(c));
    const auto n = static_cast<long>(std::llround(leg.seconds * 1e6 / static_cast<double>(P.clock.step_us)));
    for (long i = 0; i < n; ++i) {
      clock.publishTick();
      bus.drain();
      if (husky.base().state().collided) {
        lcm.unsubscribe(sub);
        const auto& st = husky.base().state();
        throw IoError(log_path + ": the drive collides with " + st.collision + " at (" + std::to_string(st.gt_pose.x()) + ", " +
                      std::to_string(st.gt_pose.y()) + "); change --drive (nothing written)");
      }
    }
  }
  lcm.unsubscribe(sub);
  writer.close();
  return static_cast<long>(node.scans());
}

Json runTrial(const std::string& log_path, const world::Scene& scene, const NodesParams& P, const std::vector<TrialLayout>& layouts,
              const CameraFactory& camera_factory, const TagDetectorFn& detector, const std::string& out_dir) {
  const auto events = io::readLcmLog(log_path);
  // The truth, for the camera simulation and the evaluation only.
  std::vector<localization::StampedPose> truth;
  for (const auto& e : events) {
    if (e.channel != msgs::kGroundTruthPose) continue;
    ess_msgs::pose_cov_t m;
    std::string err;
    if (!bridge::decode(e.data.data(), e.data.size(), m, err)) continue;
    localization::StampedPose p;
    p.t_s = static_cast<double>(m.utime) * 1e-6;
    p.pose = *bridge::poseFromArrays(m.position, m.orientation);
    truth.push_back(p);
  }
  if (truth.empty()) throw IoError(log_path + ": no GROUND_TRUTH_POSE: a trial needs a simulated drive");
  io::StagingDir stage(out_dir, true);
  Json summary;
  summary["drive"] = {{"log", log_path}, {"events", static_cast<long>(events.size())}, {"truth_poses", static_cast<long>(truth.size())}};
  const Eigen::Isometry3d start = truth.front().pose;
  struct Result {
    std::string name;
    localization::TrajectoryErrors err;
    std::vector<localization::Estimate> est;
    Json slam;
  };
  std::vector<Result> results;
  const std::int64_t cam_period = P.renderer.camera_period_us > 0 ? P.renderer.camera_period_us : 500000;
  for (const auto& layout : layouts) {
    SlamCore core(P.localization, layout.markers, start, P.slam, detector);
    auto cam = layout.markers.empty() || !camera_factory ? nullptr : camera_factory(layout.markers);
    lcm::LCM lcm("memq://");
    Bus bus(lcm, "ess-trial");
    SlamNode node(bus, core);
    std::int64_t next_cam = 0;
    std::size_t ti = 0;
    for (const auto& e : events) {
      if (e.channel == msgs::kGroundTruthPose) {
        // The simulator renders the layout's camera at the true pose (the localizer never sees it).
        ++ti;
        if (cam) {
          ess_msgs::pose_cov_t m;
          std::string err;
          if (bridge::decode(e.data.data(), e.data.size(), m, err) && m.utime >= next_cam) {
            next_cam = m.utime + cam_period;
            auto im = cam->render(*bridge::poseFromArrays(m.position, m.orientation) * P.localization.base_T_camera);
            im.utime = m.utime;
            bus.publish(msgs::kCameraImage, bridge::toLcm(im));
            bus.drain();
          }
        }
        continue;
      }
      lcm.publish(e.channel, e.data.data(), static_cast<unsigned>(e.data.size()));
      bus.drain();
    }
    Result r;
    r.name = layout.name;
    r.err = localization::compareTrajectories(core.trajectory(), truth, 0.011, 1.0);
    r.est = core.estimates();
    r.slam = core.summary();
    core.writeOutputs(stage.file("layouts/" + layout.name));
    results.push_back(std::move(r));
  }
  // Error over the path (Fig. 4.5 / 4.21): one line per layout.
  const int W = 900, H = 420, L = 60, B = 40;
  cv::Mat plot(H, W, CV_8UC3, cv::Scalar(255, 255, 255));
  double smax = 1e-3, emax = 1e-3;
  for (const auto& r : results)
    for (std::size_t i = 0; i < r.err.along_path_m.size(); ++i) {
      smax = std::max(smax, r.err.along_path_m[i]);
      emax = std::max(emax, r.err.error_xy_m[i]);
    }
  auto P2 = [&](double s, double e) { return cv::Point(L + static_cast<int>((W - L - 20) * s / smax), H - B - static_cast<int>((H - B - 30) * e / emax)); };
  cv::line(plot, P2(0, 0), P2(smax, 0), cv::Scalar(0, 0, 0));
  cv::line(plot, P2(0, 0), P2(0, emax), cv::Scalar(0, 0, 0));
  std::ostringstream ax;
  ax << "x-y error (max " << std::setprecision(3) << emax << " m) over the path (" << std::setprecision(3) << smax << " m)";
  cv::putText(plot, ax.str(), cv::Point(L, 20), cv::FONT_HERSHEY_SIMPLEX, 0.5, cv::Scalar(0, 0, 0), 1, cv::LINE_AA);
  for (std::size_t k = 0; k < results.size(); ++k) {
    const auto& r = results[k];
    const auto col = kColours[k % 6];
    for (std::size_t i = 1; i < r.err.along_path_m.size(); ++i)
      cv::line(plot, P2(r.err.along_path_m[i - 1], r.err.error_xy_m[i - 1]), P2(r.err.along_path_m[i], r.err.error_xy_m[i]), col, 2, cv::LINE_AA);
    cv::putText(plot, r.name, cv::Point(W - 200, 45 + 18 * static_cast<int>(k)), cv::FONT_HERSHEY_SIMPLEX, 0.5, col, 1, cv::LINE_AA);
  }
  std::vector<std::uint8_t> plot_png;
  cv::imencode(".png", plot, plot_png);
  io::writeFileAtomic(stage.file("error_over_path.png"), std::string(plot_png.begin(), plot_png.end()));
  // The map of the first layout (no markers): the path coloured by its error, degenerate scans,
  // and where markers would help: the start of every stretch where the error grows or the ICP is
  // degenerate, a marker on the nearest obstacle there.
  const auto& base = results.front();
  const double ppm = std::clamp(1200.0 / std::max(1.0, scene.hall.x_max_m - scene.hall.x_min_m), 10.0, 60.0);
  const int top = 40;
  const double x0 = scene.hall.x_min_m, y1 = scene.hall.y_max_m;
  const int MW = std::max(600, static_cast<int>((scene.hall.x_max_m - x0) * ppm) + 1);
  const int MH = static_cast<int>((y1 - scene.hall.y_min_m) * ppm) + 1 + top;
  cv::Mat map(MH, MW, CV_8UC3, cv::Scalar(255, 255, 255));
  auto px = [&](const Eigen::Vector2d& p) { return cv::Point(static_cast<int>((p.x() - x0) * ppm), top + static_cast<int>((y1 - p.y()) * ppm)); };
  cv::rectangle(map, px({scene.hall.x_min_m, scene.hall.y_min_m}), px({scene.hall.x_max_m, scene.hall.y_max_m}), cv::Scalar(0, 0, 0), 1);
  for (const auto& o : scene.objects) {
    std::vector<cv::Point> poly;
    for (const auto& v : o.footprint) poly.push_back(px(v));
    if (poly.size() >= 3) cv::fillConvexPoly(map, poly, cv::Scalar(190, 190, 190));
  }
  Json suggestions = Json::array();
  double last_suggest_s = -1e9;
  const double tol = std::max(0.02, 2.0 * base.err.ate_xy_rmse_m);  // the 2 cm, or twice the typical error
  for (std::size_t i = 0; i < base.est.size() && i < base.err.error_xy_m.size(); ++i) {
    const Eigen::Vector2d p = base.est[i].pose.translation().head<2>();
    const double e = base.err.error_xy_m[i];
    const int g = static_cast<int>(std::min(255.0, 255.0 * e / std::max(1e-3, base.err.ate_xy_max_m)));
    cv::circle(map, px(p), 2, cv::Scalar(255 - g, 0, g), -1);
    if (base.est[i].degenerate) cv::circle(map, px(p), 5, cv::Scalar(0, 140, 255), 1);
    const bool bad = base.est[i].degenerate || e > tol;
    if (bad && base.err.along_path_m[i] - last_suggest_s > 3.0) {
      last_suggest_s = base.err.along_path_m[i];
      // On the nearest wall of the hall, 1.2 m high, facing the path.
      const double dx0 = p.x() - scene.hall.x_min_m, dx1 = scene.hall.x_max_m - p.x(), dy0 = p.y() - scene.hall.y_min_m, dy1 = scene.hall.y_max_m - p.y();
      const double m = std::min({dx0, dx1, dy0, dy1});
      Eigen::Vector2d q = p;
      double yaw = 0;
      if (m == dx0) q.x() = scene.hall.x_min_m + 0.01, yaw = 0;
      else if (m == dx1) q.x() = scene.hall.x_max_m - 0.01, yaw = 180;
      else if (m == dy0) q.y() = scene.hall.y_min_m + 0.01, yaw = 90;
      else q.y() = scene.hall.y_max_m - 0.01, yaw = -90;
      suggestions.push_back({{"x_m", q.x()}, {"y_m", q.y()}, {"z_m", 1.2}, {"yaw_deg", yaw}, {"path_m", base.err.along_path_m[i]},
                             {"why", base.est[i].degenerate ? "ICP degenerate" : "error above " + std::to_string(tol) + " m"}});
      cv::drawMarker(map, px(q), cv::Scalar(0, 160, 0), cv::MARKER_SQUARE, 12, 2);
    }
  }
  std::ostringstream leg;
  leg << std::setprecision(3) << "layout '" << base.name << "': path blue (0) to red (" << base.err.ate_xy_max_m << " m x-y error)";
  cv::putText(map, leg.str(), cv::Point(5, 15), cv::FONT_HERSHEY_SIMPLEX, 0.45, cv::Scalar(0, 0, 0), 1, cv::LINE_AA);
  cv::putText(map, "orange rings: degenerate ICP; green squares: suggested markers (1.2 m high)", cv::Point(5, 32), cv::FONT_HERSHEY_SIMPLEX,
              0.45, cv::Scalar(0, 0, 0), 1, cv::LINE_AA);
  std::vector<std::uint8_t> map_png;
  cv::imencode(".png", map, map_png);
  io::writeFileAtomic(stage.file("error_map.png"), std::string(map_png.begin(), map_png.end()));
  // Report.
  std::ostringstream md, html;
  md << std::setprecision(4);
  md << "# Marker-assisted localization trial\n\nDrive: `" << log_path << "` (" << truth.size() << " true poses). The ground truth is read only here, by the evaluation.\n\n"
     << "| layout | markers | poses | ATE x-y rmse (m) | ATE x-y max (m) | ATE yaw rmse (deg) | RPE x-y /1 m (m) | RPE yaw /1 m (deg) | degenerate scans | markers used |\n|---|---|---|---|---|---|---|---|---|---|\n";
  Json lj = Json::object();
  for (std::size_t k = 0; k < results.size(); ++k) {
    const auto& r = results[k];
    md << "| " << r.name << " | " << layouts[k].markers.size() << " | " << r.err.matched << " | " << r.err.ate_xy_rmse_m << " | " << r.err.ate_xy_max_m
       << " | " << r.err.ate_yaw_rmse_deg << " | " << r.err.rpe_xy_rmse_m << " | " << r.err.rpe_yaw_rmse_deg << " | " << r.slam["degenerate_scans"] << " | "
       << r.slam["markers_used"] << " |\n";
    lj[r.name] = {{"markers", static_cast<long>(layouts[k].markers.size())}, {"matched", r.err.matched}, {"ate_xy_rmse_m", r.err.ate_xy_rmse_m},
                  {"ate_xy_max_m", r.err.ate_xy_max_m}, {"ate_z_rmse_m", r.err.ate_z_rmse_m}, {"ate_yaw_rmse_deg", r.err.ate_yaw_rmse_deg},
                  {"ate_yaw_max_deg", r.err.ate_yaw_max_deg}, {"rpe_xy_rmse_m", r.err.rpe_xy_rmse_m}, {"rpe_yaw_rmse_deg", r.err.rpe_yaw_rmse_deg},
                  {"slam", r.slam}};
  }
  md << "\nThe estimate is SE(2) (z, roll, pitch fixed at the floor); x and y errors are reported together as the x-y distance.\n\n"
     << "![error over the path](error_over_path.png)\n\n![where the error grows](error_map.png)\n\n## Suggested markers (Sec. 3.6.2)\n\n";
  if (suggestions.empty()) md << "None: the error stays within " << tol << " m and no scan is degenerate.\n";
  for (const auto& s : suggestions)
    md << "- x " << s["x_m"].get<double>() << ", y " << s["y_m"].get<double>() << ", z 1.2, yaw_deg " << s["yaw_deg"].get<double>() << " (at "
       << s["path_m"].get<double>() << " m of path: " << s["why"].get<std::string>() << ")\n";
  io::writeFileAtomic(stage.file("report.md"), md.str());
  std::string body = md.str();
  html << "<!DOCTYPE html><html><head><meta charset=\"utf-8\"><title>ess-trial</title></head><body><pre>\n";
  for (char c : body) html << (c == '<' ? "&lt;" : c == '>' ? "&gt;" : c == '&' ? "&amp;" : std::string(1, c));
  html << "</pre>\n<img alt=\"error over the path\" src=\"data:image/png;base64," << b64(plot_png) << "\">\n<img alt=\"error map\" src=\"data:image/png;base64,"
       << b64(map_png) << "\">\n</body></html>\n";
  io::writeFileAtomic(stage.file("report.html"), html.str());
  summary["layouts"] = lj;
  summary["suggested_markers"] = suggestions;
  io::writeFileAtomic(stage.file("summary.json"), summary.dump(2) + "\n");
  stage.commit();
  return summary;
}

}  // namespace ess::nodes
