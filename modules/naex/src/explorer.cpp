#include "ess/naex/explorer.hpp"

#include <cmath>
#include <sstream>
#include <stdexcept>

namespace ess::naex {

const char* toString(Phase p) {
  switch (p) {
    case Phase::Exploring: return "exploring";
    case Phase::BackingUp: return "backing up";
    case Phase::Returning: return "returning";
    case Phase::Done: return "done";
  }
  return "?";
}

void ExplorerConfig::checkValid() const {
  frontier.checkValid();
  if (!(goal_timeout_s > 0) || !(replan_period_s > 0) || !(goal_tolerance_m > 0) || !(checkpoint_spacing_m > 0) ||
      !(start_tolerance_m > 0))
    throw std::invalid_argument("naex: goal_timeout_s, replan_period_s, goal_tolerance_m, checkpoint_spacing_m, start_tolerance_m must be > 0");
  if (!(max_path_m >= 0) || !(max_time_s >= 0)) throw std::invalid_argument("naex: max_path_m and max_time_s must be >= 0 (0: no budget)");
  if (return_attempts < 1) throw std::invalid_argument("naex: return_attempts must be >= 1");
  if (!(reverse_s >= 0) || !(reverse_mps > 0) || reverse_mps > 1) throw std::invalid_argument("naex: reverse_s >= 0, reverse_mps in (0, 1]");
}

Explorer::Explorer(ExplorerConfig cfg, const Eigen::Vector2d& start_xy) : cfg_(std::move(cfg)), start_(start_xy) { cfg_.checkValid(); }

void Explorer::pose(double time_s, const Eigen::Vector2d& xy) {
  if (t0_s_ < 0) t0_s_ = time_s;
  if (last_xy_) {
    const double d = (xy - *last_xy_).norm();
    stats_.path_m += d;
    since_cp_ += d;
  } else {
    checkpoints_.push_front(xy);
  }
  last_xy_ = xy;
  if (since_cp_ >= cfg_.checkpoint_spacing_m) {
    since_cp_ = 0;
    checkpoints_.push_front(xy);
    if (checkpoints_.size() > 100) checkpoints_.pop_back();
  }
}

bool Explorer::budgetSpent(double time_s) const {
  return (cfg_.max_path_m > 0 && stats_.path_m >= cfg_.max_path_m) || (cfg_.max_time_s > 0 && t0_s_ >= 0 && time_s - t0_s_ >= cfg_.max_time_s);
}

void Explorer::startReturn(const std::string& reason) {
  phase_ = Phase::Returning;
  if (stats_.end_reason.empty()) stats_.end_reason = reason;
}

Action Explorer::send(double time_s, const Eigen::Vector2d& xy, double tol, const std::string& why) {
  Action a;
  a.kind = Action::SendGoal;
  a.xy = xy;
  a.tolerance_m = tol;
  a.why = why;
  active_ = true;
  cancel_sent_ = false;
  goal_ = xy;
  goal_phase_ = phase_;
  goal_start_s_ = time_s;
  ++stats_.goals;
  sent_.emplace_back(xy, phase_);
  return a;
}

void Explorer::goalEnded(GoalOutcome o, const std::optional<Eigen::Vector2d>& checkpoint, const std::string&) {
  if (!active_) return;
  active_ = false;
  cancel_sent_ = false;
  switch (goal_phase_) {
    case Phase::Exploring:
      if (o == GoalOutcome::Reached) ++stats_.reached;
      if (o == GoalOutcome::Failed || o == GoalOutcome::Stuck) ++stats_.failed;
      if (o != GoalOutcome::Cancelled) ignore_.push_back(goal_);
      if (o == GoalOutcome::Stuck) {
        ++stats_.stuck;
        reverse_pending_ = cfg_.reverse_s > 0;
        if (checkpoint) {
          backup_to_ = *checkpoint;
        } else if (last_xy_) {
          for (const auto& c : checkpoints_)
            if ((c - *last_xy_).norm() >= cfg_.checkpoint_spacing_m) {
              backup_to_ = c;
              break;
            }
        }
      }
      break;
    case Phase::BackingUp:
      if (phase_ == Phase::BackingUp) phase_ = Phase::Exploring;
      break;
    case Phase::Returning:
      if (o == GoalOutcome::Reached && last_xy_ && (*last_xy_ - start_).norm() <= cfg_.start_tolerance_m + 0.5) {
        stats_.returned = true;
        phase_ = Phase::Done;
      }
      if (o == GoalOutcome::Stuck) {
        // Reverse, then to a checkpoint of its own path behind (a way it came), then the way back again.
        ++stats_.stuck;
        reverse_pending_ = cfg_.reverse_s > 0;
        if (last_xy_)
          for (const auto& c : checkpoints_)
            if ((c - *last_xy_).norm() >= 2 * cfg_.checkpoint_spacing_m) {
              backup_to_ = c;
              break;
            }
      }
      break;
    case Phase::Done: break;
  }
}

Action Explorer::step(double time_s, const navigation::Grid& grid, const std::vector<float>& clearance) {
  if (t0_s_ < 0) t0_s_ = time_s;
  if (phase_ == Phase::Done || !last_xy_) return {};
  const Eigen::Vector2d here = *last_xy_;
  if (active_) {
    if (cancel_sent_) return {};
    Action c;
    c.kind = Action::Cancel;
    if (time_s - goal_start_s_ > cfg_.goal_timeout_s) {
      ++stats_.timeouts;
      if (goal_phase_ == Phase::Exploring) ignore_.push_back(goal_);
      cancel_sent_ = true;
      c.why = "timeout";
      return c;
    }
    if (goal_phase_ == Phase::Exploring && time_s - last_replan_s_ >= cfg_.replan_period_s) {
      last_replan_s_ = time_s;
      ++stats_.replans;
      if (budgetSpent(time_s)) {
        startReturn(cfg_.max_path_m > 0 && stats_.path_m >= cfg_.max_path_m ? "path budget" : "time budget");
        cancel_sent_ = true;
        c.why = "budget spent: " + stats_.end_reason;
        return c;
      }
      // The map grew: is the goal's frontier still there?
      last_ = findFrontiers(grid, clearance, here, cfg_.frontier, ignore_);
      const double near = cfg_.frontier.goal_search_m + grid.resolution();
      bool alive = false;
      for (const auto& cl : last_.clusters) {
        for (int k : cl.cells)
          if ((grid.centre(k % grid.nx(), k / grid.nx()) - goal_).norm() <= near) {
            alive = true;
            break;
          }
        if (alive) break;
      }
      if (!alive) {
        ++stats_.switches;
        cancel_sent_ = true;
        c.why = "its frontier is explored";
        return c;
      }
    }
    return {};
  }
  if (phase_ == Phase::BackingUp) phase_ = Phase::Exploring;  // (the backup goal ended)
  if (phase_ == Phase::Exploring) {
    if (reverse_pending_) {
      reverse_pending_ = false;
      Action r;
      r.kind = Action::Reverse;
      r.seconds = cfg_.reverse_s;
      r.speed_mps = cfg_.reverse_mps;
      r.why = "stuck: reversing";
      return r;
    }
    if (backup_to_) {
      const Eigen::Vector2d b = *backup_to_;
      backup_to_.reset();
      ++stats_.backups;
      phase_ = Phase::BackingUp;
      return send(time_s, b, cfg_.goal_tolerance_m, "stuck: back to the previous checkpoint");
    }
    if (budgetSpent(time_s)) {
      startReturn(cfg_.max_path_m > 0 && stats_.path_m >= cfg_.max_path_m ? "path budget" : "time budget");
    } else {
      last_ = findFrontiers(grid, clearance, here, cfg_.frontier, ignore_);
      last_replan_s_ = time_s;
      if (const auto* cl = last_.chosen()) {
        std::ostringstream w;
        w.precision(3);
        w << "frontier of " << cl->cells.size() << " cells, path " << cl->path_m << " m, score " << cl->score;
        return send(time_s, cl->goal, cfg_.goal_tolerance_m, w.str());
      }
      startReturn("no reachable frontier");
    }
  }
  if (phase_ == Phase::Returning) {
    if (reverse_pending_ && (here - start_).norm() > cfg_.start_tolerance_m && return_tries_ < cfg_.return_attempts) {
      reverse_pending_ = false;
      Action r;
      r.kind = Action::Reverse;
      r.seconds = cfg_.reverse_s;
      r.speed_mps = cfg_.reverse_mps;
      r.why = "stuck on the way back: reversing";
      return r;
    }
    if (backup_to_) {
      const Eigen::Vector2d b = *backup_to_;
      backup_to_.reset();
      ++stats_.backups;
      return send(time_s, b, cfg_.goal_tolerance_m, "stuck on the way back: to a checkpoint behind");
    }
    if ((here - start_).norm() <= cfg_.start_tolerance_m) {
      stats_.returned = true;
      phase_ = Phase::Done;
      return {};
    }
    if (return_tries_ >= cfg_.return_attempts) {
      phase_ = Phase::Done;
      return {};
    }
    ++return_tries_;
    return send(time_s, start_, cfg_.start_tolerance_m, "return to the start (" + stats_.end_reason + ")");
  }
  return {};
}

}  // namespace ess::naex
