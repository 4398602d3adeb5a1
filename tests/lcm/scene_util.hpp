#pragma once
// A small hall (10 x 8 x 4 m, origin at its centre) with one box, for the LCM node tests.

#include "ess/world/footprint.hpp"
#include "ess/world/primitives.hpp"
#include "ess/world/scene.hpp"

namespace ess::test {

inline world::Scene smallHall(bool with_box = true) {
  world::Scene s;
  s.hall.x_min_m = -5;
  s.hall.x_max_m = 5;
  s.hall.y_min_m = -4;
  s.hall.y_max_m = 4;
  s.hall.height_m = 4;
  s.shell = world::buildHallShell(s.hall);
  if (with_box) {
    world::PlacedObject o;
    o.id = 0;
    o.name = "box";
    o.mesh = world::prim::boxMinMax(Eigen::Vector3d(3, -1, 0), Eigen::Vector3d(4, 1, 1.5));
    o.bounds = o.mesh.bounds();
    o.footprint = world::footprintOf(o.mesh);
    s.objects.push_back(o);
  }
  return s;
}

}  // namespace ess::test
