// ess-world: build, check and disturb factory worlds (layout + templates -> models).
#include "ess/common/cli.hpp"
#include "ess/common/error.hpp"
#include "ess/common/json.hpp"
#include "ess/common/log.hpp"
#include "ess/common/progress.hpp"
#include "ess/io/fs.hpp"
#include "ess/io/world_io.hpp"
#include "ess/pipeline/world_disturb.hpp"
#include "ess/pipeline/world_generate.hpp"
#include "ess/world/factory_layout.hpp"
#include "ess/world/templates.hpp"

#include <chrono>
#include <cstdio>
#include <fstream>
#include <iostream>
#include <map>
#include <memory>

namespace {

const char* kUsage = R"(usage: ess-world <command> [options]

Commands:
  generate WORLD_DIR --out DIR   Build every model of a world: mesh.ply (per-face object id),
                                 reference_cloud.pcd/.ply (per-point object id), occupancy.grid,
                                 world.bt (OctoMap), projection.pgm/.yaml/.png, manifest.json.
      --params FILE      read defaults from FILE's [generate] section (see params/world.ini)
      --resolution M     voxel edge in metres (default 0.1)
      --density N        reference cloud density, points per m^2 (default 10000 = 1 per cm^2)
      --zmin M --zmax M  2D projection band in metres (default 0.1 and 0.9)
      --seed N           sampling seed (default 1)
      --no-ply           write the reference cloud as PCD only
      --summary FILE     also write the run's summary keys (world.*) to FILE (JSON)
      --force            replace DIR if it exists
  disturb WORLD_DIR --preset P --out DIR
                                 Write a disturbed copy of a world (layout.tsv, world.ini,
                                 templates/) and ground_truth.csv (name, dx, dy, dz, dyaw, shifted).
      --preset P         small (1/3 of objects, N(0, 0.01 m^2)), medium (2/3, N(0, 0.25 m^2)),
                         big (all, N(0, 1 m^2)), nine (3 manipulators, 4 lifters, 2 others,
                         0.10-0.20 m in x, y or both)
      --seed N           random seed (default 1)
      --force            replace DIR if it exists
  check WORLD_DIR                Parse and place a world; report overlaps; exit 1 on any error.
  builtin NAME --out DIR         Write a built-in world (factory or cell): layout.tsv, world.ini,
                                 templates/ (the procedural templates as OBJ).
      --force            replace DIR if it exists
  templates --out DIR            Write the procedural templates as OBJ files.

A world directory holds layout.tsv (Fig. A.3 format: Node name X Y Z RX RY RZ Filename, metres
and radians), world.ini ([hall] extent, height, pillars, start) and templates/<Filename>.obj|.ply.
Outputs are written atomically: on failure no partial directory is left behind.
Exit status: 0 success, 1 error in the input or while writing, 2 usage error.
)";

using Clock = std::chrono::steady_clock;

double secondsSince(Clock::time_point t0) {
  return std::chrono::duration<double>(Clock::now() - t0).count();
}

std::string requireOne(const ess::Args& a, const char* what) {
  if (a.positional().size() != 1) throw ess::UsageError(std::string("expected one ") + what);
  return a.positional()[0];
}

std::string requireOut(const ess::Args& a) {
  if (!a.has("out")) throw ess::UsageError("--out DIR is required");
  return a.get("out", "");
}

