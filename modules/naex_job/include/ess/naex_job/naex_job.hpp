#pragma once
// The Naex-like baseline's run (thesis Sec. 2.6, 4.1, Tab. 4.1/4.2; issue #15 item 3): the
// simulated robot explores `truth_dir`'s world with its LiDAR alone (NaexNode driving NavNode, the
// pose from SlamNode: LiDAR + odometry), mapping into a 2 cm point map placed at the localization
// pose; then the installation check of that map against the prior, with the truth world for the
// evaluation figures only. The simulator (HuskySim, RendererNode) and the evaluation (the true
// trajectory, the check's --truth) are the only readers of the ground truth.
//
// out_dir: map.pcd (the 2 cm map, hall frame), trajectory.tum (the localization's poses, the
// ones the map used), trajectory_truth.tum (evaluation), path.png (the path over the plan: the
// prior's footprints, the explorer's grid, its goals), summary.json (naex.*, then check.*),
// check/ (ess-check's report on map.pcd).

#include "ess/check_job/check_params.hpp"
#include "ess/common/json.hpp"
#include "ess/localization/localizer.hpp"
#include "ess/naex/explorer.hpp"
#include "ess/nodes/params.hpp"
#include "ess/world/scene.hpp"

#include <functional>
#include <string>

namespace ess::naexjob {

struct NaexJobOptions {
  std::string prior_dir;     ///< the digital twin: the plan of the picture and the check's prior
  std::string truth_dir;     ///< the world the simulator renders and collides with; the check's truth
  std::string out_dir;
  bool overwrite = false;    ///< replace an existing out_dir
  double max_sim_s = 7200;   ///< safety stop (simulated s): the run ends there whatever the explorer does
  bool run_check = true;
};

/// One exploration, in-process over memq:// (each process on its own Bus over one LCM).
struct NaexRun {
  Json summary;                                     ///< the naex.* keys
  std::vector<Eigen::Vector3f> map;                 ///< the point map (hall frame)
  std::vector<localization::StampedPose> estimate;  ///< the localization poses the map used
  std::vector<localization::StampedPose> truth;     ///< the simulator's (evaluation only)
  naex::ExplorerStats stats;
  bool done = false;                                ///< the explorer finished (else: the safety stop)
  std::size_t collisions = 0;
  std::vector<std::string> explorer_channels, nav_channels, slam_channels;  ///< what each subscribed to
};
/// Flies the robot through `truth` (the simulator's world) from the start ([husky] start_* or
/// the prior's); with `out_dir` ("" none; created) writes map.pcd, trajectory.tum,
/// trajectory_truth.tum, path.png, summary.json there.
NaexRun simulateNaex(const world::Scene& prior, const world::Scene& truth, const nodes::NodesParams& params, double max_sim_s,
                     const std::string& out_dir, const std::function<void(const std::string&)>& log = {});

/// Runs the exploration and the check; returns summary.json's content. `log(line)`: progress.
Json runNaexJob(const NaexJobOptions& opt, const nodes::NodesParams& params, const checkjob::CheckParams& check_params,
                const std::function<void(const std::string&)>& log = {});

}  // namespace ess::naexjob
