#pragma once
// nanoflann over a std::vector<Eigen::Vector3f> (private to the module).

#include <Eigen/Core>
#include <nanoflann.hpp>

#include <cstdint>
#include <memory>
#include <vector>

namespace ess::check::detail {

struct CloudAdaptor {
  const std::vector<Eigen::Vector3f>* pts = nullptr;
  std::size_t kdtree_get_point_count() const { return pts->size(); }
  float kdtree_get_pt(std::size_t i, std::size_t d) const { return (*pts)[i][static_cast<int>(d)]; }
  template <class B>
  bool kdtree_get_bbox(B&) const { return false; }
};

using KdTreeBase = nanoflann::KDTreeSingleIndexAdaptor<nanoflann::L2_Simple_Adaptor<float, CloudAdaptor>,
                                                        CloudAdaptor, 3, std::uint32_t>;

// nanoflann result set keeping the nearest point within a bound.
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

/// A kd-tree over points it does not own (the vector must outlive it and stay unchanged).
class KdTree {
 public:
  explicit KdTree(const std::vector<Eigen::Vector3f>& pts) : adaptor_{&pts} {
    if (!pts.empty()) {
      tree_ = std::make_unique<KdTreeBase>(3, adaptor_, nanoflann::KDTreeSingleIndexAdaptorParams(16));
      tree_->buildIndex();
    }
  }
  bool empty() const { return !tree_; }
  /// Nearest point within sqrt(max_d2): (index, squared distance); (0, max_d2) when none is nearer.
  /// The bound prunes the search: far queries (unseen surface) cost little.
  std::pair<std::uint32_t, float> nearestWithin(const Eigen::Vector3f& q, float max_d2) const {
    NearestWithin rs{max_d2, 0};
    if (tree_) tree_->findNeighbors(rs, q.data(), nanoflann::SearchParams());
    return {rs.index, rs.d2};
  }
  /// Nearest point: (index, squared distance); (0, +inf) when empty.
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

 private:
  CloudAdaptor adaptor_;
  std::unique_ptr<KdTreeBase> tree_;
};

/// Runs fn(i) for i in [0, n) on `threads` workers (an atomic counter hands out the items).
template <class Fn>
void parallelFor(std::size_t n, int threads, Fn&& fn);

}  // namespace ess::check::detail

#include <atomic>
#include <exception>
#include <mutex>
#include <thread>

template <class Fn>
void ess::check::detail::parallelFor(std::size_t n, int threads, Fn&& fn) {
  threads = std::max(1, std::min<int>(threads, static_cast<int>(n)));
  if (threads <= 1) {
    for (std::size_t i = 0; i < n; ++i) fn(i);
    return;
  }
  std::atomic<std::size_t> next{0};
  std::exception_ptr err;
  std::mutex m;
  auto work = [&] {
    try {
      for (std::size_t i; (i = next.fetch_add(1)) < n;) fn(i);
    } catch (...) {
      std::lock_guard<std::mutex> l(m);
      if (!err) err = std::current_exception();
      next = n;
    }
  };
  std::vector<std::thread> pool;
  for (int t = 1; t < threads; ++t) pool.emplace_back(work);
  work();
  for (auto& t : pool) t.join();
  if (err) std::rethrow_exception(err);
}
