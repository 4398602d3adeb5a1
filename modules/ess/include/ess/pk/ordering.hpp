#pragma once
// Ordering of scanning positions (Sec. 3.3.5): a Hamiltonian path from the start over the
// complete graph of shortest-path distances.

#include <vector>

namespace ess::pk {

/// Symmetric distance matrix, metres; infinity where unreachable.
using DistanceMatrix = std::vector<std::vector<double>>;

/// Greedy nearest neighbour from node `start` (the thesis's method). Returns the visiting order.
std::vector<int> greedyPath(const DistanceMatrix& d, int start);
/// 2-opt improvement of an open path with a fixed first node (beyond the thesis): segment
/// reversals are applied while any shortens the path. Never longer than the input.
std::vector<int> twoOpt(const DistanceMatrix& d, std::vector<int> path);
/// Length of an open path, metres.
double pathLength(const DistanceMatrix& d, const std::vector<int>& path);
/// Exhaustive optimum for small instances (at most 10 nodes), fixed first node.
std::vector<int> bruteForcePath(const DistanceMatrix& d, int start);

}  // namespace ess::pk