int cmdGenerate(int argc, char** argv) {
  ess::Args a(argc, argv, 2, {"help", "force", "no-ply"},
              {"out", "resolution", "density", "zmin", "zmax", "seed", "params", "summary"});
  if (a.flag("help")) { std::cout << kUsage; return 0; }
  const std::string dir = requireOne(a, "WORLD_DIR"), out = requireOut(a);
  ess::pipeline::GenerateOptions opt;
  if (a.has("params")) opt = ess::pipeline::readGenerateOptions(a.get("params", ""));
  opt.resolution_m = a.number("resolution", opt.resolution_m);
  opt.density_per_m2 = a.number("density", opt.density_per_m2);
  opt.projection_z_min_m = a.number("zmin", opt.projection_z_min_m);
  opt.projection_z_max_m = a.number("zmax", opt.projection_z_max_m);
  opt.seed = static_cast<std::uint64_t>(a.integer("seed", 1));
  if (a.flag("no-ply")) opt.write_cloud_ply = false;
  opt.overwrite = a.flag("force");
  try { opt.checkValid(); } catch (const std::invalid_argument& e) { throw ess::UsageError(e.what()); }
  const auto t0 = Clock::now();
  const auto w = ess::io::loadWorld(dir);
  for (const auto& warn : w.warnings) ess::log::warn(warn);
  std::map<std::string, std::unique_ptr<ess::ProgressBar>> bars;
  const auto manifest = ess::pipeline::generateWorld(
      w, out, opt, [&](const std::string& step, std::size_t d, std::size_t t) {
        auto& b = bars[step];
        if (!b) b = std::make_unique<ess::ProgressBar>(step);
        (*b)(d, t);
      });
  const auto& c = *manifest.find("counts");
  std::printf("world %s at %.3g m: %.0f objects from %.0f templates, %.0f triangles\n", dir.c_str(),
              opt.resolution_m, c.find("objects")->number(), c.find("templates")->number(),
              c.find("triangles")->number());
  std::printf("  reference cloud: %.0f points over %.1f m^2\n", c.find("reference_points")->number(),
              c.find("reference_area_m2")->number());
  std::printf("  voxel model: %.0f occupied voxels (%.0f in OctoMap world.bt)\n",
              c.find("occupied_voxels")->number(), c.find("octomap_voxels")->number());
  std::printf("  2D projection: %.0f occupied cells; footprint overlaps: %.0f\n",
              c.find("projection_occupied_cells")->number(), c.find("footprint_overlaps")->number());
  const double seconds = secondsSince(t0);
  std::printf("  done in %.1f s; outputs in %s (picture: %s/projection.png)\n", seconds, out.c_str(), out.c_str());
  if (a.has("summary")) {
    ess::Json s = ess::Json::object();
    s["world.dir"] = dir;
    s["world.output_dir"] = out;
    s["world.resolution_m"] = opt.resolution_m;
    for (const char* k : {"objects", "templates", "triangles", "reference_points", "occupied_voxels",
                          "projection_occupied_cells", "footprint_overlaps"})
      s[std::string("world.") + k] = c.find(k)->number();
    s["world.hall_size_m"] = *manifest.find("hall")->find("size_m");
    s["world.generate_seconds"] = seconds;
    ess::io::writeFileAtomic(a.get("summary", ""), s.dump(2) + "\n");
  }
  return 0;
}

int cmdDisturb(int argc, char** argv) {
  ess::Args a(argc, argv, 2, {"help", "force"}, {"out", "preset", "seed"});
  if (a.flag("help")) { std::cout << kUsage; return 0; }
  const std::string dir = requireOne(a, "WORLD_DIR"), out = requireOut(a);
  if (!a.has("preset")) throw ess::UsageError("--preset is required (small, medium, big, nine)");
  ess::world::DisturbConfig cfg;
  try { cfg.preset = ess::world::parseDisturbPreset(a.get("preset", "")); }
  catch (const std::invalid_argument& e) { throw ess::UsageError(e.what()); }
  cfg.seed = static_cast<std::uint64_t>(a.integer("seed", 1));
  const auto w = ess::io::loadWorld(dir);
  const auto s = ess::pipeline::disturbWorld(w, cfg, out, a.flag("force"));
  std::printf("disturbed %s (%s, seed %llu): %zu of %zu objects shifted (max %.3f m), %zu could not be placed\n",
              dir.c_str(), ess::world::toString(cfg.preset).c_str(), static_cast<unsigned long long>(cfg.seed),
              s.num_shifted, s.num_objects, s.max_offset_m, s.num_failed);
  std::printf("  world in %s, ground truth in %s/ground_truth.csv\n", out.c_str(), out.c_str());
  return 0;
}

