#include "ess/navigation/reactive.hpp"

#include <mrpt/config/CConfigFileMemory.h>
#include <mrpt/kinematics/CVehicleVelCmd_DiffDriven.h>
#include <mrpt/maps/CSimplePointsMap.h>
#include <mrpt/nav/reactive/CReactiveNavigationSystem.h>
#include <mrpt/nav/reactive/CRobot2NavInterface.h>
#include <mrpt/nav/reactive/TWaypoint.h>
#include <mrpt/system/datetime.h>

#include <cmath>
#include <sstream>
#include <stdexcept>

namespace ess::navigation {

void ReactiveConfig::checkValid() const {
  auto pos = [](double v, const char* n) {
    if (!(std::isfinite(v) && v > 0)) throw std::invalid_argument(std::string("reactive: ") + n + " must be > 0");
  };
  pos(footprint_length_m, "footprint_length_m");
  pos(footprint_width_m, "footprint_width_m");
  if (!(std::isfinite(footprint_margin_m) && footprint_margin_m >= 0)) throw std::invalid_argument("reactive: footprint_margin_m must be >= 0");
  pos(max_v_mps, "max_v_mps");
  pos(max_w_degps, "max_w_degps");
  pos(ref_distance_m, "ref_distance_m");
  pos(ptg_resolution_m, "ptg_resolution_m");
  pos(waypoint_spacing_m, "waypoint_spacing_m");
  pos(goal_tolerance_m, "goal_tolerance_m");
  if (num_paths < 5 || num_paths > 1000) throw std::invalid_argument("reactive: num_paths must be in [5, 1000]");
}

std::vector<Eigen::Vector2d> sampleWaypoints(const std::vector<Eigen::Vector2d>& path, double spacing_m) {
  std::vector<Eigen::Vector2d> out;
  if (path.empty()) return out;
  double acc = 0;
  for (std::size_t k = 1; k < path.size(); ++k) {
    acc += (path[k] - path[k - 1]).norm();
    if (acc >= spacing_m && k + 1 < path.size()) {
      out.push_back(path[k]);
      acc = 0;
    }
  }
  out.push_back(path.back());
  return out;
}

void obstaclesAround(const Grid& grid, const Eigen::Vector3d& pose, double radius_m, std::vector<Eigen::Vector2f>& out) {
  out.clear();
  if (!grid.inside(pose.head<2>())) return;
  const double c = std::cos(pose.z()), s = std::sin(pose.z()), r2 = radius_m * radius_m;
  const int k = static_cast<int>(std::ceil(radius_m / grid.resolution()));
  const int i0 = grid.ix(pose.x()), j0 = grid.iy(pose.y()), nx = grid.nx(), ny = grid.ny();
  auto obstacle = [&](int i, int j) { return i >= 0 && j >= 0 && i < nx && j < ny && grid.at(i, j) == Cell::Obstacle; };
  for (int j = std::max(0, j0 - k); j <= std::min(ny - 1, j0 + k); ++j)
    for (int i = std::max(0, i0 - k); i <= std::min(nx - 1, i0 + k); ++i) {
      if (grid.at(i, j) != Cell::Obstacle) continue;
      // The grid's border counts as open: an obstacle there is a boundary.
      const bool interior = i > 0 && j > 0 && i + 1 < nx && j + 1 < ny && obstacle(i - 1, j) && obstacle(i + 1, j) &&
                            obstacle(i, j - 1) && obstacle(i, j + 1);
      if (interior) continue;
      const Eigen::Vector2d d = grid.centre(i, j) - pose.head<2>();
      if (d.squaredNorm() > r2) continue;
      out.emplace_back(static_cast<float>(c * d.x() + s * d.y()), static_cast<float>(-s * d.x() + c * d.y()));
    }
}

namespace {

/// The robot as MRPT's navigator sees it: the inputs of the current step and a command sink.
class PlainRobot : public mrpt::nav::CRobot2NavInterface {
 public:
  ReactiveInput in;
  double cmd_v = 0, cmd_w = 0;
  bool blocked = false, ended = false, error = false;

