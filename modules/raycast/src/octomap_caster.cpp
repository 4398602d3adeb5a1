// OctoMap's castRay behind the RayCaster interface, and the StateGrid -> OcTree conversion.
//
// castRay(origin, direction, end, ignoreUnknownCells = !stop_at_unknown, max_range) with float
// point3d. true: Occupied at `end`. false: LeftMap when `end` lies outside the grid (castRay walks
// the unknown space beyond it), Unknown when stop_at_unknown, the tree has no node at `end` and
// `end` is within range (or is the origin voxel), MaxRange otherwise. The voxel is
// geometry.voxelOf(end); a hit in the origin voxel has range 0.
//
// toOctree builds the pruned tree directly: a recursion over key cubes finds the uniform ones
// (all free or all occupied, inside the grid) and inserts each as one leaf at its depth, so that
// the result equals updateNode on every known voxel (free: clamping min, occupied: clamping max)
// followed by prune(), without ever holding the 17 M unpruned leaves of a factory grid.
#include "ess/raycast/ray_caster.hpp"

#include <octomap/OcTree.h>

#include <cmath>
#include <stdexcept>

namespace ess::raycast {

namespace {

void checkAligned(double tree_res, const world::GridGeometry& g, const char* what) {
  if (!(g.resolution > 0.0) || std::fabs(tree_res - g.resolution) > 1e-9 * g.resolution)
    throw std::invalid_argument(std::string(what) + ": grid resolution differs from the tree's");
  for (int a = 0; a < 3; ++a) {
    const double u = g.origin[a] / g.resolution;
    if (std::fabs(u - std::round(u)) > 1e-6)
      throw std::invalid_argument(std::string(what) + ": grid origin is not a multiple of the resolution");
  }
}

}  // namespace

OctomapRayCaster::OctomapRayCaster(const octomap::OcTree& tree, const world::GridGeometry& geometry)
    : tree_(tree), geom_(geometry) {
  checkAligned(tree.getResolution(), geometry, "OctomapRayCaster");
}

RayHit OctomapRayCaster::cast(const Eigen::Vector3d& origin, const Eigen::Vector3d& direction,
                              const CastQuery& query) const {
  const octomap::point3d o(static_cast<float>(origin.x()), static_cast<float>(origin.y()),
                           static_cast<float>(origin.z()));
  const octomap::point3d d(static_cast<float>(direction.x()), static_cast<float>(direction.y()),
                           static_cast<float>(direction.z()));
  octomap::point3d end = o;
  const bool occupied = tree_.castRay(o, d, end, /*ignoreUnknownCells=*/!query.stop_at_unknown, query.max_range_m);
  const Eigen::Vector3d e(end.x(), end.y(), end.z());
  RayHit h;
  h.voxel = geom_.voxelOf(e);
  // The origin voxel is a hit at range 0 (castRay returns its centre).
  const bool at_origin = tree_.coordToKey(end) == tree_.coordToKey(o);
  const double range = at_origin ? 0.0 : (e - origin).norm();
  h.range_m = static_cast<float>(range);
  if (occupied) {
    h.kind = HitKind::Occupied;
  } else if (!geom_.contains(h.voxel)) {
    h.kind = HitKind::LeftMap;  // unknown space outside the grid (or the key limit)
  } else if (query.stop_at_unknown && tree_.search(end) == nullptr &&
             (at_origin || query.max_range_m <= 0.0 || range <= query.max_range_m)) {
    h.kind = HitKind::Unknown;
  } else {
    h.kind = HitKind::MaxRange;
  }
  return h;
}

namespace {

constexpr int kFree = 0, kOcc = 1, kUnknown = 2, kMixed = 3;

struct TreeBuilder {
  const StateGrid& grid;
  octomap::OcTree& tree;
  int tree_depth;
  long k0[3], n[3];  // key of grid voxel 0, voxels per axis
  float occ_value, free_value;

