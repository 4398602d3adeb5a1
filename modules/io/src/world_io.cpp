#include "ess/io/world_io.hpp"

#include "ess/common/error.hpp"
#include "ess/io/mesh_io.hpp"

#include <mrpt/config/CConfigFile.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <set>
#include <sstream>

namespace fs = std::filesystem;

namespace ess::io {
namespace {

double requireDouble(const mrpt::config::CConfigFile& ini, const std::string& path,
                     const std::string& key, double fallback, bool required) {
  if (!ini.keyExists("hall", key)) {
    if (required) throw ParseError(path, 0, "[hall] lacks the required key '" + key + "'");
    return fallback;
  }
  const std::string s = ini.read_string("hall", key, "", false);
  char* end = nullptr;
  const double v = std::strtod(s.c_str(), &end);
  if (s.empty() || end == s.c_str() || (*end != '\0' && !std::isspace(static_cast<unsigned char>(*end))) || !std::isfinite(v))
    throw ParseError(path, 0, "[hall] " + key + " = '" + s + "' is not a finite number");
  return v;
}

std::vector<double> readList(const mrpt::config::CConfigFile& ini, const std::string& path, const std::string& key) {
  std::vector<double> out;
  if (!ini.keyExists("hall", key)) return out;
  std::string s = ini.read_string("hall", key, "", false);
  for (auto& c : s)
    if (c == ',' || c == ';') c = ' ';
  std::istringstream in(s);
  std::string tok;
  while (in >> tok) {
    char* end = nullptr;
    const double v = std::strtod(tok.c_str(), &end);
    if (end == tok.c_str() || *end != '\0' || !std::isfinite(v))
      throw ParseError(path, 0, "[hall] " + key + ": '" + tok + "' is not a finite number");
    out.push_back(v);
  }
  return out;
}

}  // namespace

world::HallConfig readHallIni(const std::string& path) {
  if (!fs::is_regular_file(path)) throw IoError(path + ": missing (a world needs world.ini)");
  mrpt::config::CConfigFile ini(path);
  if (!ini.sectionExists("hall")) throw ParseError(path, 0, "no [hall] section");
  world::HallConfig h;
  h.x_min_m = requireDouble(ini, path, "x_min_m", h.x_min_m, true);
  h.x_max_m = requireDouble(ini, path, "x_max_m", h.x_max_m, true);
  h.y_min_m = requireDouble(ini, path, "y_min_m", h.y_min_m, true);
  h.y_max_m = requireDouble(ini, path, "y_max_m", h.y_max_m, true);
  h.height_m = requireDouble(ini, path, "height_m", h.height_m, false);
  h.pillar_size_m = requireDouble(ini, path, "pillar_size_m", h.pillar_size_m, false);
  h.start_xy.x() = requireDouble(ini, path, "start_x_m", h.x_min_m + 2.05, false);
  h.start_xy.y() = requireDouble(ini, path, "start_y_m", h.y_min_m + 2.05, false);
  const auto px = readList(ini, path, "pillars_x_m"), py = readList(ini, path, "pillars_y_m");
  if (px.size() != py.size())
    throw ParseError(path, 0, "[hall] pillars_x_m and pillars_y_m differ in length");
  for (std::size_t i = 0; i < px.size(); ++i) h.pillars.emplace_back(px[i], py[i]);
  try {
    h.checkValid();
  } catch (const std::invalid_argument& e) {
    throw ParseError(path, 0, e.what());
  }
  return h;
}

void writeHallIni(const std::string& path, const world::HallConfig& h, const std::string& title) {
  std::ofstream o(path);
  if (!o) throw IoError(path + ": cannot write");
  std::ostringstream px, py;
  for (std::size_t i = 0; i < h.pillars.size(); ++i) {
    px << (i ? " " : "") << h.pillars[i].x();
    py << (i ? " " : "") << h.pillars[i].y();
  }
  o << "# " << title << "\n"
    << "# The building shell of a world (MRPT INI). Objects are in layout.tsv, meshes in templates/.\n"
    << "[hall]\n"
    << "# m, interior west wall (required)\nx_min_m = " << h.x_min_m << "\n"
    << "# m, interior east wall (required)\nx_max_m = " << h.x_max_m << "\n"
    << "# m, interior south wall (required)\ny_min_m = " << h.y_min_m << "\n"
    << "# m, interior north wall (required)\ny_max_m = " << h.y_max_m << "\n"
    << "# m, roof height (default 10)\nheight_m = " << h.height_m << "\n"
    << "# m, edge of the square pillars (default 0.5)\npillar_size_m = " << h.pillar_size_m << "\n"
    << "# m, pillar centres, x then y, space separated lists of equal length (default none)\n"
    << "pillars_x_m = " << px.str() << "\npillars_y_m = " << py.str() << "\n"
    << "# m, robot start position (default x_min_m + 2.05, y_min_m + 2.05: grid cell [20, 20])\n"
    << "start_x_m = " << h.start_xy.x() << "\nstart_y_m = " << h.start_xy.y() << "\n";
  if (!o) throw IoError(path + ": write failed");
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
    w.templates.emplace(stem, std::move(t));
    loaded.insert(stem);
  }
  return w;
}

void writeTemplates(const std::string& templates_dir, const std::vector<world::TemplateModel>& catalogue) {
  std::error_code ec;
  fs::create_directories(templates_dir, ec);
  if (ec) throw IoError(templates_dir + ": cannot create: " + ec.message());
  for (const auto& t : catalogue) writeObj(templates_dir + "/" + t.name + ".obj", t.mesh, "category: " + t.category);
}

}  // namespace ess::io
