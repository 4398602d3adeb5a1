#include "ess/nodes/leica.hpp"

#include "ess/bridge/convert.hpp"
#include "ess/common/params.hpp"
#include "ess/msgs/channels.hpp"

#include <ess_msgs/controller_state_t.hpp>
#include <ess_msgs/pose_cov_t.hpp>
#include <ess_msgs/scan_done_t.hpp>
#include <ess_msgs/scan_failed_t.hpp>
#include <ess_msgs/scan_progress_t.hpp>
#include <ess_msgs/scan_request_t.hpp>

#include <cmath>
#include <filesystem>
#include <stdexcept>

namespace ess::nodes {

AcquiredScan toAcquiredScan(const sim::SimulatedScan& s, const sim::ScanSpec& spec) {
  sim::ScanGrid g = sim::toGrid(s, spec.model);
  AcquiredScan a;
  a.scan.rows = a.truth.rows = g.rows;
  a.scan.cols = a.truth.cols = g.cols;
  a.scan.points = std::move(g.points_sensor);
  a.scan.intensity.assign(g.intensity.begin(), g.intensity.end());
  a.scan.layout = {g.azimuth0_deg, g.azimuth_step_deg, g.polar0_deg, g.polar_step_deg};
  io::snapToStored(a.scan);  // what the file holds: range x the cell's direction
  a.scan.meta["sensor"] = spec.model.name;
  a.scan.meta["h_res_deg"] = params::formatNumber(spec.model.h_res_deg);
  a.scan.meta["v_res_deg"] = params::formatNumber(spec.model.v_res_deg);
  a.scan.meta["rays"] = std::to_string(s.num_rays);
  a.truth.pose = s.sensor_pose_world;
  a.truth.labels = std::move(g.labels);
  return a;
}

SimTruthPose::SimTruthPose(Bus& bus, double sensor_height_m, std::optional<Eigen::AlignedBox3d> workspace)
    : bus_(bus), height_m_(sensor_height_m), gate_(std::move(workspace)) {
  bus_.subscribe<ess_msgs::pose_cov_t>(msgs::kGroundTruthPose, [this](const ess_msgs::pose_cov_t& m) {
    const auto pose = bridge::fromLcm(m)->pose;
    if (gate_.accept(bus_.process(), msgs::kGroundTruthPose, pose)) base_ = pose;
  });
}

std::optional<Eigen::Isometry3d> SimTruthPose::sensorPose() const {
  if (!base_) return std::nullopt;
  return Eigen::Isometry3d(*base_ * Eigen::Translation3d(0, 0, height_m_));
}

AcquiredScan SimScanBackend::acquire(const Eigen::Isometry3d& pose, std::uint64_t seed) {
  Eigen::Isometry3d at = pose;
  if (truth_) {
    const auto t = truth_->sensorPose();
    if (!t) throw std::runtime_error("the simulator has published no GROUND_TRUTH_POSE yet");
    at = *t;
  }
  return toAcquiredScan(sim::simulateScan(scene_, spec_, at, seed), spec_);
}

void LeicaConfig::checkValid() const {
  if (!(duration_s >= 0) || !(duration_s * 1e6 <= static_cast<double>(bridge::kMaxScanDurationUs)))
    throw std::invalid_argument("LeicaConfig: duration_s must be in [0, " + std::to_string(bridge::kMaxScanDurationUs / 1000000) + "]");
  if (sectors < 1) throw std::invalid_argument("LeicaConfig: sectors must be >= 1");
  if (format != "pcd")
    throw std::invalid_argument("LeicaConfig: format must be pcd (the organised scanner-frame grid; world-frame .ply "
                                "scans are no longer written)");
  if (out_dir.empty()) throw std::invalid_argument("LeicaConfig: empty out_dir");
}

LeicaNode::LeicaNode(Bus& bus, LeicaConfig cfg, ScanBackend& backend)
    : bus_(bus), cfg_(std::move(cfg)), backend_(backend), time_(bus, [this](std::int64_t u, std::int64_t s) { onTick(u, s); }),
      pose_gate_(backend.workspace()) {
  cfg_.checkValid();
  namespace fs = std::filesystem;
  fs::create_directories(cfg_.out_dir);
  cfg_.out_dir = fs::absolute(cfg_.out_dir).lexically_normal().string();
  // A writer killed between its temporary file and the rename leaves "<name>.<ext>.tmp-<pid>".
  for (const auto& e : fs::directory_iterator(cfg_.out_dir)) {
    const std::string n = e.path().filename().string();
    if (n.find(".tmp-") != std::string::npos && e.is_regular_file()) {
      std::error_code ec;
      fs::remove(e.path(), ec);
      ess::log::warn(bus_.process(), ": removed the stale temporary file ", e.path().string());
    }
  }
  const char* pose_channel = cfg_.pose_source == LeicaPoseSource::Localization ? msgs::kLocalizationPose : msgs::kGroundTruthPose;
  bus_.subscribe<ess_msgs::pose_cov_t>(pose_channel, [this, pose_channel](const ess_msgs::pose_cov_t& m) {
    const auto pose = bridge::fromLcm(m)->pose;
    if (!pose_gate_.accept(bus_.process(), pose_channel, pose)) return;  // outside the hall: forged
    if (pose_order_.accept(m.utime)) base_pose_ = pose;                // a late pose is where the robot was
  });
  bus_.subscribe<ess_msgs::controller_state_t>(msgs::kBaseState, [this](const ess_msgs::controller_state_t& m) {
    if (!base_order_.accept(m.utime)) return;  // a late one would fail a scan for an old motion
    base_state_ = m;
    if (job_ && moving()) {
      const auto id = job_->request_id;
      job_.reset();
      fail(id, ess_msgs::scan_failed_t::MOVING, "the robot moved during the scan");
    }
  });
  // A request that fails validation (an unsafe name) is answered: the requester does not wait.
  bus_.subscribe<ess_msgs::scan_request_t>(
      msgs::kScanRequest, [this](const ess_msgs::scan_request_t& r) { onRequest(r); },
      [this](const ess_msgs::scan_request_t& r, const std::string& why) { fail(r.request_id, ess_msgs::scan_failed_t::BAD_REQUEST, why); });
}

bool LeicaNode::moving() const {
  return base_state_ && (std::abs(base_state_->v_mps) > cfg_.moving_v_mps || std::abs(base_state_->w_radps) > cfg_.moving_w_radps);
}

void LeicaNode::fail(std::int64_t id, std::int8_t code, const std::string& reason) {
  ++refused_;
  ess::log::warn(bus_.process(), ": scan ", id, " refused/failed: ", reason);
  ess_msgs::scan_failed_t f;
  f.version = f.kVersion;
  f.utime = time_.nowUs();
  f.request_id = id;
  f.code = code;
  f.reason = ess::log::sanitize(reason, 2000);  // it may quote the request: no raw control bytes
  bus_.publish(msgs::kScanFailed, f);
}

void LeicaNode::progress(const Job& j, std::int8_t state, std::int64_t utime) {
  ess_msgs::scan_progress_t p;
  p.version = p.kVersion;
  p.utime = utime;
  p.request_id = j.request_id;
  p.state = state;
  p.sector = j.sectors_done;
  p.num_sectors = cfg_.sectors;
  p.fraction = static_cast<float>(j.sectors_done) / static_cast<float>(cfg_.sectors);
  p.remaining_us = std::max<std::int64_t>(0, j.end_us - utime);
  bus_.publish(msgs::kScanProgress, p);
}

void LeicaNode::onRequest(const ess_msgs::scan_request_t& r) {
  using F = ess_msgs::scan_failed_t;
  if (job_) return fail(r.request_id, F::BUSY, "already scanning (request " + std::to_string(job_->request_id) + ")");
  if (!time_.started()) return fail(r.request_id, F::NO_POSE, "no simulation clock yet");
  if (!base_pose_) return fail(r.request_id, F::NO_POSE, "no pose of the robot yet");
  if (moving()) return fail(r.request_id, F::MOVING, "the robot is moving");
  const std::string stem = r.name.empty() ? "scan_" + std::to_string(r.request_id) : r.name;
  const std::string path = cfg_.out_dir + "/" + stem + "." + cfg_.format;
  if (std::filesystem::exists(path)) {
    // A scan of that name was finished: its SCAN_DONE was lost (UDP, [faults]) or this node
    // restarted since, and the request came again. The file is whole (written atomically): it
    // is announced again under the new request, never scanned twice.
    try {
      const auto h = io::readScanHeader(path);
      if (h.meta.count("checksum") && h.meta.count("request_id")) {
        ess_msgs::scan_done_t m;
        m.version = m.kVersion;
        m.utime = time_.nowUs();
        m.request_id = r.request_id;
        m.path = path;
        m.num_points = h.meta.count("returns") ? std::stoll(h.meta.at("returns")) : 0;
        m.checksum = h.meta.at("checksum");
        bridge::poseToArrays(h.pose, m.sensor_position, m.sensor_orientation);
        m.duration_us = 0;
        ess::log::info(bus_.process(), ": scan ", r.request_id, ": ", path, " was done already (request ", h.meta.at("request_id"),
                       "): announcing it again");
        ++reannounced_;
        bus_.publish(msgs::kScanDone, m);
        return;
      }
    } catch (const std::exception& e) {
      return fail(r.request_id, F::BAD_REQUEST, path + " exists already and is not a scan: " + e.what());
    }
    return fail(r.request_id, F::BAD_REQUEST, path + " exists already");
  }
  Job j;
  j.request_id = r.request_id;
  j.path = path;
  j.start_us = time_.nowUs();
  j.end_us = j.start_us + static_cast<std::int64_t>(std::llround(cfg_.duration_s * 1e6));
  j.sensor_pose = *base_pose_ * Eigen::Translation3d(0, 0, cfg_.sensor_height_m);
  ess::log::info(bus_.process(), ": scan ", j.request_id, " accepted -> ", path);
  progress(j, ess_msgs::scan_progress_t::STATE_ACCEPTED, j.start_us);
  job_ = j;
  if (cfg_.duration_s == 0) finish(j.start_us);
}

void LeicaNode::onTick(std::int64_t utime, std::int64_t) {
  if (!job_) return;
  const double span = static_cast<double>(job_->end_us - job_->start_us);
  const int due = span <= 0 ? cfg_.sectors
                            : std::min(cfg_.sectors, static_cast<int>(std::floor(static_cast<double>(utime - job_->start_us) / span * cfg_.sectors)));
  if (due > job_->sectors_done && due < cfg_.sectors) {
    job_->sectors_done = due;
    progress(*job_, ess_msgs::scan_progress_t::STATE_SCANNING, utime);
  }
  if (utime >= job_->end_us) finish(utime);
}

void LeicaNode::finish(std::int64_t utime) {
  Job j = *job_;
  j.sectors_done = cfg_.sectors;
  progress(j, ess_msgs::scan_progress_t::STATE_WRITING, utime);
  if (auto* f = bus_.faults(); f && f->scanFails()) {  // [faults] scan_fail: the scanner gives up
    job_.reset();
    return fail(j.request_id, ess_msgs::scan_failed_t::SIM_FAILED, "the scan failed (fault injection)");
  }
  AcquiredScan d;
  try {
    d = backend_.acquire(j.sensor_pose, cfg_.seed + static_cast<std::uint64_t>(j.request_id));
  } catch (const std::exception& e) {
    job_.reset();
    return fail(j.request_id, ess_msgs::scan_failed_t::SIM_FAILED, std::string("acquisition failed: ") + e.what());
  }
  const std::size_t returns = d.scan.rows * d.scan.cols == d.scan.points.size() ? d.scan.returns() : 0;
  if (returns == 0) {
    job_.reset();
    return fail(j.request_id, ess_msgs::scan_failed_t::SIM_FAILED, "the scan has no points (nothing in range of the sensor)");
  }
  // The pose the node was given: the localization's estimate (or, in simulator tests, the ground
  // truth - flagged).
  d.scan.pose = j.sensor_pose;
  d.scan.pose_kind = cfg_.pose_source == LeicaPoseSource::Localization ? io::PoseKind::Estimated : io::PoseKind::GroundTruth;
  const std::string sum = bridge::scanChecksum(d.scan);
  d.scan.meta["checksum"] = sum;
  d.scan.meta["request_id"] = std::to_string(j.request_id);
  d.scan.meta["returns"] = std::to_string(returns);
  d.scan.meta["utime"] = std::to_string(utime);
  d.scan.meta["backend"] = backend_.name();
  try {
    if (d.truth.rows > 0) io::writeScanTruth(io::truthPathOf(j.path), d.truth);
    io::writeScan(j.path, d.scan);  // temporary file, fsync, rename
  } catch (const std::exception& e) {
    job_.reset();
    return fail(j.request_id, ess_msgs::scan_failed_t::WRITE_FAILED, std::string("write failed: ") + e.what());
  }
  job_.reset();
  ++done_;
  ess_msgs::scan_done_t m;
  m.version = m.kVersion;
  m.utime = utime;
  m.request_id = j.request_id;
  m.path = j.path;
  m.num_points = static_cast<std::int64_t>(returns);
  m.checksum = sum;
  bridge::poseToArrays(j.sensor_pose, m.sensor_position, m.sensor_orientation);
  m.duration_us = j.end_us - j.start_us;
  ess::log::info(bus_.process(), ": scan ", j.request_id, " done: ", m.num_points, " points -> ", j.path);
  bus_.publish(msgs::kScanDone, m);
}

}  // namespace ess::nodes
