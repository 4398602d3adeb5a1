#include "ess/nodes/params.hpp"

#include <cmath>

namespace ess::nodes {
namespace {
constexpr double kDeg = M_PI / 180.0;
using params::any;
using params::nonNegative;
using params::positive;

void declareClock(params::Schema& s, SimClockConfig& c) {
  s.section("clock", "The simulation clock (ess-husky --clock).");
  s.number("rate", c.rate, "simulated s per wall s", nonNegative(), "0: as fast as possible");
  s.scaledInt("step_ms", c.step_us, 1000, "ms", {0, 60000, true, false}, "simulated time between ticks");
  s.boolean("lockstep", c.lockstep, "each tick waits for a SIM_ACK from every participant (deterministic)");
  s.words("participants", c.participants, "process names (ESS_PROCESS_NAME) that acknowledge ticks in lockstep mode");
  s.number("ack_timeout_s", c.ack_timeout_s, "s (wall)", positive(),
           "warn when a participant has not acknowledged a tick for this long");
  s.check([&c] {
    if (c.lockstep && c.participants.empty()) throw std::invalid_argument("lockstep needs participants");
  });
}

void declareHusky(params::Schema& s, NodesParams& p) {
  auto& b = p.husky.base;
  s.section("husky", "The simulated Husky base (ess-husky). Its collision radius is [robot] footprint_radius_m.");
  s.number("max_v_mps", b.max_v_mps, "m/s", {0, 1, true, false}, "forward speed limit (the Husky's top speed is 1 m/s)");
  s.number("max_w_radps", b.max_w_radps, "rad/s", positive(), "yaw-rate limit");
  s.number("max_acc_mps2", b.max_acc_mps2, "m/s^2", {0, 3, true, false}, "linear acceleration limit (at most 3)");
  s.number("max_wacc_radps2", b.max_wacc_radps2, "rad/s^2", positive(), "angular acceleration limit");
  s.number("wheel_base_m", b.wheel_base_m, "m", positive(), "track width (wheel travel in ODOMETRY)");
  s.boolean("odometry_errors", b.odometry_errors, "wheel odometry drifts (the ground truth does not)");
  s.number("odo_scale_error", b.odo_scale_error, "relative", any(), "distance scale error of the odometry (wheel radius)");
  s.number("odo_yaw_scale_error", b.odo_yaw_scale_error, "relative", any(), "turned-angle scale error of the odometry (track width)");
  s.number("odo_xy_std_mps", b.odo_xy_std_mps, "m per sqrt(s)", nonNegative(), "white noise on the distance while moving");
  s.number("odo_yaw_bias_radps", b.odo_yaw_bias_radps, "rad/s", any(), "yaw bias while moving");
  s.number("odo_yaw_std_radps", b.odo_yaw_std_radps, "rad per sqrt(s)", nonNegative(), "white noise on the yaw while moving");
  s.count("seed", b.seed, "integer", "seed of the odometry noise");
  s.scaledInt("cmd_timeout_s", p.husky.cmd_timeout_us, 1e6, "s (simulated)", {0, 10, true, false},
              "stop when no CMD_VEL arrived for this long (the dead-man)");
  s.scaledInt("publish_period_ms", p.husky.publish_period_us, 1e3, "ms (simulated)", {0, 10000, true, false},
              "period of GROUND_TRUTH_POSE, ODOMETRY, BASE_STATE");
  s.optionalNumber("start_x_m", p.start_x_m, "m", any(), "start pose x (unset: the world's start_x_m)");
  s.optionalNumber("start_y_m", p.start_y_m, "m", any(), "start pose y (unset: the world's start_y_m)");
  s.scaled("start_yaw_deg", p.start_yaw_rad, kDeg, "deg", any(), "start heading");
  s.check([&p] {
    if (p.start_x_m.has_value() != p.start_y_m.has_value())
      throw std::invalid_argument("give both start_x_m and start_y_m, or neither");
  });
}

void declareLeica(params::Schema& s, LeicaConfig& c) {
  s.section("leica", "The BLK360 trigger (ess-leica). The scan's resolution and noise are [scanner.terrestrial]'s, "
                     "its height [robot] terrestrial_height_m.");
  s.number("duration_s", c.duration_s, "s (simulated)", nonNegative(), "duration of one terrestrial scan (BLK360: about 3 min)");
  s.integer("sectors", c.sectors, "count", 1, 3600, "progress steps (the BLK360 turns through 12 sectors of 30 deg)");
  s.choice("format", c.format, {{"pcd", std::string("pcd")}},
           "scan file format: pcd, the organised scanner-frame grid with the pose (docs/scan-format.md)");
  s.count("seed", c.seed, "integer", "noise seed (request k uses seed + k)");
  s.number("moving_v_mps", c.moving_v_mps, "m/s", nonNegative(), "the base counts as moving above this speed");
  s.number("moving_w_radps", c.moving_w_radps, "rad/s", nonNegative(), "or above this turn rate");
}

void declareRenderer(params::Schema& s, NodesParams& p) {
  auto& c = p.renderer;
  s.section("renderer", "The off-screen renderer (ess-renderer): the LiDAR of [scanner.lidar] at [robot] lidar_height_m, "
                        "the camera of [camera], the map picture.");
  s.choice("lidar_backend", p.lidar_backend, {{"embree", LidarBackend::Embree}, {"egl", LidarBackend::Egl}},
           "ray tracing (~30 OS0-128 scans/s on one core) or EGL depth rendering (CFBORender sub-views sampled at the "
           "beams: for a machine with a GPU; ~2.4 scans/s on Mesa's software device; no range noise)");
  s.count("seed", p.renderer_seed, "integer", "seed of the LiDAR range noise");
  s.scaledInt("lidar_period_ms", c.lidar_period_us, 1e3, "ms (simulated)", {0, 60000, true, false}, "LiDAR period (100: 10 Hz)");
  s.scaledInt("camera_period_ms", c.camera_period_us, 1e3, "ms (simulated)", {0, 600000, false, false},
              "camera period, 0: no camera (CFBORender over EGL, ~50 ms a frame on Mesa's software device at 640 x 480 "
              "with 2x supersampling)");
  s.boolean("camera_png", c.camera_png, "PNG-compress CAMERA_IMAGE");
  s.scaledInt("map_period_s", c.map_period_us, 1e6, "s (simulated)", {0, 86400, false, false}, "period of RUN_DIR/map.png, 0: no picture");
}

void declareCamera(params::Schema& s, CameraParams& c) {
  s.section("camera", "The marker camera (CFBORender over EGL), looking along the base's +x.");
  s.integer("width", c.width, "pixels", 16, 8192, "image width");
  s.integer("height", c.height, "pixels", 16, 8192, "image height");
  s.number("hfov_deg", c.hfov_deg, "deg", {1, 170, true, true}, "horizontal field of view");
  s.number("x_m", c.x_m, "m", any(), "camera position in the base frame, forward");
  s.number("y_m", c.y_m, "m", any(), "camera position in the base frame, left");
  s.number("z_m", c.z_m, "m", any(), "camera position in the base frame, up");
  s.number("pitch_deg", c.pitch_deg, "deg", {-90, 90, false, false}, "camera pitch (down positive)");
  s.boolean("gray", c.gray, "mono8 instead of rgb8");
  s.integer("supersample", c.supersample, "count", 1, 4, "render at this multiple and average down (anti-aliasing)");
}

}  // namespace

void declare(params::Schema& s, NodesParams& p) {
  sim::declare(s, p.sensors);
  declareClock(s, p.clock);
  declareHusky(s, p);
  declareLeica(s, p.leica);
  declareRenderer(s, p);
  declareCamera(s, p.camera);
}

void NodesParams::applySensors() {
  husky.base.robot_radius_m = sensors.robot.footprint_radius_m;
  leica.sensor_height_m = sensors.robot.terrestrial_height_m;
  renderer.lidar_height_m = sensors.robot.lidar_height_m;
}

Eigen::Vector3d NodesParams::startPose(const Eigen::Vector2d& world_start) const {
  return {start_x_m.value_or(world_start.x()), start_y_m.value_or(world_start.y()), start_yaw_rad};
}

}  // namespace ess::nodes
