// ess::KdTree3f (ess/common/kdtree.hpp), the one nearest-neighbour index of registration and
// check, against brute force: nearest, nearest within a bound, k nearest; ties and an empty tree.
#include "ess/common/kdtree.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <random>
#include <vector>

namespace {
// The squared distance as nanoflann's L2_Simple_Adaptor sums it.
float d2(const Eigen::Vector3f& a, const Eigen::Vector3f& b) {
  float s = 0.0f;
  for (int k = 0; k < 3; ++k) s += (a[k] - b[k]) * (a[k] - b[k]);
  return s;
}
}  // namespace

TEST(KdTree3f, AgreesWithBruteForce) {
  std::mt19937 rng(5);
  std::uniform_int_distribution<int> cell(0, 20);
  std::uniform_real_distribution<float> u(-1.0f, 22.0f);
  std::vector<Eigen::Vector3f> pts;
  for (int i = 0; i < 3000; ++i) pts.emplace_back(0.5f * cell(rng), 0.5f * cell(rng), 0.25f * cell(rng));  // many ties
  for (int i = 0; i < 500; ++i) pts.emplace_back(0.5f * u(rng), 0.5f * u(rng), 0.25f * u(rng));
  const ess::KdTree3f tree(pts);
  ASSERT_FALSE(tree.empty());
  EXPECT_EQ(tree.size(), pts.size());
  for (int q = 0; q < 400; ++q) {
    const Eigen::Vector3f p(0.5f * u(rng), 0.5f * u(rng), 0.25f * u(rng));
    std::vector<float> all;
    for (const auto& x : pts) all.push_back(d2(x, p));
    std::sort(all.begin(), all.end());
    const auto [i, d] = tree.nearest(p);
    ASSERT_EQ(d, all[0]) << q;
    ASSERT_EQ(d2(pts[i], p), d) << q;
    // Within a bound: the same nearest point when it is strictly nearer, else (0, bound).
    for (const float bound : {all[0] * 0.5f, all[0], std::nextafter(all[0], 1e9f), all[0] * 2.0f + 0.01f}) {
      const auto [j, e] = tree.nearestWithin(p, bound);
      if (all[0] < bound) {
        ASSERT_EQ(e, all[0]) << q;
        ASSERT_EQ(d2(pts[j], p), e) << q;
      } else {
        ASSERT_EQ(j, 0u) << q;
        ASSERT_EQ(e, bound) << q;
      }
    }
    std::uint32_t idx[12];
    float dist[12];
    ASSERT_EQ(tree.knn(p, 12, idx, dist), 12u);
    for (int k = 0; k < 12; ++k) {
      ASSERT_EQ(dist[k], all[k]) << q << " " << k;  // nearest first
      ASSERT_EQ(d2(pts[idx[k]], p), dist[k]) << q << " " << k;
    }
    for (int k = 1; k < 12; ++k) ASSERT_NE(idx[k], idx[k - 1]);
  }
}

TEST(KdTree3f, SmallAndEmptyClouds) {
  const std::vector<Eigen::Vector3f> none;
  const ess::KdTree3f empty(none);
  EXPECT_TRUE(empty.empty());
  const Eigen::Vector3f q(1, 2, 3);
  EXPECT_EQ(empty.nearest(q).first, 0u);
  EXPECT_EQ(empty.nearest(q).second, std::numeric_limits<float>::infinity());
  EXPECT_EQ(empty.nearestWithin(q, 4.0f).second, 4.0f);
  std::uint32_t idx[4];
  float dist[4];
  EXPECT_EQ(empty.knn(q, 4, idx, dist), 0u);
  const std::vector<Eigen::Vector3f> two = {{0, 0, 0}, {1, 2, 2.5f}};
  const ess::KdTree3f t(two);
  EXPECT_EQ(t.knn(q, 4, idx, dist), 2u);  // fewer than asked
  EXPECT_EQ(idx[0], 1u);
  EXPECT_FLOAT_EQ(dist[0], 0.25f);
  EXPECT_EQ(idx[1], 0u);
  EXPECT_EQ(t.nearestWithin(q, 0.25f).second, 0.25f);  // strictly nearer only: none
  EXPECT_EQ(t.nearestWithin(q, 0.26f).first, 1u);
}
