// ess-world: build, check and disturb factory worlds (layout + templates -> models).
#include "ess/common/params.hpp"
#include "ess/common/cli.hpp"
#include "ess/io/fs.hpp"
#include "ess/pipeline/world_jobs.hpp"

#include <cstdio>
#include <iostream>
#include <vector>
#include <stdexcept>

namespace {

const char* kUsage = R"(usage: ess-world <command> [options]

Commands:
  generate WORLD_DIR --out DIR   Build every model of a world: mesh.ply (per-face object id),
                                 reference_cloud.pcd/.ply (per-point object id), occupancy.grid,
                                 world.bt (OctoMap), projection.pgm/.yaml/.png, manifest.json.
      --params FILE      read defaults from FILE's [generate] section (see params/world.ini; an
                         unknown key is an error naming FILE:LINE)
      --print-params     print the effective [generate] values (after the flags) and exit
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
  check WORLD_DIR                Parse and place a world; report overlaps and a start inside an
                                 object or a pillar; exit 1 on any of them.
  builtin NAME --out DIR         Write a built-in world (factory, cell or corridor): layout.tsv, world.ini,
                                 templates/ (the procedural templates as OBJ).
      --force            replace DIR if it exists
  templates --out DIR            Write the procedural templates as OBJ files.

A world directory holds layout.tsv (Fig. A.3 format: Node name X Y Z RX RY RZ Filename, metres
and radians), world.ini ([hall] extent, height, pillars, start) and templates/<Filename>.obj|.ply.
Outputs are written atomically: on failure or SIGINT/SIGTERM no partial directory is left behind
(one left by a killed run is removed by the next run for the same DIR). An output DIR that is,
contains or lies inside the input WORLD_DIR is refused (even with --force).
Exit status: 0 success, 1 error in the input or while writing, 2 usage error.
)";

std::string requireOne(const ess::Args& a, const char* what) {
  if (a.positional().size() != 1) throw ess::UsageError(std::string("expected one ") + what);
  return a.positional()[0];
}

std::string requireOut(const ess::Args& a) {
  if (!a.has("out")) throw ess::UsageError("--out DIR is required");
  return a.get("out", "");
}

int cmdGenerate(int argc, char** argv) {
  ess::Args a(argc, argv, 2, {"help", "force", "no-ply", "print-params"},
              {"out", "resolution", "density", "zmin", "zmax", "seed", "params", "summary"});
  if (a.flag("help")) { std::cout << kUsage; return 0; }
  ess::pipeline::GenerateOptions opt;
  if (a.has("params")) opt = ess::pipeline::readGenerateOptions(a.get("params", ""));
  opt.resolution_m = a.number("resolution", opt.resolution_m);
  opt.density_per_m2 = a.number("density", opt.density_per_m2);
  opt.projection_z_min_m = a.number("zmin", opt.projection_z_min_m);
  opt.projection_z_max_m = a.number("zmax", opt.projection_z_max_m);
  opt.seed = static_cast<std::uint64_t>(a.integer("seed", static_cast<long long>(opt.seed)));
  if (a.flag("no-ply")) opt.write_cloud_ply = false;
  opt.overwrite = a.flag("force");
  try { opt.checkValid(); } catch (const std::invalid_argument& e) { throw ess::UsageError(e.what()); }
  if (a.flag("print-params")) {
    ess::pipeline::GenerateOptions shown;
    ess::params::Schema s;
    declare(s, shown);  // the defaults, then the effective values
    shown = opt;
    std::cout << s.print();
    return 0;
  }
  const std::string dir = requireOne(a, "WORLD_DIR"), out = requireOut(a);
  return ess::pipeline::generateWorldJob(dir, out, opt, a.get("summary", ""));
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
  return ess::pipeline::disturbWorldJob(dir, cfg, out, a.flag("force"));
}

int cmdCheck(int argc, char** argv) {
  ess::Args a(argc, argv, 2, {"help"}, {});
  if (a.flag("help")) { std::cout << kUsage; return 0; }
  return ess::pipeline::checkWorldJob(requireOne(a, "WORLD_DIR"));
}

int cmdBuiltin(int argc, char** argv) {
  ess::Args a(argc, argv, 2, {"help", "force"}, {"out"});
  if (a.flag("help")) { std::cout << kUsage; return 0; }
  const std::string name = requireOne(a, "NAME (factory, cell or corridor)"), out = requireOut(a);
  if (!ess::pipeline::isBuiltinWorld(name)) throw ess::UsageError("unknown built-in world '" + name + "' (factory, cell or corridor)");
  return ess::pipeline::builtinWorldJob(name, out, a.flag("force"));
}

int cmdTemplates(int argc, char** argv) {
  ess::Args a(argc, argv, 2, {"help"}, {"out"});
  if (a.flag("help")) { std::cout << kUsage; return 0; }
  if (!a.positional().empty()) throw ess::UsageError("templates takes no positional argument");
  return ess::pipeline::templatesJob(requireOut(a));
}

}  // namespace

int main(int argc, char** argv) {
  if (argc < 2) { std::fputs(kUsage, stderr); return 2; }
  const std::string cmd = argv[1];
  ess::io::removeStagingOnSignals();  // SIGINT/SIGTERM leave no <out>.partial-<pid> behind
  if (cmd == "--help" || cmd == "-h" || cmd == "help") { std::fputs(kUsage, stdout); return 0; }
  try {
    if (cmd == "generate") return cmdGenerate(argc, argv);
    if (cmd == "--print-params") {  // the tool's one parameter file: generate's [generate]
      std::vector<char*> v{argv[0], const_cast<char*>("generate")};
      for (int i = 1; i < argc; ++i) v.push_back(argv[i]);
      return cmdGenerate(static_cast<int>(v.size()), v.data());
    }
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
