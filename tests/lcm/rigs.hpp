#pragma once
// What the node tests share: a memq:// bus with a clock, an exact Husky, the Leica trigger on the
// small hall, and messages as a requester or a forger sends them.

#include "ess/bridge/convert.hpp"
#include "ess/msgs/channels.hpp"
#include "ess/nodes/husky.hpp"
#include "ess/nodes/leica.hpp"
#include "scene_util.hpp"
#include "test_util.hpp"

#include <ess_msgs/scan_done_t.hpp>
#include <ess_msgs/scan_failed_t.hpp>
#include <ess_msgs/scan_progress_t.hpp>
#include <ess_msgs/scan_request_t.hpp>

#include <cstdint>
#include <string>
#include <vector>

namespace ess::test {

/// What a forger sends: encoded without Bus::publish's validation.
template <typename T>
void publishRaw(lcm::LCM& lcm, const std::string& channel, const T& m) {
  const int n = m.getEncodedSize();
  std::vector<std::uint8_t> buf(static_cast<std::size_t>(n));
  m.encode(buf.data(), 0, n);
  lcm.publish(channel, buf.data(), static_cast<unsigned>(n));
}

inline ess_msgs::scan_request_t scanRequest(std::int64_t id, const std::string& name, std::int64_t utime = 0) {
  ess_msgs::scan_request_t r;
  r.version = r.kVersion;
  r.utime = utime;
  r.request_id = id;
  r.requester = "test";
  r.name = name;
  return r;
}

struct Rig {
  lcm::LCM lcm{"memq://"};
  nodes::Bus bus{lcm, "test"};
  nodes::SimClock clock;
  explicit Rig(nodes::SimClockConfig c = {}) : clock(bus, c) {}
  void tick(int n = 1) {
    for (int i = 0; i < n; ++i) {
      clock.publishTick();
      bus.drain();
    }
  }
  void cmd(double v, double w, std::int64_t timeout_us = 0) {
    bridge::VelocityCommand c;
    c.utime = clock.nowUs();
    c.v_mps = v;
    c.w_radps = w;
    c.timeout_us = timeout_us;
    bus.publish(msgs::kCmdVel, bridge::toLcm(c));
    bus.drain();
  }
};

inline nodes::HuskyConfig exactHusky(Eigen::Vector3d start = Eigen::Vector3d::Zero()) {
  nodes::HuskyConfig h;
  h.base.odometry_errors = false;
  h.start_pose = start;
  h.cmd_timeout_us = 1'000'000'000;
  return h;
}

/// The Husky and the Leica trigger (scans of `duration_s`, from `backend` or the simulation on
/// the small hall), recording what the trigger answers.
struct LeicaRig : Rig {
  world::Scene scene = smallHall();
  sim::MeshScene mesh = sim::MeshScene::fromScene(scene);
  TempDir dir;
  nodes::SimScanBackend backend{mesh, sim::ScanSpec::terrestrial(2.0)};
  nodes::HuskySim husky;
  nodes::LeicaNode leica;
  std::vector<ess_msgs::scan_failed_t> failed;
  std::vector<ess_msgs::scan_done_t> done;
  std::vector<ess_msgs::scan_progress_t> progress;
  static nodes::LeicaConfig cfg(const std::string& out, double duration_s) {
    nodes::LeicaConfig c;
    c.duration_s = duration_s;
    c.out_dir = out;
    c.pose_source = nodes::LeicaPoseSource::GroundTruth;  // no localization in these rigs
    return c;
  }
  explicit LeicaRig(nodes::ScanBackend* other = nullptr, double duration_s = 2.0)
      : husky(bus, exactHusky(), nodes::CollisionMap::fromScene(scene)),
        leica(bus, cfg(dir / "scans", duration_s), other ? *other : backend) {
    bus.subscribe<ess_msgs::scan_failed_t>(msgs::kScanFailed, [this](const ess_msgs::scan_failed_t& m) { failed.push_back(m); });
    bus.subscribe<ess_msgs::scan_done_t>(msgs::kScanDone, [this](const ess_msgs::scan_done_t& m) { done.push_back(m); });
    bus.subscribe<ess_msgs::scan_progress_t>(msgs::kScanProgress, [this](const ess_msgs::scan_progress_t& m) { progress.push_back(m); });
  }
  /// Published as a requester does (validated) and handled.
  void request(std::int64_t id, const std::string& name = "") {
    bus.publish(msgs::kScanRequest, scanRequest(id, name, clock.nowUs()));
    bus.drain();
  }
};

}  // namespace ess::test
