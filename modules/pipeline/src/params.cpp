#include "ess/common/error.hpp"
#include "ess/pipeline/world_generate.hpp"

#include <mrpt/config/CConfigFile.h>

#include <cmath>
#include <filesystem>

namespace ess::pipeline {
namespace {

double number(const mrpt::config::CConfigFile& ini, const std::string& path, const char* key, double fallback) {
  if (!ini.keyExists("generate", key)) return fallback;
  const std::string s = ini.read_string("generate", key, "", false);
  char* end = nullptr;
  const double v = std::strtod(s.c_str(), &end);
  if (s.empty() || end == s.c_str() || *end != '\0' || !std::isfinite(v))
    throw ParseError(path, 0, std::string("[generate] ") + key + " = '" + s + "' is not a finite number");
  return v;
}

bool boolean(const mrpt::config::CConfigFile& ini, const std::string& path, const char* key, bool fallback) {
  if (!ini.keyExists("generate", key)) return fallback;
  const std::string s = ini.read_string("generate", key, "", false);
  if (s == "true" || s == "1" || s == "yes") return true;
  if (s == "false" || s == "0" || s == "no") return false;
  throw ParseError(path, 0, std::string("[generate] ") + key + " = '" + s + "' is not true or false");
}

}  // namespace

GenerateOptions readGenerateOptions(const std::string& path, GenerateOptions o) {
  if (!std::filesystem::is_regular_file(path)) throw IoError(path + ": parameter file not found");
  mrpt::config::CConfigFile ini(path);
  if (!ini.sectionExists("generate")) throw ParseError(path, 0, "no [generate] section");
  o.resolution_m = number(ini, path, "resolution_m", o.resolution_m);
  o.density_per_m2 = number(ini, path, "density_per_m2", o.density_per_m2);
  o.projection_z_min_m = number(ini, path, "projection_z_min_m", o.projection_z_min_m);
  o.projection_z_max_m = number(ini, path, "projection_z_max_m", o.projection_z_max_m);
  const double seed = number(ini, path, "seed", static_cast<double>(o.seed));
  if (seed < 0 || seed != std::floor(seed)) throw ParseError(path, 0, "[generate] seed must be a non-negative integer");
  o.seed = static_cast<std::uint64_t>(seed);
  o.write_cloud_ply = boolean(ini, path, "write_cloud_ply", o.write_cloud_ply);
  o.skip_hidden_bottoms = boolean(ini, path, "skip_hidden_bottoms", o.skip_hidden_bottoms);
  try {
    o.checkValid();
  } catch (const std::invalid_argument& e) {
    throw ParseError(path, 0, e.what());
  }
  return o;
}

}  // namespace ess::pipeline