  // State of the key cube [base, base + 2^level) (kMixed when not uniform); uniform children of
  // a mixed cube are inserted as single (pruned) nodes.
  int build(int level, const long base[3]) {
    const long w = 1L << level;
    bool full = true;
    for (int a = 0; a < 3; ++a) {
      if (base[a] + w <= k0[a] || base[a] >= k0[a] + n[a]) return kUnknown;  // no overlap
      if (base[a] < k0[a] || base[a] + w > k0[a] + n[a]) full = false;
    }
    if (level == 0) {
      const Eigen::Vector3i v(static_cast<int>(base[0] - k0[0]), static_cast<int>(base[1] - k0[1]),
                              static_cast<int>(base[2] - k0[2]));
      const auto s = grid.at(v);
      return s == VoxelState::Occupied ? kOcc : s == VoxelState::Free ? kFree : kUnknown;
    }
    int states[8];
    long cb[8][3];
    const long h = w / 2;
    for (int c = 0; c < 8; ++c) {  // OctoMap child index: bit 0 x, bit 1 y, bit 2 z
      cb[c][0] = base[0] + ((c & 1) ? h : 0);
      cb[c][1] = base[1] + ((c & 2) ? h : 0);
      cb[c][2] = base[2] + ((c & 4) ? h : 0);
      states[c] = build(level - 1, cb[c]);
    }
    bool uniform = states[0] != kMixed;
    for (int c = 1; c < 8 && uniform; ++c) uniform = states[c] == states[0];
    if (uniform && (full || states[0] == kUnknown)) return states[0];
    for (int c = 0; c < 8; ++c)
      if (states[c] == kFree || states[c] == kOcc) insert(level - 1, cb[c], states[c] == kOcc);
    return kMixed;
  }

  // One node covering the key cube [base, base + 2^level), as pruning would leave it: a leaf at
  // depth tree_depth - level, reached from the root through created inner nodes.
  void insert(int level, const long base[3], bool occupied) {
    const octomap::OcTreeKey key(static_cast<octomap::key_type>(base[0]), static_cast<octomap::key_type>(base[1]),
                                 static_cast<octomap::key_type>(base[2]));
    const float value = occupied ? occ_value : free_value;
    const int depth = tree_depth - level;
    octomap::OcTreeNode* node = tree.getRoot();
    if (!node) {
      // The root can only be made by an update, which builds a path to the finest depth: cut it
      // back to `depth` (once per tree).
      tree.updateNode(key, value, /*lazy_eval=*/true);
      node = tree.getRoot();
      for (int d = 0; d < depth; ++d)
        node = tree.getNodeChild(node, octomap::computeChildIdx(key, tree_depth - 1 - d));
      makeLeaf(node);
    } else {
      for (int d = 0; d < depth; ++d) {
        const unsigned pos = octomap::computeChildIdx(key, tree_depth - 1 - d);
        node = tree.nodeChildExists(node, pos) ? tree.getNodeChild(node, pos) : tree.createNodeChild(node, pos);
      }
    }
    node->setLogOdds(value);
  }

  // Removes the subtree below `node`. deleteNodeChild only deletes a child without a child array,
  // so each emptied node is normalised by expanding it and pruning it again.
  void makeLeaf(octomap::OcTreeNode* node) {
    if (!tree.nodeHasChildren(node)) return;
    for (unsigned c = 0; c < 8; ++c) {
      if (!tree.nodeChildExists(node, c)) continue;
      makeLeaf(tree.getNodeChild(node, c));
      tree.deleteNodeChild(node, c);
    }
    tree.expandNode(node);
    if (!tree.pruneNode(node)) throw std::logic_error("toOctree: cannot collapse a node");
  }
};

}  // namespace

std::unique_ptr<octomap::OcTree> toOctree(const StateGrid& grid) {
  const auto& g = grid.geometry();
  auto tree = std::make_unique<octomap::OcTree>(g.resolution);
  checkAligned(tree->getResolution(), g, "toOctree");
  TreeBuilder b{grid, *tree, static_cast<int>(tree->getTreeDepth()), {}, {}, tree->getClampingThresMaxLog(),
                tree->getClampingThresMinLog()};
  const long max_val = 1L << (b.tree_depth - 1);  // key of coordinate 0
  for (int a = 0; a < 3; ++a) {
    b.k0[a] = std::lround(g.origin[a] / g.resolution) + max_val;
    b.n[a] = g.size[a];
    if (b.k0[a] < 0 || b.k0[a] + b.n[a] > 2 * max_val)
      throw std::invalid_argument("toOctree: grid outside OctoMap's key range");
  }
  if (g.numVoxels() > 0) {
    const long root[3] = {0, 0, 0};
    const int s = b.build(b.tree_depth, root);
    if (s == kFree || s == kOcc) b.insert(b.tree_depth, root, s == kOcc);  // the grid fills the key space
  }
  tree->updateInnerOccupancy();
  tree->prune();
  return tree;
}

}  // namespace ess::raycast
