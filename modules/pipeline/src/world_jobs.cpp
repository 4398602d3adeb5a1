#include "ess/pipeline/world_jobs.hpp"

#include "ess/common/error.hpp"
#include "ess/common/json.hpp"
#include "ess/common/log.hpp"
#include "ess/common/progress.hpp"
#include "ess/io/fs.hpp"
#include "ess/io/world_io.hpp"
#include "ess/pipeline/world_disturb.hpp"
#include "ess/world/factory_layout.hpp"
#include "ess/world/templates.hpp"

#include <chrono>
#include <cstdio>
#include <fstream>
#include <map>
#include <memory>
#include <stdexcept>

namespace ess::pipeline {

int generateWorldJob(const std::string& dir, const std::string& out, const GenerateOptions& opt,
                     const std::string& summary_path) {
  using Clock = std::chrono::steady_clock;
  const auto t0 = Clock::now();
  const auto w = io::loadWorld(dir);
  for (const auto& warn : w.warnings) log::warn(warn);
  std::map<std::string, std::unique_ptr<ProgressBar>> bars;
  const auto manifest = generateWorld(w, out, opt, [&](const std::string& step, std::size_t d, std::size_t t) {
    auto& b = bars[step];
    if (!b) b = std::make_unique<ProgressBar>(step);
    (*b)(d, t);
  });
  const auto& c = manifest.at("counts");
  std::printf("world %s at %.3g m: %.0f objects from %.0f templates, %.0f triangles\n", dir.c_str(),
              opt.resolution_m, c.at("objects").get<double>(), c.at("templates").get<double>(),
              c.at("triangles").get<double>());
  std::printf("  reference cloud: %.0f points over %.1f m^2\n", c.at("reference_points").get<double>(),
              c.at("reference_area_m2").get<double>());
  std::printf("  voxel model: %.0f occupied voxels (%.0f in OctoMap world.bt)\n",
              c.at("occupied_voxels").get<double>(), c.at("octomap_voxels").get<double>());
  std::printf("  2D projection: %.0f occupied cells; footprint overlaps: %.0f\n",
              c.at("projection_occupied_cells").get<double>(), c.at("footprint_overlaps").get<double>());
  const double seconds = std::chrono::duration<double>(Clock::now() - t0).count();
  std::printf("  done in %.1f s; outputs in %s (picture: %s/projection.png)\n", seconds, out.c_str(), out.c_str());
  if (!summary_path.empty()) {
    Json s = Json::object();
    s["world.dir"] = dir;
    s["world.output_dir"] = out;
    s["world.resolution_m"] = opt.resolution_m;
    for (const char* k : {"objects", "templates", "triangles", "reference_points", "occupied_voxels",
                          "projection_occupied_cells", "footprint_overlaps"})
      s[std::string("world.") + k] = c.at(k).get<double>();
    s["world.hall_size_m"] = manifest.at("hall").at("size_m");
    s["world.generate_seconds"] = seconds;
    io::writeFileAtomic(summary_path, s.dump(2) + "\n");
  }
  return 0;
}

int disturbWorldJob(const std::string& dir, const world::DisturbConfig& cfg, const std::string& out, bool overwrite) {
  const auto w = io::loadWorld(dir);
  const auto s = disturbWorld(w, cfg, out, overwrite);
  std::printf("disturbed %s (%s, seed %llu): %zu of %zu objects shifted (max %.3f m), %zu could not be placed\n",
              dir.c_str(), world::toString(cfg.preset).c_str(), static_cast<unsigned long long>(cfg.seed),
              s.num_shifted, s.num_objects, s.max_offset_m, s.num_failed);
  std::printf("  world in %s, ground truth in %s/ground_truth.csv\n", out.c_str(), out.c_str());
  return 0;
}

int checkWorldJob(const std::string& dir) {
  const auto w = io::loadWorld(dir);
  for (const auto& warn : w.warnings) log::warn(warn);
  const auto scene = world::buildScene(w.hall, w.layout, w.templates, w.layout_path);
  const auto overlaps = world::findFootprintOverlaps(scene);
  for (const auto& [i, j] : overlaps)
    std::printf("%s:%d: '%s' overlaps %s\n", w.layout_path.c_str(), w.layout.objects[i].line,
                scene.objects[i].name.c_str(), j >= 0 ? ("'" + scene.objects[j].name + "'").c_str() : "a pillar");
  // The robot's start: not inside an object's footprint or a pillar (outside the hall is already
  // refused when the world is read).
  const Eigen::Vector2d start = w.hall.start_xy;
  std::size_t bad_start = 0;
  for (std::size_t i = 0; i < scene.objects.size(); ++i)
    if (world::insideConvex(scene.objects[i].footprint, start)) {
      std::printf("%s: the start (%g, %g) lies inside object '%s' (%s:%d)\n", w.ini_path.c_str(), start.x(), start.y(),
                  scene.objects[i].name.c_str(), w.layout_path.c_str(), w.layout.objects[i].line);
      ++bad_start;
    }
  for (std::size_t k = 0; k < w.hall.pillars.size(); ++k)
    if (((start - w.hall.pillars[k]).cwiseAbs().array() <= 0.5 * w.hall.pillar_size_m).all()) {
      std::printf("%s: the start (%g, %g) lies inside pillar %zu at (%g, %g)\n", w.ini_path.c_str(), start.x(), start.y(),
                  k + 1, w.hall.pillars[k].x(), w.hall.pillars[k].y());
      ++bad_start;
    }
  std::printf("%s: %zu objects, %zu templates, %zu triangles, %zu overlaps%s\n", dir.c_str(), scene.objects.size(),
              w.templates.size(), scene.numTriangles(), overlaps.size(), bad_start ? ", a blocked start" : "");
  return overlaps.empty() && bad_start == 0 ? 0 : 1;
}

bool isBuiltinWorld(const std::string& name) { return name == "factory" || name == "cell" || name == "corridor"; }

int builtinWorldJob(const std::string& name, const std::string& out, bool overwrite) {
  if (!isBuiltinWorld(name)) throw std::invalid_argument("unknown built-in world '" + name + "' (factory, cell or corridor)");
  const world::GeneratedWorld g = name == "factory" ? world::generateFactoryWorld()
                                  : name == "cell"  ? world::generateCellWorld()
                                                    : world::generateCorridorWorld();
  io::StagingDir stage(out, overwrite);
  {
    std::ofstream o(stage.file("layout.tsv"));
    world::writeLayout(o, g.layout);
    if (!o) throw IoError(stage.file("layout.tsv") + ": write failed");
  }
  io::writeHallIni(stage.file("world.ini"), g.hall, "built-in world '" + name + "' (ess-world builtin)");
  io::writeTemplates(stage.file("templates"), world::buildTemplateCatalogue());
  stage.commit();
  std::printf("wrote built-in world '%s' (%zu objects) to %s\n", name.c_str(), g.layout.objects.size(), out.c_str());
  return 0;
}

int templatesJob(const std::string& out) {
  const auto cat = world::buildTemplateCatalogue();
  io::writeTemplates(out, cat);
  std::printf("wrote %zu templates to %s\n", cat.size(), out.c_str());
  return 0;
}

}  // namespace ess::pipeline
