#include "ess/sim/sensor_config.hpp"

namespace ess::sim {

void declare(params::Schema& s, SensorsConfig& c) {
  world::declare(s, c.robot);
  s.section("scanner.terrestrial", "The Leica BLK360-like terrestrial scanner (Sec. 2.2.2; Tab. 4.4 Ang comb 0: "
                                   "0.1/0.1 deg; Tab. 4.6 names 0.05 deg). Its height is [robot] terrestrial_height_m.");
  raycast::declare(s, c.terrestrial);
  s.boolean("noise", c.terrestrial_noise, "BLK360 range noise (4 mm at 10 m, at least 1 mm)");
  s.section("scanner.lidar", "The Ouster OS0-like LiDAR (10 Hz; Tab. 4.4 Ang comb 0: 0.2/0.7 deg). Its height is "
                             "[robot] lidar_height_m.");
  raycast::declare(s, c.lidar);
  s.choice("pattern", c.lidar_pattern, {{"grid", LidarPattern::Grid}, {"os0_128", LidarPattern::Os0128}},
           "grid: h_res_deg x v_res_deg over the field of view (the thesis's simulation); os0_128: the OS0-128 beam "
           "pattern, 2048 x 128 (the resolutions are then unused)");
  s.boolean("noise", c.lidar_noise, "OS0 range noise (1.5 cm to 1 m, 5 cm at 50 m)");
  s.number("floor_mirror_fraction", c.lidar_floor_mirror_fraction, "fraction", params::fraction(),
           "polished floor (Sec. 5.2): this fraction of the rays hitting the floor goes on mirrored and returns a "
           "point below the floor (range = the total path); seeded by the LiDAR's seed; 0 = matt floor");
}

ScanSpec terrestrialSpec(const SensorsConfig& c) {
  ScanSpec s = ScanSpec::terrestrial(c.terrestrial.h_res_deg, c.robot.terrestrial_height_m);
  const double h = s.model.sensor_height_m;
  s.model = c.terrestrial;
  s.model.name = "terrestrial";
  s.model.sensor_height_m = h;
  if (!c.terrestrial_noise) s.noise = RangeNoise::none();
  return s;
}

ScanSpec lidarSpec(const SensorsConfig& c) {
  ScanSpec s = c.lidar_pattern == LidarPattern::Os0128 ? ScanSpec::os0_128(c.robot.lidar_height_m)
                                                       : ScanSpec::lidar(c.lidar.h_res_deg, c.lidar.v_res_deg, c.robot.lidar_height_m);
  if (c.lidar_pattern == LidarPattern::Grid) {
    const double h = s.model.sensor_height_m;
    s.model = c.lidar;
    s.model.name = "lidar";
    s.model.sensor_height_m = h;
  } else {
    s.model.min_range_m = c.lidar.min_range_m;
    s.model.max_range_m = c.lidar.max_range_m;
  }
  if (!c.lidar_noise) s.noise = RangeNoise::none();
  s.floor_mirror_fraction = c.lidar_floor_mirror_fraction;
  return s;
}

void applyAngComb(SensorsConfig& c, int index) {
  const AngComb a = angComb(index, 1.0);
  c.terrestrial.h_res_deg = a.terrestrial.model.h_res_deg;
  c.terrestrial.v_res_deg = a.terrestrial.model.v_res_deg;
  c.lidar.h_res_deg = a.lidar.model.h_res_deg;
  c.lidar.v_res_deg = a.lidar.model.v_res_deg;
  c.lidar_pattern = LidarPattern::Grid;
}

}  // namespace ess::sim
