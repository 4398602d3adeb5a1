#pragma once
// The Naex-like explorer (Sec. 2.6): continuous frontier exploration with the LiDAR alone. It
// chooses a frontier cluster by reward / cost (frontier.hpp) and hands its goal to the navigation;
// while a goal is followed it re-plans every replan_period_s as the map grows (the goal's frontier
// gone: a new goal); the follower takes the next goal when the path completes, fails, or
// goal_timeout_s passes; when the navigation reports the robot stuck it backs up: first in
// reverse for reverse_s (the base may be pressed against what it could not see), then to the
// previous checkpoint (the navigation's, else its own: one every checkpoint_spacing_m of path). Exploration
// ends when no reachable frontier is left, or at the budget (path, time); then it returns to the
// start. Pure: the caller passes the time, the pose, the grid and what became of each goal.

#include "ess/naex/frontier.hpp"
#include "ess/navigation/grid.hpp"

#include <Eigen/Core>

#include <deque>
#include <optional>
#include <string>
#include <vector>

namespace ess::naex {

struct ExplorerConfig {
  FrontierConfig frontier;
  double goal_timeout_s = 90;         ///< a goal not reached in this long is given up (cancelled)
  double replan_period_s = 2.0;       ///< the frontiers are recomputed this often while a goal is followed
  double goal_tolerance_m = 0.5;      ///< a frontier goal is reached within this
  double checkpoint_spacing_m = 1.0;  ///< own checkpoints along the path
  double max_path_m = 0;              ///< exploration budget: path driven (0: none)
  double max_time_s = 0;              ///< exploration budget: time since the start (0: none)
  int return_attempts = 5;            ///< the way back to the start is tried this often (stuck: reversing before each)
  double reverse_s = 3.0;             ///< stuck: first this long in reverse (0: straight to the checkpoint)
  double reverse_mps = 0.3;           ///< at this speed
  double start_tolerance_m = 0.5;     ///< back at the start within this
  void checkValid() const;
};

enum class Phase { Exploring, BackingUp, Returning, Done };
const char* toString(Phase p);

/// What the navigation made of a goal.
enum class GoalOutcome { Reached, Failed, Stuck, Cancelled };

struct Action {
  enum Kind { None, SendGoal, Cancel, Reverse } kind = None;  ///< Reverse: drive backwards for `seconds` at `speed_mps`
  Eigen::Vector2d xy{Eigen::Vector2d::Zero()};
  double tolerance_m = 0.5;
  double seconds = 0, speed_mps = 0;
  std::string why;
};

struct ExplorerStats {
  int goals = 0, reached = 0, failed = 0, timeouts = 0, stuck = 0, backups = 0, replans = 0, switches = 0;
  double path_m = 0;
  std::string end_reason;  ///< why exploration ended ("no reachable frontier", "path budget", ...)
  bool returned = false;   ///< back at the start
};

class Explorer {
 public:
  Explorer(ExplorerConfig cfg, const Eigen::Vector2d& start_xy);
  /// The robot's (estimated) position at `time_s`: path length and checkpoints.
  void pose(double time_s, const Eigen::Vector2d& xy);
  /// The goal sent last has ended; `checkpoint`: the navigation's safe place behind (stuck).
  void goalEnded(GoalOutcome o, const std::optional<Eigen::Vector2d>& checkpoint = std::nullopt, const std::string& why = "");
  /// One decision at `time_s` on the current grid and its clearance field.
  Action step(double time_s, const navigation::Grid& grid, const std::vector<float>& clearance);

  Phase phase() const { return phase_; }
  bool goalActive() const { return active_; }
  const ExplorerStats& stats() const { return stats_; }
  /// Goals visited or failed (their frontiers are ignored).
  const std::vector<Eigen::Vector2d>& ignored() const { return ignore_; }
  /// The goals sent, in order (x, y), with the phase each was sent in.
  const std::vector<std::pair<Eigen::Vector2d, Phase>>& goalsSent() const { return sent_; }
  const std::deque<Eigen::Vector2d>& checkpoints() const { return checkpoints_; }
  /// The last frontier search (pictures, tests).
  const FrontierResult& lastFrontiers() const { return last_; }

 private:
  Action send(double time_s, const Eigen::Vector2d& xy, double tol, const std::string& why);
  bool budgetSpent(double time_s) const;
  void startReturn(const std::string& reason);

  ExplorerConfig cfg_;
  Eigen::Vector2d start_;
  Phase phase_ = Phase::Exploring, goal_phase_ = Phase::Exploring;
  bool active_ = false, cancel_sent_ = false;
  Eigen::Vector2d goal_{Eigen::Vector2d::Zero()};
  double goal_start_s_ = 0, last_replan_s_ = -1e9, t0_s_ = -1;
  std::optional<Eigen::Vector2d> backup_to_;
  bool reverse_pending_ = false;
  std::optional<Eigen::Vector2d> last_xy_;
  double since_cp_ = 0;
  std::deque<Eigen::Vector2d> checkpoints_;
  std::vector<Eigen::Vector2d> ignore_;
  std::vector<std::pair<Eigen::Vector2d, Phase>> sent_;
  int return_tries_ = 0;
  ExplorerStats stats_;
  FrontierResult last_;
};

}  // namespace ess::naex
