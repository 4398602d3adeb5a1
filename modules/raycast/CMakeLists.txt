# Ray casting: a dense state grid with a tight Amanatides-Woo traversal (the hot path), OctoMap's
# castRay behind the same interface (the baseline), and scanner direction sets.
# ess::octomap is PUBLIC: the headers forward-declare octomap::OcTree, and users that build trees
# (toOctree, fromOctree) include <octomap/OcTree.h> themselves.
ess_add_module(raycast
  SOURCES src/state_grid.cpp src/ray_caster.cpp src/octomap_caster.cpp src/scanner_model.cpp
  PUBLIC_DEPS ess::world ess::common Eigen3::Eigen ess::octomap)