  bool getCurrentPoseAndSpeeds(mrpt::math::TPose2D& pose, mrpt::math::TTwist2D& vel, mrpt::system::TTimeStamp& stamp,
                               mrpt::math::TPose2D& odo, std::string& frame_id) override {
    pose = mrpt::math::TPose2D(in.pose.x(), in.pose.y(), in.pose.z());
    const double c = std::cos(in.pose.z()), s = std::sin(in.pose.z());
    vel = mrpt::math::TTwist2D(in.v_mps * c, in.v_mps * s, in.w_radps);
    // MRPT wants a timestamp; it only feeds the delay model (off) and the obstacles' age check.
    stamp = mrpt::system::now();
    odo = pose;
    frame_id = "map";
    return true;
  }
  bool changeSpeeds(const mrpt::kinematics::CVehicleVelCmd& c) override {
    cmd_v = c.getVelCmdElement(0);
    cmd_w = c.getVelCmdElement(1);
    return true;
  }
  bool changeSpeedsNOP() override { return true; }
  bool stop(bool) override {
    cmd_v = cmd_w = 0;
    return true;
  }
  mrpt::kinematics::CVehicleVelCmd::Ptr getEmergencyStopCmd() override { return getStopCmd(); }
  mrpt::kinematics::CVehicleVelCmd::Ptr getStopCmd() override {
    auto c = std::make_shared<mrpt::kinematics::CVehicleVelCmd_DiffDriven>();
    c->setToStop();
    return c;
  }
  bool senseObstacles(mrpt::maps::CSimplePointsMap& obs, mrpt::system::TTimeStamp& stamp) override {
    obs.clear();
    obs.reserve(in.obstacles.size());
    for (const auto& p : in.obstacles) obs.insertPoint(p.x(), p.y(), 0.5f);
    stamp = mrpt::system::now();
    return true;
  }
  void sendNavigationEndEvent() override { ended = true; }
  void sendNavigationEndDueToErrorEvent() override { error = true; }
  void sendWaySeemsBlockedEvent() override { blocked = true; }
  void sendCannotGetCloserToBlockedTargetEvent() override { blocked = true; }
  double getNavigationTime() override { return in.time_s - t0_; }
  void resetNavigationTimer() override { t0_ = in.time_s; }

