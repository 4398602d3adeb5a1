#include "ess/pipeline/ess_params.hpp"
#include "ess/pipeline/offline.hpp"
#include "ess/pipeline/world_generate.hpp"
#include "ess/io/params_file.hpp"

namespace ess::pipeline {

GenerateOptions readGenerateOptions(const std::string& path, GenerateOptions o) {
  params::Schema s;
  declare(s, o);
  const auto doc = io::loadParams(path, s);
  if (!doc.hasSection("generate")) throw ParseError(path, 0, "no [generate] section");
  return o;
}

void declare(params::Schema& s, EssParams& p) {
  using params::nonNegative;
  using params::positive;
  sim::declare(s, p.sensors);
  auto& m = p.mission;
  s.section("pk");
  s.number("resolution_m", p.resolution_m, "m", params::atLeast(0.005), "voxel edge of the prior model when it is built from a world directory");
  s.optionalNumber("start_x_m", p.start_x_m, "m", params::any(), "robot start position x (unset: the world's world.ini start)");
  s.optionalNumber("start_y_m", p.start_y_m, "m", params::any(), "robot start position y (unset: the world's)");
  pk::declare(s, m.pk);
  s.check([&p] {
    if (p.start_x_m.has_value() != p.start_y_m.has_value())
      throw std::invalid_argument("start_x_m and start_y_m must be given together");
    // The floor's voxels have their centre at resolution / 2 (issue #11 item 6).
    if (0.5 * p.resolution_m >= p.mission.pk.projection_z_min_m - 1e-9)
      throw std::invalid_argument("resolution_m = " + params::formatNumber(p.resolution_m) +
                                  " puts the floor voxels' centres inside the projection band from projection_z_min_m = " +
                                  params::formatNumber(p.mission.pk.projection_z_min_m) +
                                  ": use a finer resolution or raise projection_z_min_m");
  });
  nbs::declare(s, m.nbs);
  s.boolean("gain_lidar_free", m.gain_lidar_free,
            "count the gain in the static model with the air the LiDAR saw empty passed through (nbs::gainModel; beyond "
            "the thesis, whose Sec. 5.1 asks for a better empty-voxel estimate); false counts the first voxel unknown in "
            "the static model as the thesis does");
  s.section("offline", "ess-offline: one mission without the robot (Sec. 4.2). The scanners are [scanner.terrestrial] "
                       "and [scanner.lidar] at the [robot] mounts.");
  s.choice("strategy", m.strategy,
           {{"ess_pk", mission::Strategy::EssWithPk}, {"ess_nopk", mission::Strategy::EssWithoutPk},
            {"frontier", mission::Strategy::Frontier}},
           "ESS with the PK phase, ESS from the start scan, or the frontier baseline");
  s.integer("total_scans", m.total_scans, "count", 1, 100000, "scans in all");
  s.integer("pk_sps", m.pk_sps, "count", 1, 100000, "SPs planned in the PK phase (ess_pk)");
  s.boolean("save_scans", p.save_scans, "save every terrestrial scan with its pose (about 8 M points each at 0.1 deg)");
  s.boolean("return_to_start", m.return_to_start, "on a low gain return to the start once and continue from there");
  s.count("seed", m.seed, "integer", "seed of the scan noise and the NBS sampling");
  s.number("time_budget_s", m.time_budget_s, "s", nonNegative(),
           "0 = none: simulated mission time (path / robot_speed_mps + scans x scan_duration_s) after which no new scan "
           "starts (Sec. 3.4.6)");
  s.number("robot_speed_mps", m.robot_speed_mps, "m/s", {0, 1, true, false}, "simulated driving speed (the Husky: up to 1 m/s)");
  s.number("scan_duration_s", m.scan_duration_s, "s", nonNegative(), "simulated duration of one terrestrial scan");
  s.boolean("operator_filter", m.lidar.operator_filter, "the LiDAR operator filter (Sec. 3.4.3)");
  s.integer("eraser_period", m.lidar.eraser_period, "count", 0, 1000000,
            "dynamic-object eraser period (10 in the thesis; 0 = off here: the offline program has no people walking, "
            "and with exact surface points the eraser wipes floor voxels crossed by grazing rays)");
  s.boolean("static_carve_unknown", m.static_carve_unknown,
            "true frees the static model's voxels along every successful ray even where the LiDAR saw nothing (the "
            "thesis's wording); false frees only voxels the LiDAR saw free. On the factory true wrongly frees ~63 k "
            "occupied floor voxels between the LiDAR's rings, and the missions cover less (Sec. 4.2.3 sweep, no PK: "
            "S_M 0.463 vs 0.502 after 30 scans)");
  s.number("lidar_spacing_m", p.lidar_spacing_m, "m", nonNegative(),
           "the LiDAR also scans while the robot drives between SPs, one scan per this much path (the OS0 runs at "
           "10 Hz; every 1 m keeps missions quick); 0 = LiDAR scans only at the SPs");
  s.boolean("nbs_division", m.nbs_division,
            "model division in the NBS phase (Sec. 3.4.7, variant 2): with [pk] parts_x * parts_y > 1 the next SP is "
            "chosen inside the current part until its best gain is under min_gain, then in the nearest unfinished part; "
            "when all parts are done the whole hall is open again");
  auto& pe = p.pose_error;
  s.number("pose_error_xy_m", pe.xy_m, "m", nonNegative(),
           "sigma of the error in x and in y (each) of the pose written with each terrestrial scan (the robot's "
           "estimate; the scan itself is simulated at the true pose); seeded by seed and the scan's index; 0 = exact");
  s.number("pose_error_z_m", pe.z_m, "m", nonNegative(), "sigma of the written pose's error in z");
  s.number("pose_error_yaw_deg", pe.yaw_deg, "deg", nonNegative(), "sigma of the written pose's error in yaw");
  s.number("pose_error_rollpitch_deg", pe.rollpitch_deg, "deg", nonNegative(),
           "sigma of the written pose's error in roll and in pitch (each)");
}

PlanParams EssParams::plan() const {
  PlanParams p;
  p.pk = mission.pk;
  p.resolution_m = resolution_m;
  p.pk.robot_radius_m = sensors.robot.footprint_radius_m;
  p.pk.scanner = sim::terrestrialSpec(sensors).model;
  if (start_x_m && start_y_m) {
    p.pk.start_xy = {*start_x_m, *start_y_m};
    p.start_from_params = true;
  }
  return p;
}

OfflineParams EssParams::offline() const {
  OfflineParams o;
  o.mission = mission;
  o.mission.pk.robot_radius_m = sensors.robot.footprint_radius_m;
  o.mission.nbs.robot_radius_m = sensors.robot.footprint_radius_m;
  o.mission.nbs.band_z_min_m = mission.pk.projection_z_min_m;
  o.mission.nbs.band_z_max_m = mission.pk.projection_z_max_m;
  o.sensors = sensors;
  o.resolution_m = resolution_m;
  o.save_scans = save_scans;
  o.lidar_spacing_m = lidar_spacing_m;
  o.pose_error = pose_error;
  return o;
}

EssParams readEssParams(const std::string& path) { return io::readParams<EssParams>(path); }

PlanParams readPlanParams(const std::string& path) { return readEssParams(path).plan(); }

OfflineParams readOfflineParams(const std::string& path) { return readEssParams(path).offline(); }

}  // namespace ess::pipeline
