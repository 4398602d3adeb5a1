#include "ess/pk/ordering.hpp"

#include <algorithm>
#include <limits>
#include <numeric>
#include <stdexcept>

namespace ess::pk {

std::vector<int> greedyPath(const DistanceMatrix& d, int start) {
  const int n = static_cast<int>(d.size());
  std::vector<int> path;
  if (n == 0) return path;
  std::vector<bool> used(n, false);
  int cur = start;
  path.push_back(cur);
  used[cur] = true;
  for (int step = 1; step < n; ++step) {
    int best = -1;
    double bd = std::numeric_limits<double>::infinity();
    for (int k = 0; k < n; ++k)
      if (!used[k] && (best < 0 || d[cur][k] < bd)) {  // ties: lowest index
        best = k;
        bd = d[cur][k];
      }
    path.push_back(best);
    used[best] = true;
    cur = best;
  }
  return path;
}

double pathLength(const DistanceMatrix& d, const std::vector<int>& p) {
  double len = 0;
  for (std::size_t i = 1; i < p.size(); ++i) len += d[p[i - 1]][p[i]];
  return len;
}

std::vector<int> twoOpt(const DistanceMatrix& d, std::vector<int> p) {
  const int n = static_cast<int>(p.size());
  if (n < 3) return p;
  bool improved = true;
  int guard = 0;
  while (improved && guard++ < 1000) {
    improved = false;
    // Reverse p[i..j] (1 <= i < j <= n-1): edges (i-1,i) and (j,j+1) become (i-1,j) and (i,j+1);
    // an open path has no edge after the last node.
    for (int i = 1; i < n - 1; ++i)
      for (int j = i + 1; j < n; ++j) {
        const double before = d[p[i - 1]][p[i]] + (j + 1 < n ? d[p[j]][p[j + 1]] : 0.0);
        const double after = d[p[i - 1]][p[j]] + (j + 1 < n ? d[p[i]][p[j + 1]] : 0.0);
        if (after + 1e-9 < before) {
          std::reverse(p.begin() + i, p.begin() + j + 1);
          improved = true;
        }
      }
  }
  return p;
}

std::vector<int> bruteForcePath(const DistanceMatrix& d, int start) {
  const int n = static_cast<int>(d.size());
  if (n > 10) throw std::invalid_argument("bruteForcePath: at most 10 nodes");
  std::vector<int> rest;
  for (int k = 0; k < n; ++k)
    if (k != start) rest.push_back(k);
  std::vector<int> best;
  double bl = std::numeric_limits<double>::infinity();
  do {
    std::vector<int> p{start};
    p.insert(p.end(), rest.begin(), rest.end());
    const double l = pathLength(d, p);
    if (l < bl - 1e-12) {
      bl = l;
      best = p;
    }
  } while (std::next_permutation(rest.begin(), rest.end()));
  return best;
}

}  // namespace ess::pk
