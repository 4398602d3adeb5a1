#pragma once
// What MRPT's reactive navigation cannot do with the Husky's forward-only PTGs (issue #15), done
// around it: a waypoint far off the robot's heading (behind it, or close beside it) is turned
// toward on the spot before MRPT drives on (MRPT's forward arcs, radius >= v/w, loop toward such a
// waypoint and, in an aisle narrower than the loop, find it blocked and wander off); and a robot
// standing so close to an obstacle that neither a forward arc nor a turn on the spot is free backs
// up straight until it can turn (MRPT has no backward PTG here: with them the Husky drove long
// stretches backwards); and the last metre to the goal, when the straight way there is free, is
// driven straight after a turn toward it (MRPT's alpha PTG dithered on the spot 0.32 m from a goal
// of 0.3 m tolerance until the stuck detection gave up). Every other step is MRPT's command,
// unchanged.
//
// Obstacles are points in the robot frame, as the reactive step gets them. A turn on the spot is
// free when no point lies within the rectangle's swept circle (plus `clearance_m`); backing up
// is free when no point lies in the strip behind the rectangle's rear edge that
// `backup_distance_m` sweeps (a point beside the body stays as near while the robot reverses).

#include <Eigen/Core>

#include <vector>

namespace ess::navigation {

struct AssistConfig {
  double align_start_deg = 75.0;   ///< a heading error above this starts a turn on the spot
  double align_stop_deg = 15.0;    ///< and the turn ends below this
  double turn_rate_radps = 1.0;    ///< the turn's top rate (proportional below it)
  double backup_speed_mps = 0.25;  ///< backing up: straight, at this speed
  double backup_distance_m = 0.6;  ///< at most this far per backing up
  int max_backups = 3;             ///< per goal: then it is left to the stuck detection
  double zero_wait_s = 0.5;        ///< MRPT commanding nothing for this long: turn or back up
  double final_approach_m = 1.0;   ///< this near the goal, with the straight way free: turn, then drive straight
  double final_speed_mps = 0.4;    ///< the final approach's top speed (slower nearer)
  double clearance_m = 0.05;       ///< beyond the rectangle, for the turn's and the reversal's checks
  double half_length_m = 0.495;    ///< the robot's rectangle (the PTGs' one, margin included)
  double half_width_m = 0.455;
  void checkValid() const;
};

enum class AssistMode { Mrpt, Turning, BackingUp, Final };

struct AssistStep {
  double v_mps = 0.0, w_radps = 0.0;
  AssistMode mode = AssistMode::Mrpt;
};

class TurnAssist {
 public:
  explicit TurnAssist(const AssistConfig& cfg);
  /// A new goal or path: back to MRPT's commands, the backing-up budget restored.
  void reset();
  /// One control step at `time_s`: the pose (x, y, yaw), the point to drive toward next (world
  /// frame), the obstacles (robot frame), MRPT's command for this step and the goal (world
  /// frame). Returns the command to send.
  AssistStep step(double time_s, const Eigen::Vector3d& pose, const Eigen::Vector2d& aim, const std::vector<Eigen::Vector2f>& obstacles,
                  double mrpt_v, double mrpt_w, const Eigen::Vector2d& goal);
  AssistMode mode() const { return mode_; }
  int turns() const { return turns_; }
  int backups() const { return backups_; }

  /// True when no obstacle is within the circle a turn on the spot sweeps.
  bool turnFree(const std::vector<Eigen::Vector2f>& obstacles) const;
  /// True when no obstacle is in the strip behind the robot that backing up `distance_m` sweeps.
  bool rearFree(const std::vector<Eigen::Vector2f>& obstacles, double distance_m) const;
  /// True when no obstacle is in the strip the rectangle sweeps driving straight to `target`
  /// (robot frame) and its half length beyond.
  bool wayFree(const std::vector<Eigen::Vector2f>& obstacles, const Eigen::Vector2d& target) const;

 private:
  AssistConfig cfg_;
  AssistMode mode_ = AssistMode::Mrpt;
  double zero_since_s_ = -1;
  Eigen::Vector2d backup_from_{Eigen::Vector2d::Zero()};
  int backups_ = 0, turns_ = 0;
};

}  // namespace ess::navigation
