#include "ess/mission/mission_core.hpp"

#include "ess/nbs/static_model.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <memory>
#include <stdexcept>

namespace ess::mission {

const char* toString(SpPhase p) {
  switch (p) {
    case SpPhase::Pk: return "pk";
    case SpPhase::Start: return "start";
    case SpPhase::Nbs: return "nbs";
    case SpPhase::Frontier: return "frontier";
    case SpPhase::Revisit: return "revisit";
  }
  return "?";
}

const char* toString(Action::Kind k) {
  switch (k) {
    case Action::Kind::ScanHere: return "scan_here";
    case Action::Kind::GoTo: return "go_to";
    case Action::Kind::ReturnToStart: return "return_to_start";
    case Action::Kind::Done: return "done";
  }
  return "?";
}

namespace {

double legLength(const std::vector<Eigen::Vector2i>& cells, double res) {
  double l = 0;
  for (std::size_t k = 1; k < cells.size(); ++k) l += (cells[k] - cells[k - 1]).cast<double>().norm() * res;
  return l;
}

// The free cell nearest to `p` (within 1 m), for legs that start or end on an inflated cell.
Eigen::Vector2i freeCellNear(const pk::Grid2D& g, const Eigen::Vector2d& p) {
  const Eigen::Vector2i c = pk::cellOf(g, p);
  const int r = static_cast<int>(std::ceil(1.0 / g.resolution));
  Eigen::Vector2i best = c;
  int bd = std::numeric_limits<int>::max();
  for (int dy = -r; dy <= r; ++dy)
    for (int dx = -r; dx <= r; ++dx) {
      const int i = c.x() + dx, j = c.y() + dy;
      if (!g.contains(i, j) || g.at(i, j)) continue;
      if (dx * dx + dy * dy < bd) { bd = dx * dx + dy * dy; best = {i, j}; }
    }
  return best;
}

nbs::StaticEstimateOptions staticOptions(const MissionConfig& c) {
  nbs::StaticEstimateOptions o;
  o.carve_unknown = c.static_carve_unknown;
  return o;
}

// Cells whose centres lie within `radius_m` of `xy` become obstacles.
void blockDisk(pk::Grid2D& g, const Eigen::Vector2d& xy, double radius_m) {
  const Eigen::Vector2i c = pk::cellOf(g, xy);
  const int r = static_cast<int>(std::ceil(radius_m / g.resolution));
  for (int j = c.y() - r; j <= c.y() + r; ++j)
    for (int i = c.x() - r; i <= c.x() + r; ++i)
      if (g.contains(i, j) && (pk::cellCenter(g, {i, j}) - xy).norm() <= radius_m) g.at(i, j) = 1;
}

}  // namespace

MissionCore::MissionCore(const raycast::StateGrid& prior, const Eigen::Vector2d& start_xy, const MissionConfig& config,
                         Stopwatch stopwatch)
    : cfg_(config),
      stopwatch_(std::move(stopwatch)),
      start_(start_xy),
      cur_(start_xy),
      dyn_(prior.geometry()),
      stat_(prior.geometry(), raycast::VoxelState::Unknown),
      rng_(config.seed) {
  cfg_.checkValid();
  const int parts = cfg_.pk.parts_x * cfg_.pk.parts_y;
  division_ = cfg_.nbs_division && parts > 1 && cfg_.strategy != Strategy::Frontier;
  parts_done_.assign(division_ ? static_cast<std::size_t>(parts) : 0, 0);
  if (cfg_.strategy == Strategy::EssWithPk) planPk(prior);
}

// Initialisation with prior knowledge (Sec. 3.4.1): the PK phase's SPs in path order.
void MissionCore::planPk(const raycast::StateGrid& prior) {
  pk::PkConfig pc = cfg_.pk;
  pc.start_xy = start_;
  pc.max_sps = std::min(cfg_.pk_sps, cfg_.total_scans);
  pc.scanner.sensor_height_m = cfg_.terrestrial.sensor_height_m;
  const auto pkr = pk::runPkPhase(prior, pc);
  if (pkr.status != pk::PkStatus::Ok) throw std::runtime_error(std::string("PK phase failed: ") + pkr.message);
  pk_grid_ = pkr.inflated;
  for (const auto& s : pkr.sps) {
    ScanPosition sp;
    sp.phase = SpPhase::Pk;
    sp.xy = s.xy;
    sp.gain = s.new_elements;
    pk_plan_.push_back(sp);
  }
  phase_ = MissionPhase::Pk;
}

double MissionCore::missionTime() const {
  return path_m_ / cfg_.robot_speed_mps + static_cast<double>(scans_.size()) * cfg_.scan_duration_s;
}

// ---- What next? ----

Action MissionCore::next() {
  if (await_ != Await::Nothing) throw std::logic_error("MissionCore::next: the last action is still outstanding");
  if (at_target_) return scanHere();
  switch (phase_) {
    case MissionPhase::Pk: return nextPk();
    case MissionPhase::Start:
      // Initialisation without prior knowledge: the first scan where the robot stands.
      target_ = ScanPosition{};
      target_.phase = SpPhase::Start;
      target_.xy = cur_;
      return scanHere();
    case MissionPhase::Explore: return nextExplore();
    case MissionPhase::FinalReturn:  // its ReturnToStart is outstanding until answered
    case MissionPhase::Done: break;
  }
  return action(Action::Kind::Done, stop_reason_);
}

Action MissionCore::nextPk() {
  if (pk_next_ < pk_plan_.size()) {
    const std::size_t k = pk_next_++;
    return goTo(pk_plan_[k], pk_grid_,
                "PK SP " + std::to_string(k + 1) + " of " + std::to_string(pk_plan_.size()) + " (Sec. 3.4.1)");
  }
  enterExplore();
  return nextExplore();
}

void MissionCore::enterExplore() {
  // The first static approximation: all PK SPs at once, after they are scanned (Sec. 3.4.3).
  if (phase_ == MissionPhase::Pk)
    nbs::estimateStaticScans(dyn_.grid(), stat_, pk_origins_, cfg_.terrestrial.min_range_m,
                             cfg_.terrestrial.max_range_m, staticOptions(cfg_));
  // Model division (Sec. 3.4.7, variant 2): the parts one after another, starting with the part
  // the robot stands in.
  current_part_ = division_ ? partOf(cur_) : -1;
  phase_ = MissionPhase::Explore;
}

// Next-Best-Scan (or the frontier baseline) until the scan budget is spent.
Action MissionCore::nextExplore() {
  for (;;) {
    if (static_cast<int>(scans_.size()) >= cfg_.total_scans) return finish("scan budget reached");
    if (cfg_.time_budget_s > 0 && missionTime() >= cfg_.time_budget_s) return finish("time budget");
    if (static_cast<int>(skipped_.size()) >= cfg_.total_scans) return finish("too many failed goals");
    const pk::Grid2D trav = traversable();
    const double t0 = now();
    if (cfg_.strategy == Strategy::Frontier) return nextFrontier(trav, t0);
    const bool divided = division_ && current_part_ >= 0;
    const Eigen::Vector4d region = divided ? partRegion(current_part_) : Eigen::Vector4d::Zero();
    std::unique_ptr<raycast::StateGrid> gm;
    if (cfg_.gain_lidar_free) gm = std::make_unique<raycast::StateGrid>(nbs::gainModel(stat_, dyn_.grid()));
    const nbs::NbsDecision d = nbs::decideNextScan(gm ? *gm : stat_, trav, cur_, cfg_.terrestrial, cfg_.nbs, rng_,
                                                   divided ? &region : nullptr);
    const double dt = now() - t0;
    decisions_.push_back(dt);
    if (!d.found && divided) {
      // Sec. 3.4.7, variant 2: this part is done; go on in the nearest unfinished part.
      parts_done_[static_cast<std::size_t>(current_part_)] = 1;
      const int next = nearestOpenPart();
      notes_.push_back("part " + std::to_string(current_part_) + " done (best gain below " +
                       std::to_string(cfg_.nbs.min_gain) + ")" +
                       (next >= 0 ? ", next part " + std::to_string(next) : std::string(", all parts done")));
      current_part_ = next;
      continue;
    }
    if (!d.found) {
      if (cfg_.return_to_start && !returned_early_ && (cur_ - start_).norm() > cfg_.nbs.min_distance_m) {
        notes_.push_back("gain below " + std::to_string(cfg_.nbs.min_gain) +
                         ": returning to the start and continuing from there (Sec. 3.4.6)");
        returned_early_ = true;
        return returnToStart(trav, GoalKind::Return, "best gain below min_gain: on from the start (Sec. 3.4.6)");
      }
      return finish("best gain below min_gain");
    }
    ScanPosition sp;
    sp.phase = SpPhase::Nbs;
    sp.xy = d.best.xy;
    sp.gain = d.best.gain;
    sp.decision_s = dt;
    sp.part = divided ? current_part_ : -1;
    return goTo(sp, trav, "next best scan, gain " + std::to_string(d.best.gain) + " (Sec. 3.4.4-3.4.5)");
  }
}

// The frontier baseline (Sec. 2.6): the best frontier, else the place farthest from all scans.
Action MissionCore::nextFrontier(const pk::Grid2D& trav, double t0) {
  Eigen::Vector2d goal;
  double path_m = 0;
  SpPhase phase = SpPhase::Frontier;
  if (!nbs::frontierGoal(dyn_.grid(), trav, cur_, cfg_.nbs, goal, path_m)) {
    if (!farthestFromScans(trav, goal)) return finish("no frontier and no unscanned place left");
    phase = SpPhase::Revisit;
  }
  ScanPosition sp;
  sp.phase = phase;
  sp.xy = goal;
  sp.decision_s = now() - t0;
  decisions_.push_back(sp.decision_s);
  return goTo(sp, trav, phase == SpPhase::Frontier ? "frontier goal (Sec. 2.6)" : "no frontier left: the place farthest from all scans");
}

// No frontier left: go where no scan has been, the reachable cell farthest from all scans
// (false when that is nearer than min_distance_m).
bool MissionCore::farthestFromScans(const pk::Grid2D& trav, Eigen::Vector2d& goal) const {
  const auto sp = pk::dijkstra(trav, freeCellNear(trav, cur_));
  double best = -1;
  for (std::size_t c = 0; c < trav.cells.size(); ++c) {
    if (!std::isfinite(sp.dist[c])) continue;
    const auto xy = pk::cellCenter(trav, {static_cast<int>(c % trav.width), static_cast<int>(c / trav.width)});
    double dmin = 1e300;
    for (const auto& v : scans_) dmin = std::min(dmin, (xy - v.xy).norm());
    if (dmin > best) { best = dmin; goal = xy; }
  }
  return best >= cfg_.nbs.min_distance_m;
}

Action MissionCore::finish(const std::string& reason) {
  stop_reason_ = reason;
  phase_ = MissionPhase::FinalReturn;
  // Back to the start (Sec. 3.4.6).
  return returnToStart(nbs::traversableGrid(dyn_.grid(), cfg_.nbs), GoalKind::FinalReturn,
                       "mission over (" + reason + "): back to the start (Sec. 3.4.6)");
}

// ---- Actions ----

Action MissionCore::action(Action::Kind kind, const std::string& reason) {
  Action a;
  a.kind = kind;
  a.reason = reason;
  a.notes = std::move(notes_);
  notes_.clear();
  return a;
}

Action MissionCore::goTo(const ScanPosition& sp, const pk::Grid2D& grid, const std::string& reason) {
  target_ = sp;
  leg_ = planPath(grid, sp.xy);
  goal_kind_ = GoalKind::Sp;
  await_ = Await::Goal;
  Action a = action(Action::Kind::GoTo, reason);
  a.xy = sp.xy;
  a.phase = sp.phase;
  a.gain = sp.gain;
  a.path = leg_;
  return a;
}

Action MissionCore::returnToStart(const pk::Grid2D& grid, GoalKind kind, const std::string& reason) {
  leg_ = planPath(grid, start_);
  goal_kind_ = kind;
  await_ = Await::Goal;
  Action a = action(Action::Kind::ReturnToStart, reason);
  a.xy = start_;
  a.path = leg_;
  return a;
}

Action MissionCore::scanHere() {
  await_ = Await::Scan;
  Action a = action(Action::Kind::ScanHere, std::string("terrestrial scan at the ") + toString(target_.phase) + " SP");
  a.xy = cur_;
  a.yaw_rad = std::atan2(heading_.y(), heading_.x());
  a.phase = target_.phase;
  return a;
}

// The shortest path on `grid` from the robot's cell to the goal's (the nearest free cells when
// either is inflated); unreachable on the grid: the straight leg between the two cells.
PlannedPath MissionCore::planPath(const pk::Grid2D& grid, const Eigen::Vector2d& target) const {
  const auto sp = pk::dijkstra(grid, freeCellNear(grid, cur_));
  PlannedPath p;
  p.cells = pk::extractPath(grid, sp, freeCellNear(grid, target));
  if (p.cells.empty()) p.cells = {pk::cellOf(grid, cur_), pk::cellOf(grid, target)};
  p.resolution_m = grid.resolution;
  p.length_m = legLength(p.cells, grid.resolution);
  for (const auto& c : p.cells) p.xy.push_back(pk::cellCenter(grid, c));
  return p;
}

// ---- Observations ----

void MissionCore::expect(Await what, const char* call) const {
  if (await_ == what) return;
  const char* outstanding = await_ == Await::Goal ? "a goal" : await_ == Await::Scan ? "a scan" : "nothing";
  throw std::logic_error(std::string("MissionCore::") + call + ": no such action outstanding (outstanding: " +
                         outstanding + ")");
}

void MissionCore::onLidarScan(const Eigen::Isometry3d& sensor_pose_world, const std::vector<Eigen::Vector3f>& points_world) {
  dyn_.integrateScan(sensor_pose_world, points_world, cfg_.lidar);
}

void MissionCore::moveTo(const Eigen::Vector2d& actual_xy) {
  if ((actual_xy - cur_).norm() > 1e-9) heading_ = (actual_xy - cur_).normalized();
  cur_ = actual_xy;
}

void MissionCore::onGoalReached(const Eigen::Vector2d& actual_xy) {
  expect(Await::Goal, "onGoalReached");
  path_m_ += leg_.length_m;
  moveTo(actual_xy);
  await_ = Await::Nothing;
  if (goal_kind_ == GoalKind::Sp) at_target_ = true;
  if (goal_kind_ == GoalKind::FinalReturn) phase_ = MissionPhase::Done;
}

void MissionCore::onGoalFailed(const std::string& reason, const Eigen::Vector2d& actual_xy) {
  expect(Await::Goal, "onGoalFailed");
  path_m_ += (actual_xy - cur_).norm();  // at least this much was driven; the real leg is not known
  moveTo(actual_xy);
  await_ = Await::Nothing;
  switch (goal_kind_) {
    case GoalKind::Sp:
      skipped_.push_back({target_, reason, actual_xy});
      failed_goals_.push_back(target_.xy);
      break;
    case GoalKind::Return: break;  // on from where the robot stands
    case GoalKind::FinalReturn:
      stop_reason_ += " (return to the start failed: " + reason + ")";
      phase_ = MissionPhase::Done;
      break;
  }
}

void MissionCore::onTerrestrialScanDone() {
  expect(Await::Scan, "onTerrestrialScanDone");
  ScanPosition rec = target_;
  rec.index = static_cast<int>(scans_.size()) + 1;
  rec.xy = cur_;
  rec.path_m = path_m_;
  scans_.push_back(rec);
  await_ = Await::Nothing;
  at_target_ = false;
  updateStaticEstimate(rec);
  if (phase_ == MissionPhase::Start) enterExplore();
}

// The static model after a scan (Sec. 3.4.3): estimated from the dynamic model as seen from the
// SP; PK SPs are collected and estimated at once after the last (enterExplore).
void MissionCore::updateStaticEstimate(const ScanPosition& sp) {
  const bool estimate = sp.phase == SpPhase::Nbs || (sp.phase == SpPhase::Start && cfg_.strategy == Strategy::EssWithoutPk);
  if (sp.phase == SpPhase::Pk) pk_origins_.push_back(scannerOrigin(sp.xy));
  if (estimate)
    nbs::estimateStaticScan(dyn_.grid(), stat_, scannerOrigin(sp.xy), cfg_.terrestrial.min_range_m,
                            cfg_.terrestrial.max_range_m, staticOptions(cfg_));
}

Eigen::Vector3d MissionCore::scannerOrigin(const Eigen::Vector2d& xy) const {
  return Eigen::Vector3d(xy.x(), xy.y(), cfg_.terrestrial.sensor_height_m);
}

// ---- Grids and parts ----

// The traversable grid of the dynamic model, without the places of failed goals (within
// min_distance_m of one, unless the robot stands there), so that they are not chosen again.
pk::Grid2D MissionCore::traversable() const {
  pk::Grid2D trav = nbs::traversableGrid(dyn_.grid(), cfg_.nbs);
  for (const auto& g : failed_goals_)
    if ((g - cur_).norm() > cfg_.nbs.min_distance_m) blockDisk(trav, g, cfg_.nbs.min_distance_m);
  return trav;
}

int MissionCore::partOf(const Eigen::Vector2d& xy) const {
  const auto& geo = dyn_.geometry();
  const Eigen::Vector3d lo = geo.origin, span = geo.size.cast<double>() * geo.resolution;
  const int parts_x = cfg_.pk.parts_x, parts_y = cfg_.pk.parts_y;
  const int ix = std::clamp(static_cast<int>((xy.x() - lo.x()) / span.x() * parts_x), 0, parts_x - 1);
  const int iy = std::clamp(static_cast<int>((xy.y() - lo.y()) / span.y() * parts_y), 0, parts_y - 1);
  return iy * parts_x + ix;
}

// min/max corners of a part of the parts_x x parts_y division of the hall.
Eigen::Vector4d MissionCore::partRegion(int part) const {
  const auto& geo = dyn_.geometry();
  const Eigen::Vector3d lo = geo.origin, span = geo.size.cast<double>() * geo.resolution;
  const int parts_x = cfg_.pk.parts_x, parts_y = cfg_.pk.parts_y;
  const int ix = part % parts_x, iy = part / parts_x;
  const double w = span.x() / parts_x, h = span.y() / parts_y;
  return Eigen::Vector4d(lo.x() + ix * w, lo.y() + iy * h, lo.x() + (ix + 1) * w, lo.y() + (iy + 1) * h);
}

int MissionCore::nearestOpenPart() const {
  int best = -1;
  double bd = 1e300;
  for (std::size_t k = 0; k < parts_done_.size(); ++k) {
    if (parts_done_[k]) continue;
    const Eigen::Vector4d r = partRegion(static_cast<int>(k));
    const double d = (Eigen::Vector2d(0.5 * (r[0] + r[2]), 0.5 * (r[1] + r[3])) - cur_).norm();
    if (d < bd) { bd = d; best = static_cast<int>(k); }
  }
  return best;
}

}  // namespace ess::mission
