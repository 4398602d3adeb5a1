#include "ess/pk/pk_phase.hpp"

#include "ess/common/parallel.hpp"
#include "ess/common/rng.hpp"

#include <algorithm>
#include <atomic>
#include <exception>
#include <memory>
#include <mutex>
#include <thread>
#include <cmath>
#include <limits>
#include <sstream>
#include <stdexcept>

namespace ess::pk {
namespace {

Grid2D projectStates(const raycast::StateGrid& grid, double z_min, double z_max) {
  return world::projectLayers(grid.geometry(), grid.data(), static_cast<std::uint8_t>(raycast::VoxelState::Occupied),
                              z_min, z_max);
}

int partOf(const Grid2D& g, const Eigen::Vector2d& xy, int px, int py) {
  const double fx = (xy.x() - g.origin.x()) / (g.width * g.resolution);
  const double fy = (xy.y() - g.origin.y()) / (g.height * g.resolution);
  const int ix = std::clamp(static_cast<int>(fx * px), 0, px - 1);
  const int iy = std::clamp(static_cast<int>(fy * py), 0, py - 1);
  return iy * px + ix;
}

PkResult fail(PkResult r, PkStatus s, const std::string& msg) {
  r.status = s;
  r.message = msg;
  return r;
}

}  // namespace

void declare(params::Schema& s, PkConfig& c) {
  s.section("pk", "Prior-Knowledge phase (Sec. 3.3). Defaults follow the thesis (Tab. 4.6: 15 SPs, first SP at "
                  "the start, 3D prior model, terrestrial scanner at 1 m) where it gives them.");
  s.number("projection_z_min_m", c.projection_z_min_m, "m", params::any(), "lowest obstacle height of the 2D projection (Sec. 3.3.1)");
  s.number("projection_z_max_m", c.projection_z_max_m, "m", params::any(), "highest obstacle height of the 2D projection (the robot's height)");
  s.number("inflation_margin_m", c.inflation_margin_m, "m", params::nonNegative(),
           "safety margin added to [robot] footprint_radius_m for the obstacle inflation");
  s.number("candidate_step_m", c.candidate_step_m, "m", params::positive(), "candidate (SPC) subsampling step");
  s.number("candidate_offset_m", c.candidate_offset_m, "m", params::nonNegative(),
           "each sample moves by a uniform random offset in [-offset, offset] per axis");
  s.integer("candidate_retries", c.candidate_retries, "count", 1, 1000, "offsets tried before a sample is dropped");
  s.count("seed", c.seed, "integer", "seed of the candidate offsets");
  s.choice("visibility", c.visibility,
           {{"2d", VisibilityMode::TwoD}, {"3d_forward", VisibilityMode::ThreeDForward}, {"3d_exact", VisibilityMode::ThreeDExact}},
           "visibility of a candidate (Sec. 3.3.2-3.3.3); 3d_exact is the terrestrial scanner's voxel-to-SP special "
           "case (every voxel in range tested by rays to it), 3d_forward casts the direction set (faster, undercounts "
           "distant surfaces)");
  s.integer("threads", c.threads, "count", 0, 256,
            "worker threads of the 3D visibility, one candidate each (0: all cores); the plan does not depend on it");
  s.number("forward_res_deg", c.forward_res_deg, "deg", {0, 45, true, false},
           "direction-set step of 3d_forward (eq. 3.6: 0.1 m voxels at 6 m)");
  s.choice("circle", c.circle, {{"bresenham", CircleMethod::Bresenham}, {"angle_increment", CircleMethod::AngleIncrement}},
           "circle of the 2D ray table (eq. 3.1-3.2)");
  s.number("circle_res_deg", c.circle_res_deg, "deg", {0, 45, true, false}, "angle increment of the 2D circle");
  s.number("count_z_min_m", c.count_z_min_m, "m", params::any(), "only occupied voxels with centre z in this band count (lower end)");
  s.number("count_z_max_m", c.count_z_max_m, "m", params::any(), "upper end of the counted band");
  s.choice("first_sp", c.first_sp, {{"start", FirstSp::Start}, {"best", FirstSp::Best}},
           "the first SP is the start position or the best candidate");
  s.integer("max_sps", c.max_sps, "count", 1, 100000, "SPs in all (per part when the model is divided)");
  s.count("min_contribution", c.min_contribution, "count", "stop when the best candidate adds fewer new cells/voxels");
  s.integer("parts_x", c.parts_x, "count", 1, 64, "model division into parts_x * parts_y parts (Sec. 3.4.7), along x");
  s.integer("parts_y", c.parts_y, "count", 1, 64, "model division, along y");
  s.boolean("two_opt", c.two_opt, "improve the greedy order with 2-opt (beyond the thesis)");
  s.check([&c] {
    if (!(c.projection_z_max_m > c.projection_z_min_m))
      throw std::invalid_argument("projection_z_max_m must exceed projection_z_min_m");
    if (!(c.count_z_max_m > c.count_z_min_m)) throw std::invalid_argument("count_z_max_m must exceed count_z_min_m");
    if (!(c.robot_radius_m >= 0)) throw std::invalid_argument("the robot radius must be >= 0");
  });
}

void PkConfig::checkValid() const {
  PkConfig copy = *this;
  params::Schema s;
  declare(s, copy);
  s.validate();
  scanner.checkValid();
}

const char* toString(PkStatus s) {
  switch (s) {
    case PkStatus::Ok: return "ok";
    case PkStatus::EmptyModel: return "empty_model";
    case PkStatus::StartOutside: return "start_outside";
    case PkStatus::StartOccupied: return "start_occupied";
    case PkStatus::StartUnreachable: return "start_unreachable";
    default: return "no_candidates";
  }
}

std::vector<std::pair<int, std::size_t>> selectGreedy(const std::vector<BitSet>& sets, int first, int max_count,
                                                      std::size_t min_contribution, const std::vector<int>& allowed_in) {
  std::vector<std::pair<int, std::size_t>> chosen;
  if (sets.empty() || max_count <= 0) return chosen;
  std::vector<int> allowed = allowed_in;
  if (allowed.empty())
    for (int i = 0; i < static_cast<int>(sets.size()); ++i) allowed.push_back(i);
  BitSet uni(sets[static_cast<std::size_t>(allowed[0])].universe());
  std::vector<bool> used(sets.size(), false);
  auto take = [&](int c, std::size_t gain) {
    chosen.emplace_back(c, gain);
    used[c] = true;
    uni.unite(sets[c]);
  };
  if (first >= 0) {
    take(first, sets[first].count());
  } else {
    int best = -1;
    std::size_t bg = 0;
    for (int c : allowed) {
      const std::size_t g = sets[c].count();
      if (best < 0 || g > bg) { best = c; bg = g; }
    }
    if (bg < min_contribution) return chosen;
    take(best, bg);
  }
  while (static_cast<int>(chosen.size()) < max_count) {
    int best = -1;
    std::size_t bg = 0;
    for (int c : allowed) {
      if (used[c]) continue;
      const std::size_t g = sets[c].countNotIn(uni);
      if (g > bg) { best = c; bg = g; }  // ties: the first (lowest index)
    }
    if (best < 0 || bg < min_contribution) break;
    take(best, bg);
  }
  return chosen;
}

PkResult runPkPhase(const raycast::StateGrid& prior, const PkConfig& cfg, const ProgressFn& progress,
                    const raycast::RayCaster* external) {
  cfg.checkValid();
  PkResult r;
  const auto& g3 = prior.geometry();
  if (prior.count(raycast::VoxelState::Occupied) == 0)
    return fail(std::move(r), PkStatus::EmptyModel, "the prior model has no occupied voxel");

  r.projection = projectStates(prior, cfg.projection_z_min_m, cfg.projection_z_max_m);
  const Grid2D& proj = r.projection;
  const Eigen::Vector2i start = cellOf(proj, cfg.start_xy);
  std::ostringstream where;
  where << "(" << cfg.start_xy.x() << ", " << cfg.start_xy.y() << ") m";
  if (!proj.contains(start.x(), start.y()))
    return fail(std::move(r), PkStatus::StartOutside, "the start " + where.str() + " lies outside the model");
  if (proj.at(start.x(), start.y()))
    return fail(std::move(r), PkStatus::StartOccupied, "the start " + where.str() + " is inside an obstacle");
  r.inflated = inflate(proj, cfg.robot_radius_m + cfg.inflation_margin_m);
  r.reachable = reachableFrom(r.inflated, start);
  if (r.inflated.at(start.x(), start.y()))
    return fail(std::move(r), PkStatus::StartUnreachable,
                "the start " + where.str() + " is closer than robot radius + margin to an obstacle");

  // Candidates: the start first, then the subsampled grid with random offsets (Sec. 3.3.1).
  Candidate sc;
  sc.xy = cfg.start_xy;
  sc.cell = start;
  sc.part = partOf(proj, sc.xy, cfg.parts_x, cfg.parts_y);
  sc.is_start = true;
  r.candidates.push_back(sc);
  Rng rng(cfg.seed);
  const double x0 = proj.origin.x(), y0 = proj.origin.y();
  const double W = proj.width * proj.resolution, H = proj.height * proj.resolution;
  for (double y = y0 + 0.5 * cfg.candidate_step_m; y < y0 + H; y += cfg.candidate_step_m)
    for (double x = x0 + 0.5 * cfg.candidate_step_m; x < x0 + W; x += cfg.candidate_step_m)
      for (int t = 0; t < cfg.candidate_retries; ++t) {
        const Eigen::Vector2d p(x + rng.uniform(-cfg.candidate_offset_m, cfg.candidate_offset_m),
                                y + rng.uniform(-cfg.candidate_offset_m, cfg.candidate_offset_m));
        const Eigen::Vector2i c = cellOf(proj, p);
        if (!proj.contains(c.x(), c.y()) || r.inflated.at(c.x(), c.y()) ||
            !r.reachable[static_cast<std::size_t>(c.y()) * proj.width + c.x()])
          continue;
        Candidate cand;
        cand.xy = p;
        cand.cell = c;
        cand.part = partOf(proj, p, cfg.parts_x, cfg.parts_y);
        r.candidates.push_back(cand);
        break;
      }
  if (r.candidates.size() <= 1)
    return fail(std::move(r), PkStatus::NoCandidates,
                "no free candidate reachable from the start (step " + std::to_string(cfg.candidate_step_m) + " m)");

  // Visibility of every candidate.
  const auto& sm = cfg.scanner;
  std::vector<int> element_part;  // part of each universe element, for the model division
  const int nparts = cfg.parts_x * cfg.parts_y;
  if (cfg.visibility == VisibilityMode::TwoD) {
    const RayTable2D table =
        buildRayTable(cfg.circle, static_cast<int>(std::lround(sm.max_range_m / proj.resolution)), cfg.circle_res_deg);
    r.universe = proj.cells.size();
    for (std::size_t i = 0; i < r.candidates.size(); ++i) {
      r.visibility.push_back(visibility2D(proj, table, r.candidates[i].cell, sm.min_range_m / proj.resolution));
      if (progress) progress(i + 1, r.candidates.size());
    }
    if (nparts > 1)
      for (int j = 0; j < proj.height; ++j)
        for (int i = 0; i < proj.width; ++i)
          element_part.push_back(partOf(proj, cellCenter(proj, {i, j}), cfg.parts_x, cfg.parts_y));
  } else {
    const OccupiedIndex index(prior, cfg.count_z_min_m, cfg.count_z_max_m);
    r.universe = index.size();
    if (index.size() == 0)
      return fail(std::move(r), PkStatus::EmptyModel, "no occupied voxel in the counted height band");
    const raycast::DenseRayCaster dense(prior);
    const raycast::RayCaster& caster = external ? *external : static_cast<const raycast::RayCaster&>(dense);
    raycast::ScannerModel fwd = sm;
    fwd.h_res_deg = fwd.v_res_deg = cfg.forward_res_deg;
    const auto dirs = raycast::directionSet(fwd);
    // The exact case on the dense grid takes the fast path (the same sets as the reverse casts);
    // an external caster (OctoMap, to compare) keeps the plain reverse casts.
    std::unique_ptr<ExactVisibility> exact;
    if (cfg.visibility == VisibilityMode::ThreeDExact && !external) exact = std::make_unique<ExactVisibility>(prior, index);
    const std::size_t n = r.candidates.size();
    r.visibility.assign(n, BitSet());
    // Candidates are independent: workers take them in turn, each writes only its own set, so the
    // result does not depend on the number of threads. An external caster runs on one.
    int threads = external ? 1 : cfg.threads;
    if (threads <= 0) threads = static_cast<int>(std::max(1u, std::thread::hardware_concurrency()));
    threads = static_cast<int>(std::min<std::size_t>(static_cast<std::size_t>(threads), n));
    std::size_t done = 0;
    std::mutex progress_mutex;
    ess::parallelFor(n, threads, [&](std::size_t i) {
      const Eigen::Vector3d o(r.candidates[i].xy.x(), r.candidates[i].xy.y(), sm.sensor_height_m);
      if (cfg.visibility == VisibilityMode::ThreeDForward)
        r.visibility[i] = visibility3DForward(caster, index, o, dirs, sm.min_range_m, sm.max_range_m);
      else if (exact)
        r.visibility[i] = exact->visibleFrom(o, sm.min_range_m, sm.max_range_m);
      else
        r.visibility[i] = visibility3DReverse(caster, index, o, sm.min_range_m, sm.max_range_m);
      if (progress) {
        std::lock_guard<std::mutex> lock(progress_mutex);
        progress(++done, n);
      }
    });
    if (nparts > 1)
      for (std::size_t id = 0; id < index.size(); ++id)
        element_part.push_back(partOf(proj, g3.center(index.voxel(id)).head<2>(), cfg.parts_x, cfg.parts_y));
  }

  // Selection (Sec. 3.3.4), part by part when the model is divided (Sec. 3.4.7).
  std::vector<std::pair<int, std::size_t>> chosen;
  if (nparts == 1) {
    chosen = selectGreedy(r.visibility, cfg.first_sp == FirstSp::Start ? 0 : -1, cfg.max_sps, cfg.min_contribution);
  } else {
    for (int p = 0; p < nparts; ++p) {
      BitSet mask(r.universe);
      for (std::size_t e = 0; e < element_part.size(); ++e)
        if (element_part[e] == p) mask.set(e);
      std::vector<BitSet> masked;
      std::vector<int> ids;
      for (std::size_t c = 0; c < r.candidates.size(); ++c) {
        if (r.candidates[c].part != p) continue;
        BitSet b = r.visibility[c];
        b.intersect(mask);
        masked.push_back(std::move(b));
        ids.push_back(static_cast<int>(c));
      }
      if (masked.empty()) continue;
      int first = -1;
      if (cfg.first_sp == FirstSp::Start && r.candidates[0].part == p) first = 0;  // ids[0] is the start
      for (const auto& [local, gain] : selectGreedy(masked, first, cfg.max_sps, cfg.min_contribution))
        chosen.emplace_back(ids[local], gain);
    }
  }
  if (chosen.empty()) return fail(std::move(r), PkStatus::NoCandidates, "no candidate sees anything");

  // Ordering (Sec. 3.3.5): path distances between all SPs on the inflated grid, from the start.
  std::vector<Eigen::Vector2i> nodes;
  bool start_is_sp = false;
  for (const auto& c : chosen) start_is_sp |= (c.first == 0);
  if (!start_is_sp) nodes.push_back(start);  // the path begins where the robot stands
  const int offset = start_is_sp ? 0 : 1;
  int start_node = 0;
  for (std::size_t k = 0; k < chosen.size(); ++k) {
    nodes.push_back(r.candidates[chosen[k].first].cell);
    if (chosen[k].first == 0) start_node = static_cast<int>(k);
  }
  const std::size_t n = nodes.size();
  DistanceMatrix d(n, std::vector<double>(n, 0.0));
  std::vector<ShortestPaths> trees;
  for (std::size_t a = 0; a < n; ++a) {
    trees.push_back(dijkstra(r.inflated, nodes[a]));
    for (std::size_t b = 0; b < n; ++b)
      d[a][b] = trees[a].dist[static_cast<std::size_t>(nodes[b].y()) * proj.width + nodes[b].x()] * proj.resolution;
  }
  std::vector<int> greedy = greedyPath(d, start_node);
  std::vector<int> best = cfg.two_opt ? twoOpt(d, greedy) : greedy;
  r.path_length_greedy_m = pathLength(d, greedy);
  r.path_length_2opt_m = cfg.two_opt ? pathLength(d, best) : r.path_length_greedy_m;
  auto toSelection = [&](const std::vector<int>& p) {
    std::vector<int> out;
    for (int node : p)
      if (node >= offset) out.push_back(node - offset);
    return out;
  };
  r.order_greedy = toSelection(greedy);
  r.order_2opt = toSelection(best);
  for (std::size_t k = 1; k < best.size(); ++k)
    r.path_cells.push_back(extractPath(r.inflated, trees[best[k - 1]], nodes[best[k]]));

  r.covered = BitSet(r.universe);
  int order = 0;
  for (int sel : r.order_2opt) {
    ScanningPosition sp;
    sp.candidate = chosen[sel].first;
    sp.xy = r.candidates[sp.candidate].xy;
    sp.selection_rank = sel;
    sp.order = order++;
    sp.new_elements = chosen[sel].second;
    r.covered.unite(r.visibility[sp.candidate]);
    sp.cumulative_coverage = static_cast<double>(r.covered.count()) / static_cast<double>(r.universe);
    r.sps.push_back(sp);
  }
  r.predicted_coverage = static_cast<double>(r.covered.count()) / static_cast<double>(r.universe);
  return r;
}

}  // namespace ess::pk
