#pragma once
// The ess-world sub-commands as jobs: each loads its input, does the work, prints its report to
// stdout (warnings to the log) and returns the exit status. apps/ess-world only parses options.

#include "ess/pipeline/world_generate.hpp"
#include "ess/world/disturb.hpp"

#include <string>

namespace ess::pipeline {

/// `generate`: loads `world_dir`, generates every model into `out_dir` (with progress bars),
/// prints the counts; with `summary_path`, also writes the world.* summary keys there (JSON).
int generateWorldJob(const std::string& world_dir, const std::string& out_dir, const GenerateOptions& opt,
                     const std::string& summary_path = "");

/// `disturb`: a disturbed copy of `world_dir` in `out_dir` and what moved.
int disturbWorldJob(const std::string& world_dir, const world::DisturbConfig& cfg, const std::string& out_dir,
                    bool overwrite);

/// `check`: parses and places a world, prints every footprint overlap; 1 when there is one.
int checkWorldJob(const std::string& world_dir);

/// True for the names builtinWorldJob knows (factory, cell).
bool isBuiltinWorld(const std::string& name);
/// `builtin`: writes a built-in world (layout.tsv, world.ini, templates/) to `out_dir` atomically.
/// Throws std::invalid_argument for an unknown name.
int builtinWorldJob(const std::string& name, const std::string& out_dir, bool overwrite);

/// `templates`: writes the procedural templates as OBJ files into `out_dir`.
int templatesJob(const std::string& out_dir);

}  // namespace ess::pipeline
