#include "ess/nodes/app.hpp"

#include "ess/io/world_io.hpp"

#include <atomic>
#include <cmath>
#include <csignal>
#include <cstdlib>

namespace ess::nodes {
namespace {
std::atomic<int> g_stop{0};
void onSignal(int s) { g_stop = s; }
constexpr double kDeg = M_PI / 180.0;
}  // namespace

void installStopSignals() {
  struct sigaction sa {};
  sa.sa_handler = onSignal;
  sigemptyset(&sa.sa_mask);
  sigaction(SIGINT, &sa, nullptr);
  sigaction(SIGTERM, &sa, nullptr);
  std::signal(SIGPIPE, SIG_IGN);
}

bool stopRequested() { return g_stop.load() != 0; }
int stopSignal() { return g_stop.load(); }

world::Scene loadScene(const std::string& world_dir) {
  const auto w = io::loadWorld(world_dir);
  return world::buildScene(w.hall, w.layout, w.templates, w.layout_path);
}

SimClockConfig readClockConfig(const Ini& ini) {
  SimClockConfig c;
  const std::string s = "clock";
  c.rate = ini.number(s, "rate", c.rate);
  c.step_us = static_cast<std::int64_t>(std::llround(ini.number(s, "step_ms", 10.0) * 1000.0));
  c.lockstep = ini.boolean(s, "lockstep", c.lockstep);
  c.participants = ini.list(s, "participants");
  c.ack_timeout_s = ini.number(s, "ack_timeout_s", c.ack_timeout_s);
  try {
    c.checkValid();
  } catch (const std::exception& e) {
    ini.fail(s, "rate/step_ms/lockstep", "", e.what());
  }
  return c;
}

HuskyConfig readHuskyConfig(const Ini& ini, const world::Scene& scene) {
  HuskyConfig h;
  const std::string s = "husky";
  auto& b = h.base;
  b.max_v_mps = ini.number(s, "max_v_mps", b.max_v_mps);
  b.max_w_radps = ini.number(s, "max_w_radps", b.max_w_radps);
  b.max_acc_mps2 = ini.number(s, "max_acc_mps2", b.max_acc_mps2);
  b.max_wacc_radps2 = ini.number(s, "max_wacc_radps2", b.max_wacc_radps2);
  b.robot_radius_m = ini.number(s, "robot_radius_m", b.robot_radius_m);
  b.wheel_base_m = ini.number(s, "wheel_base_m", b.wheel_base_m);
  b.odometry_errors = ini.boolean(s, "odometry_errors", b.odometry_errors);
  b.odo_scale_error = ini.number(s, "odo_scale_error", b.odo_scale_error);
  b.odo_yaw_scale_error = ini.number(s, "odo_yaw_scale_error", b.odo_yaw_scale_error);
  b.odo_xy_std_mps = ini.number(s, "odo_xy_std_mps", b.odo_xy_std_mps);
  b.odo_yaw_bias_radps = ini.number(s, "odo_yaw_bias_radps", b.odo_yaw_bias_radps);
  b.odo_yaw_std_radps = ini.number(s, "odo_yaw_std_radps", b.odo_yaw_std_radps);
  b.seed = ini.count(s, "seed", b.seed);
  if (b.max_v_mps > 1.0) ini.fail(s, "max_v_mps", std::to_string(b.max_v_mps), "at most 1.0 (the Husky's top speed)");
  if (b.max_acc_mps2 > 3.0) ini.fail(s, "max_acc_mps2", std::to_string(b.max_acc_mps2), "at most 3.0");
  try {
    b.checkValid();
  } catch (const std::exception& e) {
    ini.fail(s, "limits", "", e.what());
  }
  h.start_pose = Eigen::Vector3d(ini.number(s, "start_x_m", scene.hall.start_xy.x()), ini.number(s, "start_y_m", scene.hall.start_xy.y()),
                                 ini.number(s, "start_yaw_deg", 0.0) * kDeg);
  h.cmd_timeout_us = static_cast<std::int64_t>(ini.number(s, "cmd_timeout_s", 0.5) * 1e6);
  h.publish_period_us = static_cast<std::int64_t>(ini.number(s, "publish_period_ms", 20.0) * 1e3);
  return h;
}

LeicaConfig readLeicaConfig(const Ini& ini, sim::ScanSpec& spec) {
  LeicaConfig c;
  const std::string s = "leica";
  c.duration_s = ini.number(s, "duration_s", c.duration_s);
  c.sectors = static_cast<int>(ini.count(s, "sectors", 12));
  c.sensor_height_m = ini.number(s, "sensor_height_m", c.sensor_height_m);
  c.format = ini.string(s, "format", c.format);
  c.seed = ini.count(s, "seed", c.seed);
  c.moving_v_mps = ini.number(s, "moving_v_mps", c.moving_v_mps);
  c.moving_w_radps = ini.number(s, "moving_w_radps", c.moving_w_radps);
  const double res = ini.number(s, "res_deg", 0.2);
  if (!(res > 0)) ini.fail(s, "res_deg", std::to_string(res), "positive");
  spec = sim::ScanSpec::terrestrial(res, c.sensor_height_m);
  if (!ini.boolean(s, "noise", true)) spec.noise = sim::RangeNoise::none();
  try {
    c.checkValid();
  } catch (const std::exception& e) {
    ini.fail(s, "duration_s/sectors/format", "", e.what());
  }
  return c;
}

RendererConfig readRendererConfig(const Ini& ini, sim::ScanSpec& lidar, bool& noise) {
  RendererConfig c;
  const std::string s = "renderer";
  const int kind = ini.choice(s, "lidar", {"os0_128", "lidar"}, 0);
  c.lidar_height_m = ini.number(s, "lidar_height_m", c.lidar_height_m);
  lidar = kind == 0 ? sim::ScanSpec::os0_128(c.lidar_height_m)
                    : sim::ScanSpec::lidar(ini.number(s, "lidar_h_res_deg", 0.2), ini.number(s, "lidar_v_res_deg", 0.7), c.lidar_height_m);
  noise = ini.boolean(s, "noise", true);
  c.lidar_period_us = static_cast<std::int64_t>(ini.number(s, "lidar_period_ms", 100.0) * 1e3);
  c.camera_period_us = static_cast<std::int64_t>(ini.number(s, "camera_period_ms", 0.0) * 1e3);
  c.camera_png = ini.boolean(s, "camera_png", c.camera_png);
  c.map_period_us = static_cast<std::int64_t>(ini.number(s, "map_period_s", 0.0) * 1e6);
  return c;
}

std::string processName(const std::string& fallback) {
  const char* n = std::getenv("ESS_PROCESS_NAME");
  return (n && *n) ? std::string(n) : fallback;
}

void runLoop(Bus& bus, Heartbeat& hb, const std::function<std::int64_t()>& sim_now, const std::function<std::string()>& status,
             const std::function<void()>& idle) {
  hb.poll(sim_now(), status(), true);
  while (!stopRequested()) {
    bus.lcm().handleTimeout(100);
    hb.poll(sim_now(), status());
    if (idle) idle();
  }
}

}  // namespace ess::nodes
