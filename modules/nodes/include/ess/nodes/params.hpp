#pragma once
// The processes' parameter file (params/deploy/nodes.ini) declared once: [clock], [husky], [leica],
// [renderer], [camera], [localization], [slam], [nav], [controller], [teleop], [planner], and the shared [robot], [scanner.terrestrial], [scanner.lidar] that it
// includes from params/robot.ini. Every simulated process reads the whole file, so a misspelled
// key in any section is an error naming FILE:LINE, and --print-params shows every effective value.

#include "ess/common/params.hpp"
#include "ess/localization/localizer.hpp"
#include "ess/nodes/bus.hpp"
#include "ess/nodes/controller.hpp"
#include "ess/nodes/nav.hpp"
#include "ess/nodes/planner.hpp"
#include "ess/nodes/naex_node.hpp"
#include "ess/nodes/teleop.hpp"
#include "ess/nodes/husky.hpp"
#include "ess/nodes/leica.hpp"
#include "ess/localization/localizer.hpp"
#include "ess/nodes/renderer.hpp"
#include "ess/nodes/slam_node.hpp"
#include "ess/sim/sensor_config.hpp"

#include <optional>
#include <string>

namespace ess::nodes {

enum class LidarBackend { Embree, Egl };

/// [camera]: the camera of the AprilTag markers (CFBORender), looking along the base's +x.
struct CameraParams {
  int width = 640, height = 480;  ///< pixels
  double hfov_deg = 60;           ///< horizontal field of view
  double x_m = 0.3, y_m = 0.0, z_m = 0.6;  ///< position in the base frame
  double pitch_deg = 0;           ///< down positive
  bool gray = false;              ///< mono8 instead of rgb8
  int supersample = 2;            ///< render at this multiple and average down
  /// camera (x right, y down, z forward) -> base_link: the same transform as render::forwardCamera.
  Eigen::Isometry3d inBase() const;
};

struct NodesParams {
  sim::SensorsConfig sensors;
  SimClockConfig clock;
  NodeClockConfig node_clock;    ///< [clock] source, wall_tick_ms: ess-nav, ess-controller, ess-teleop
  HuskyConfig husky;
  std::optional<double> start_x_m, start_y_m;  ///< default: the world's start
  double start_yaw_rad = 0;
  LeicaConfig leica;
  RendererConfig renderer;
  LidarBackend lidar_backend = LidarBackend::Embree;
  std::uint64_t renderer_seed = 1;
  CameraParams camera;
  localization::LocalizerConfig localization;  ///< [localization] (mounts from [robot] and [camera])
  SlamConfig slam;                             ///< [slam]: ess-slam
  NavConfig nav;                 ///< [nav] (ess-nav)
  NaexConfig naex;               ///< [exploration] (the Naex-like baseline; its grid and margin are [nav]'s)
  ControllerConfig controller;   ///< [controller] (ess-controller; its pad mapping is [teleop]'s)
  TeleopConfig teleop;           ///< [teleop] (ess-teleop)
  PlannerConfig planner;         ///< [planner] (ess-planner; its LiDAR mount is [robot]'s)
  std::string teleop_device = "/dev/input/js0";

  /// [localization] with the mounts of [robot] (LiDAR) and [camera], for ess-slam.
  localization::LocalizerConfig localizer() const;
  /// The values [robot] and [scanner.*] give the processes (collision radius, mount heights), and
  /// [clock] source to ess-nav, ess-controller and ess-teleop.
  void applySensors();
  /// The start pose: [husky] start_* or the world's start.
  Eigen::Vector3d startPose(const Eigen::Vector2d& world_start) const;
};

void declare(params::Schema& s, NodesParams& p);

}  // namespace ess::nodes
