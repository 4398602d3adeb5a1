#pragma once
// A world instantiated: the hall shell plus every layout object placed in the world frame.

#include "ess/world/footprint.hpp"
#include "ess/world/hall.hpp"
#include "ess/world/layout.hpp"
#include "ess/world/mesh.hpp"
#include "ess/world/templates.hpp"

#include <map>
#include <string>
#include <utility>
#include <vector>

namespace ess::world {

/// Templates by name (file stem).
using TemplateLibrary = std::map<std::string, TemplateModel>;

struct PlacedObject {
  int id = 0;                 ///< index in the layout, also the point-cloud object id
  std::string name;           ///< layout "Node name"
  std::string template_name;  ///< template stem
  std::string category;       ///< template category
  Eigen::Isometry3d pose{Eigen::Isometry3d::Identity()};
  Mesh mesh;                  ///< in the world frame
  Aabb bounds;                ///< of `mesh`
  Polygon2 footprint;         ///< convex hull of `mesh` on x-y, world frame
  TemplateParts parts;        ///< the template's fixed base, when articulated
};

struct Scene {
  HallConfig hall;
  Mesh shell;  ///< floor, walls, roof, pillars (not objects)
  std::vector<PlacedObject> objects;

  /// Shell and all objects as one mesh.
  Mesh combinedMesh() const;
  /// Bounds of everything.
  Aabb bounds() const;
  std::size_t numTriangles() const;
};

/// Places every layout row. Throws ess::ParseError naming `layout_source` and the row's line for
/// an unknown template or an object whose footprint leaves the hall.
Scene buildScene(const HallConfig& hall, const Layout& layout, const TemplateLibrary& templates,
                 const std::string& layout_source);

/// Pairs of objects (indices) whose footprints overlap by more than `tolerance_m`, and objects that
/// overlap a pillar (second index -1 - pillar index).
std::vector<std::pair<int, int>> findFootprintOverlaps(const Scene& scene,
                                                       double tolerance_m = 1e-3);

/// Templates from the procedural catalogue, by name.
TemplateLibrary proceduralLibrary();

}  // namespace ess::world
