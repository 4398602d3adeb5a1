#pragma once
// A parallel loop (private to the module). The k-d tree is ess/common/kdtree.hpp (ess::KdTree3f).

#include <algorithm>
#include <cstddef>
#include <vector>

namespace ess::check::detail {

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
