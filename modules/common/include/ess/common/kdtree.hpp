#pragma once
// The one nearest-neighbour index of the modules (registration, check): a k-d tree (nanoflann,
// leaves of 16 points) over a std::vector<Eigen::Vector3f> it does not own. Header-only; a module
// that includes it links nanoflann::nanoflann (and has Eigen).
//
// Queries are const and may run from several threads at once. The tree refers to its points and
// nanoflann's index refers to the tree's adaptor, so the vector must outlive the tree, unchanged and
// unmoved, and the tree itself is never copied or moved (build it in place or in a unique_ptr).

#include <Eigen/Core>
#include <nanoflann.hpp>

#include <cstdint>
#include <limits>
#include <memory>
#include <utility>
#include <vector>

namespace ess {

class KdTree3f {
 public:
  explicit KdTree3f(const std::vector<Eigen::Vector3f>& points) : adaptor_{&points} {
    if (!points.empty()) {
      tree_ = std::make_unique<Index>(3, adaptor_, nanoflann::KDTreeSingleIndexAdaptorParams(16));
      tree_->buildIndex();
    }
  }
  KdTree3f(const KdTree3f&) = delete;
  KdTree3f& operator=(const KdTree3f&) = delete;

  bool empty() const { return !tree_; }
  std::size_t size() const { return adaptor_.pts->size(); }

  /// The nearest point: (index, squared distance); (0, +inf) when the tree is empty.
  std::pair<std::uint32_t, float> nearest(const Eigen::Vector3f& q) const {
    std::uint32_t idx = 0;
    float d2 = std::numeric_limits<float>::infinity();
    if (tree_) {
      nanoflann::KNNResultSet<float, std::uint32_t> rs(1);
      rs.init(&idx, &d2);
      tree_->findNeighbors(rs, q.data(), nanoflann::SearchParams());
    }
    return {idx, d2};
  }

  /// The nearest point strictly nearer than sqrt(max_d2): (index, squared distance); (0, max_d2)
  /// when there is none. The bound prunes the search, so far queries (unseen surface) cost little.
  std::pair<std::uint32_t, float> nearestWithin(const Eigen::Vector3f& q, float max_d2) const {
    NearestWithin rs{max_d2, 0};
    if (tree_) tree_->findNeighbors(rs, q.data(), nanoflann::SearchParams());
    return {rs.index, rs.d2};
  }

  /// The k nearest points, nearest first, into idx[] and d2[] (room for k each); returns how many
  /// (fewer than k when the tree holds fewer points, 0 when it is empty).
  std::size_t knn(const Eigen::Vector3f& q, std::size_t k, std::uint32_t* idx, float* d2) const {
    if (!tree_ || k == 0) return 0;
    nanoflann::KNNResultSet<float, std::uint32_t> rs(k);
    rs.init(idx, d2);
    tree_->findNeighbors(rs, q.data(), nanoflann::SearchParams());
    return rs.size();
  }

 private:
  struct Adaptor {
    const std::vector<Eigen::Vector3f>* pts = nullptr;
    std::size_t kdtree_get_point_count() const { return pts->size(); }
    float kdtree_get_pt(std::size_t i, std::size_t d) const { return (*pts)[i][static_cast<int>(d)]; }
    template <class B>
    bool kdtree_get_bbox(B&) const { return false; }
  };
  using Index =
      nanoflann::KDTreeSingleIndexAdaptor<nanoflann::L2_Simple_Adaptor<float, Adaptor>, Adaptor, 3, std::uint32_t>;

  // A nanoflann result set that keeps the nearest point within a bound.
  struct NearestWithin {
    float d2;
    std::uint32_t index;
    std::size_t size() const { return 1; }
    bool full() const { return true; }
    bool addPoint(float dist, std::uint32_t i) {
      if (dist < d2) {
        d2 = dist;
        index = i;
      }
      return true;
    }
    float worstDist() const { return d2; }
  };

  Adaptor adaptor_;
  std::unique_ptr<Index> tree_;
};

}  // namespace ess
