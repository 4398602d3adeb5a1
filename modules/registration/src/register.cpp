// The whole registration: links, the pose graph (inconsistent links dropped one at a time), the
// largest block anchored on the hall shell, per-scan verdicts and warnings.
#include "internal.hpp"

#include <algorithm>
#include <cstdio>
#include <map>
#include <set>

namespace ess::registration {

using namespace detail;

namespace {

std::string fmt(const char* f, double v) {
  char b[96];
  std::snprintf(b, sizeof b, f, v);
  return b;
}

bool usable(const Link& l) { return l.status == LinkStatus::Ok || l.status == LinkStatus::Weak; }

// The pairs to register: each scan with its best-overlapping partners.
std::vector<std::pair<std::size_t, std::size_t>> candidatePairs(const std::vector<const PreparedScan*>& scans,
                                                                 const RegistrationConfig& c,
                                                                 std::map<std::pair<std::size_t, std::size_t>, double>& overlap) {
  const std::size_t n = scans.size();
  for (std::size_t i = 0; i < n; ++i)
    for (std::size_t j = i + 1; j < n; ++j) overlap[{i, j}] = overlapFraction(*scans[i], *scans[j], c);
  std::set<std::pair<std::size_t, std::size_t>> chosen;
  for (std::size_t i = 0; i < n; ++i) {
    std::vector<std::pair<double, std::size_t>> partners;
    for (std::size_t j = 0; j < n; ++j) {
      if (j == i) continue;
      const double o = overlap[{std::min(i, j), std::max(i, j)}];
      if (o >= c.min_overlap) partners.emplace_back(-o, j);
    }
    std::sort(partners.begin(), partners.end());
    for (std::size_t k = 0; k < partners.size() && k < static_cast<std::size_t>(c.max_links_per_scan); ++k)
      chosen.insert({std::min(i, partners[k].second), std::max(i, partners[k].second)});
  }
  return {chosen.begin(), chosen.end()};
}

}  // namespace

RegistrationResult registerScans(const std::vector<const PreparedScan*>& scans, const HallShell& shell,
                                 const RegistrationConfig& c, const ProgressFn& progress) {
  c.checkValid();
  RegistrationResult R;
  const std::size_t n = scans.size();
  R.scans.resize(n);
  for (std::size_t k = 0; k < n; ++k) {
    R.scans[k].name = scans[k]->name();
    R.scans[k].initial_pose = R.scans[k].pose = scans[k]->initialPose();
  }
  if (n == 0) return R;

  // 1. Links.
  std::map<std::pair<std::size_t, std::size_t>, double> overlap;
  const auto pairs = candidatePairs(scans, c, overlap);
  R.links.resize(pairs.size());
  std::atomic<std::size_t> done{0};
  std::mutex m;
  parallelFor(pairs.size(), c.num_threads, [&](std::size_t k) {
    R.links[k] = registerPair(*scans[pairs[k].first], *scans[pairs[k].second], pairs[k].first, pairs[k].second, c);
    const std::size_t d = ++done;
    if (progress) {
      std::lock_guard<std::mutex> l(m);
      progress(d, pairs.size());
    }
  });
  for (const auto& l : R.links) {
    ++R.scans[l.from].links_tried;
    ++R.scans[l.to].links_tried;
  }

  // 2. The pose graph of the largest block; the link the optimum disagrees with most (beyond the
  //    consistency limits) fails, and the graph is optimised again.
  std::vector<Eigen::Isometry3d> poses(n);
  std::vector<int> comp;
  std::vector<std::size_t> block;
  for (;;) {
    ++R.graph_rounds;
    std::vector<std::pair<std::size_t, std::size_t>> edges;
    for (const auto& l : R.links)
      if (usable(l)) edges.emplace_back(l.from, l.to);
    comp = components(n, edges);
    std::map<int, std::size_t> size;
    for (int r : comp) ++size[r];
    int best = comp[0];
    for (const auto& [root, s] : size)
      if (s > size[best] || (s == size[best] && root < best)) best = root;
    block.clear();
    for (std::size_t k = 0; k < n; ++k)
      if (comp[k] == best) block.push_back(k);
    std::vector<Eigen::Isometry3d> bp;
    std::map<std::size_t, std::size_t> local;
    for (auto k : block) local[k] = bp.size(), bp.push_back(scans[k]->initialPose());
    std::vector<GraphEdge> ge;
    std::vector<std::size_t> ge_link;
    for (std::size_t li = 0; li < R.links.size(); ++li) {
      const auto& l = R.links[li];
      if (!usable(l) || !local.count(l.from) || !local.count(l.to)) continue;
      ge.push_back({local[l.from], local[l.to], l.relative, l.information});
      ge_link.push_back(li);
    }
    R.graph_iterations += optimiseGraph(bp, ge, 0, c.graph_max_iterations);
    for (auto k : block) poses[k] = bp[local[k]];
    // Agreement of every link between block scans with the optimum.
    double worst = 0;
    std::size_t worst_link = R.links.size();
    for (std::size_t li = 0; li < R.links.size(); ++li) {
      auto& l = R.links[li];
      l.in_graph = false;
      if (!local.count(l.from) || !local.count(l.to)) continue;
      const Eigen::Isometry3d E = poses[l.from].inverse() * poses[l.to] * l.relative.inverse();
      l.graph_error_m = (poses[l.from].inverse() * poses[l.to]).translation().operator-(l.relative.translation()).norm();
      l.graph_error_rad = angleOf(E);
      if (!usable(l)) continue;
      l.in_graph = true;
      const double score = std::max(l.graph_error_m / c.consistency_m, l.graph_error_rad / c.consistency_rad);
      if (score > 1 && score > worst) worst = score, worst_link = li;
    }
    if (worst_link == R.links.size()) break;
    auto& l = R.links[worst_link];
    l.status = LinkStatus::Failed;
    l.in_graph = false;
    l.reason = "disagrees with the other links by " + fmt("%.1f mm", l.graph_error_m * 1000) + " / " +
               fmt("%.3f deg", l.graph_error_rad * 180 / M_PI);
  }
  for (auto& s : R.scans) s.links = 0;
  for (const auto& l : R.links)
    if (l.in_graph) ++R.scans[l.from].links, ++R.scans[l.to].links;

  // 3. The block's gauge: the rigid motion that best maps the graph onto the estimated poses
  //    (their mean error is the smallest start for the anchoring), then the anchoring itself.
  const bool alone = n == 1;
  R.block_size = block.size() >= 2 || alone ? block.size() : 0;
  if (R.block_size > 0) {
    const std::size_t k0 = block[0];
    const Eigen::Isometry3d G0 = scans[k0]->initialPose() * poses[k0].inverse();
    Vector6d mean = Vector6d::Zero();
    for (auto k : block) mean += incrementOf(Eigen::Isometry3d(scans[k]->initialPose() * poses[k].inverse() * G0.inverse()));
    mean /= static_cast<double>(block.size());
    const Eigen::Isometry3d G = increment(mean) * G0;
    std::vector<const PreparedScan*> bs;
    std::vector<Eigen::Isometry3d> bp;
    for (auto k : block) {
      poses[k] = G * poses[k];
      bs.push_back(scans[k]);
      bp.push_back(poses[k]);
    }
    R.anchor = anchorBlock(bs, bp, shell, c);
    if (R.anchor.ok) {
      for (auto k : block) poses[k] = R.anchor.correction * poses[k];
      if (c.per_scan_shell) {
        // Each scan's own fit on the shell (an exact, noise-free surface) as a factor beside the
        // links: the final graph has no fixed node, the shell holds the gauge.
        std::vector<GraphPrior> priors;
        std::map<std::size_t, std::size_t> local;
        std::vector<Eigen::Isometry3d> fp;
        for (auto k : block) local[k] = fp.size(), fp.push_back(poses[k]);
        for (auto k : block) {
          const ShellFit f = fitScanOnShell(*scans[k], poses[k], shell, c);
          if (f.inliers >= static_cast<std::size_t>(c.anchor_min_inliers)) priors.push_back({local[k], f.pose, f.info});
        }
        std::vector<GraphEdge> ge;
        for (const auto& l : R.links)
          if (l.in_graph) ge.push_back({local[l.from], local[l.to], l.relative, l.information});
        R.graph_iterations += optimiseGraph(fp, ge, kNoFixedNode, c.graph_max_iterations, priors);
        for (auto k : block) poses[k] = fp[local[k]];
        R.shell_factors = priors.size();
      }
    }
  } else {
    R.anchor.reason = "no two scans are linked";
  }

  // 4. Verdicts and warnings.
  for (const auto& l : R.links)
    if (l.status != LinkStatus::Ok)
      R.warnings.push_back(std::string("link ") + R.scans[l.from].name + " - " + R.scans[l.to].name + ": " +
                           toString(l.status) + " (" + l.reason + ")");
  const std::set<std::size_t> in_block(block.begin(), block.end());
  for (std::size_t k = 0; k < n; ++k) {
    auto& s = R.scans[k];
    if (R.block_size > 0 && in_block.count(k) && R.anchor.ok) {
      s.status = ScanStatus::Registered;
      s.pose = poses[k];
      s.correction_m = (s.pose.translation() - s.initial_pose.translation()).norm();
      s.correction_rad = angleOf(Eigen::Isometry3d(s.pose.rotation() * s.initial_pose.rotation().transpose()));
      if (alone) R.warnings.push_back("scan " + s.name + " is the only scan: anchored on the hall shell alone");
      continue;
    }
    s.status = ScanStatus::Failed;
    s.pose = s.initial_pose;
    if (R.block_size > 0 && in_block.count(k))
      s.reason = "the block could not be anchored to the hall (" + R.anchor.reason + ")";
    else if (s.links == 0)
      s.reason = s.links_tried == 0 ? "joins no other scan (no overlap with any)"
                                    : "joins no other scan (" + std::to_string(s.links_tried) + " links, none usable)";
    else
      s.reason = "not connected to the main block of " + std::to_string(R.block_size) + " scans";
    R.warnings.push_back("scan " + s.name + ": not registered: " + s.reason);
  }
  if (R.block_size > 0 && !R.anchor.ok) R.warnings.push_back("anchoring failed: " + R.anchor.reason);
  if (R.anchor.ok && R.anchor.degenerate)
    R.warnings.push_back("anchoring: the hall shell does not constrain every direction (smallest eigenvalue " +
                         fmt("%.4f", R.anchor.min_eigenvalue) + ")");
  return R;
}

}  // namespace ess::registration
