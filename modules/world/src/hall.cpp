#include "ess/world/hall.hpp"

#include "ess/world/primitives.hpp"

#include <sstream>
#include <stdexcept>

namespace ess::world {

void HallConfig::checkValid() const {
  if (!(x_max_m > x_min_m) || !(y_max_m > y_min_m))
    throw std::invalid_argument("hall: empty extent (x_max must exceed x_min, y_max y_min)");
  if (!(height_m > 0)) throw std::invalid_argument("hall: height_m must be positive");
  if (!(pillar_size_m > 0)) throw std::invalid_argument("hall: pillar_size_m must be positive");
  for (const auto& p : pillars)
    if (!inside(p, 0.5 * pillar_size_m)) {
      std::ostringstream s;
      s << "hall: pillar at (" << p.x() << ", " << p.y() << ") is outside the hall";
      throw std::invalid_argument(s.str());
    }
  if (!inside(start_xy)) throw std::invalid_argument("hall: start position is outside the hall");
}

Mesh buildHallShell(const HallConfig& h) {
  Mesh m;
  const double x0 = h.x_min_m, x1 = h.x_max_m, y0 = h.y_min_m, y1 = h.y_max_m, z1 = h.height_m;
  auto quad = [&m](Eigen::Vector3d a, Eigen::Vector3d b, Eigen::Vector3d c, Eigen::Vector3d d) {
    const int i = static_cast<int>(m.vertices.size());
    m.vertices.insert(m.vertices.end(), {a, b, c, d});
    m.faces.emplace_back(i, i + 1, i + 2);
    m.faces.emplace_back(i, i + 2, i + 3);
  };
  // Each face points into the hall.
  quad({x0, y0, 0}, {x1, y0, 0}, {x1, y1, 0}, {x0, y1, 0});     // floor, normal +z
  quad({x0, y0, z1}, {x0, y1, z1}, {x1, y1, z1}, {x1, y0, z1});  // roof, normal -z
  quad({x0, y0, 0}, {x0, y0, z1}, {x1, y0, z1}, {x1, y0, 0});    // south wall, normal +y
  quad({x0, y1, 0}, {x1, y1, 0}, {x1, y1, z1}, {x0, y1, z1});    // north wall, normal -y
  quad({x0, y0, 0}, {x0, y1, 0}, {x0, y1, z1}, {x0, y0, z1});    // west wall, normal +x
  quad({x1, y0, 0}, {x1, y0, z1}, {x1, y1, z1}, {x1, y1, 0});    // east wall, normal -x
  const double s = h.pillar_size_m;
  for (const auto& p : h.pillars)
    m.append(prim::box(Eigen::Vector3d(s, s, z1), Eigen::Vector3d(p.x(), p.y(), 0.5 * z1)));
  return m;
}

}  // namespace ess::world
