#pragma once
// The procedural template catalogue: factory equipment built from primitives at realistic sizes.

#include "ess/world/mesh.hpp"

#include <string>
#include <vector>

namespace ess::world {

/// Which part of an articulated template is fixed to the floor (the sidecar file
/// templates/<name>.parts.ini, docs/world-format.md). A template without one is rigid.
struct TemplateParts {
  double base_max_z_m = 0;  ///< the base is the part of the mesh below this height (template frame); 0 = rigid
  double reach_m = 0;       ///< x-y radius about the base's centre that any configuration stays within
  bool articulated() const { return base_max_z_m > 0; }
};

/// One template object: a mesh with its origin at the x-y centroid and its bottom at z = 0.
struct TemplateModel {
  std::string name;      ///< file stem, e.g. "kuka_type2"
  std::string category;  ///< manipulator, car_body_holder, type_tag_reader, lifter, ...
  Mesh mesh;
  TemplateParts parts;   ///< the fixed base of an articulated template (manipulators)
};

/// Joint offsets from a manipulator template's configuration, radians: A1 turns the arm about
/// the base's vertical axis, A2 / A3 / A5 raise the upper arm, the forearm and the wrist.
struct JointPose {
  double a1_rad = 0, a2_rad = 0, a3_rad = 0, a5_rad = 0;
};

/// Builds every procedural template (at least 37, 8 of them six-axis manipulators on pedestals).
/// Deterministic: the same meshes every call. Each mesh is normalized (normalizeTemplate).
/// The manipulators get TemplateParts (base: foot plate, pedestal and the A1 drum).
std::vector<TemplateModel> buildTemplateCatalogue();

/// True for the catalogue's six-axis manipulators (kuka_type1 ... kuka_type8).
bool isPoseableManipulator(const std::string& name);

/// The catalogue's manipulator `name` in another joint configuration, named `new_name`, in the
/// same template frame as the catalogue's (the base stands exactly where the template's does).
/// Throws std::invalid_argument when `name` is not a catalogue manipulator.
TemplateModel reposedManipulator(const std::string& name, const JointPose& q, const std::string& new_name);

}  // namespace ess::world
