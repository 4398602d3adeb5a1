#include "ess/io/world_io.hpp"

#include "ess/common/error.hpp"
#include "ess/io/mesh_io.hpp"

#include "ess/common/params.hpp"
#include "ess/io/fs.hpp"

#include <cmath>
#include <filesystem>
#include <fstream>
#include <optional>
#include <set>
#include <sstream>

namespace fs = std::filesystem;

namespace ess::io {
namespace {

// world.ini as declared once: reading, the error messages and the written file come from it.
struct HallFile {
  world::HallConfig hall;
  std::vector<double> pillars_x, pillars_y;
  std::optional<double> start_x, start_y;
  std::optional<double> x_min, x_max, y_min, y_max;
};

params::Schema hallSchema(HallFile& f) {
  params::Schema s;
  s.section("hall", "The building shell of a world. Objects are in layout.tsv, meshes in templates/.");
  s.optionalNumber("x_min_m", f.x_min, "m", params::any(), "interior west wall (required)");
  s.optionalNumber("x_max_m", f.x_max, "m", params::any(), "interior east wall (required)");
  s.optionalNumber("y_min_m", f.y_min, "m", params::any(), "interior south wall (required)");
  s.optionalNumber("y_max_m", f.y_max, "m", params::any(), "interior north wall (required)");
  s.number("height_m", f.hall.height_m, "m", params::positive(), "roof height");
  s.number("pillar_size_m", f.hall.pillar_size_m, "m", params::positive(), "edge of the square pillars");
  s.numbers("pillars_x_m", f.pillars_x, "m", params::any(), "pillar centres' x (a list as long as pillars_y_m)");
  s.numbers("pillars_y_m", f.pillars_y, "m", params::any(), "pillar centres' y");
  s.optionalNumber("start_x_m", f.start_x, "m", params::any(), "robot start position x (unset: x_min_m + 2.05, grid cell 20)");
  s.optionalNumber("start_y_m", f.start_y, "m", params::any(), "robot start position y (unset: y_min_m + 2.05)");
  return s;
}

// templates/<name>.parts.ini: the fixed base of an articulated template.
params::Schema partsSchema(world::TemplateParts& p) {
  params::Schema s;
  s.section("parts", "The part of an articulated template fixed to the floor (docs/world-format.md).");
  s.number("base_max_z_m", p.base_max_z_m, "m", params::positive(),
           "the base is the part of the mesh below this height (template frame): it decides in place / shifted");
  s.number("reach_m", p.reach_m, "m", params::nonNegative(),
           "x-y radius about the base's centre that every configuration stays within (measured points there are "
           "the object's, not unexpected equipment)");
  return s;
}

}  // namespace

world::TemplateParts readTemplateParts(const std::string& path) {
  world::TemplateParts p;
  p.base_max_z_m = 0.5;
  const params::Schema schema = partsSchema(p);
  const params::Document doc = params::Document::parse(readFile(path), path);
  if (!doc.hasSection("parts")) throw ParseError(path, 0, "no [parts] section");
  schema.apply(doc);
  doc.rejectUnused(schema.known());
  return p;
}

void writeTemplateParts(const std::string& path, const world::TemplateParts& parts, const std::string& title) {
  world::TemplateParts p = parts;
  writeFileAtomic(path, "# " + title + "\n" + partsSchema(p).print());
}

world::HallConfig readHallIni(const std::string& path) {
  if (!fs::is_regular_file(path)) throw IoError(path + ": missing (a world needs world.ini)");
  HallFile f;
  const params::Schema schema = hallSchema(f);
  const params::Document doc = params::Document::parse(readFile(path), path);
  if (!doc.hasSection("hall")) throw ParseError(path, 0, "no [hall] section");
  // An empty pillar list is allowed ("pillars_x_m =").
  for (const char* k : {"pillars_x_m", "pillars_y_m"}) {
    const auto* e = doc.find("hall", k);
    if (e && e->value.empty()) e->used = true;
  }
  schema.apply(doc);
  doc.rejectUnused(schema.known());
  for (const auto* k : {"x_min_m", "x_max_m", "y_min_m", "y_max_m"})
    if (!doc.find("hall", k)) throw ParseError(path, 0, std::string("[hall] lacks the required key '") + k + "'");
  world::HallConfig h = f.hall;
  h.x_min_m = *f.x_min;
  h.x_max_m = *f.x_max;
  h.y_min_m = *f.y_min;
  h.y_max_m = *f.y_max;
  h.start_xy = {f.start_x.value_or(h.x_min_m + 2.05), f.start_y.value_or(h.y_min_m + 2.05)};
  if (f.pillars_x.size() != f.pillars_y.size())
    doc.fail("hall", "[hall] pillars_x_m and pillars_y_m differ in length");
  h.pillars.clear();
  for (std::size_t i = 0; i < f.pillars_x.size(); ++i) h.pillars.emplace_back(f.pillars_x[i], f.pillars_y[i]);
  try {
    h.checkValid();
  } catch (const std::invalid_argument& e) {
    doc.fail("hall", e.what());
  }
  return h;
}

void writeHallIni(const std::string& path, const world::HallConfig& h, const std::string& title) {
  HallFile f;
  const params::Schema schema = hallSchema(f);  // defaults recorded before the values are set
  f.hall = h;
  f.x_min = h.x_min_m;
  f.x_max = h.x_max_m;
  f.y_min = h.y_min_m;
  f.y_max = h.y_max_m;
  f.start_x = h.start_xy.x();
  f.start_y = h.start_xy.y();
  f.pillars_x.clear();
  f.pillars_y.clear();
  for (const auto& p : h.pillars) {
    f.pillars_x.push_back(p.x());
    f.pillars_y.push_back(p.y());
  }
  writeFileAtomic(path, "# " + title + "\n" + schema.print());
}

WorldFiles loadWorld(const std::string& dir_in) {
  WorldFiles w;
  w.dir = dir_in;
  while (w.dir.size() > 1 && w.dir.back() == '/') w.dir.pop_back();
  if (!fs::is_directory(w.dir)) throw IoError(w.dir + ": not a world directory");
  w.layout_path = w.dir + "/layout.tsv";
  w.ini_path = w.dir + "/world.ini";
  w.templates_dir = w.dir + "/templates";
  w.hall = readHallIni(w.ini_path);
  {
    std::ifstream in(w.layout_path);
    if (!in) throw IoError(w.layout_path + ": missing or unreadable");
    w.layout = world::parseLayout(in, w.layout_path);
  }
  if (w.layout.objects.empty()) throw ParseError(w.layout_path, 0, "layout has no object");
  std::set<std::string> loaded;
  for (const auto& row : w.layout.objects) {
    const std::string stem = world::templateStem(row.filename);
    if (loaded.count(stem)) continue;
    std::string file;
    for (const char* ext : {".obj", ".ply", ".OBJ", ".PLY"}) {
      const std::string cand = w.templates_dir + "/" + stem + ext;
      if (fs::is_regular_file(cand)) { file = cand; break; }
    }
    if (file.empty())
      throw ParseError(w.layout_path, row.line,
                       "object '" + row.name + "': unknown template '" + row.filename + "' (no " +
                           stem + ".obj or .ply in " + w.templates_dir + ")");
    std::size_t dropped = 0;
    world::TemplateModel t;
    t.name = stem;
    t.mesh = readMesh(file, &dropped);
    t.category = "object";
    if (dropped) w.warnings.push_back(file + ": dropped " + std::to_string(dropped) + " degenerate faces");
    // The category of a template is the first line "# category: X" of its OBJ, when present.
    std::ifstream head(file);
    std::string first;
    for (int k = 0; k < 3 && std::getline(head, first); ++k)
      if (first.rfind("# category: ", 0) == 0) t.category = first.substr(12);
    const std::string parts = w.templates_dir + "/" + stem + ".parts.ini";
    if (fs::is_regular_file(parts)) t.parts = readTemplateParts(parts);
    w.templates.emplace(stem, std::move(t));
    loaded.insert(stem);
  }
  return w;
}

void writeTemplates(const std::string& templates_dir, const std::vector<world::TemplateModel>& catalogue) {
  std::error_code ec;
  fs::create_directories(templates_dir, ec);
  if (ec) throw IoError(templates_dir + ": cannot create: " + ec.message());
  for (const auto& t : catalogue) {
    writeObj(templates_dir + "/" + t.name + ".obj", t.mesh, "category: " + t.category);
    if (t.parts.articulated())
      writeTemplateParts(templates_dir + "/" + t.name + ".parts.ini", t.parts, t.name + ": articulated template");
  }
}

}  // namespace ess::io