int cmdCheck(int argc, char** argv) {
  ess::Args a(argc, argv, 2, {"help"}, {});
  if (a.flag("help")) { std::cout << kUsage; return 0; }
  const std::string dir = requireOne(a, "WORLD_DIR");
  const auto w = ess::io::loadWorld(dir);
  for (const auto& warn : w.warnings) ess::log::warn(warn);
  const auto scene = ess::world::buildScene(w.hall, w.layout, w.templates, w.layout_path);
  const auto overlaps = ess::world::findFootprintOverlaps(scene);
  for (const auto& [i, j] : overlaps)
    std::printf("%s:%d: '%s' overlaps %s\n", w.layout_path.c_str(), w.layout.objects[i].line,
                scene.objects[i].name.c_str(), j >= 0 ? ("'" + scene.objects[j].name + "'").c_str() : "a pillar");
  std::printf("%s: %zu objects, %zu templates, %zu triangles, %zu overlaps\n", dir.c_str(), scene.objects.size(),
              w.templates.size(), scene.numTriangles(), overlaps.size());
  return overlaps.empty() ? 0 : 1;
}

int cmdBuiltin(int argc, char** argv) {
  ess::Args a(argc, argv, 2, {"help", "force"}, {"out"});
  if (a.flag("help")) { std::cout << kUsage; return 0; }
  const std::string name = requireOne(a, "NAME (factory or cell)"), out = requireOut(a);
  ess::world::GeneratedWorld g;
  if (name == "factory") g = ess::world::generateFactoryWorld();
  else if (name == "cell") g = ess::world::generateCellWorld();
  else throw ess::UsageError("unknown built-in world '" + name + "' (factory or cell)");
  ess::io::StagingDir stage(out, a.flag("force"));
  {
    std::ofstream o(stage.file("layout.tsv"));
    ess::world::writeLayout(o, g.layout);
    if (!o) throw ess::IoError(stage.file("layout.tsv") + ": write failed");
  }
  ess::io::writeHallIni(stage.file("world.ini"), g.hall, "built-in world '" + name + "' (ess-world builtin)");
  ess::io::writeTemplates(stage.file("templates"), ess::world::buildTemplateCatalogue());
  stage.commit();
  std::printf("wrote built-in world '%s' (%zu objects) to %s\n", name.c_str(), g.layout.objects.size(), out.c_str());
  return 0;
}

int cmdTemplates(int argc, char** argv) {
  ess::Args a(argc, argv, 2, {"help"}, {"out"});
  if (a.flag("help")) { std::cout << kUsage; return 0; }
  if (!a.positional().empty()) throw ess::UsageError("templates takes no positional argument");
  const std::string out = requireOut(a);
  const auto cat = ess::world::buildTemplateCatalogue();
  ess::io::writeTemplates(out, cat);
  std::printf("wrote %zu templates to %s\n", cat.size(), out.c_str());
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  if (argc < 2) { std::fputs(kUsage, stderr); return 2; }
  const std::string cmd = argv[1];
  if (cmd == "--help" || cmd == "-h" || cmd == "help") { std::fputs(kUsage, stdout); return 0; }
  try {
    if (cmd == "generate") return cmdGenerate(argc, argv);
    if (cmd == "disturb") return cmdDisturb(argc, argv);
    if (cmd == "check") return cmdCheck(argc, argv);
    if (cmd == "builtin") return cmdBuiltin(argc, argv);
    if (cmd == "templates") return cmdTemplates(argc, argv);
    throw ess::UsageError("unknown command '" + cmd + "'");
  } catch (const ess::UsageError& e) {
    std::fprintf(stderr, "ess-world: %s\n(run 'ess-world --help' for usage)\n", e.what());
    return 2;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "ess-world: error: %s\n", e.what());
    return 1;
  }
}
