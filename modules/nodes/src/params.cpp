#include "ess/nodes/params.hpp"

#include <cmath>

namespace ess::nodes {
namespace {
constexpr double kDeg = M_PI / 180.0;
using params::any;
using params::nonNegative;
using params::positive;

void declareClock(params::Schema& s, SimClockConfig& c, NodeClockConfig& n) {
  s.section("clock", "The simulation clock (ess-husky --clock), and where ess-nav, ess-controller and ess-teleop take "
                     "their time from.");
  s.choice("source", n.source, {{"sim", ClockSource::Sim}, {"wall", ClockSource::Wall}},
           "ess-nav, ess-controller, ess-teleop: sim follows SIM_CLOCK (the simulator); wall is the system's steady "
           "clock (the field, no SIM_CLOCK; their --clock-source overrides it)");
  s.scaledInt("wall_tick_ms", n.wall_tick_us, 1000, "ms (wall)", {0, 1000, true, false}, "the wall clock's tick period (source wall)");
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
  s.boolean("slip", b.slip, "wheel slip events (with odometry_errors): while accelerating or turning hard a wheel "
                            "reports more travel than it made; the ground truth is unchanged");
  s.number("slip_min_acc_mps2", b.slip_min_acc_mps2, "m/s^2", nonNegative(), "|linear acceleration| from which a slip may start");
  s.number("slip_min_w_radps", b.slip_min_w_radps, "rad/s", nonNegative(), "or |yaw rate| from which a slip may start");
  s.number("slip_rate_hz", b.slip_rate_hz, "1/s", nonNegative(), "slip events per second while a condition holds (Poisson)");
  s.number("slip_duration_s", b.slip_duration_s, "s (simulated)", nonNegative(), "length of one slip event");
  s.number("slip_max_fraction", b.slip_max_fraction, "relative", {0, 1, true, true},
           "per event the slipping wheel reports (1 + U(0, this)) times its true travel");
  s.count("seed", b.seed, "integer", "seed of the odometry noise and of the slip events");
  s.scaledInt("cmd_timeout_s", p.husky.cmd_timeout_us, 1e6, "s (simulated)", {0, 10, true, false},
              "stop when no CMD_VEL arrived for this long (the dead-man)");
  s.scaledInt("teleop_priority_s", p.husky.teleop_priority_us, 1e6, "s (simulated)", {0, 10, true, false},
              "after a CMD_VEL from source teleop, the others are ignored this long (the operator overrides the autonomy)");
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
  s.choice("pose_source", c.pose_source, {{"localization", LeicaPoseSource::Localization}, {"ground_truth", LeicaPoseSource::GroundTruth}},
           "the pose written with a scan: localization (LOCALIZATION_POSE, the robot's estimate; pose_kind estimated) "
           "or ground_truth (GROUND_TRUTH_POSE, simulator tests only; pose_kind ground_truth). The simulated scanner "
           "always scans where it truly stands");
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

void declareNav(params::Schema& s, NavConfig& c) {
  s.section("nav", "The navigation (ess-nav, Sec. 2.5, 2.6): the traversability grid from LIDAR_SCAN placed with "
                   "LOCALIZATION_POSE, the global path, MRPT's reactive navigation, stuck detection. Its robot radius is "
                   "[robot] footprint_radius_m, the LiDAR's mount [robot] lidar_height_m.");
  s.number("resolution_m", c.grid.resolution_m, "m", {0.02, 1, false, false}, "grid cell edge");
  s.number("floor_tolerance_m", c.grid.floor_tolerance_m, "m", nonNegative(), "points lower than the floor by more are reflections: dropped");
  s.number("max_step_m", c.grid.max_step_m, "m", positive(), "a height difference between neighbouring cells above this is an obstacle");
  s.number("max_obstacle_z_m", c.grid.max_obstacle_z_m, "m", positive(), "points higher above the floor do not block (the robot passes under)");
  s.number("max_range_m", c.grid.max_range_m, "m", positive(), "the local grid's radius around the LiDAR");
  s.number("clear_min_range_m", c.grid.clear_min_range_m, "m", nonNegative(),
           "a cell nearer to the LiDAR that shows only floor does not clear a known obstacle (its vertical field of view "
           "does not reach max_obstacle_z_m above it: an arm overhanging the aisle stays an obstacle); 0: any");
  s.number("path_margin_m", c.planner.extra_margin_m, "m", nonNegative(), "the path keeps this much more than the robot radius from obstacles (room to manoeuvre)");
  s.number("cost_distance_m", c.planner.cost_distance_m, "m", nonNegative(), "the path's extra cost fades out at this clearance beyond the robot radius");
  s.number("cost_weight", c.planner.cost_weight, "factor", nonNegative(), "extra cost of a step at the robot radius from an obstacle (0: shortest path)");
  s.number("footprint_length_m", c.reactive.footprint_length_m, "m", positive(), "the PTGs' robot rectangle, length (Husky: 0.99)");
  s.number("footprint_width_m", c.reactive.footprint_width_m, "m", positive(), "and width (Husky: 0.67)");
  s.number("footprint_margin_m", c.reactive.footprint_margin_m, "m", nonNegative(),
           "the rectangle widened by this on both sides (the simulated base collides as a disc of [robot] footprint_radius_m)");
  s.number("max_v_mps", c.reactive.max_v_mps, "m/s", {0, 1, true, false}, "reactive navigation's top speed (Husky: 1)");
  s.number("max_w_degps", c.reactive.max_w_degps, "deg/s", positive(), "reactive navigation's top turn rate");
  s.number("ref_distance_m", c.reactive.ref_distance_m, "m", {0.5, 20, false, false}, "obstacles beyond this are not considered (PTG range)");
  s.number("ptg_resolution_m", c.reactive.ptg_resolution_m, "m", {0.01, 0.5, false, false}, "the PTGs' collision-grid cell");
  s.integer("num_paths", c.reactive.num_paths, "count", 5, 1000, "trajectories per PTG");
  s.number("waypoint_spacing_m", c.reactive.waypoint_spacing_m, "m", positive(), "the global path is handed to MRPT sampled at this spacing");
  s.number("align_start_deg", c.assist.align_start_deg, "deg", {1, 179, false, false},
           "MRPT's waypoint this far off the heading: turn on the spot first (its forward arcs loop toward it)");
  s.number("align_stop_deg", c.assist.align_stop_deg, "deg", {0.5, 90, false, false}, "the turn on the spot ends within this of the waypoint's bearing");
  s.number("turn_rate_radps", c.assist.turn_rate_radps, "rad/s", positive(), "the turn on the spot's top rate");
  s.number("backup_distance_m", c.assist.backup_distance_m, "m", positive(),
           "no forward arc and no turn free: back up straight this far at most (while the rear is free)");
  s.number("backup_speed_mps", c.assist.backup_speed_mps, "m/s", {0, 1, true, false}, "backing up's speed");
  s.number("final_approach_m", c.assist.final_approach_m, "m", nonNegative(),
           "this near the goal, with the straight way free: turn toward it, then drive straight (0: MRPT to the end)");
  s.number("final_speed_mps", c.assist.final_speed_mps, "m/s", {0, 1, true, false}, "the final approach's top speed (slower nearer)");
  s.integer("max_backups", c.assist.max_backups, "count", 0, 100, "backing up at most this often per goal (then the stuck detection decides)");
  s.number("tolerance_m", c.default_tolerance_m, "m", positive(), "a goal without its own tolerance is reached within this");
  s.integer("min_map_sweeps", c.min_map_sweeps, "count", 0, 100000,
            "a goal that comes before the map holds this many LiDAR sweeps (just started: a respawn, --resume) is not "
            "judged yet: no status, the controller sends it again");
  s.number("stuck_time_s", c.progress.stuck_time_s, "s (simulated)", positive(), "no progress for this long while driving: FAILED (stuck)");
  s.number("progress_m", c.progress.progress_m, "m", positive(), "what counts as progress (closer to the goal, or moved)");
  s.number("checkpoint_spacing_m", c.progress.checkpoint_spacing_m, "m", positive(), "a safe checkpoint every this much driven path");
  s.scaledInt("stale_pose_ms", c.stale_pose_us, 1e3, "ms (simulated)", {1, 10000, false, false}, "no LOCALIZATION_POSE for this long: stop and hold");
  s.scaledInt("control_period_ms", c.control_period_us, 1e3, "ms (simulated)", {1, 1000, false, false}, "reactive navigation step period");
  s.scaledInt("replan_period_ms", c.replan_period_us, 1e3, "ms (simulated)", {1, 60000, false, false}, "the path is checked against the map this often");
  s.number("approach_timeout_s", c.approach_timeout_s, "s (simulated)", positive(),
           "the distance to go along the path not shorter by progress_m in this long: FAILED (stuck; moving without coming closer)");
  s.number("goal_timeout_s", c.goal_timeout_s, "s (simulated)", positive(), "a goal not reached in this long: FAILED (timeout)");
  s.scaledInt("cmd_timeout_ms", c.cmd_timeout_us, 1e3, "ms (simulated)", {1, 1000, false, false}, "CMD_VEL's dead-man");
}

void declareNaex(params::Schema& s, NaexConfig& c) {
  auto& e = c.explorer;
  auto& f = e.frontier;
  s.section("exploration", "The Naex-like baseline (thesis Sec. 2.6, 4.1; issue #15 item 3): continuous LiDAR-only frontier "
                    "exploration driving ess-nav, and the 2 cm point map of the LiDAR scans placed at LOCALIZATION_POSE. "
                    "Its traversability grid and robot margin are [nav]'s.");
  s.integer("min_cluster_cells", f.min_cluster_cells, "cells", 1, 100000, "frontier clusters smaller than this are ignored");
  s.number("goal_search_m", f.goal_search_m, "m", positive(), "a cluster's goal: the reachable cell within this of one of its cells nearest to its centroid");
  s.number("cost_offset_m", f.cost_offset_m, "m", positive(), "score = cells^reward_exponent / (path + this)");
  s.number("reward_exponent", f.reward_exponent, "1", positive(), "the reward is the cluster's size to this power");
  s.number("ignore_radius_m", f.ignore_radius_m, "m", nonNegative(), "frontier cells this near a visited or failed goal are dropped");
  s.number("min_goal_distance_m", f.min_goal_distance_m, "m", nonNegative(), "a goal nearer than this to the robot is not taken");
  s.number("goal_timeout_s", e.goal_timeout_s, "s (simulated)", positive(), "a goal not reached in this long is cancelled and the next taken");
  s.number("replan_period_s", e.replan_period_s, "s (simulated)", positive(), "the frontiers are recomputed this often while a goal is followed");
  s.number("goal_tolerance_m", e.goal_tolerance_m, "m", positive(), "a frontier goal is reached within this");
  s.number("checkpoint_spacing_m", e.checkpoint_spacing_m, "m", positive(), "own checkpoints along the path (stuck without ess-nav's checkpoint: back to the previous)");
  s.number("max_path_m", e.max_path_m, "m", nonNegative(), "exploration budget: path driven, then back to the start (0: none)");
  s.number("max_time_s", e.max_time_s, "s (simulated)", nonNegative(), "exploration budget: time, then back to the start (0: none)");
  s.integer("return_attempts", e.return_attempts, "count", 1, 100, "the way back to the start is tried this often");
  s.number("reverse_s", e.reverse_s, "s (simulated)", nonNegative(), "stuck: first this long in reverse (CMD_VEL while ess-nav is idle), then to the previous checkpoint (0: no reversing)");
  s.number("reverse_mps", e.reverse_mps, "m/s", {0, 1, true, false}, "the reversing speed");
  s.number("start_tolerance_m", e.start_tolerance_m, "m", positive(), "back at the start within this");
  s.number("map_voxel_m", c.map_voxel_m, "m", positive(), "the point map's voxel: one point (the centroid) per voxel (the thesis: 0.02)");
  s.number("map_min_range_m", c.map_min_range_m, "m", nonNegative(), "LiDAR returns nearer than this are not mapped");
  s.number("map_max_range_m", c.map_max_range_m, "m", positive(), "nor farther than this");
  s.number("map_min_z_m", c.map_min_z_m, "m (world z)", any(), "returns lower than this are not mapped (e.g. 0.05: the floor, which the check never uses; default: everything)");
  s.integer("map_every_n", c.map_every_n, "count", 1, 1000, "every n-th placed scan goes into the point map (all go into the grid)");
  s.boolean("fill_free_columns", c.fill_free_columns, "the frontier grid also takes as free the unknown cells a LiDAR column's rays passed over at floor level (up to its nearest obstacle return, else its farthest floor return; within [nav] max_range_m): the floor between the rings and under the robot");
  s.number("step_period_s", c.step_period_s, "s (simulated)", positive(), "the explorer decides this often");
}

void declareController(params::Schema& s, ControllerConfig& c) {
  s.section("controller", "The mission-state controller (ess-controller, Sec. 3.5.1, Fig. 3.8).");
  s.boolean("start_is_sp", c.mission.start_is_sp, "the start is a scanning position (IDLE -> SCANNING)");
  s.number("reach_timeout_s", c.mission.reach_timeout_s, "s (simulated)", positive(), "MOVING this long: scan where it stands");
  s.number("go_back_timeout_s", c.mission.go_back_timeout_s, "s (simulated)", positive(), "GOING BACK this long: scan where it stands");
  s.number("experiment_timeout_s", c.mission.experiment_timeout_s, "s (simulated)", positive(), "then back to the start (END OF EXPERIMENT)");
  s.integer("max_sps", c.mission.max_sps, "count", 1, 10000, "scans in all, then back to the start");
  s.boolean("autostart", c.autostart, "start once a LOCALIZATION_POSE arrived (else --start or button B)");
  s.number("goal_tolerance_m", c.goal_tolerance_m, "m", positive(), "the SPs' tolerance in NAV_GOAL");
  s.number("retry_s", c.retry_s, "s (simulated)", positive(), "an unanswered next-SP or scan request, and a goal NAV_STATUS stays silent about (a restarted ess-nav), is sent again after this");
  s.number("stopped_v_mps", c.stopped_v_mps, "m/s", positive(), "the base stands still at or below this speed (keep <= [leica] moving_v_mps)");
  s.number("stopped_w_radps", c.stopped_w_radps, "rad/s", positive(), "and at or below this turn rate (keep <= [leica] moving_w_radps)");
  s.number("stop_wait_s", c.stop_wait_s, "s (simulated)", nonNegative(), "a scan is asked once the base stands still, or after this long anyway (0: at once)");
  s.integer("scan_retries", c.scan_retries, "count", 0, 100, "a refused scan is asked again this often, then counted (noted)");
  s.number("state_period_s", c.state_period_s, "s (simulated)", positive(), "MISSION_STATE period (and on every transition)");
}

void declareTeleop(params::Schema& s, NodesParams& p) {
  auto& c = p.teleop;
  s.section("teleop", "The operator's game pad (ess-teleop, Sec. 3.5.2): an Xbox 360 pad under the Linux joystick interface.");
  s.text("device", p.teleop_device, "the joystick device");
  s.number("max_v_mps", c.pad.max_v_mps, "m/s", {0, 1, false, false}, "speed at full stick");
  s.number("max_w_radps", c.pad.max_w_radps, "rad/s", nonNegative(), "turn rate at full stick");
  s.number("deadzone", c.pad.deadzone, "fraction", {0, 1, false, true}, "stick deflection below this is 0");
  s.scaledInt("cmd_period_ms", c.cmd_period_us, 1e3, "ms (simulated)", {1, 1000, false, false}, "CMD_VEL period while driving or holding");
  s.scaledInt("state_period_ms", c.state_period_us, 1e3, "ms (simulated)", {1, 10000, false, false}, "TELEOP period (and on every change)");
}

void declarePlanner(params::Schema& s, PlannerConfig& c) {
  s.section("planner", "The online ESS planner (ess-planner, Sec. 3.4): the mission of params/ess.ini on the robot. LiDAR "
                       "sweeps are placed at LOCALIZATION_POSE with the [robot] LiDAR mount and integrated one per [offline] "
                       "lidar_spacing_m of travel (as ess-offline) plus one at each SP.");
  s.integer("point_stride", c.point_stride, "count", 1, 1024, "every n-th return of an integrated sweep goes into the dynamic model (1: all)");
  s.scaledInt("pose_max_gap_ms", c.pose_max_gap_us, 1e3, "ms (simulated)", {1, 10000, false, false},
              "a sweep is placed between two localization poses at most this far apart, or at one this close to its time; else dropped");
  s.integer("max_pending_scans", c.max_pending_scans, "count", 1, 1000, "sweeps waiting for their localization pose (the oldest beyond are dropped)");
  s.number("sp_tolerance_m", c.sp_tolerance_m, "m", positive(),
           "a scan farther than this from its SP is noted (stuck, timeout); the start scan is the first SP's within it");
  s.number("trail_spacing_m", c.trail_spacing_m, "m", positive(), "the driven path in sps.png: one point per this much travel");
  s.integer("state_every_sweeps", c.state_every_sweeps, "count", 0, 100000,
            "planner.state (what a respawned planner goes on from) is also written after this many integrated sweeps (0: only at "
            "SPs and replies)");
}

}  // namespace

void declare(params::Schema& s, NodesParams& p) {
  sim::declare(s, p.sensors);
  declareClock(s, p.clock, p.node_clock);
  declareHusky(s, p);
  declareLeica(s, p.leica);
  declareRenderer(s, p);
  declareCamera(s, p.camera);
  declareNav(s, p.nav);
  declareNaex(s, p.naex);
  declareController(s, p.controller);
  declareTeleop(s, p);
  declarePlanner(s, p.planner);
  localization::declare(s, p.localization);
  declare(s, p.slam);
}

Eigen::Isometry3d CameraParams::inBase() const {
  // Camera axes in the base frame: z (forward) = +x, x (right) = -y, y (down) = -z; then pitch.
  Eigen::Matrix3d R;
  R.col(0) = -Eigen::Vector3d::UnitY();
  R.col(1) = -Eigen::Vector3d::UnitZ();
  R.col(2) = Eigen::Vector3d::UnitX();
  Eigen::Isometry3d p = Eigen::Isometry3d::Identity();
  p.linear() = Eigen::AngleAxisd(pitch_deg * kDeg, Eigen::Vector3d::UnitY()).toRotationMatrix() * R;
  p.translation() = Eigen::Vector3d(x_m, y_m, z_m);
  return p;
}

localization::LocalizerConfig NodesParams::localizer() const {
  localization::LocalizerConfig c = localization;
  localization::setMounts(c, sensors.robot);
  localization::setCameraMount(c, camera.x_m, camera.y_m, camera.z_m, camera.pitch_deg);
  return c;
}

void NodesParams::applySensors() {
  husky.base.robot_radius_m = sensors.robot.footprint_radius_m;
  husky.base.robot_length_m = sensors.robot.footprint_length_m;  // the simulated base collides as its rectangle
  husky.base.robot_width_m = sensors.robot.footprint_width_m;
  leica.sensor_height_m = sensors.robot.terrestrial_height_m;
  renderer.lidar_height_m = sensors.robot.lidar_height_m;
  localization::setMounts(localization, sensors.robot);
  localization.base_T_camera = camera.inBase();
  nav.lidar_height_m = sensors.robot.lidar_height_m;
  nav.planner.robot_radius_m = sensors.robot.footprint_radius_m;
  controller.pad = teleop.pad;
  nav.clock = controller.clock = teleop.clock = node_clock;
  planner.base_T_lidar = Eigen::Isometry3d::Identity();
  planner.base_T_lidar.translation() = Eigen::Vector3d(sensors.robot.lidar_x_m, sensors.robot.lidar_y_m, sensors.robot.lidar_height_m);
  naex.lidar_height_m = nav.lidar_height_m;
  naex.grid = nav.grid;
  naex.planner = nav.planner;
  naex.clock = node_clock;
}

Eigen::Vector3d NodesParams::startPose(const Eigen::Vector2d& world_start) const {
  return {start_x_m.value_or(world_start.x()), start_y_m.value_or(world_start.y()), start_yaw_rad};
}

}  // namespace ess::nodes
