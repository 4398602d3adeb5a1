#pragma once
// A world directory: layout.tsv + world.ini (hall, MRPT INI) + templates/ (OBJ or PLY meshes).

#include "ess/world/hall.hpp"
#include "ess/world/layout.hpp"
#include "ess/world/scene.hpp"

#include <string>
#include <vector>

namespace ess::io {

struct WorldFiles {
  std::string dir;            ///< the world directory
  std::string layout_path;    ///< dir/layout.tsv
  std::string ini_path;       ///< dir/world.ini
  std::string templates_dir;  ///< dir/templates
  world::HallConfig hall;
  world::Layout layout;
  world::TemplateLibrary templates;  ///< only the templates the layout names
  std::vector<std::string> warnings;  ///< e.g. degenerate faces dropped
};

/// Reads a world directory (a template's optional sidecar <name>.parts.ini into its parts). Every problem is an exception naming the file (and line where there
/// is one): a missing file, a bad layout row, a template that does not exist or does not parse.
WorldFiles loadWorld(const std::string& dir);

/// Reads world.ini's [hall] section (keys documented in params/world.ini.md).
world::HallConfig readHallIni(const std::string& path);
/// Writes a world.ini for `hall`, each key with its unit and meaning.
void writeHallIni(const std::string& path, const world::HallConfig& hall, const std::string& title);

/// Reads a template's sidecar templates/<name>.parts.ini ([parts] base_max_z_m, reach_m). ParseError
/// naming the file and line on a bad or unknown key.
world::TemplateParts readTemplateParts(const std::string& path);
/// Writes a sidecar, each key with its unit and meaning.
void writeTemplateParts(const std::string& path, const world::TemplateParts& parts, const std::string& title);

/// Writes each template as templates_dir/<name>.obj (and <name>.parts.ini when articulated).
void writeTemplates(const std::string& templates_dir, const std::vector<world::TemplateModel>& catalogue);

}  // namespace ess::io
