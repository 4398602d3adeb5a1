// What a mission's LCM log says: decoded with the generated ess_msgs types, in log order.
#include "ess/mission_report/mission_report.hpp"

#include "ess/bridge/convert.hpp"
#include "ess/io/lcm_log.hpp"
#include "ess/msgs/channels.hpp"

#include <ess_msgs/controller_state_t.hpp>
#include <ess_msgs/mission_state_t.hpp>
#include <ess_msgs/pose_cov_t.hpp>
#include <ess_msgs/scan_done_t.hpp>
#include <ess_msgs/scan_failed_t.hpp>
#include <ess_msgs/sim_clock_t.hpp>

#include <algorithm>
#include <cmath>
#include <set>

namespace ess::report {
namespace {

template <typename T>
bool decode(const io::LcmLogEvent& e, T& m) {
  return m.decode(e.data.data(), 0, static_cast<int>(e.data.size())) == static_cast<int>(e.data.size());
}

StampedPose2 planar(const Eigen::Isometry3d& p, std::int64_t utime) {
  StampedPose2 s;
  s.t_s = static_cast<double>(utime) * 1e-6;
  s.x = p.translation().x();
  s.y = p.translation().y();
  const Eigen::Vector3d xa = p.linear().col(0);
  s.yaw = std::atan2(xa.y(), xa.x());
  return s;
}

double wrap(double a) { return std::atan2(std::sin(a), std::cos(a)); }

}  // namespace

std::string missionStateName(int s) {
  static const char* names[] = {"IDLE", "SCANNING", "READY_TO_MOVE", "MOVING", "STUCK",
                                "STOPPED", "GOING_BACK", "TELEOP", "END_OF_EXPERIMENT"};
  return s >= 0 && s < 9 ? names[s] : "?";
}

MissionLog readMissionLog(const std::vector<std::string>& files) {
  MissionLog L;
  std::set<std::int64_t> scans_seen;
  bool collided = false;
  int last_state = -1;
  auto seen = [&L](std::int64_t utime) { L.sim_s = std::max(L.sim_s, static_cast<double>(utime) * 1e-6); };
  for (const auto& f : files) {
    io::LcmLogReader r(f, true);
    io::LcmLogEvent e;
    while (r.next(e)) {
      ++L.events;
      const std::string& ch = e.channel;
      if (ch == msgs::kGroundTruthPose || ch == msgs::kLocalizationPose) {
        ess_msgs::pose_cov_t m;
        if (!decode(e, m)) { ++L.malformed; continue; }
        const auto p = bridge::fromLcm(m);
        if (!p) { ++L.malformed; continue; }
        (ch == msgs::kGroundTruthPose ? L.truth : L.estimate).push_back(planar(p->pose, m.utime));
        seen(m.utime);
      } else if (ch == msgs::kMissionState) {
        ess_msgs::mission_state_t m;
        if (!decode(e, m)) { ++L.malformed; continue; }
        seen(m.utime);
        L.final_state = missionStateName(m.state);
        if (m.state == ess_msgs::mission_state_t::END_OF_EXPERIMENT) L.reached_end = true;
        if (m.state != last_state) {
          L.states.push_back({static_cast<double>(m.utime) * 1e-6, m.state, missionStateName(m.state), m.cause, m.sps_done});
          last_state = m.state;
        }
      } else if (ch == msgs::kBaseState) {
        ess_msgs::controller_state_t m;
        if (!decode(e, m)) { ++L.malformed; continue; }
        seen(m.utime);
        if (m.collided && !collided) ++L.contacts;
        collided = m.collided;
      } else if (ch == msgs::kScanDone) {
        ess_msgs::scan_done_t m;
        if (!decode(e, m)) { ++L.malformed; continue; }
        seen(m.utime);
        if (!scans_seen.insert(m.request_id).second) continue;
        ScanEvent s;
        s.t_s = static_cast<double>(m.utime) * 1e-6;
        s.request_id = m.request_id;
        s.path = m.path;
        s.position = {m.sensor_position[0], m.sensor_position[1], m.sensor_position[2]};
        L.scans.push_back(s);
      } else if (ch == msgs::kScanFailed) {
        ess_msgs::scan_failed_t m;
        if (!decode(e, m)) { ++L.malformed; continue; }
        seen(m.utime);
        L.scan_failures.push_back(m.reason);
      } else if (ch == msgs::kSimClock) {
        ess_msgs::sim_clock_t m{};
        if (!decode(e, m)) { ++L.malformed; continue; }
        seen(m.utime);
      }
    }
    if (r.report().truncated_tail_bytes > 0) L.cut_tails.push_back(f + ": " + std::to_string(r.report().truncated_tail_bytes) + " bytes");
  }
  return L;
}

LocalizationError localizationError(const std::vector<StampedPose2>& truth_in, const std::vector<StampedPose2>& est) {
  LocalizationError E;
  std::vector<StampedPose2> truth = truth_in;
  std::stable_sort(truth.begin(), truth.end(), [](const auto& a, const auto& b) { return a.t_s < b.t_s; });
  if (truth.empty()) return E;
  std::vector<double> along(truth.size(), 0.0);
  for (std::size_t i = 1; i < truth.size(); ++i)
    along[i] = along[i - 1] + std::hypot(truth[i].x - truth[i - 1].x, truth[i].y - truth[i - 1].y);
  E.path_m = along.back();
  double sq = 0, sq_yaw = 0;
  for (const auto& e : est) {
    if (e.t_s < truth.front().t_s || e.t_s > truth.back().t_s) continue;
    const auto it = std::lower_bound(truth.begin(), truth.end(), e.t_s, [](const auto& a, double t) { return a.t_s < t; });
    const std::size_t j = static_cast<std::size_t>(it - truth.begin());
    StampedPose2 t = truth[j];
    double a = along[j];
    if (j > 0 && truth[j].t_s > e.t_s) {
      const auto& p = truth[j - 1];
      const double f = (e.t_s - p.t_s) / (truth[j].t_s - p.t_s);
      t.x = p.x + f * (truth[j].x - p.x);
      t.y = p.y + f * (truth[j].y - p.y);
      t.yaw = p.yaw + f * wrap(truth[j].yaw - p.yaw);
      a = along[j - 1] + f * (along[j] - along[j - 1]);
    }
    const double exy = std::hypot(e.x - t.x, e.y - t.y), eyaw = std::abs(wrap(e.yaw - t.yaw)) * 180.0 / M_PI;
    E.along_m.push_back(a);
    E.err_xy_m.push_back(exy);
    E.err_yaw_deg.push_back(eyaw);
    sq += exy * exy;
    sq_yaw += eyaw * eyaw;
    E.max_xy_m = std::max(E.max_xy_m, exy);
  }
  if (!E.err_xy_m.empty()) {
    E.ate_xy_m = std::sqrt(sq / static_cast<double>(E.err_xy_m.size()));
    E.ate_yaw_deg = std::sqrt(sq_yaw / static_cast<double>(E.err_xy_m.size()));
  }
  return E;
}

}  // namespace ess::report
