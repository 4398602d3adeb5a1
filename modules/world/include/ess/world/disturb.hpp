#pragma once
// Disturbed versions of a layout (Tab. 4.3 and Sec. 4.1.2): the "real" hall to compare with.

#include "ess/world/layout.hpp"
#include "ess/world/scene.hpp"

#include <cstdint>
#include <string>
#include <vector>

namespace ess::world {

enum class DisturbPreset {
  Small,   ///< 1/3 of the objects, x-y offsets ~ N(0, 0.01 m^2)
  Medium,  ///< 2/3 of the objects, N(0, 0.25 m^2)
  Big,     ///< all objects, N(0, 1 m^2)
  Nine,    ///< 3 manipulators, 4 lifters, 2 others shifted by 0.10-0.20 m in x, y or both
  Real,    ///< a real hall (issue #17): 4 manipulators re-posed (2 of them also shifted), 6 more objects
           ///< shifted by 0.10-0.20 m, 3 objects removed, 4 unknown objects (0.35-1.2 m) added
};

/// Parses "small", "medium", "big", "nine", "real"; throws std::invalid_argument otherwise.
DisturbPreset parseDisturbPreset(const std::string& name);
std::string toString(DisturbPreset p);

struct DisturbConfig {
  DisturbPreset preset = DisturbPreset::Small;
  std::uint64_t seed = 1;
  int max_tries_per_object = 200;  ///< redraws before an object is left in place
  double clearance_m = 0.0;        ///< minimum gap to other footprints and the walls
};

/// Ground truth of one object after disturbance.
struct ObjectDeviation {
  std::string name;
  double dx_m = 0, dy_m = 0, dz_m = 0, dyaw_rad = 0;
  bool shifted = false;        ///< selected and actually moved
  bool placement_failed = false;  ///< selected but no free spot found: left in place
  bool removed = false;        ///< taken out of the hall (no row in the disturbed layout)
  bool reposed = false;        ///< a manipulator in another joint configuration (its template: template_name)
  JointPose joints;            ///< the joint offsets of a re-posed manipulator
  std::string template_name;   ///< the re-posed template's name ("" when not re-posed)
};

/// An object the prior does not know, added to the disturbed layout.
struct AddedObject {
  std::string name, template_name;
  double x_m = 0, y_m = 0, yaw_rad = 0;            ///< layout pose (z = 0)
  double size_x_m = 0, size_y_m = 0, height_m = 0;  ///< template extent along its own axes
};

struct DisturbResult {
  Layout layout;                          ///< the disturbed layout
  std::vector<ObjectDeviation> deviations;  ///< one per object, layout order
  std::size_t num_selected = 0;
  std::size_t num_shifted = 0;
  std::size_t num_failed = 0;
  std::size_t num_removed = 0, num_reposed = 0;
  std::vector<AddedObject> added;              ///< rows appended to the layout
  std::vector<TemplateModel> new_templates;    ///< re-posed manipulators and added objects' meshes
};

/// Draws the disturbance. No moved object overlaps another footprint, a pillar, or leaves the
/// hall; an object that cannot be placed after `max_tries_per_object` draws stays put and is
/// reported as placement_failed (not shifted). Deterministic for a given seed.
DisturbResult disturbLayout(const Scene& scene, const Layout& layout, const DisturbConfig& config);

}  // namespace ess::world
