#pragma once
// The ESS scanning mission as a step-able object (Sec. 3.4): the driver asks what to do next
// (next()), does it (drives, scans) and reports what happened (the on...() observations). The
// same core runs in ess-offline (a point scanner placed at each goal, scans ray-traced) and on the
// robot (over LCM). It owns the mission state: the dynamic model (LiDAR), the static estimate,
// the SPs scanned and skipped, the path, the budget. Pure: no files, no clock (decisions are
// timed with the stopwatch the driver passes in), no ground truth.
//
// Protocol: next() -> an Action; the driver carries it out and answers with one observation:
//   GoTo, ReturnToStart -> onGoalReached(actual_xy) or onGoalFailed(reason, actual_xy)
//   ScanHere            -> onTerrestrialScanDone()  (after the LiDAR scan at the SP, if any)
//   Done                -> nothing; next() keeps answering Done.
// onLidarScan() may come at any time (while driving, at the SPs). Calling next() while
// an action is outstanding, or an observation that answers no outstanding action, is a
// std::logic_error.

#include "ess/common/rng.hpp"
#include "ess/mission/config.hpp"
#include "ess/nbs/dynamic_model.hpp"
#include "ess/raycast/state_grid.hpp"

#include <Eigen/Geometry>

#include <functional>
#include <string>
#include <vector>

namespace ess::mission {

/// Which step of the mission chose an SP.
enum class SpPhase { Pk, Start, Nbs, Frontier, Revisit };
const char* toString(SpPhase p);  ///< "pk", "start", "nbs", "frontier", "revisit"

/// A scanning position the mission chose.
struct ScanPosition {
  int index = 0;          ///< 1-based order of the scans done (0: not scanned)
  SpPhase phase = SpPhase::Nbs;
  Eigen::Vector2d xy{Eigen::Vector2d::Zero()};
  double path_m = 0;      ///< cumulative path length when the scan starts
  std::size_t gain = 0;   ///< predicted gain (NBS) or PK predicted new elements
  double decision_s = 0;  ///< duration of the decision that chose it (NBS, frontier), stopwatch seconds
  int part = -1;          ///< NBS model part it was chosen in (nbs_division), -1 none
};

/// An SP whose goal the robot did not reach: never scanned.
struct SkippedPosition {
  ScanPosition sp;
  std::string reason;                             ///< as the driver reported it
  Eigen::Vector2d stopped_xy{Eigen::Vector2d::Zero()};  ///< where the robot was instead
};

/// A drive planned on a 2D grid (8-connected cells, robot's cell to the goal's).
struct PlannedPath {
  std::vector<Eigen::Vector2i> cells;
  std::vector<Eigen::Vector2d> xy;  ///< the cells' centres, m
  double resolution_m = 0;          ///< cell edge
  double length_m = 0;              ///< along the cells
};

/// The core's answer to "what next?".
struct Action {
  enum class Kind { ScanHere, GoTo, ReturnToStart, Done };
  Kind kind = Kind::Done;
  Eigen::Vector2d xy{Eigen::Vector2d::Zero()};  ///< GoTo, ReturnToStart: the goal; ScanHere: the SP
  double yaw_rad = 0;        ///< ScanHere: heading of the last leg (the scanners' yaw offline)
  SpPhase phase = SpPhase::Nbs;  ///< GoTo, ScanHere: the SP's phase
  std::size_t gain = 0;      ///< GoTo: the SP's predicted gain (NBS) or PK new elements
  PlannedPath path;          ///< GoTo, ReturnToStart
  std::string reason;        ///< why (Done: the stop reason)
  std::vector<std::string> notes;  ///< decisions taken on the way to this action (a part done, ...), for the log
};
const char* toString(Action::Kind k);  ///< "scan_here", "go_to", "return_to_start", "done"

/// Where the mission stands.
enum class MissionPhase { Pk, Start, Explore, FinalReturn, Done };

class MissionCore {
 public:
  /// Seconds since any fixed instant; only differences are used (decision durations).
  using Stopwatch = std::function<double()>;

  /// `prior`: the prior model (its geometry is the models' grid); `start_xy`: where the robot
  /// stands and returns to. The PK phase (ess_pk) is planned here; throws std::runtime_error when
  /// it fails and std::invalid_argument for an invalid config. Without `stopwatch` every
  /// decision_s is 0.
  MissionCore(const raycast::StateGrid& prior, const Eigen::Vector2d& start_xy, const MissionConfig& config,
              Stopwatch stopwatch = {});

  /// What to do next (see the protocol above).
  Action next();

