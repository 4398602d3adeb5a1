// Coverage counts (Tab. 3.1) in one pass over two byte grids. With SSE2: 16 voxels per step,
// per-category byte counters (compare masks are -1, subtracted) flushed with _mm_sad_epu8 every
// 255 steps before they can overflow. A measured byte other than Free or Occupied counts as
// unknown; a truth byte other than Free or Occupied is excluded (truth_unknown).
#include "ess/nbs/coverage.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <stdexcept>

#if defined(__SSE2__)
#include <emmintrin.h>
#endif

namespace ess::nbs {

bool sameGeometry(const world::GridGeometry& a, const world::GridGeometry& b) {
  return a.size == b.size && a.resolution == b.resolution && a.origin == b.origin;
}

namespace {

#if defined(__SSE2__)
inline std::uint64_t hsum8(__m128i v) {
  const __m128i s = _mm_sad_epu8(v, _mm_setzero_si128());
  return static_cast<std::uint64_t>(_mm_cvtsi128_si64(s)) +
         static_cast<std::uint64_t>(_mm_cvtsi128_si64(_mm_unpackhi_epi64(s, s)));
}
#endif

}  // namespace

CoverageCounts compareModels(const raycast::StateGrid& ground_truth, const raycast::StateGrid& measured) {
  if (!sameGeometry(ground_truth.geometry(), measured.geometry()))
    throw std::invalid_argument("compareModels: the ground truth and the measured model have different geometries");
  constexpr std::uint8_t kFree = static_cast<std::uint8_t>(raycast::VoxelState::Free);
  constexpr std::uint8_t kOcc = static_cast<std::uint8_t>(raycast::VoxelState::Occupied);
  const std::uint8_t* t = ground_truth.data().data();
  const std::uint8_t* m = measured.data().data();
  const std::size_t n = ground_truth.data().size();
  std::uint64_t go = 0, gf = 0, ho = 0, mo = 0, mf = 0, hf = 0;
  std::size_t i = 0;
#if defined(__SSE2__)
  const __m128i vf = _mm_set1_epi8(static_cast<char>(kFree)), vo = _mm_set1_epi8(static_cast<char>(kOcc));
  while (n - i >= 16) {
    const std::size_t steps = std::min<std::size_t>((n - i) / 16, 255);
    __m128i a_go = _mm_setzero_si128(), a_gf = a_go, a_ho = a_go, a_mo = a_go, a_mf = a_go, a_hf = a_go;
    for (std::size_t s = 0; s < steps; ++s, i += 16) {
      const __m128i tv = _mm_loadu_si128(reinterpret_cast<const __m128i*>(t + i));
      const __m128i mv = _mm_loadu_si128(reinterpret_cast<const __m128i*>(m + i));
      const __m128i t1 = _mm_cmpeq_epi8(tv, vo), t0 = _mm_cmpeq_epi8(tv, vf);
      const __m128i m1 = _mm_cmpeq_epi8(mv, vo), m0 = _mm_cmpeq_epi8(mv, vf);
      a_go = _mm_sub_epi8(a_go, t1);
      a_gf = _mm_sub_epi8(a_gf, t0);
      a_ho = _mm_sub_epi8(a_ho, _mm_and_si128(t1, m1));
      a_mo = _mm_sub_epi8(a_mo, _mm_and_si128(t1, m0));
      a_mf = _mm_sub_epi8(a_mf, _mm_and_si128(t0, m1));
      a_hf = _mm_sub_epi8(a_hf, _mm_and_si128(t0, m0));
    }
    go += hsum8(a_go);
    gf += hsum8(a_gf);
    ho += hsum8(a_ho);
    mo += hsum8(a_mo);
    mf += hsum8(a_mf);
    hf += hsum8(a_hf);
  }
#endif
  for (; i < n; ++i) {
    const bool t1 = t[i] == kOcc, t0 = t[i] == kFree, m1 = m[i] == kOcc, m0 = m[i] == kFree;
    go += t1;
    gf += t0;
    ho += t1 && m1;
    mo += t1 && m0;
    mf += t0 && m1;
    hf += t0 && m0;
  }
  CoverageCounts c;
  c.G_o = go;
  c.G_f = gf;
  c.H_o = ho;
  c.M_o = mo;
  c.M_f = mf;
  c.H_f = hf;
  c.U_o = go - ho - mo;
  c.U_f = gf - hf - mf;
  c.truth_unknown = n - go - gf;
  return c;
}

double similarityS(const CoverageCounts& c) {
  const double den = static_cast<double>(c.G_o) + 0.01 * static_cast<double>(c.G_f);
  if (den == 0.0) return std::numeric_limits<double>::quiet_NaN();
  return (static_cast<double>(c.H_o) + 0.01 * static_cast<double>(c.H_f) - static_cast<double>(c.M_f) -
          static_cast<double>(c.M_o)) /
         den;
}

double similaritySM(const CoverageCounts& c) {
  if (c.G_o == 0) return std::numeric_limits<double>::quiet_NaN();
  return (static_cast<double>(c.H_o) - static_cast<double>(c.M_f)) / static_cast<double>(c.G_o);
}

}  // namespace ess::nbs
