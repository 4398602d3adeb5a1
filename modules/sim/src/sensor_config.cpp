#include "ess/sim/sensor_config.hpp"

#include <cstdlib>
#include <sstream>
#include <stdexcept>

namespace ess::sim {

std::vector<std::int32_t> darkObjects(const std::string& ids) {
  std::vector<std::int32_t> out;
  std::istringstream in(ids);
  for (std::string w; in >> w;) {
    char* end = nullptr;
    const long v = std::strtol(w.c_str(), &end, 10);
    if (w.empty() || *end != '\0' || v < 0 || v > 0x7fffffff)
      throw std::invalid_argument("dark_objects: '" + w + "' is not an object id (a non-negative integer)");
    out.push_back(static_cast<std::int32_t>(v));
  }
  return out;
}

void declare(params::Schema& s, SensorsConfig& c) {
  world::declare(s, c.robot);
  s.section("scanner.terrestrial", "The Leica BLK360-like terrestrial scanner (Sec. 2.2.2; Tab. 4.4 Ang comb 0: "
                                   "0.1/0.1 deg; Tab. 4.6 names 0.05 deg). Its height is [robot] terrestrial_height_m.");
  raycast::declare(s, c.terrestrial);
  s.boolean("noise", c.terrestrial_noise, "BLK360 range noise (4 mm at 10 m, at least 1 mm)");
  auto& e = c.terrestrial_effects;
  s.number("angular_sigma_deg", e.angular_sigma_deg, "deg", params::between(0, 1),
           "beam-pointing error, one normal per axis across the beam; the point is reported along the nominal "
           "direction (0.018: the datasheet's 6 mm 3D accuracy at 10 m beside its 4 mm range accuracy); 0 = off");
  s.number("max_incidence_deg", e.max_incidence_deg, "deg", params::between(0, 90),
           "returns whose incidence angle (beam to surface normal) exceeds this are lost (grazing); 90 = none lost");
  s.number("min_signal", e.min_signal, "1", params::fraction(),
           "a return is lost when reflectivity * cos(incidence) * min(1, (10 m / range)^2) is below this (dark, far "
           "or grazing surfaces); 0 = never");
  s.number("reflectivity_shell", e.reflectivity_shell, "1", params::fraction(), "reflectivity of the floor, walls, roof and pillars");
  s.number("reflectivity_objects", e.reflectivity_objects, "1", params::fraction(), "reflectivity of the objects");
  s.text("dark_objects", c.terrestrial_dark_objects,
         "space-separated object ids (the layout's row index, the scans' label) with dark_reflectivity (black "
         "machines); empty = none");
  s.check([&c] { darkObjects(c.terrestrial_dark_objects); });
  s.number("dark_reflectivity", e.dark_reflectivity, "1", params::fraction(), "reflectivity of the dark_objects");
  s.number("mixed_pixel_probability", e.mixed_pixel_probability, "1", params::fraction(),
           "at a depth edge (neighbours in a row more than mixed_pixel_min_jump_m apart) the farther return is, with "
           "this probability, placed at a uniform random range between the two; 0 = off");
  s.number("mixed_pixel_min_jump_m", e.mixed_pixel_min_jump_m, "m", params::positive(), "range jump that makes a depth edge");
  s.section("scanner.lidar", "The Ouster OS0-like LiDAR (10 Hz; Tab. 4.4 Ang comb 0: 0.2/0.7 deg). Its height is "
                             "[robot] lidar_height_m.");
  raycast::declare(s, c.lidar);
  s.choice("pattern", c.lidar_pattern, {{"grid", LidarPattern::Grid}, {"os0_128", LidarPattern::Os0128}},
           "grid: h_res_deg x v_res_deg over the field of view (the thesis's simulation); os0_128: the OS0-128 beam "
           "pattern, 2048 x 128 (the resolutions are then unused)");
  s.boolean("noise", c.lidar_noise, "OS0 range noise (1.5 cm to 1 m, 5 cm at 50 m)");
}

ScanSpec terrestrialSpec(const SensorsConfig& c) {
  ScanSpec s = ScanSpec::terrestrial(c.terrestrial.h_res_deg, c.robot.terrestrial_height_m);
  const double h = s.model.sensor_height_m;
  s.model = c.terrestrial;
  s.model.name = "terrestrial";
  s.model.sensor_height_m = h;
  if (!c.terrestrial_noise) s.noise = RangeNoise::none();
  s.effects = c.terrestrial_effects;
  s.effects.dark_objects.clear();
  s.effects.dark_objects = darkObjects(c.terrestrial_dark_objects);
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
