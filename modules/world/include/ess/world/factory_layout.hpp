#pragma once
// Generators of the two default worlds' layouts (the files committed under datasets/worlds/).

#include "ess/world/hall.hpp"
#include "ess/world/layout.hpp"

namespace ess::world {

struct GeneratedWorld {
  HallConfig hall;
  Layout layout;
};

/// The default factory: a hall of about 50 x 34 x 10 m with robotic cells and drivable aisles,
/// about 254 objects (43 manipulators, 8 car body holders, 8 type tag readers, 4 lifters,
/// 3 filtration stations, 2 conveyors, other equipment), including the 15 rows of Fig. A.3 verbatim.
/// Deterministic.
GeneratedWorld generateFactoryWorld();

/// The cell world: about 15 x 12 x 10 m, one robotic cell and its surroundings. Deterministic.
GeneratedWorld generateCellWorld();

/// The corridor world: a long aisle of 60 x 4 x 4 m with few features (a pallet by each end wall),
/// where a planar ICP alone slides along the aisle once the end walls are out of range; for the
/// localization tests and params/markers/corridor.ini. Deterministic.
GeneratedWorld generateCorridorWorld();

}  // namespace ess::world