  /// A LiDAR scan (world-frame points, sensor pose) integrated into the dynamic model (Sec. 3.4.3).
  void onLidarScan(const Eigen::Isometry3d& sensor_pose_world, const std::vector<Eigen::Vector3f>& points_world);
  /// The goal of the last GoTo/ReturnToStart is reached; the robot stands at `actual_xy`.
  void onGoalReached(const Eigen::Vector2d& actual_xy);
  /// The goal was not reached (unreachable, blocked, aborted): its SP is skipped with `reason`,
  /// the robot stands at `actual_xy`, and the next decision starts from there.
  void onGoalFailed(const std::string& reason, const Eigen::Vector2d& actual_xy);
  /// The terrestrial scan of the last ScanHere is done: the SP is recorded and the static
  /// estimate updated (Sec. 3.4.3: at once for all PK SPs after the last one, else per NBS SP).
  void onTerrestrialScanDone();

  MissionPhase phase() const { return phase_; }
  bool done() const { return phase_ == MissionPhase::Done; }
  const std::string& stopReason() const { return stop_reason_; }  ///< empty until the scanning ends
  const std::vector<ScanPosition>& scans() const { return scans_; }
  const std::vector<SkippedPosition>& skipped() const { return skipped_; }
  const std::vector<ScanPosition>& pkPlan() const { return pk_plan_; }  ///< the PK phase's SPs in path order
  const raycast::StateGrid& dynamicModel() const { return dyn_.grid(); }
  const raycast::StateGrid& staticModel() const { return stat_; }
  const Eigen::Vector2d& position() const { return cur_; }
  const Eigen::Vector2d& start() const { return start_; }
  double pathLength() const { return path_m_; }
  /// path / speed + scans x scan duration (Sec. 4.2 time budget).
  double missionTime() const;
  const std::vector<double>& decisionTimes() const { return decisions_; }
  bool returnedToStartEarly() const { return returned_early_; }

  /// The mission's state as bytes (issue #16: the planner's state on disk): everything next() and
  /// the observations depend on (the two models, the SPs scanned and skipped, the outstanding
  /// action, the sampler's state), with a fingerprint of what the core was built from (the grid,
  /// the start, the PK plan, the seed and budget) and a checksum. Pure: the caller stores it.
  std::string saveState() const;
  /// Goes on from a saveState() of a core built from the same prior, start and config: afterwards
  /// this core answers every call as that one would have. std::invalid_argument naming what is
  /// wrong (not a mission state, cut short, a bad checksum, another mission's); the core is then
  /// unchanged.
  void restoreState(const std::string& bytes);

 private:
  enum class Await { Nothing, Goal, Scan };
  enum class GoalKind { Sp, Return, FinalReturn };

  Action nextPk();
  Action nextExplore();
  Action nextFrontier(const pk::Grid2D& trav, double t0);
  Action goTo(const ScanPosition& sp, const pk::Grid2D& grid, const std::string& reason);
  Action returnToStart(const pk::Grid2D& grid, GoalKind kind, const std::string& reason);
  Action scanHere();
  Action finish(const std::string& reason);
  void planPk(const raycast::StateGrid& prior);
  void enterExplore();
  void moveTo(const Eigen::Vector2d& actual_xy);
  void updateStaticEstimate(const ScanPosition& sp);
  PlannedPath planPath(const pk::Grid2D& grid, const Eigen::Vector2d& target) const;
  pk::Grid2D traversable() const;
  bool farthestFromScans(const pk::Grid2D& trav, Eigen::Vector2d& goal) const;
  int partOf(const Eigen::Vector2d& xy) const;
  Eigen::Vector4d partRegion(int part) const;
  int nearestOpenPart() const;
  Eigen::Vector3d scannerOrigin(const Eigen::Vector2d& xy) const;
  double now() const { return stopwatch_ ? stopwatch_() : 0.0; }
  Action action(Action::Kind kind, const std::string& reason);
  void expect(Await what, const char* call) const;

  MissionConfig cfg_;
  Stopwatch stopwatch_;
  Eigen::Vector2d start_, cur_, heading_{1, 0};
  nbs::DynamicModel dyn_;
  raycast::StateGrid stat_;
  Rng rng_;
  MissionPhase phase_ = MissionPhase::Start;

  // PK phase.
  std::vector<ScanPosition> pk_plan_;
  pk::Grid2D pk_grid_;  ///< the inflated prior projection the PK legs are planned on
  std::size_t pk_next_ = 0;
  std::vector<Eigen::Vector3d> pk_origins_;

  // Model division (Sec. 3.4.7, variant 2).
  bool division_ = false;
  std::vector<std::uint8_t> parts_done_;
  int current_part_ = -1;

  // The outstanding action.
  Await await_ = Await::Nothing;
  GoalKind goal_kind_ = GoalKind::Sp;
  ScanPosition target_;  ///< the SP of the last GoTo (or ScanHere)
  PlannedPath leg_;      ///< the path of the last GoTo/ReturnToStart
  bool at_target_ = false;

  std::vector<ScanPosition> scans_;
  std::vector<SkippedPosition> skipped_;
  std::vector<Eigen::Vector2d> failed_goals_;
  std::vector<double> decisions_;
  double path_m_ = 0;
  bool returned_early_ = false;
  std::string stop_reason_;
  std::vector<std::string> notes_;  ///< for the next action
};

}  // namespace ess::mission
