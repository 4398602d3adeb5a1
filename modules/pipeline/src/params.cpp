#include "ess/pipeline/world_generate.hpp"
#include "ini.hpp"

namespace ess::pipeline {

GenerateOptions readGenerateOptions(const std::string& path, GenerateOptions o) {
  const detail::Ini ini(path);
  if (!ini.hasSection("generate")) throw ParseError(path, 0, "no [generate] section");
  const std::string s = "generate";
  o.resolution_m = ini.number(s, "resolution_m", o.resolution_m);
  o.density_per_m2 = ini.number(s, "density_per_m2", o.density_per_m2);
  o.projection_z_min_m = ini.number(s, "projection_z_min_m", o.projection_z_min_m);
  o.projection_z_max_m = ini.number(s, "projection_z_max_m", o.projection_z_max_m);
  o.seed = ini.count(s, "seed", o.seed);
  o.write_cloud_ply = ini.boolean(s, "write_cloud_ply", o.write_cloud_ply);
  o.skip_hidden_bottoms = ini.boolean(s, "skip_hidden_bottoms", o.skip_hidden_bottoms);
  try {
    o.checkValid();
  } catch (const std::invalid_argument& e) {
    throw ParseError(path, 0, e.what());
  }
  return o;
}

}  // namespace ess::pipeline
