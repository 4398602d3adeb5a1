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

OfflineParams readOfflineParams(const std::string& path) {
  OfflineParams p;
  const PlanParams plan = readPlanParams(path);
  p.resolution_m = plan.resolution_m;
  mission::MissionConfig& m = p.mission;
  m.pk = plan.pk;
  const detail::Ini ini(path);
  const std::string o = "offline", n = "nbs";
  if (ini.has(o, "strategy")) m.strategy = static_cast<Strategy>(ini.choice(o, "strategy", {"ess_pk", "ess_nopk", "frontier"}, 0));
  m.total_scans = static_cast<int>(ini.integer(o, "total_scans", m.total_scans));
  m.pk_sps = static_cast<int>(ini.integer(o, "pk_sps", m.pk_sps));
  p.ang_comb = static_cast<int>(ini.integer(o, "ang_comb", p.ang_comb));
  p.sensor_height_m = ini.number(o, "sensor_height_m", p.sensor_height_m);
  p.terrestrial_res_deg = ini.number(o, "terrestrial_res_deg", p.terrestrial_res_deg);
  p.save_scans = ini.boolean(o, "save_scans", p.save_scans);
  m.return_to_start = ini.boolean(o, "return_to_start", m.return_to_start);
  m.seed = ini.count(o, "seed", m.seed);
  m.time_budget_s = ini.number(o, "time_budget_s", m.time_budget_s);
  m.robot_speed_mps = ini.number(o, "robot_speed_mps", m.robot_speed_mps);
  m.scan_duration_s = ini.number(o, "scan_duration_s", m.scan_duration_s);
  m.lidar.operator_filter = ini.boolean(o, "operator_filter", m.lidar.operator_filter);
  m.lidar.eraser_period = static_cast<int>(ini.integer(o, "eraser_period", m.lidar.eraser_period));
  m.static_carve_unknown = ini.boolean(o, "static_carve_unknown", m.static_carve_unknown);
  p.lidar_spacing_m = ini.number(o, "lidar_spacing_m", p.lidar_spacing_m);
  m.nbs_division = ini.boolean(o, "nbs_division", m.nbs_division);
  m.gain_lidar_free = ini.boolean(n, "gain_lidar_free", m.gain_lidar_free);
  auto& c = m.nbs;
  c.neighbourhood_m = ini.number(n, "neighbourhood_m", c.neighbourhood_m);
  c.target_samples = static_cast<int>(ini.integer(n, "target_samples", c.target_samples));
  c.min_candidates = static_cast<int>(ini.integer(n, "min_candidates", c.min_candidates));
  c.enlarge_factor = ini.number(n, "enlarge_factor", c.enlarge_factor);
  c.max_enlargements = static_cast<int>(ini.integer(n, "max_enlargements", c.max_enlargements));
  c.low_gain = ini.count(n, "low_gain", c.low_gain);
  c.screen_res_deg = ini.number(n, "screen_res_deg", c.screen_res_deg);
  c.screen_keep = static_cast<int>(ini.integer(n, "screen_keep", c.screen_keep));
  c.disturbance_sigma_m = ini.number(n, "disturbance_sigma_m", c.disturbance_sigma_m);
  c.retries = static_cast<int>(ini.integer(n, "retries", c.retries));
  c.min_distance_m = ini.number(n, "min_distance_m", c.min_distance_m);
  c.robot_radius_m = ini.number(n, "robot_radius_m", c.robot_radius_m);
  c.gain_res_deg = ini.number(n, "gain_res_deg", c.gain_res_deg);
  c.gain_z_min_m = ini.number(n, "gain_z_min_m", c.gain_z_min_m);
  c.gain_z_max_m = ini.number(n, "gain_z_max_m", c.gain_z_max_m);
  c.min_gain = ini.count(n, "min_gain", c.min_gain);
  try {
    m.checkValid();
    if (p.ang_comb < 0 || p.ang_comb > 2) throw std::invalid_argument("offline: ang_comb must be 0, 1 or 2");
    if (!(p.sensor_height_m > 0)) throw std::invalid_argument("offline: sensor_height_m must be positive");
    if (p.terrestrial_res_deg < 0) throw std::invalid_argument("offline: terrestrial_res_deg must be >= 0");
    if (p.lidar_spacing_m < 0) throw std::invalid_argument("offline: lidar_spacing_m must be >= 0");
  } catch (const std::invalid_argument& e) {
    throw ParseError(path, 0, e.what());
  }
  return p;
}

}  // namespace ess::pipeline
