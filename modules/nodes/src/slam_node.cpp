#include "ess/nodes/slam_node.hpp"

#include "ess/nodes/rawlog_export.hpp"
#include "ess/nodes/app.hpp"

#include "ess/bridge/convert.hpp"
#include "ess/common/error.hpp"
#include "ess/common/log.hpp"
#include "ess/io/cloud_io.hpp"
#include "ess/io/fs.hpp"
#include "ess/msgs/channels.hpp"

#include <ess_msgs/image_t.hpp>
#include <ess_msgs/lidar_scan_t.hpp>
#include <ess_msgs/pose_cov_t.hpp>
#include <ess_msgs/wheel_odom_t.hpp>

#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include <algorithm>
#include <cstring>
#include <cmath>
#include <filesystem>
#include <iomanip>
#include <sstream>
#include <unordered_map>

#include <unistd.h>

namespace ess::nodes {

namespace {
constexpr double kDeg = M_PI / 180.0;
}

void declare(params::Schema& s, SlamConfig& c) {
  using namespace params;
  s.section("slam", "The localization process (ess-slam): its outputs and inputs; the localizer itself is [localization].");
  s.number("occupancy_resolution_m", c.occupancy_resolution_m, "m", {0.005, 5, false, false}, "cell of the occupancy picture map.png");
  s.number("occupancy_min_z_m", c.occupancy_min_z_m, "m", any(), "map points from this height (world z) are obstacles in map.png");
  s.number("occupancy_max_z_m", c.occupancy_max_z_m, "m", any(), "up to this height");
  s.integer("occupancy_min_points", c.occupancy_min_points, "count", 1, 1000, "map points in a cell to draw it occupied");
  s.boolean("use_camera", c.use_camera, "detect AprilTag markers on CAMERA_IMAGE and fuse them");
  s.number("flush_every_s", c.flush_every_s, "s", nonNegative(),
           "sensor time (the scans' stamps) between atomic rewrites of trajectory.tum while running, so a crash loses "
           "little (0: written only at the end)");
  s.number("state_period_s", c.state_period_s, "s", nonNegative(),
           "sensor time between atomic rewrites of RUN_DIR/<name>.state under ess-launch (the last pose and its "
           "odometry, from which a respawned ess-slam resumes; 0: after every pose)");
  s.number("map_state_period_s", c.map_state_period_s, "s", nonNegative(),
           "sensor time between atomic rewrites of RUN_DIR/<name>.state.map, the planar ICP map a respawned ess-slam "
           "aligns to (written only when it grew; 0: after every pose)");
  s.number("start_x_m", c.start_x_m, "m", any(), "initial pose x of the base in the hall (--start overrides)");
  s.number("start_y_m", c.start_y_m, "m", any(), "initial pose y");
  s.scaled("start_yaw_deg", c.start_yaw_rad, kDeg, "deg", any(), "initial heading");
  s.check([&c] {
    if (!(c.occupancy_max_z_m > c.occupancy_min_z_m)) throw std::invalid_argument("occupancy_max_z_m must exceed occupancy_min_z_m");
  });
}

SlamCore::SlamCore(localization::LocalizerConfig cfg, std::vector<localization::MapMarker> markers, const Eigen::Isometry3d& initial,
                   SlamConfig sc, TagDetectorFn detector, std::string flush_dir)
    : cfg_(std::move(cfg)), sc_(sc), loc_(cfg_, markers, initial), detector_(std::move(detector)), flush_dir_(std::move(flush_dir)) {
  for (const auto& m : markers) sizes_[m.id] = m.size_m;
  localization::StampedPose p0;
  p0.t_s = 0;
  p0.pose = initial;
}

std::optional<localization::Estimate> SlamCore::addLidar(sensors::RangeImage scan) {
  // The simulator's truth travels in the message; the localizer must never see it.
  scan.sensor_pose_world = Eigen::Isometry3d::Identity();
  if (last_scan_ && scan.utime <= *last_scan_) {
    ++counters_.scans_rejected_before;  // the localizer counts it too, by kind
  }
  const bool used = loc_.addLidar(scan);
  if (!used) return std::nullopt;
  last_scan_ = scan.utime;
  auto e = loc_.estimate();
  localization::StampedPose p;
  p.t_s = static_cast<double>(e.utime) * 1e-6;
  p.pose = e.pose;
  trajectory_.push_back(p);
  estimates_.push_back(e);
  if (!flush_dir_.empty() && sc_.flush_every_s > 0) {
    if (!last_flush_) last_flush_ = scan.utime;
    if (static_cast<double>(scan.utime - *last_flush_) * 1e-6 >= sc_.flush_every_s) {
      std::filesystem::create_directories(flush_dir_);
      io::writeFileAtomic(flush_dir_ + "/trajectory.tum", formatTum(trajectory_));
      last_flush_ = scan.utime;
      ++flushes_;
    }
  }
  return e;
}

void SlamCore::addOdometry(const localization::OdometrySample& odo) {
  if (!std::isfinite(odo.x_m) || !std::isfinite(odo.y_m) || !std::isfinite(odo.yaw_rad) || !std::isfinite(odo.v_mps) ||
      !std::isfinite(odo.w_radps) || (last_odo_ && odo.utime <= *last_odo_)) {
    ++counters_.odometry_rejected;
    return;
  }
  last_odo_ = odo.utime;
  last_odometry_ = odo;
  loc_.addOdometry(odo);
}

namespace {
constexpr const char* kSlamStateHeader = "ess-slam-state 1";
}  // namespace

namespace {
constexpr const char* kSlamMapHeader = "ess-slam-map 1";
// <path>.map: a header line "ess-slam-map 1 PARENT LAUNCH COUNT" (LAUNCH "-" without an id), then
// COUNT float32 (x, y) pairs.
std::string formatMap(const std::vector<Eigen::Vector2f>& pts) {
  const std::string launch = launchId();
  std::string out = std::string(kSlamMapHeader) + " " + std::to_string(::getppid()) + " " + (launch.empty() ? "-" : launch) + " " +
                    std::to_string(pts.size()) + "\n";
  const std::size_t head = out.size();
  out.resize(head + pts.size() * 8);
  for (std::size_t i = 0; i < pts.size(); ++i) {
    const float v[2] = {pts[i].x(), pts[i].y()};
    std::memcpy(&out[head + 8 * i], v, 8);
  }
  return out;
}
std::vector<Eigen::Vector2f> parseMap(const std::string& bytes, std::string& why) {
  const auto nl = bytes.find('\n');
  std::istringstream h(bytes.substr(0, nl == std::string::npos ? 0 : nl));
  std::string a, b, launch;
  long parent = 0;
  std::size_t n = 0;
  if (!(h >> a >> b >> parent >> launch >> n) || a + " " + b != kSlamMapHeader) {
    why = "not an ess-slam map file";
    return {};
  }
  if (!sameLaunch(launch == "-" ? "" : launch, parent)) {
    why = "written under another parent process (another run)";
    return {};
  }
  if (bytes.size() - nl - 1 != n * 8) {
    why = "cut short (" + std::to_string(bytes.size() - nl - 1) + " bytes for " + std::to_string(n) + " points)";
    return {};
  }
  std::vector<Eigen::Vector2f> pts(n);
  for (std::size_t i = 0; i < n; ++i) {
    float v[2];
    std::memcpy(v, &bytes[nl + 1 + 8 * i], 8);
    pts[i] = Eigen::Vector2f(v[0], v[1]);
    if (!pts[i].allFinite()) {
      why = "a point is not finite";
      return {};
    }
  }
  return pts;
}
}  // namespace

SlamStateFile::SlamStateFile(std::string path, std::string process, double period_s, double map_period_s)
    : path_(std::move(path)), process_(std::move(process)), period_s_(period_s), map_period_s_(map_period_s) {
  if (path_.empty() || !std::filesystem::exists(path_)) return;
  std::string why;
  localization::OdometrySample o;
  try {
    std::istringstream in(io::readFile(path_));
    std::string line, key;
    long parent = 0;
    std::string launch;
    int seen = 0;
    if (!std::getline(in, line) || line != kSlamStateHeader) why = "not an ess-slam state file";
    while (why.empty() && in >> key) {
      if (key == "parent") in >> parent;
      else if (key == "launch") {
        in >> launch;
        if (launch == "-") launch.clear();
        --seen;  // counted below: seen counts parent, pose, odometry
      }
      else if (key == "pose") in >> x_ >> y_ >> yaw_;
      else if (key == "odometry") in >> o.utime >> o.x_m >> o.y_m >> o.yaw_rad >> o.v_mps >> o.w_radps;
      else why = "unknown key " + key;
      if (why.empty() && !in) why = "bad value of " + key;
      ++seen;
    }
    const double v[] = {x_, y_, yaw_, o.x_m, o.y_m, o.yaw_rad, o.v_mps, o.w_radps};
    if (why.empty() && seen != 3) why = "incomplete";
    if (why.empty() && !std::all_of(std::begin(v), std::end(v), [](double d) { return std::isfinite(d); })) why = "a value is not finite";
    if (why.empty() && !sameLaunch(launch, parent)) why = "written under another launch (another run)";
  } catch (const std::exception& e) {
    why = e.what();
  }
  if (!why.empty()) {
    ess::log::warn(process_, ": not resuming from ", path_, ": ", why, "; starting at the start pose");
    return;
  }
  resumed_ = true;
  odometry_ = o;
  ess::log::info(process_, ": resumed from ", path_, " at (", x_, ", ", y_, ", ", yaw_ * 180 / M_PI, " deg)");
  const std::string map_path = path_ + ".map";
  if (std::filesystem::exists(map_path)) {
    std::string why;
    try {
      map_ = parseMap(io::readFile(map_path), why);
    } catch (const std::exception& e) {
      why = e.what();
    }
    if (why.empty())
      ess::log::info(process_, ": the map so far from ", map_path, ": ", map_.size(), " points");
    else
      ess::log::warn(process_, ": not using the map of ", map_path, ": ", why, "; a new map starts at the resumed pose");
    map_written_size_ = map_.size();
  }
}

Eigen::Isometry3d SlamStateFile::startPose(const Eigen::Isometry3d& otherwise) const {
  return resumed_ ? bridge::fromPlanar(x_, y_, yaw_) : otherwise;
}

void SlamStateFile::prime(SlamCore& core) const {
  if (resumed_ && odometry_) core.addOdometry(*odometry_);
  if (resumed_ && !map_.empty()) core.seedPlanarMap(map_);
}

void SlamStateFile::update(const localization::Estimate& e, const std::optional<localization::OdometrySample>& odometry,
                           const SlamCore* core) {
  if (path_.empty() || !odometry) return;
  // The map first: a state never points at a map older than the one it was written with.
  if (core && (!last_map_write_ || static_cast<double>(e.utime - *last_map_write_) * 1e-6 >= map_period_s_)) {
    auto pts = core->planarMap();
    if (pts.size() != map_written_size_) {
      try {
        io::writeFileAtomic(path_ + ".map", formatMap(pts));
        map_written_size_ = pts.size();
        ++map_writes_;
      } catch (const std::exception& ex) {
        ess::log::warn(process_, ": the map state file was not written: ", ex.what());
      }
    }
    last_map_write_ = e.utime;
  }
  if (last_write_ && static_cast<double>(e.utime - *last_write_) * 1e-6 < period_s_) return;
  std::ostringstream o;
  const std::string launch = launchId();
  o << std::setprecision(17) << kSlamStateHeader << "\nparent " << ::getppid() << "\nlaunch " << (launch.empty() ? "-" : launch) << "\npose " << e.x_m << " " << e.y_m << " "
    << e.yaw_rad << "\nodometry " << odometry->utime << " " << odometry->x_m << " " << odometry->y_m << " " << odometry->yaw_rad << " "
    << odometry->v_mps << " " << odometry->w_radps << "\n";
  try {
    io::writeFileAtomic(path_, o.str());
    last_write_ = e.utime;
    ++writes_;
  } catch (const std::exception& ex) {
    ess::log::warn(process_, ": the state file was not written: ", ex.what());
  }
}

void SlamCore::addImage(const sensors::CameraImage& im) {
  ++counters_.images;
  if (!sc_.use_camera || !detector_) return;
  if (im.width <= 0 || im.height <= 0 || !(im.fx > 0) || !(im.fy > 0) || !std::isfinite(im.cx) || !std::isfinite(im.cy) ||
      im.pixels.size() != static_cast<std::size_t>(im.width) * im.height * im.channels || (last_image_ && im.utime <= *last_image_)) {
    ++counters_.images_rejected;
    return;
  }
  last_image_ = im.utime;
  std::vector<std::uint8_t> gray;
  if (im.channels == 1) gray = im.pixels;
  else {
    gray.resize(static_cast<std::size_t>(im.width) * im.height);
    for (std::size_t i = 0; i < gray.size(); ++i) {
      const auto* p = &im.pixels[3 * i];
      gray[i] = static_cast<std::uint8_t>((299 * p[0] + 587 * p[1] + 114 * p[2] + 500) / 1000);
    }
  }
  const auto raw = detector_(gray, im.width, im.height, im.fx, im.fy, im.cx, im.cy);
  std::vector<localization::MarkerObservation> obs;
  for (const auto& t : raw) {
    ++counters_.detections;
    localization::MarkerObservation o;
    o.id = t.id;
    o.hamming = t.hamming;
    o.decision_margin = t.decision_margin;
    o.tag_in_camera = t.tag_in_camera_unit;
    const auto it = sizes_.find(t.id);
    // The pose of a tag of edge s is that of the unit tag with its translation times s (an
    // unknown id keeps the unit size: the localizer rejects it by id).
    if (it != sizes_.end()) o.tag_in_camera.translation() *= it->second;
    // Reprojection of the tag centre (the detector's quad centre vs the pose's centre).
    const Eigen::Vector3d c = o.tag_in_camera.translation();
    o.reprojection_error_px = c.z() > 1e-6 ? (Eigen::Vector2d(im.fx * c.x() / c.z() + im.cx, im.fy * c.y() / c.z() + im.cy) - t.center_px).norm() : 1e9;
    obs.push_back(o);
  }
  loc_.addMarkers(im.utime, obs);
}

Json SlamCore::summary() const {
  const auto& c = loc_.counters();
  Json j;
  j["lidar_scans"] = c.lidar_scans;
  j["lidar_used"] = c.lidar_used;
  j["poses"] = static_cast<long>(trajectory_.size());
  j["published"] = counters_.published;
  j["trajectory_flushes"] = flushes_;
  j["rejections"] = {{"lidar_nan", c.rejected_nan},
                     {"lidar_out_of_order", c.rejected_out_of_order},
                     {"lidar_repeated", c.rejected_repeated},
                     {"lidar_empty", c.rejected_empty},
                     {"lidar_malformed", c.rejected_malformed},
                     {"odometry_jump", c.rejected_odometry_jump},
                     {"odometry_bad_or_out_of_order", counters_.odometry_rejected},
                     {"images", counters_.images_rejected},
                     {"markers_unknown_id", c.markers_unknown_id},
                     {"markers_reprojection", c.markers_reprojection},
                     {"markers_distance", c.markers_distance},
                     {"markers_jump", c.markers_jump},
                     {"markers_pose_error", c.markers_pose_error}};
  j["icp_failed"] = c.icp_failed;
  j["degenerate_scans"] = c.degenerate_scans;
  j["keyframes"] = c.keyframes;
  j["loops"] = {{"attempts", c.loop_attempts}, {"accepted", c.loops_accepted}, {"optimisations", c.loop_optimisations}};
  j["floor_points_removed"] = c.floor_points_removed;
  j["band_points_not_vertical"] = c.band_points_not_vertical;
  j["nan_ranges"] = c.nan_ranges;
  j["odometry_used"] = c.odometry_used;
  j["images"] = counters_.images;
  j["tag_detections"] = counters_.detections;
  j["markers_used"] = c.markers_accepted;
  j["marker_map_size"] = static_cast<long>(sizes_.size());
  if (!trajectory_.empty()) {
    const auto& e = estimates_.back();
    j["final_pose"] = {{"x_m", e.x_m}, {"y_m", e.y_m}, {"yaw_deg", e.yaw_rad / kDeg}};
    j["final_sigma_xy_m"] = std::sqrt(std::max(0.0, e.covariance(0, 0) + e.covariance(1, 1)));
  }
  return j;
}

std::string formatTum(const std::vector<localization::StampedPose>& traj) {
  std::ostringstream o;
  o << "# t x y z qx qy qz qw (TUM; base_link in the hall frame; written by ess-slam)\n" << std::fixed;
  for (const auto& p : traj) {
    const Eigen::Quaterniond q(p.pose.linear());
    const auto& t = p.pose.translation();
    o << std::setprecision(6) << p.t_s << ' ' << std::setprecision(5) << t.x() << ' ' << t.y() << ' ' << t.z() << ' '
      << std::setprecision(7) << q.x() << ' ' << q.y() << ' ' << q.z() << ' ' << q.w() << '\n';
  }
  return o.str();
}

std::vector<localization::StampedPose> parseTum(const std::string& text, const std::string& file) {
  std::vector<localization::StampedPose> out;
  std::istringstream in(text);
  std::string line;
  int n = 0;
  while (std::getline(in, line)) {
    ++n;
    const auto k = line.find_first_not_of(" \t\r");
    if (k == std::string::npos || line[k] == '#') continue;
    std::istringstream l(line);
    double v[8];
    for (double& x : v)
      if (!(l >> x) || !std::isfinite(x)) throw ParseError(file, n, "expected 8 finite numbers: t x y z qx qy qz qw");
    Eigen::Quaterniond q(v[7], v[4], v[5], v[6]);
    if (std::abs(q.norm() - 1.0) > 1e-3) throw ParseError(file, n, "the quaternion is not a unit one");
    localization::StampedPose p;
    p.t_s = v[0];
    p.pose.linear() = q.normalized().toRotationMatrix();
    p.pose.translation() = Eigen::Vector3d(v[1], v[2], v[3]);
    out.push_back(p);
  }
  return out;
}

void SlamCore::writeOutputs(const std::string& dir, const Json& extra) const {
  namespace fs = std::filesystem;
  fs::create_directories(dir);
  io::writeFileAtomic(dir + "/trajectory.tum", formatTum(trajectory_));
  world::LabeledCloud cloud;
  cloud.points = loc_.mapPoints();
  cloud.labels.assign(cloud.points.size(), 0);
  io::writeCloudPly(dir + "/map.ply", cloud);
  // The occupancy picture: cells with enough map points in the obstacle band, the path on top.
  const double res = sc_.occupancy_resolution_m;
  Eigen::Vector2d lo(1e18, 1e18), hi(-1e18, -1e18);
  for (const auto& p : cloud.points) {
    lo = lo.cwiseMin(p.head<2>().cast<double>());
    hi = hi.cwiseMax(p.head<2>().cast<double>());
  }
  for (const auto& p : trajectory_) {
    lo = lo.cwiseMin(p.pose.translation().head<2>());
    hi = hi.cwiseMax(p.pose.translation().head<2>());
  }
  if (!(hi.x() >= lo.x())) lo = hi = Eigen::Vector2d::Zero();
  lo -= Eigen::Vector2d(1, 1);
  hi += Eigen::Vector2d(1, 1);
  const int W = std::min(8000, static_cast<int>(std::ceil((hi.x() - lo.x()) / res)));
  const int H = std::min(8000, static_cast<int>(std::ceil((hi.y() - lo.y()) / res)));
  std::vector<int> count(static_cast<std::size_t>(W) * H, 0);
  for (const auto& p : cloud.points) {
    if (p.z() < sc_.occupancy_min_z_m || p.z() > sc_.occupancy_max_z_m) continue;
    const int i = static_cast<int>((p.x() - lo.x()) / res), j = static_cast<int>((p.y() - lo.y()) / res);
    if (i >= 0 && j >= 0 && i < W && j < H) ++count[static_cast<std::size_t>(j) * W + i];
  }
  const int top = 30;
  cv::Mat img(H + top, W, CV_8UC3, cv::Scalar(255, 255, 255));
  for (int j = 0; j < H; ++j)
    for (int i = 0; i < W; ++i)
      if (count[static_cast<std::size_t>(j) * W + i] >= sc_.occupancy_min_points) img.at<cv::Vec3b>(top + H - 1 - j, i) = cv::Vec3b(0, 0, 0);
  auto px = [&](const Eigen::Vector3d& p) {
    return cv::Point(static_cast<int>((p.x() - lo.x()) / res), top + H - 1 - static_cast<int>((p.y() - lo.y()) / res));
  };
  for (std::size_t k = 1; k < trajectory_.size(); ++k)
    cv::line(img, px(trajectory_[k - 1].pose.translation()), px(trajectory_[k].pose.translation()), cv::Scalar(200, 80, 0), 1, cv::LINE_AA);
  for (std::size_t k = 0; k < estimates_.size(); ++k)
    if (estimates_[k].degenerate) cv::circle(img, px(estimates_[k].pose.translation()), 2, cv::Scalar(0, 140, 255), -1);
  // The scale: a bar of a round length and its label.
  const double bar_m = std::pow(10.0, std::floor(std::log10(std::max(0.1, 0.25 * W * res))));
  const int bar_px = static_cast<int>(bar_m / res);
  cv::rectangle(img, cv::Point(0, 0), cv::Point(W - 1, top - 1), cv::Scalar(240, 240, 240), -1);
  cv::line(img, cv::Point(8, top - 8), cv::Point(8 + bar_px, top - 8), cv::Scalar(0, 0, 0), 3);
  std::ostringstream label;
  label << bar_m << " m  (" << res * 100 << " cm/px; blue: path, orange: degenerate ICP)";
  cv::putText(img, label.str(), cv::Point(std::min(W - 10, 14 + bar_px), top - 4), cv::FONT_HERSHEY_SIMPLEX, 0.4, cv::Scalar(0, 0, 0), 1, cv::LINE_AA);
  std::vector<std::uint8_t> png;
  cv::imencode(".png", img, png);
  io::writeFileAtomic(dir + "/map.png", std::string(png.begin(), png.end()));
  std::ostringstream yaml;
  yaml << "image: map.png\nresolution: " << res << "\norigin: [" << lo.x() << ", " << lo.y() << ", 0.0]\n"
       << "# the picture's bottom-left cell is at origin; its top " << top << " rows are the scale bar\n";
  io::writeFileAtomic(dir + "/map.yaml", yaml.str());
  Json s = extra;
  s["slam"] = summary();
  io::writeFileAtomic(dir + "/summary.json", s.dump(2) + "\n");
}

SlamNode::SlamNode(Bus& bus, SlamCore& core, SlamStateFile* state) : bus_(bus), core_(core), time_(bus, {}), state_(state) {
  if (state_) state_->prime(core_);
  bus_.subscribe<ess_msgs::lidar_scan_t>(msgs::kLidarScan, [this](const ess_msgs::lidar_scan_t& m) {
    auto r = bridge::fromLcm(m);
    if (!r) return;
    auto e = core_.addLidar(*r);
    if (!e) return;
    bridge::PoseWithCov p;
    p.utime = e->utime;
    p.frame = "world";
    p.child_frame = "base_link";
    p.pose = e->pose;
    p.covariance = e->covariance;
    if (bus_.publish(msgs::kLocalizationPose, bridge::toLcm(p))) ++core_.slamCounters().published;
    if (state_) state_->update(*e, core_.lastOdometry(), &core_);
  });
  bus_.subscribe<ess_msgs::wheel_odom_t>(msgs::kOdometry, [this](const ess_msgs::wheel_odom_t& m) {
    auto r = bridge::fromLcm(m);
    if (!r) {
      ++core_.slamCounters().odometry_rejected;
      return;
    }
    localization::OdometrySample o;
    o.utime = r->utime;
    o.x_m = r->x_m;
    o.y_m = r->y_m;
    o.yaw_rad = r->yaw_rad;
    o.v_mps = r->v_mps;
    o.w_radps = r->w_radps;
    core_.addOdometry(o);
  });
  bus_.subscribe<ess_msgs::image_t>(msgs::kCameraImage, [this](const ess_msgs::image_t& m) {
    auto r = bridge::fromLcm(m);
    if (!r) {
      ++core_.slamCounters().images_rejected;
      return;
    }
    auto im = *r;
    im.camera_pose_world = Eigen::Isometry3d::Identity();  // the simulator's truth: never used
    core_.addImage(im);
  });
}

std::vector<std::string> SlamNode::channels() { return {msgs::kLidarScan, msgs::kOdometry, msgs::kCameraImage, msgs::kSimClock}; }

LogReplay replayLcmLog(const std::string& path, SlamCore& core) {
  LogReplay rep;
  lcm::LCM lcm("memq://");
  if (!lcm.good()) throw IoError("memq:// LCM: cannot start");
  Bus bus(lcm, "ess-slam");
  SlamNode node(bus, core);
  io::LcmLogReader reader(path);
  io::LcmLogEvent ev;
  const auto before = bus.rejected();
  while (reader.next(ev)) {
    if (ev.channel == msgs::kLidarScan) ++rep.lidar;
    else if (ev.channel == msgs::kOdometry) ++rep.odometry;
    else if (ev.channel == msgs::kCameraImage) ++rep.images;
    else {
      ++rep.other;  // GROUND_TRUTH_POSE among them: not even published to the node's bus
      continue;
    }
    lcm.publish(ev.channel, ev.data.data(), static_cast<unsigned>(ev.data.size()));
    bus.drain();
  }
  rep.malformed = static_cast<long>(bus.rejected() - before);
  rep.log = reader.report();
  return rep;
}

sensors::RangeImage rangeImageOf(const io::RawlogLaser& L) {
  sensors::RangeImage r;
  r.utime = L.utime;
  r.sensor = L.label.empty() ? L.type : L.label;
  r.min_range_m = 0.01f;
  if (L.planar && L.increment_rad != 0.0 && L.ranges_m.size() >= 2) {
    const double inc = std::abs(L.increment_rad);
    r.rows = 1;
    r.cols = std::max(static_cast<int>(L.ranges_m.size()), static_cast<int>(std::lround(2 * M_PI / inc)));
    r.elevation_rad = {0.0f};
    r.range_m.assign(static_cast<std::size_t>(r.cols), 0.0f);
    r.max_range_m = L.max_range_m > 0 ? L.max_range_m : 1000.0f;
    const std::size_t n = L.ranges_m.size();
    // Columns counter-clockwise from the ray of smallest angle.
    const bool ccw = L.increment_rad > 0;
    r.azimuth0_rad = static_cast<float>(ccw ? L.angle0_rad : L.angle0_rad + (n - 1) * L.increment_rad);
    for (std::size_t i = 0; i < n; ++i) {
      const std::size_t c = ccw ? i : n - 1 - i;
      const float v = L.ranges_m[i];
      if (v > 0 && v < r.max_range_m && c < r.range_m.size()) r.range_m[c] = v;
    }
    return r;
  }
  // 3D: bins of elevation (rows) and azimuth (cols), the nearest return per bin.
  float el_lo = 1e9f, el_hi = -1e9f, rmax = 0;
  for (const auto& p : L.points_sensor) {
    const float rr = p.norm();
    if (!(rr > 0)) continue;
    const float el = std::asin(std::clamp(p.z() / rr, -1.0f, 1.0f));
    el_lo = std::min(el_lo, el);
    el_hi = std::max(el_hi, el);
    rmax = std::max(rmax, rr);
  }
  r.rows = 64;
  r.cols = 1024;
  if (el_hi < el_lo) el_lo = el_hi = 0;
  const float span = std::max(1e-3f, el_hi - el_lo);
  r.elevation_rad.resize(r.rows);
  for (int i = 0; i < r.rows; ++i) r.elevation_rad[i] = el_lo + span * (static_cast<float>(i) + 0.5f) / static_cast<float>(r.rows);
  r.range_m.assign(static_cast<std::size_t>(r.rows) * r.cols, 0.0f);
  r.max_range_m = rmax + 1.0f;
  r.azimuth0_rad = 0;
  for (const auto& p : L.points_sensor) {
    const float rr = p.norm();
    if (!(rr > 0)) continue;
    const float el = std::asin(std::clamp(p.z() / rr, -1.0f, 1.0f));
    float az = std::atan2(p.y(), p.x());
    if (az < 0) az += static_cast<float>(2 * M_PI);
    const int row = std::clamp(static_cast<int>((el - el_lo) / span * r.rows), 0, r.rows - 1);
    const int col = static_cast<int>(az / (2 * M_PI) * r.cols) % r.cols;
    float& cell = r.range_m[static_cast<std::size_t>(row) * r.cols + col];
    if (cell == 0 || rr < cell) cell = rr;
  }
  return r;
}

void adaptToRawlog(localization::LocalizerConfig& cfg, const std::vector<io::RawlogRecord>& records) {
  for (const auto& r : records) {
    if (r.kind != io::RawlogRecord::Kind::Laser) continue;
    cfg.base_T_lidar = r.laser.sensor_in_base;
    // A 2D laser sees one plane: the planar ICP's band must contain its height, whatever it is.
    if (r.laser.planar) {
      const double z = r.laser.sensor_in_base.translation().z();
      cfg.band_min_z_m = std::min(cfg.band_min_z_m, z - 0.1);
      cfg.band_max_z_m = std::max(cfg.band_max_z_m, z + 0.1);
      cfg.floor_z_m = std::min(cfg.floor_z_m, z - 0.2);
      cfg.min_range_m = std::min(cfg.min_range_m, 0.1);
    }
    return;
  }
}

void feedRawlog(const std::vector<io::RawlogRecord>& records, SlamCore& core) {
  for (const auto& r : records) {
    if (r.kind == io::RawlogRecord::Kind::Odometry) {
      localization::OdometrySample o;
      o.utime = r.odometry.utime;
      o.x_m = r.odometry.x_m;
      o.y_m = r.odometry.y_m;
      o.yaw_rad = r.odometry.yaw_rad;
      o.v_mps = r.odometry.v_mps;
      o.w_radps = r.odometry.w_radps;
      core.addOdometry(o);
    } else {
      core.addLidar(rangeImageOf(r.laser));
    }
  }
}

io::RawlogLaser planarScanOf(const sensors::RangeImage& r, const Eigen::Isometry3d& base_T_lidar, double min_z_m, double max_z_m, int n) {
  io::RawlogLaser L;
  L.utime = r.utime;
  L.sensor_in_base = base_T_lidar;
  L.planar = true;
  L.type = "CObservation2DRangeScan";
  L.label = "OS0_2D";
  L.angle0_rad = -M_PI;
  L.increment_rad = 2 * M_PI / n;
  L.max_range_m = r.max_range_m;
  L.ranges_m.assign(static_cast<std::size_t>(n + 1), 0.0f);
  const double lz = base_T_lidar.translation().z();
  for (int row = 0; row < r.rows; ++row)
    for (int c = 0; c < r.cols; ++c) {
      const float rr = r.range_m[static_cast<std::size_t>(row) * r.cols + c];
      if (!(rr > 0) || !std::isfinite(rr)) continue;
      const Eigen::Vector3f d = r.direction(row, c) * rr;
      const double z = lz + d.z();
      if (z < min_z_m || z > max_z_m) continue;
      const double horiz = std::hypot(d.x(), d.y());
      const double az = std::atan2(d.y(), d.x());
      const int k = std::clamp(static_cast<int>(std::lround((az + M_PI) / L.increment_rad)), 0, n);
      float& cell = L.ranges_m[static_cast<std::size_t>(k)];
      if (cell == 0 || horiz < cell) cell = static_cast<float>(horiz);
    }
  for (std::size_t k = 0; k < L.ranges_m.size(); ++k)
    if (L.ranges_m[k] > 0) {
      const double a = L.angle0_rad + static_cast<double>(k) * L.increment_rad;
      L.points_sensor.emplace_back(L.ranges_m[k] * std::cos(a), L.ranges_m[k] * std::sin(a), 0.0f);
    }
  return L;
}

std::vector<io::RawlogRecord> lcmLogToRawlog(const std::string& path, const Eigen::Isometry3d& base_T_lidar, const ExportOptions& opt,
                                             LogReplay* stats) {
  LogReplay rep;
  std::vector<io::RawlogRecord> out;
  io::LcmLogReader reader(path);
  io::LcmLogEvent ev;
  std::optional<std::int64_t> last_scan, last_odo;
  while (reader.next(ev)) {
    std::string err;
    if (ev.channel == msgs::kLidarScan) {
      ++rep.lidar;
      ess_msgs::lidar_scan_t m;
      bridge::RangeImage ri;
      if (!bridge::decode(ev.data.data(), ev.data.size(), m, err)) {
        ++rep.malformed;
        continue;
      }
      auto r = bridge::fromLcm(m);
      if (!r || (last_scan && r->utime <= *last_scan)) {
        ++rep.malformed;
        continue;
      }
      last_scan = r->utime;
      io::RawlogRecord rec;
      rec.kind = io::RawlogRecord::Kind::Laser;
      auto& L = rec.laser;
      L.utime = r->utime;
      L.label = "OS0";
      L.sensor_in_base = base_T_lidar;  // never the message's (truth) pose
      if (opt.planar) {
        auto P = planarScanOf(*r, base_T_lidar, opt.min_z_m, opt.max_z_m, opt.planar_rays);
        P.utime = L.utime;
        L = std::move(P);
      } else {
        L.type = "CObservationPointCloud";
        for (int row = 0; row < r->rows; ++row)
          for (int c = 0; c < r->cols; ++c) {
            const float rr = r->range_m[static_cast<std::size_t>(row) * r->cols + c];
            if (rr > 0 && std::isfinite(rr)) L.points_sensor.push_back(r->direction(row, c) * rr);
          }
      }
      out.push_back(std::move(rec));
    } else if (ev.channel == msgs::kOdometry) {
      ++rep.odometry;
      ess_msgs::wheel_odom_t m;
      if (!bridge::decode(ev.data.data(), ev.data.size(), m, err)) {
        ++rep.malformed;
        continue;
      }
      if (last_odo && m.utime <= *last_odo) {
        ++rep.malformed;
        continue;
      }
      last_odo = m.utime;
      io::RawlogRecord rec;
      rec.kind = io::RawlogRecord::Kind::Odometry;
      rec.odometry.utime = m.utime;
      rec.odometry.x_m = m.x_m;
      rec.odometry.y_m = m.y_m;
      rec.odometry.yaw_rad = m.yaw_rad;
      rec.odometry.has_velocity = true;
      rec.odometry.v_mps = m.v_mps;
      rec.odometry.w_radps = m.w_radps;
      out.push_back(rec);
    } else {
      ++rep.other;
    }
  }
  rep.log = reader.report();
  if (stats) *stats = rep;
  if (rep.lidar == 0) throw IoError(path + ": no LIDAR_SCAN message in the log");
  return out;
}

}  // namespace ess::nodes
