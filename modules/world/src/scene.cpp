#include "ess/world/scene.hpp"

#include <algorithm>

#include "ess/common/error.hpp"

#include <sstream>

namespace ess::world {

Mesh Scene::combinedMesh() const {
  Mesh m = shell;
  for (const auto& o : objects) m.append(o.mesh);
  return m;
}

Aabb Scene::bounds() const {
  Aabb b = shell.bounds();
  for (const auto& o : objects) b.extend(o.bounds);
  return b;
}

std::size_t Scene::numTriangles() const {
  std::size_t n = shell.numTriangles();
  for (const auto& o : objects) n += o.mesh.numTriangles();
  return n;
}

Scene buildScene(const HallConfig& hall, const Layout& layout, const TemplateLibrary& templates,
                 const std::string& layout_source) {
  hall.checkValid();
  Scene scene;
  scene.hall = hall;
  scene.shell = buildHallShell(hall);
  scene.objects.reserve(layout.objects.size());
  for (std::size_t i = 0; i < layout.objects.size(); ++i) {
    const auto& row = layout.objects[i];
    const std::string stem = templateStem(row.filename);
    const auto it = templates.find(stem);
    if (it == templates.end())
      throw ParseError(layout_source, row.line,
                       "object '" + row.name + "': unknown template '" + row.filename + "'");
    PlacedObject o;
    o.id = static_cast<int>(i);
    o.name = row.name;
    o.template_name = stem;
    o.category = it->second.category;
    o.parts = it->second.parts;
    o.pose = poseFromXyzRpy(row.xyz, row.rpy);
    o.mesh = it->second.mesh.transformed(o.pose);
    o.bounds = o.mesh.bounds();
    o.footprint = footprintOf(o.mesh);
    const auto [lo, hi] = polygonBounds(o.footprint);
    if (!hall.inside(lo) || !hall.inside(hi) || o.bounds.max.z() > hall.height_m ||
        o.bounds.min.z() < -1e-9) {
      std::ostringstream s;
      s << "object '" << row.name << "' at (" << row.xyz.x() << ", " << row.xyz.y()
        << ") is outside the hall (x " << hall.x_min_m << ".." << hall.x_max_m << ", y "
        << hall.y_min_m << ".." << hall.y_max_m << ", z 0.." << hall.height_m << " m)";
      throw ParseError(layout_source, row.line, s.str());
    }
    scene.objects.push_back(std::move(o));
  }
  return scene;
}

std::vector<std::pair<int, int>> findFootprintOverlaps(const Scene& scene, double tolerance_m) {
  std::vector<std::pair<int, int>> out;
  const auto& objs = scene.objects;
  const double s = 0.5 * scene.hall.pillar_size_m;
  // Sweep and prune along x: only objects whose x extents meet are compared (100 k rows take
  // well under a second instead of minutes).
  std::vector<std::pair<Eigen::Vector2d, Eigen::Vector2d>> box(objs.size());
  std::vector<int> order(objs.size());
  for (std::size_t i = 0; i < objs.size(); ++i) {
    box[i] = polygonBounds(objs[i].footprint);
    order[i] = static_cast<int>(i);
  }
  std::sort(order.begin(), order.end(), [&](int a, int b) { return box[a].first.x() < box[b].first.x(); });
  for (std::size_t oi = 0; oi < order.size(); ++oi) {
    const int i = order[oi];
    for (std::size_t oj = oi + 1; oj < order.size(); ++oj) {
      const int j = order[oj];
      if (box[j].first.x() > box[i].second.x()) break;
      if (box[i].second.y() < box[j].first.y() || box[j].second.y() < box[i].first.y()) continue;
      if (convexOverlap(objs[i].footprint, objs[j].footprint, tolerance_m)) out.emplace_back(std::min(i, j), std::max(i, j));
    }
  }
  for (std::size_t i = 0; i < objs.size(); ++i)
    for (std::size_t p = 0; p < scene.hall.pillars.size(); ++p) {
      const auto& c = scene.hall.pillars[p];
      if (box[i].second.x() < c.x() - s || box[i].first.x() > c.x() + s || box[i].second.y() < c.y() - s ||
          box[i].first.y() > c.y() + s)
        continue;
      const Polygon2 sq = {{c.x() - s, c.y() - s}, {c.x() + s, c.y() - s}, {c.x() + s, c.y() + s}, {c.x() - s, c.y() + s}};
      if (convexOverlap(objs[i].footprint, sq, tolerance_m)) out.emplace_back(static_cast<int>(i), -1 - static_cast<int>(p));
    }
  // The order of the pairwise scan: by the first object, pillars (negative) after its objects.
  std::sort(out.begin(), out.end(), [](const auto& a, const auto& b) {
    if (a.first != b.first) return a.first < b.first;
    if ((a.second < 0) != (b.second < 0)) return a.second >= 0;
    return a.second >= 0 ? a.second < b.second : a.second > b.second;
  });
  return out;
}

TemplateLibrary proceduralLibrary() {
  TemplateLibrary lib;
  for (auto& t : buildTemplateCatalogue()) {
    std::string name = t.name;
    lib.emplace(std::move(name), std::move(t));
  }
  return lib;
}

}  // namespace ess::world