 private:
  double t0_ = 0;
};

/// MRPT's navigator without its time loggers (which print their statistics when destroyed).
class QuietNavigator : public mrpt::nav::CReactiveNavigationSystem {
 public:
  explicit QuietNavigator(mrpt::nav::CRobot2NavInterface& robot) : CReactiveNavigationSystem(robot, false, false) {
    m_timlog_delays.enable(false);
    m_navProfiler.enable(false);
    m_timelogger.enable(false);
  }
};

std::string configText(const ReactiveConfig& c) {
  const double hl = c.footprint_length_m / 2, hw = c.footprint_width_m / 2 + c.footprint_margin_m;
  std::ostringstream o;
  o << "[CAbstractNavigator]\n"
       "dist_to_target_for_sending_event = 0\n"
       "alarm_seems_not_approaching_target_timeout = 1e6\n"  // our own stuck detection decides
       "dist_check_target_is_blocked = 1.0\n"
       "hysteresis_check_target_is_blocked = 5\n"
       "[CWaypointsNavigator]\n"
       "max_distance_to_allow_skip_waypoint = -1\n"
       "min_timesteps_confirm_skip_waypoints = 1\n"
       "waypoint_angle_tolerance = 5.0\n"
       "multitarget_look_ahead = 0\n"
       "[CAbstractPTGBasedReactive]\n"
    << "robotMax_V_mps = " << c.max_v_mps << "\nrobotMax_W_degps = " << c.max_w_degps << "\n"
    << "holonomic_method = CHolonomicFullEval\n"
       "motion_decider_method = CMultiObjMotionOpt_Scalarization\n"
    << "ref_distance = " << c.ref_distance_m << "\n"
       "secure_distance_start = 0.05\nsecure_distance_end = 0.15\nuse_delays_model = false\n"
       "max_distance_predicted_actual_path = 0.15\n"
       // PTG continuations (NOP commands) are never taken: MRPT predicts them with the wall clock,
       // which is not the simulated time; every step sends a fresh command instead.
       "min_normalized_free_space_for_ptg_continuation = 2.0\n"
       // The exact clearance diagram is not computed: it cost most of the step (every obstacle
       // against every path), and nothing here reads it (CHolonomicFullEval in MRPT 2.5 does
       // not, and no score formula below names a clearance).
       "enable_obstacle_filtering = false\nevaluate_clearance = " << (c.evaluate_clearance ? "true" : "false") << "\n"
       "[CHolonomicFullEval]\n"
       "factorWeights = [0.25 0.1 1 0.05 0.5 1 1]\nfactorNormalizeOrNot = [0 0 0 0 1 1 0]\n"
       "TOO_CLOSE_OBSTACLE = 0.15\nTARGET_SLOW_APPROACHING_DISTANCE = 1.0\nOBSTACLE_SLOW_DOWN_DISTANCE = 0.15\n"
       "HYSTERESIS_SECTOR_COUNT = 5\nLOG_SCORE_MATRIX = false\nclearance_threshold_ratio = 0.10\n"
       "gap_width_ratio_threshold = 0.20\nPHASE_COUNT = 2\nPHASE1_FACTORS = [1 2 3]\nPHASE1_THRESHOLD = 0.5\n"
       "PHASE2_FACTORS = [2 0 4]\nPHASE2_THRESHOLD = 0.5\n"
       "[CMultiObjectiveMotionOptimizerBase]\n"
       "score1_name = target_distance\n"
       "score1_formula = var effective_trg_d_norm := max(0,target_d_norm-move_cur_d); "
       "if(collision_free_distance>effective_trg_d_norm, 1/(1+effective_trg_d_norm^2), 0)\n"
       "score2_name = collision_free_distance_score\n"
       "score2_formula = var effective_trg_d_norm := max(0,target_d_norm-move_cur_d); "
       "if (collision_free_distance>(effective_trg_d_norm+0.05), 1.0, collision_free_distance)\n"
       "score3_name = euclidean_nearness\nscore3_formula = 1/(1+dist_eucl_min^2)\n"
       "score4_name = hysteresis_score\nscore4_formula = hysteresis\n"
       "score5_name = path_index_near_target\n"
       "score5_formula = var dif:=abs(target_k-move_k); if (dif>(num_paths/2)) { dif:=num_paths-dif; }; "
       "exp(-abs(dif / (num_paths/10.0)));\n"
       "score6_name = ptg_priority_score\nscore6_formula = ptg_priority\n"
       "scores_to_normalize = target_distance\n"
       "[CMultiObjMotionOpt_Scalarization]\n"
       "scalar_score_formula = ptg_priority_score*(0.3*target_distance + 0.5*collision_free_distance_score + "
       "8.0*euclidean_nearness + 0.1*hysteresis_score + 0.2*path_index_near_target)\n"
       "[CReactiveNavigationSystem]\n"
       "min_obstacles_height = 0\nmax_obstacles_height = 10\nPTG_COUNT = 2\n";
  // Forward circular arcs and the "alpha" trajectories (which turn on the spot toward a target
  // behind). MRPT's demo adds backward arcs (C, K = -1); with them the Husky drove long stretches
  // backwards and dithered between forward and backward near its goal, so they are left out.
  const char* types[] = {"CPTG_DiffDrive_C", "CPTG_DiffDrive_alpha"};
  for (int i = 0; i < 2; ++i) {
    o << "PTG" << i << "_Type = " << types[i] << "\nPTG" << i << "_resolution = " << c.ptg_resolution_m << "\nPTG" << i
      << "_refDistance = " << c.ref_distance_m << "\nPTG" << i << "_num_paths = " << c.num_paths << "\nPTG" << i
      << "_v_max_mps = " << c.max_v_mps << "\nPTG" << i << "_w_max_dps = " << c.max_w_degps << "\n";
  }
  o << "PTG0_K = 1.0\nPTG0_score_priority = 1.0\n"
       "PTG1_cte_a0v_deg = 57\nPTG1_cte_a0w_deg = 57\nPTG1_score_priority = 1.0\n";
  o << "RobotModel_shape2D_xs = " << -hl << " " << hl << " " << hl << " " << -hl << "\n"
    << "RobotModel_shape2D_ys = " << hw << " " << hw << " " << -hw << " " << -hw << "\n";
  return o.str();
}

}  // namespace

struct ReactiveFollower::Impl {
  PlainRobot robot;
  std::unique_ptr<QuietNavigator> nav;
  bool following = false;
  ReactiveState last = ReactiveState::Idle;
  std::string error;
};

ReactiveFollower::ReactiveFollower(const ReactiveConfig& cfg) : cfg_(cfg), impl_(std::make_unique<Impl>()) {
  cfg_.checkValid();
  impl_->nav = std::make_unique<QuietNavigator>(impl_->robot);
  // The core never prints: MRPT's own messages are off (a failed step shows as the NAV_ERROR
  // state, read below). MRPT 2.5 throws from its first step(s) while compiling the score formulas
  // on a candidate without a target in its PTG's domain ("Undefined symbol target_d_norm"); the
  // waypoint navigator goes on with the next step.
  impl_->nav->logging_enable_console_output = false;
  impl_->robot.logging_enable_console_output = false;
  impl_->nav->setMinLoggingLevel(mrpt::system::LVL_ERROR);
  impl_->robot.setMinLoggingLevel(mrpt::system::LVL_ERROR);
  mrpt::config::CConfigFileMemory ini(configText(cfg_));
  impl_->nav->loadConfigFile(ini);
  // The PTGs' collision grids are computed in memory, never read from or written to a cache
  // file (MRPT's default is the working directory; the INI key is not read by MRPT 2.5): a path
  // under /proc cannot be created, so loading and saving both fail quietly.
  impl_->nav->params_abstract_ptg_navigator.ptg_cache_files_directory = "/proc/self/ess-no-ptg-cache";
  impl_->nav->initialize();
}

ReactiveFollower::~ReactiveFollower() = default;

void ReactiveFollower::follow(const std::vector<Eigen::Vector2d>& path, double tolerance_m) {
  const double tol = tolerance_m > 0 ? tolerance_m : cfg_.goal_tolerance_m;
  waypoints_ = sampleWaypoints(path, cfg_.waypoint_spacing_m);
  // The robot's own position is not a waypoint to reach.
  if (waypoints_.size() > 1 && !path.empty() && (waypoints_.front() - path.front()).norm() < 0.5 * cfg_.waypoint_spacing_m)
    waypoints_.erase(waypoints_.begin());
  mrpt::nav::TWaypointSequence seq;
  for (std::size_t k = 0; k < waypoints_.size(); ++k) {
    const bool last = k + 1 == waypoints_.size();
    seq.waypoints.emplace_back(waypoints_[k].x(), waypoints_[k].y(), last ? tol : std::max(tol, 0.5 * cfg_.waypoint_spacing_m), !last);
  }
  impl_->robot.ended = impl_->robot.error = false;
  impl_->error.clear();
  if (impl_->nav->getCurrentState() == mrpt::nav::CAbstractNavigator::NAV_ERROR) impl_->nav->resetNavError();
  impl_->nav->navigateWaypoints(seq);
  impl_->following = true;
  impl_->last = ReactiveState::Navigating;
}

void ReactiveFollower::cancel() {
  if (impl_->following) impl_->nav->cancel();
  impl_->following = false;
  impl_->last = ReactiveState::Idle;
  impl_->robot.cmd_v = impl_->robot.cmd_w = 0;
}

ReactiveState ReactiveFollower::state() const { return impl_->last; }

int ReactiveFollower::currentWaypoint() const {
  if (!impl_->following) return -1;
  return impl_->nav->getWaypointNavStatus().waypoint_index_current_goal;
}

ReactiveOutput ReactiveFollower::step(const ReactiveInput& in) {
  ReactiveOutput out;
  auto& r = impl_->robot;
  r.in = in;
  if (!impl_->following) {
    out.state = impl_->last;
    return out;
  }
  r.blocked = false;
  try {
    impl_->nav->navigationStep();
  } catch (const std::exception& e) {
    impl_->error = e.what();
    r.error = true;
  }
  out.blocked = r.blocked;
  const auto st = impl_->nav->getCurrentState();
  if (st == mrpt::nav::CAbstractNavigator::NAV_ERROR || r.error) {
    impl_->following = false;
    impl_->last = ReactiveState::Failed;
    out.error = impl_->error.empty() ? impl_->nav->getErrorReason().error_msg : impl_->error;
    if (out.error.empty()) out.error = "navigation error";
    r.cmd_v = r.cmd_w = 0;
  } else if (st == mrpt::nav::CAbstractNavigator::IDLE) {
    impl_->following = false;
    impl_->last = ReactiveState::Reached;
    r.cmd_v = r.cmd_w = 0;
  } else {
    impl_->last = ReactiveState::Navigating;
  }
  out.state = impl_->last;
  out.v_mps = r.cmd_v;
  out.w_radps = r.cmd_w;
  return out;
}

}  // namespace ess::navigation
