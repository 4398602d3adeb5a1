#pragma once
// Stuck detection and safe checkpoints (Sec. 2.6). Stuck: the robot is commanded to move but has
// made no progress (neither come closer to its goal nor moved from where it was) by at least
// progress_m within stuck_time_s. Checkpoints: every checkpoint_spacing_m of driven path, a pose
// where the robot was free to move (it made progress there), newest first; the robot backs up to
// one when it is stuck.

#include <Eigen/Core>

#include <deque>
#include <optional>

namespace ess::navigation {

struct ProgressConfig {
  double stuck_time_s = 4.0;          ///< no progress for this long while commanding motion: stuck
  double progress_m = 0.15;           ///< what counts as progress (closer to the goal or moved)
  double min_cmd_v_mps = 0.05;        ///< |v| above this, or
  double min_cmd_w_radps = 0.1;       ///< |w| above this, counts as commanding motion
  double checkpoint_spacing_m = 1.0;  ///< a checkpoint every this much driven path
  std::size_t max_checkpoints = 50;   ///< the oldest are forgotten
  void checkValid() const;
};

class ProgressMonitor {
 public:
  explicit ProgressMonitor(const ProgressConfig& cfg);
  /// A new goal (resets the stuck timer, keeps the checkpoints).
  void reset(double time_s, const Eigen::Vector2d& position, double distance_to_goal_m);
  /// One step: the time, where the robot is, its distance to the goal, what it commands. True
  /// once it is stuck.
  bool update(double time_s, const Eigen::Vector2d& position, double distance_to_goal_m, double cmd_v, double cmd_w);
  bool stuck() const { return stuck_; }
  /// The seconds since the last progress while commanding motion.
  double stalledFor(double time_s) const;
  /// The newest checkpoint at least `min_distance_m` from `from` (none: std::nullopt).
  std::optional<Eigen::Vector2d> checkpoint(const Eigen::Vector2d& from, double min_distance_m = 0.0) const;
  const std::deque<Eigen::Vector2d>& checkpoints() const { return checkpoints_; }

 private:
  ProgressConfig cfg_;
  bool stuck_ = false, have_ = false;
  double since_s_ = 0, best_dist_ = 0;
  Eigen::Vector2d anchor_{Eigen::Vector2d::Zero()}, last_cp_{Eigen::Vector2d::Zero()};
  bool have_cp_ = false;
  double driven_since_cp_ = 0;
  Eigen::Vector2d last_pos_{Eigen::Vector2d::Zero()};
  std::deque<Eigen::Vector2d> checkpoints_;
};

}  // namespace ess::navigation
