#pragma once
// ess-offline --help: the usage text (kept out of main.cpp, which only wires).

namespace {
const char* kUsage = R"(usage: ess-offline PRIOR_WORLD TRUTH_WORLD --out RUN_DIR [--params FILE]
                   [--strategy ess_pk|ess_nopk|frontier] [--scans N] [--summary FILE] [--force|--resume]
       ess-offline sweep MATRIX.ini --out DIR [--jobs N | --run ID | --merge | --write-tasks FILE [--slurm SCRIPT]]

sweep: runs the experiment matrix of MATRIX.ini (params/experiments/ holds Sec. 4.2.2 and 4.2.3)
with progress; finished runs (DIR/<run>/summary.json) are skipped, so an interrupted sweep
resumes. Writes DIR/results.csv (every scan of every run), the plots and DIR/summary.md (the
thesis's comparisons computed from the results). --jobs N: N missions at once on this machine.
--write-tasks FILE: one command a line (--run ID each) for GNU parallel, e.g. 'parallel --joblog
DIR/joblog --resume -j N < FILE' (add --sshloginfile for several machines sharing DIR), with
--slurm SCRIPT also a Slurm array job; then --merge writes the results. Every engine gives the
serial run's results.csv and plots.

One mission without the robot (Sec. 4.2): a point scanner placed exactly at each scanning
position; the terrestrial scanner and the LiDAR are simulated by ray tracing TRUTH_WORLD's mesh
(usually a disturbed copy of PRIOR_WORLD, see 'ess-world disturb'); the LiDAR (at each SP and
every [offline] lidar_spacing_m while driving) feeds the dynamic model, the static model is
estimated from it (Sec. 3.4.3), the next SP is the best gain (Sec. 3.4.4-3.4.6; in the current
part with nbs_division, Sec. 3.4.7), or the frontier baseline's goal. Writes RUN_DIR:
  scans/scan_NN.pcd   each terrestrial scan as the scanner delivers it: an organised grid in the
                      scanner frame with the ESTIMATED pose ([offline] pose_error_*) in VIEWPOINT
                      (docs/scan-format.md); scan_NN.truth: the true pose and labels (evaluation)
  sps.csv             the scanning positions in order, phase, path length, gain, decision time,
                      model part (-1: no division)
  metrics.csv         S and S_M (eq. 3.7, 3.8) of both scanners' models after every scan, and
                      S_M terrestrial's terms H_o, M_f, G_o
  dynamic.bt, static.bt, terrestrial.bt   the models (OctoMap)
  mission_path.png    path and SPs over the 2D projection; coverage.png: S, S_M per scan
  summary.json        nbs.num_scans, nbs.path_length_m, coverage.S_M_terrestrial,
                      coverage.S_M_lidar, nbs.mean_decision_s, ...
Options: --params FILE (default params/ess.ini: [pk], [nbs], [offline], and params/robot.ini's
[robot], [scanner.terrestrial], [scanner.lidar]; an unknown key is an error naming FILE:LINE),
--print-params prints the effective parameters and exits, --strategy and --scans
override [offline], --summary FILE merges the keys into FILE too, --force starts RUN_DIR's
mission again from scan 1 (the previous outputs are removed first).
RUN_DIR/mission.status says whether the mission is running, done or failed (with the reason); a
rerun into a RUN_DIR whose mission was interrupted (SIGINT, killed, a full disk) is refused with
what it holds: --resume goes on from its saved scans (each read back, not scanned again, so the
mission is the one an uninterrupted run flies), --force restarts it. RUN_DIR must not be, contain or
lie inside PRIOR_WORLD or TRUTH_WORLD.
Exit status: 0 done, 1 error, 2 usage error.
)";
}  // namespace
