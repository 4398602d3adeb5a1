#pragma once
// The procedural template catalogue: factory equipment built from primitives at realistic sizes.

#include "ess/world/mesh.hpp"

#include <string>
#include <vector>

namespace ess::world {

/// One template object: a mesh with its origin at the x-y centroid and its bottom at z = 0.
struct TemplateModel {
  std::string name;      ///< file stem, e.g. "kuka_type2"
  std::string category;  ///< manipulator, car_body_holder, type_tag_reader, lifter, ...
  Mesh mesh;
};

/// Builds every procedural template (at least 37, 8 of them six-axis manipulators on pedestals).
/// Deterministic: the same meshes every call. Each mesh is normalized (normalizeTemplate).
std::vector<TemplateModel> buildTemplateCatalogue();

}  // namespace ess::world
