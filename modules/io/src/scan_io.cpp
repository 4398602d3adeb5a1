#include "ess/io/scan_io.hpp"

#include "ess/common/error.hpp"
#include "ess/io/csv.hpp"
#include "ess/io/fs.hpp"
#include "ess/io/legacy_scan_io.hpp"
#include "lzf.hpp"
#include "pcd_codec.hpp"

#include <sys/mman.h>

#if defined(__SSE2__)
#include <emmintrin.h>
#endif

#include <algorithm>
#include <cctype>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <limits>
#include <memory>
#include <sstream>
#include <stdexcept>

namespace ess::io {

const char* toString(PoseKind k) {
  switch (k) {
    case PoseKind::Estimated: return "estimated";
    case PoseKind::GroundTruth: return "ground_truth";
    case PoseKind::Registered: return "registered";
  }
  return "?";
}

bool poseKindFrom(const std::string& w, PoseKind& out) {
  for (PoseKind k : {PoseKind::Estimated, PoseKind::GroundTruth, PoseKind::Registered})
    if (w == toString(k)) {
      out = k;
      return true;
    }
  return false;
}

bool ScanGridLayout::valid() const {
  return std::isfinite(azimuth0_deg) && std::isfinite(azimuth_step_deg) && std::isfinite(polar0_deg) &&
         std::isfinite(polar_step_deg) && azimuth_step_deg > 0.0 && polar_step_deg > 0.0;
}

std::size_t Scan::returns() const {
  std::size_t n = 0;
  for (const auto& p : points) n += p.allFinite();
  return n;
}

std::string truthPathOf(const std::string& scan_path) {
  const auto slash = scan_path.find_last_of('/');
  const auto dot = scan_path.find_last_of('.');
  const bool has_ext = dot != std::string::npos && (slash == std::string::npos || dot > slash);
  return (has_ext ? scan_path.substr(0, dot) : scan_path) + ".truth";
}

std::string poseProblem(const Eigen::Isometry3d& pose) {
  const Eigen::Matrix3d R = pose.linear();
  const Eigen::Vector3d t = pose.translation();
  if (!R.allFinite() || !t.allFinite()) return "the pose is not finite (NaN or infinite)";
  const double orth = (R.transpose() * R - Eigen::Matrix3d::Identity()).cwiseAbs().maxCoeff();
  if (orth > 1e-6 || R.determinant() < 0.0) return "the pose's rotation is not a rotation (R^T R != I or det < 0)";
  return "";
}


namespace {

constexpr const char* kFormatComment2 =
    "ess scan 2: organised grid in the scanner frame (metres); rows = polar angle from the zenith, columns = "
    "azimuth; NaN = no return; VIEWPOINT = the scanner's pose in the hall (docs/scan-format.md)";
constexpr const char* kFormatComment3 =
    "ess scan 3: organised grid of ranges in the scanner frame (metres); rows = polar angle from the zenith, "
    "columns = azimuth (see ess grid); NaN = no return; VIEWPOINT = the scanner's pose in the hall "
    "(docs/scan-format.md)";

// The directions of a grid's cells, per row (sin, cos of the polar angle) and per column (cos,
// sin of the azimuth), in float: the point of cell (r, c) with range d is
// (d * (sp[r] * ct[c]), d * (sp[r] * st[c]), d * cp[r]), the one expression every reader and
// snapToStored use.
struct GridDirs {
  std::vector<float> sp, cp, ct, st;
  GridDirs(const ScanGridLayout& L, std::size_t rows, std::size_t cols) : sp(rows), cp(rows), ct(cols), st(cols) {
    constexpr double kDeg = M_PI / 180.0;
    for (std::size_t r = 0; r < rows; ++r) {
      const double phi = (L.polar0_deg + static_cast<double>(r) * L.polar_step_deg) * kDeg;
      sp[r] = static_cast<float>(std::sin(phi));
      cp[r] = static_cast<float>(std::cos(phi));
    }
    for (std::size_t c = 0; c < cols; ++c) {
      const double th = (L.azimuth0_deg + static_cast<double>(c) * L.azimuth_step_deg) * kDeg;
      ct[c] = static_cast<float>(std::cos(th));
      st[c] = static_cast<float>(std::sin(th));
    }
  }
  Eigen::Vector3f point(std::size_t r, std::size_t c, float d) const {
    return Eigen::Vector3f(d * (sp[r] * ct[c]), d * (sp[r] * st[c]), d * cp[r]);
  }
  Eigen::Vector3d dir(std::size_t r, std::size_t c) const {
    return Eigen::Vector3d(double(sp[r]) * ct[c], double(sp[r]) * st[c], cp[r]);
  }
};

std::string num(double v) {
  char b[40];
  std::snprintf(b, sizeof b, "%.17g", v);
  return b;
}

bool isWord(const std::string& s) {
  if (s.empty()) return false;
  for (char c : s)
    if (std::isspace(static_cast<unsigned char>(c)) || !std::isprint(static_cast<unsigned char>(c))) return false;
  return true;
}

bool endsWith(const std::string& s, const std::string& suffix) {
  if (s.size() < suffix.size()) return false;
  std::string tail = s.substr(s.size() - suffix.size());
  for (auto& c : tail) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  return tail == suffix;
}

[[noreturn]] void refuseLegacy(const std::string& path, int line) {
  throw ParseError(path, line,
                   "a world-frame scan of an earlier ESS (labelled points at the exact simulated pose); scans are now "
                   "organised grids in the scanner frame with their estimated pose (docs/scan-format.md): "
                   "run ess-offline again to write them");
}

void checkExtension(const std::string& path) {
  if (endsWith(path, ".pcd")) return;
  if (endsWith(path, ".ply")) refuseLegacy(path, 0);
  throw IoError(path + ": unknown scan format (expected .pcd)");
}

// A field of the data: where its first value is and the step between points (AoS: the record;
// binary_compressed, SoA: the field's own size).
struct Col {
  std::size_t base = 0, stride = 0;
  detail::Ty type = detail::Ty::Bad;
  bool present = false;
};

struct Parsed {
  ScanHeader header;
  detail::PcdHeader pcd;
  std::size_t n = 0;
  Col x, y, z, intensity, range;
  bool compressed = false;
  std::size_t raw_bytes = 0;  ///< uncompressed data size
};

Parsed parseHeader(const std::string& path, detail::DataFile& file) {
  Parsed P;
  P.pcd = detail::readPcdHeader(file);
  const auto& h = P.pcd;
  ScanHeader& H = P.header;
  bool have_kind = false, have_format = false, have_grid = false;
  for (const auto& c : h.comments) {
    std::istringstream s(c);
    std::string what;
    s >> what;
    if (what == "ess") {
      std::string w;
      s >> w;
      if (w == "pose_kind") {
        s >> w;
        if (!poseKindFrom(w, H.pose_kind))
          throw ParseError(path, 0, "unknown pose kind '" + w + "' (estimated, ground_truth or registered)");
        have_kind = true;
      } else if (w == "scan") {
        have_format = true;
        int version = 0;
        if (s >> version) H.format = version;
      } else if (w == "grid") {
        std::string key;
        double value = 0.0;
        std::map<std::string, double> kv;
        while (s >> key) {
          if (!(s >> value)) throw ParseError(path, 0, "'# ess grid': '" + key + "' has no number");
          kv[key] = value;
        }
        for (const char* k : {"azimuth0_deg", "azimuth_step_deg", "polar0_deg", "polar_step_deg"})
          if (!kv.count(k)) throw ParseError(path, 0, std::string("'# ess grid' lacks ") + k);
        H.layout = {kv["azimuth0_deg"], kv["azimuth_step_deg"], kv["polar0_deg"], kv["polar_step_deg"]};
        have_grid = true;
      }
    } else if (what == "meta") {
      std::string rest;
      std::getline(s, rest);
      const std::size_t a = rest.find_first_not_of(' ');
      if (a == std::string::npos) continue;
      const std::size_t b = rest.find(' ', a);
      const std::string key = rest.substr(a, b == std::string::npos ? std::string::npos : b - a);
      const std::string value = b == std::string::npos ? "" : rest.substr(b + 1);
      // What writeScan refuses, readScan refuses: a scan read is written again (found by fuzzing).
      if (!isWord(key) || value.find_first_of("\r\n") != std::string::npos)
        throw ParseError(path, 0, "bad meta entry '" + key + "' (key a printable word, value one line)");
      H.meta[key] = value;
    }
  }
  const bool labelled = std::find(h.fields.begin(), h.fields.end(), "label") != h.fields.end() ||
                        std::find(h.fields.begin(), h.fields.end(), "object_id") != h.fields.end();
  if (!have_format && !have_kind && (labelled || h.height == 1)) refuseLegacy(path, h.data_line);
  if (h.data == "ascii") throw ParseError(path, h.data_line, "scan PCD must be DATA binary_compressed or binary (found 'ascii')");
  if (h.width < 0 || h.height < 0 || h.points < 0) throw ParseError(path, h.data_line, "scan PCD needs WIDTH, HEIGHT and POINTS");
  if (static_cast<std::uint64_t>(h.width) > kMaxScanCells || static_cast<std::uint64_t>(h.height) > kMaxScanCells ||
      static_cast<std::uint64_t>(h.width) * static_cast<std::uint64_t>(h.height) > kMaxScanCells)
    throw ParseError(path, h.data_line, "a grid of " + std::to_string(h.height) + " x " + std::to_string(h.width) +
                                            " cells is beyond the largest scan (" + std::to_string(kMaxScanCells) + " cells)");
  if (h.width * h.height != h.points) throw ParseError(path, h.data_line, "PCD WIDTH x HEIGHT disagrees with POINTS (not a grid)");
  if (h.points == 0) throw ParseError(path, h.data_line, "empty scan: the grid has no cell");
  if (!have_kind) throw ParseError(path, h.data_line, "no '# ess pose_kind estimated|ground_truth|registered' comment");
  H.rows = static_cast<std::size_t>(h.height);
  H.cols = static_cast<std::size_t>(h.width);
  P.n = static_cast<std::size_t>(h.points);
  if (h.viewpoint_line == 0) throw ParseError(path, h.data_line, "PCD has no VIEWPOINT (the scanner's pose)");
  if (h.viewpoint.size() != 7) throw ParseError(path, h.viewpoint_line, "VIEWPOINT needs tx ty tz qw qx qy qz");
  const auto& v = h.viewpoint;
  for (double x : v)
    if (!std::isfinite(x)) throw ParseError(path, h.viewpoint_line, "VIEWPOINT (the scanner's pose) is not finite");
  Eigen::Quaterniond q(v[3], v[4], v[5], v[6]);
  const double qn = q.norm();
  if (std::abs(qn - 1.0) > 1e-3)
    throw ParseError(path, h.viewpoint_line, "VIEWPOINT quaternion is not a rotation (norm " + num(qn) + ", not 1)");
  q.normalize();
  H.pose = Eigen::Isometry3d::Identity();
  H.pose.linear() = q.toRotationMatrix();
  H.pose.translation() = Eigen::Vector3d(v[0], v[1], v[2]);

  P.compressed = h.data == "binary_compressed";
  std::size_t rec = 0;
  for (std::size_t i = 0; i < h.fields.size(); ++i) rec += static_cast<std::size_t>(h.sizes[i]) * static_cast<std::size_t>(h.counts[i]);
  std::size_t soa = 0, aos = 0;
  for (std::size_t i = 0; i < h.fields.size(); ++i) {
    const detail::Ty t = detail::pcdTy(h.types[i], h.sizes[i]);
    if (t == detail::Ty::Bad || h.counts[i] < 1) throw ParseError(path, h.data_line, "unsupported PCD field '" + h.fields[i] + "'");
    const std::size_t bytes = static_cast<std::size_t>(h.sizes[i]) * static_cast<std::size_t>(h.counts[i]);
    Col c;
    c.type = t;
    c.present = true;
    c.base = P.compressed ? soa : aos;
    c.stride = P.compressed ? bytes : rec;
    const bool scalar = h.counts[i] == 1;
    if (h.fields[i] == "x" && scalar) P.x = c;
    else if (h.fields[i] == "y" && scalar) P.y = c;
    else if (h.fields[i] == "z" && scalar) P.z = c;
    else if (h.fields[i] == "intensity" && scalar) P.intensity = c;
    else if (h.fields[i] == "range" && scalar) P.range = c;
    soa += bytes * P.n;
    aos += bytes;
  }
  if (P.range.present) {  // format 3
    if (P.range.type != detail::Ty::F32) throw ParseError(path, h.data_line, "scan PCD range must be F 4");
    if (!have_grid) throw ParseError(path, h.data_line, "a range scan needs its '# ess grid' layout comment");
    if (!H.layout.valid())
      throw ParseError(path, h.data_line, "'# ess grid': the steps must be positive and every number finite");
    H.format = 3;
  } else {  // format 2
    if (!P.x.present || !P.y.present || !P.z.present) throw ParseError(path, h.data_line, "PCD has neither range nor x y z fields");
    for (const Col* c : {&P.x, &P.y, &P.z})
      if (c->type != detail::Ty::F32) throw ParseError(path, h.data_line, "scan PCD x y z must be F 4");
    H.format = 2;
    H.layout = ScanGridLayout{};
  }
  P.raw_bytes = rec * P.n;
  return P;
}

// Asks the kernel for transparent huge pages on the 2 MB-aligned interior of a fresh, untouched
// buffer. A scan's buffers are tens of MB: with 4 kB pages their first-touch page faults were
// most of a read's time (perf, scan_io bench). Only advice: where THP is off it does nothing.
void adviseHugePages(const void* p, std::size_t bytes) {
  constexpr std::uintptr_t kHuge = 2u << 20;
  if (bytes < 2 * kHuge) return;
  const auto a = reinterpret_cast<std::uintptr_t>(p);
  const std::uintptr_t lo = (a + kHuge - 1) & ~(kHuge - 1), hi = (a + bytes) & ~(kHuge - 1);
  if (hi > lo) madvise(reinterpret_cast<void*>(lo), hi - lo, MADV_HUGEPAGE);
}

// resize() of a vector whose elements need no initialisation, with the pages advised first.
template <class V>
void resizeHuge(V& v, std::size_t n) {
  v.reserve(n);
  adviseHugePages(v.data(), n * sizeof(typename V::value_type));
  v.resize(n);
}

// A byte buffer left uninitialised (every byte is written before it is read): no 70 MB memset.
struct Bytes {
  std::unique_ptr<char[]> p;
  std::size_t n = 0;
  void resize(std::size_t k) {
    p.reset(new char[k]);
    n = k;
    adviseHugePages(p.get(), k);
  }
  char* data() { return p.get(); }
  const char* data() const { return p.get(); }
  std::size_t size() const { return n; }
};

// The uncompressed data of the file (AoS records, or the SoA columns of binary_compressed).
Bytes rawData(const std::string& path, detail::DataFile& file, const Parsed& P) {
  const std::size_t avail = file.availableFrom(P.pcd.data_offset);
  file.startData(P.pcd.data_offset);
  Bytes raw;
  if (!P.compressed) {
    if (P.raw_bytes > avail)
      throw ParseError(path, 0, "truncated: " + std::to_string(P.n) + " points need " + std::to_string(P.raw_bytes) +
                                    " bytes of data, the file has " + std::to_string(avail));
    raw.resize(P.raw_bytes);
    if (!file.take(raw.data(), raw.size())) throw ParseError(path, 0, "truncated: the data ended early (the file shrank while read)");
    return raw;
  }
  std::uint32_t sizes[2];
  if (avail < sizeof sizes || !file.take(reinterpret_cast<char*>(sizes), sizeof sizes))
    throw ParseError(path, 0, "truncated: binary_compressed data lacks its two sizes");
  if (sizes[1] != P.raw_bytes)
    throw ParseError(path, 0, "binary_compressed data says " + std::to_string(sizes[1]) + " bytes uncompressed, the grid needs " +
                                  std::to_string(P.raw_bytes));
  if (sizes[0] > avail - sizeof sizes)
    throw ParseError(path, 0, "truncated: " + std::to_string(sizes[0]) + " compressed bytes announced, the file has " +
                                  std::to_string(avail - sizeof sizes));
  Bytes packed;
  packed.resize(sizes[0]);
  if (!file.take(packed.data(), packed.size())) throw ParseError(path, 0, "truncated: the data ended early (the file shrank while read)");
  raw.resize(P.raw_bytes);
  if (!detail::lzfDecompress(packed.data(), packed.size(), raw.data(), raw.size()))
    throw ParseError(path, 0, "binary_compressed data does not decode (corrupt LZF data or a wrong size)");
  return raw;
}

float f32At(const Bytes& raw, const Col& c, std::size_t i) {
  float v;
  std::memcpy(&v, raw.data() + c.base + i * c.stride, 4);
  return v;
}

// Calls sink(i, p_scanner) for each cell with a return, in grid order; an infinite coordinate (a
// NaN one marks no return) is a ParseError. Returns the count of returns.
template <class Sink>
std::size_t eachReturn(const std::string& path, const Bytes& raw, const Parsed& P, Sink&& sink) {
  std::size_t returns = 0;
  for (std::size_t i = 0; i < P.n; ++i) {
    const Eigen::Vector3f p(f32At(raw, P.x, i), f32At(raw, P.y, i), f32At(raw, P.z, i));
    if (p.allFinite()) {
      ++returns;
      sink(i, p);
    } else if (!std::isnan(p.x()) && !std::isnan(p.y()) && !std::isnan(p.z())) {
      throw ParseError(path, 0, "point " + std::to_string(i) + " is infinite (NaN marks no return)");
    }
  }
  if (returns == 0) throw ParseError(path, 0, "empty scan: no cell of the " + std::to_string(P.header.rows) + " x " +
                                                  std::to_string(P.header.cols) + " grid has a return");
  return returns;
}


// The 8-bit intensity of a field value at `at` of type `t` (a float one in [0, 1] or a wider
// integer one scaled or clamped to 8 bits).
std::uint8_t intensityOf(const char* at, detail::Ty t) {
  if (t == detail::Ty::U8 || t == detail::Ty::I8) return static_cast<std::uint8_t>(*at);
  const double v = detail::decode(at, t);
  const double s8 = t == detail::Ty::F32 || t == detail::Ty::F64 ? v * 255.0 : v;
  return static_cast<std::uint8_t>(std::clamp(std::lround(s8), 0L, 255L));
}

// The 8-bit intensity of cell i (0 when the file has none).
std::uint8_t intensityAt(const Bytes& raw, const Parsed& P, std::size_t i) {
  if (!P.intensity.present) return 0;
  return intensityOf(raw.data() + P.intensity.base + i * P.intensity.stride, P.intensity.type);
}

// The first 4 bytes of each of k 5-byte records (a float range) into range[]: four records at a
// time with SSE2 (two loads, byte shifts, unpacks), the rest one by one.
void splitRecords5(const char* __restrict src, std::size_t k, float* __restrict range) {
  std::size_t j = 0;
#if defined(__SSE2__)
  for (; j + 4 <= k; j += 4) {
    const char* p = src + 5 * j;  // 20 bytes: both loads stay inside them
    const __m128i a = _mm_loadu_si128(reinterpret_cast<const __m128i*>(p));
    const __m128i b = _mm_loadu_si128(reinterpret_cast<const __m128i*>(p + 4));
    const __m128i r01 = _mm_unpacklo_epi32(a, _mm_srli_si128(a, 5));
    const __m128i r23 = _mm_unpacklo_epi32(_mm_srli_si128(a, 10), _mm_srli_si128(b, 11));
    _mm_storeu_si128(reinterpret_cast<__m128i*>(range + j), _mm_unpacklo_epi64(r01, r23));
  }
#endif
  for (; j < k; ++j) std::memcpy(range + j, src + 5 * j, 4);
}

#if defined(__SSE2__)
// Stores the points (x[i], y[i], z[i]), i < 4, as 12 consecutive floats at o (16-byte aligned
// when Stream: non-temporal stores, the output is far larger than the cache).
template <bool Stream>
inline void storeXyz4(float* o, __m128 x, __m128 y, __m128 z) {
  // x0 y0 z0 x1 | y1 z1 x2 y2 | z2 x3 y3 z3
  const __m128 xy_lo = _mm_unpacklo_ps(x, y), xy_hi = _mm_unpackhi_ps(x, y);
  const __m128 zx = _mm_shuffle_ps(z, x, _MM_SHUFFLE(1, 1, 0, 0));      // z0 z0 x1 x1
  const __m128 yz = _mm_shuffle_ps(y, z, _MM_SHUFFLE(2, 1, 2, 1));      // y1 y2 z1 z2
  const __m128 zz = _mm_shuffle_ps(z, xy_hi, _MM_SHUFFLE(3, 2, 3, 2));  // z2 z3 x3 y3
  const __m128 o0 = _mm_shuffle_ps(xy_lo, zx, _MM_SHUFFLE(2, 0, 1, 0));
  const __m128 o1 = _mm_shuffle_ps(yz, xy_hi, _MM_SHUFFLE(1, 0, 2, 0));
  const __m128 o2 = _mm_shuffle_ps(zz, zz, _MM_SHUFFLE(1, 3, 2, 0));
  if (Stream) {
    _mm_stream_ps(o, o0);
    _mm_stream_ps(o + 4, o1);
    _mm_stream_ps(o + 8, o2);
  } else {
    _mm_storeu_ps(o, o0);
    _mm_storeu_ps(o + 4, o1);
    _mm_storeu_ps(o + 8, o2);
  }
}
#endif

// Cells before the first one whose point (12 bytes a point from xyz) starts 16-byte aligned
// (at most 3), so that four points at a time are stored aligned from there (0 for an xyz that is
// not float-aligned).
inline std::size_t cellsToAlign(const float* xyz) {
  std::size_t j = 0;
  for (auto a = reinterpret_cast<std::uintptr_t>(xyz); (a & 15) != 0 && j < 4; a += 12) ++j;
  return j < 4 ? j : 0;
}

// Orders the non-temporal stores before whatever follows (another thread may take the points).
inline void endStreaming() {
#if defined(__SSE2__)
  _mm_sfence();
#endif
}

// ---- the format-3 reader (perf, scan_io bench: the data is streamed through a small buffer and
// every loop below is a straight pass over arrays, no call or allocation per cell) ----

// The cells of a format-3 scan in grid order, block by block: the range and the 8-bit intensity
// of the next k cells. Uncompressed data (what writeScan writes) is read from the file in blocks
// straight into a buffer that stays in the cache and deinterleaved from there; binary_compressed
// data is decoded whole first (its columns are already apart).
class RangeStream {
 public:
  RangeStream(const std::string& path, detail::DataFile& file, const Parsed& P, std::size_t max_cells)
      : path_(path), file_(file), P_(P) {
    if (P.compressed) {
      raw_ = rawData(path, file, P);
      return;
    }
    const std::size_t avail = file.availableFrom(P.pcd.data_offset);
    if (P.raw_bytes > avail)
      throw ParseError(path, 0, "truncated: " + std::to_string(P.n) + " points need " + std::to_string(P.raw_bytes) +
                                    " bytes of data, the file has " + std::to_string(avail));
    file.startData(P.pcd.data_offset);
    rec_ = P.raw_bytes / P.n;
    buf_.reset(new char[max_cells * rec_]);
  }

  // The next k cells: k ranges into `range`, k intensities into `inten` (null: not wanted; 0
  // where the file has no intensity).
  void next(std::size_t k, float* __restrict range, std::uint8_t* __restrict inten) {
    const Col &R = P_.range, &I = P_.intensity;
    const char* src;
    std::size_t first = 0;  // the first cell's index in src
    if (P_.compressed) {
      src = raw_.data();
      first = at_;
    } else {
      if (!file_.take(buf_.get(), k * rec_))
        throw ParseError(path_, 0, "truncated: the data ended early (the file shrank while read)");
      src = buf_.get();
    }
    at_ += k;
    const char* rs = src + R.base + first * R.stride;
    if (R.stride == 5 && R.base == 0 && !P_.compressed) {  // writeScan's records: range, then an 8-bit intensity
      splitRecords5(rs, k, range);
      if (inten && I.present && I.base == 4 && (I.type == detail::Ty::U8 || I.type == detail::Ty::I8)) {
        for (std::size_t j = 0; j < k; ++j) inten[j] = static_cast<std::uint8_t>(rs[5 * j + 4]);
        return;
      }
    } else if (R.stride == 4) {
      std::memcpy(range, rs, 4 * k);
    } else {
      for (std::size_t j = 0; j < k; ++j) std::memcpy(range + j, rs + j * R.stride, 4);
    }
    if (!inten) return;
    if (!I.present) {
      std::memset(inten, 0, k);
      return;
    }
    const char* is = src + I.base + first * I.stride;
    if (I.type == detail::Ty::U8 || I.type == detail::Ty::I8) {
      for (std::size_t j = 0; j < k; ++j) inten[j] = static_cast<std::uint8_t>(is[j * I.stride]);
    } else {
      for (std::size_t j = 0; j < k; ++j) inten[j] = intensityOf(is + j * I.stride, I.type);
    }
  }

 private:
  const std::string& path_;
  detail::DataFile& file_;
  const Parsed& P_;
  Bytes raw_;                     // binary_compressed: all the data, decoded
  std::unique_ptr<char[]> buf_;   // uncompressed: one block of records
  std::size_t rec_ = 0, at_ = 0;  // record size; cells given so far
};

// Rows per block: about 32 k cells (a block of records and its ranges stay in the cache), at
// least one row.
std::size_t rowsPerBlock(std::size_t cols) { return std::max<std::size_t>(1, (std::size_t(1) << 15) / cols); }

// Checks k ranges of cells first.. (NaN: no return; else finite and >= 0), makes every NaN the
// quiet NaN when Canonical, and returns the count of returns; a negative or infinite range is a
// ParseError naming the first such cell. (One pass of compares and selects: vectorised.)
template <bool Canonical>
std::size_t checkRanges(const std::string& path, float* __restrict d, std::size_t k, std::size_t first) {
  constexpr float kMax = std::numeric_limits<float>::max(), qnan = std::numeric_limits<float>::quiet_NaN();
  unsigned returns = 0, bad = 0;
  for (std::size_t j = 0; j < k; ++j) {
    const float v = d[j];
    const unsigned ret = static_cast<unsigned>(v >= 0.0f) & static_cast<unsigned>(v <= kMax);
    const unsigned nan = static_cast<unsigned>(v != v);
    returns += ret;
    bad |= (ret | nan) ^ 1u;
    if (Canonical) d[j] = nan ? qnan : v;
  }
  if (bad)
    for (std::size_t j = 0; j < k; ++j)
      if (!std::isnan(d[j]) && !(d[j] >= 0.0f && d[j] <= kMax))
        throw ParseError(path, 0, "cell " + std::to_string(first + j) + " has range " + num(d[j]) + " (NaN marks no return)");
  return returns;
}

[[noreturn]] void throwEmpty(const std::string& path, const Parsed& P) {
  throw ParseError(path, 0, "empty scan: no cell of the " + std::to_string(P.header.rows) + " x " +
                                std::to_string(P.header.cols) + " grid has a return");
}

// Row r of a grid: xyz[3c..3c+2] = GridDirs::point(r, c, d[c]) (NaN where d[c] is NaN; SSE2 with
// non-temporal stores, the same products as GridDirs::point) and the intensity of a cell without a
// return set to 0.
void gridRow(const GridDirs& D, std::size_t r, std::size_t cols, const float* __restrict d, std::uint8_t* __restrict inten,
             float* __restrict xyz) {
  const float sp = D.sp[r], cp = D.cp[r];
  const float* __restrict ct = D.ct.data();
  const float* __restrict st = D.st.data();
  auto one = [&](std::size_t c) {
    const float v = d[c];
    xyz[3 * c] = v * (sp * ct[c]);
    xyz[3 * c + 1] = v * (sp * st[c]);
    xyz[3 * c + 2] = v * cp;
  };
  std::size_t c = 0;
#if defined(__SSE2__)
  for (const std::size_t head = std::min(cols, cellsToAlign(xyz)); c < head; ++c) one(c);
  const bool aligned = (reinterpret_cast<std::uintptr_t>(xyz + 3 * c) & 15) == 0;
  const __m128 sp4 = _mm_set1_ps(sp), cp4 = _mm_set1_ps(cp);
  for (; c + 4 <= cols; c += 4) {
    const __m128 v = _mm_loadu_ps(d + c);
    const __m128 x = _mm_mul_ps(v, _mm_mul_ps(sp4, _mm_loadu_ps(ct + c)));
    const __m128 y = _mm_mul_ps(v, _mm_mul_ps(sp4, _mm_loadu_ps(st + c))), z = _mm_mul_ps(v, cp4);
    if (aligned) storeXyz4<true>(xyz + 3 * c, x, y, z);
    else storeXyz4<false>(xyz + 3 * c, x, y, z);
  }
#endif
  for (; c < cols; ++c) one(c);
  for (std::size_t k = 0; k < cols; ++k) inten[k] = d[k] == d[k] ? inten[k] : 0;
}

constexpr std::size_t kSegment = 64;  // cells transformed and squeezed at a time (readScanPoints)

// The hall-frame point of cell (r, c) with range d at a pose (R, t), in float: with the rotated
// direction tables A_c = cos(theta_c) R e_x + sin(theta_c) R e_y (per column) and B_r =
// cos(phi_r) R e_z (per row), both rounded from double, w = d (sin(phi_r) A_c + B_r) + t, which is
// R (d u_rc) + t within float rounding (a few 1e-6 m at 50 m) and, at the identity, bit for bit
// GridDirs::point(r, c, d).
struct HallKernel {
  const GridDirs& D;
  std::vector<float> ax, ay, az, bx, by, bz;
  float tx, ty, tz;
  HallKernel(const GridDirs& dirs, const Eigen::Isometry3d& pose)
      : D(dirs), ax(dirs.ct.size()), ay(dirs.ct.size()), az(dirs.ct.size()), bx(dirs.cp.size()), by(dirs.cp.size()),
        bz(dirs.cp.size()) {
    const Eigen::Matrix3d R = pose.linear();
    for (std::size_t c = 0; c < ax.size(); ++c) {
      const double ct = D.ct[c], st = D.st[c];
      ax[c] = static_cast<float>(ct * R(0, 0) + st * R(0, 1));
      ay[c] = static_cast<float>(ct * R(1, 0) + st * R(1, 1));
      az[c] = static_cast<float>(ct * R(2, 0) + st * R(2, 1));
    }
    for (std::size_t r = 0; r < bx.size(); ++r) {
      const double cp = D.cp[r];
      bx[r] = static_cast<float>(cp * R(0, 2));
      by[r] = static_cast<float>(cp * R(1, 2));
      bz[r] = static_cast<float>(cp * R(2, 2));
    }
    tx = static_cast<float>(pose.translation().x());
    ty = static_cast<float>(pose.translation().y());
    tz = static_cast<float>(pose.translation().z());
  }
  // xyz[3j..3j+2] = the point of cell (r, c0 + j) with range d[j], for j < m (NaN where d[j] is).
  void dense(std::size_t r, std::size_t c0, std::size_t m, const float* d, float* xyz) const {
    points(r, m, d, ax.data() + c0, ay.data() + c0, az.data() + c0, xyz);
  }
  // The points of the returns among cells (r, c0 + j), j < m <= kSegment, one after the other at
  // xyz (room for m points); `returns` of the m cells have a range. Returns `returns`. A segment
  // with cells without a return has its returns' ranges and direction tables gathered first.
  // (Plain stores: non-temporal ones, with a segment's unaligned ends, were slower here.)
  std::size_t returnsOf(std::size_t r, std::size_t c0, std::size_t m, const float* d, std::size_t returns, float* xyz) const {
    const float *a0 = ax.data() + c0, *a1 = ay.data() + c0, *a2 = az.data() + c0;
    if (returns == m) {
      points(r, m, d, a0, a1, a2, xyz);
      return m;
    }
    alignas(16) float g[4][kSegment];
    std::size_t w = 0;
    for (std::size_t j = 0; j < m; ++j) {  // every cell stored at the next place, which moves on by a return only
      g[0][w] = d[j];
      g[1][w] = a0[j];
      g[2][w] = a1[j];
      g[3][w] = a2[j];
      w += d[j] == d[j];
    }
    points(r, w, g[0], g[1], g[2], g[3], xyz);
    return w;
  }

 private:
  // xyz[3j..3j+2] = d[j] (sp_r A_j + B_r) + t for j < m, A_j = (a0[j], a1[j], a2[j]). Four cells
  // at a time with SSE2 (GCC does not vectorise the three-way interleaved store), the same
  // operations in the same order one by one for the rest, so every cell's bits are the same
  // either way.
  void points(std::size_t r, std::size_t m, const float* __restrict d, const float* __restrict a0, const float* __restrict a1,
              const float* __restrict a2, float* __restrict xyz) const {
    const float sp = D.sp[r], bxr = bx[r], byr = by[r], bzr = bz[r];
    auto one = [&](std::size_t j) {
      const float v = d[j];
      xyz[3 * j] = v * (sp * a0[j] + bxr) + tx;
      xyz[3 * j + 1] = v * (sp * a1[j] + byr) + ty;
      xyz[3 * j + 2] = v * (sp * a2[j] + bzr) + tz;
    };
    std::size_t j = 0;
#if defined(__SSE2__)
    const __m128 s4 = _mm_set1_ps(sp), bx4 = _mm_set1_ps(bxr), by4 = _mm_set1_ps(byr), bz4 = _mm_set1_ps(bzr);
    const __m128 tx4 = _mm_set1_ps(tx), ty4 = _mm_set1_ps(ty), tz4 = _mm_set1_ps(tz);
    for (; j + 4 <= m; j += 4) {
      const __m128 v = _mm_loadu_ps(d + j);
      const __m128 x = _mm_add_ps(_mm_mul_ps(v, _mm_add_ps(_mm_mul_ps(s4, _mm_loadu_ps(a0 + j)), bx4)), tx4);
      const __m128 y = _mm_add_ps(_mm_mul_ps(v, _mm_add_ps(_mm_mul_ps(s4, _mm_loadu_ps(a1 + j)), by4)), ty4);
      const __m128 z = _mm_add_ps(_mm_mul_ps(v, _mm_add_ps(_mm_mul_ps(s4, _mm_loadu_ps(a2 + j)), bz4)), tz4);
      storeXyz4<false>(xyz + 3 * j, x, y, z);
    }
#endif
    for (; j < m; ++j) one(j);
  }
};

// Counts the cells of d[0, m) with a range.
std::size_t countReturns(const float* __restrict d, std::size_t m) {
  unsigned n = 0;
  for (std::size_t j = 0; j < m; ++j) n += static_cast<unsigned>(d[j] == d[j]);
  return n;
}

// readScan of a format-3 file: every cell written once, no intermediate copy of the data, no
// memset (Eigen's vectors and UninitAllocator leave resize() uninitialised).
void readGrid(const std::string& path, detail::DataFile& file, const Parsed& P, Scan& s) {
  const std::size_t rows = P.header.rows, cols = P.header.cols, block = rowsPerBlock(cols);
  resizeHuge(s.points, P.n);  // every cell is written below
  resizeHuge(s.intensity, P.n);
  resizeHuge(s.range, P.n);
  RangeStream in(path, file, P, block * cols);
  const GridDirs D(s.layout, rows, cols);
  float* range = s.range.data();
  std::uint8_t* inten = s.intensity.data();
  float* xyz = s.points.data()->data();
  std::size_t returns = 0;
  for (std::size_t r0 = 0; r0 < rows; r0 += block) {
    const std::size_t r1 = std::min(rows, r0 + block), i0 = r0 * cols, k = (r1 - r0) * cols;
    in.next(k, range + i0, inten + i0);
    returns += checkRanges<true>(path, range + i0, k, i0);
    for (std::size_t r = r0; r < r1; ++r) gridRow(D, r, cols, range + r * cols, inten + r * cols, xyz + 3 * r * cols);
  }
  endStreaming();
  if (returns == 0) throwEmpty(path, P);
}

// readScanPoints of a format-3 file: the returns at `pose` (HallKernel), written straight into
// out.points (without `keep`: sized for every cell, then cut to the returns).
void readGridPoints(const std::string& path, detail::DataFile& file, const Parsed& P, const Eigen::Isometry3d& pose,
                    const std::function<bool(const Eigen::Vector3f&)>& keep, ScanPoints& out) {
  const std::size_t rows = P.header.rows, cols = P.header.cols, block = rowsPerBlock(cols);
  RangeStream in(path, file, P, block * cols);
  const GridDirs D(P.header.layout, rows, cols);
  const HallKernel K(D, pose);
  std::unique_ptr<float[]> range(new float[block * cols]);
  alignas(64) float seg[3 * kSegment];
  if (!keep) resizeHuge(out.points, P.n);
  float* dst = keep ? nullptr : out.points.data()->data();
  std::size_t returns = 0, written = 0;
  for (std::size_t r0 = 0; r0 < rows; r0 += block) {
    const std::size_t r1 = std::min(rows, r0 + block), k = (r1 - r0) * cols;
    in.next(k, range.get(), nullptr);
    returns += checkRanges<false>(path, range.get(), k, r0 * cols);
    for (std::size_t r = r0; r < r1; ++r)
      for (std::size_t c0 = 0; c0 < cols; c0 += kSegment) {
        const std::size_t m = std::min(kSegment, cols - c0);
        const float* d = range.get() + (r - r0) * cols + c0;
        if (dst) {
          written += K.returnsOf(r, c0, m, d, countReturns(d, m), dst + 3 * written);
          continue;
        }
        K.dense(r, c0, m, d, seg);
        for (std::size_t j = 0; j < m; ++j) {
          if (d[j] != d[j]) continue;
          const Eigen::Vector3f w(seg[3 * j], seg[3 * j + 1], seg[3 * j + 2]);
          if (keep(w)) out.points.push_back(w);
        }
      }
  }
  if (returns == 0) throwEmpty(path, P);
  if (dst) out.points.resize(written);
  out.points_in_file = returns;
}

// The checks writeScan makes on everything but the points; the count of returns.
std::size_t checkForWrite(const std::string& path, const Scan& scan) {
  if (!endsWith(path, ".pcd")) throw IoError(path + ": scans are written as .pcd (organised PCD)");
  const std::size_t n = scan.rows * scan.cols;
  if (n == 0) throw std::invalid_argument("writeScan: an empty grid (" + std::to_string(scan.rows) + " x " + std::to_string(scan.cols) + ")");
  if (scan.points.size() != n || (!scan.intensity.empty() && scan.intensity.size() != n))
    throw std::invalid_argument("writeScan: a " + std::to_string(scan.rows) + " x " + std::to_string(scan.cols) + " grid with " +
                                std::to_string(scan.points.size()) + " points and " + std::to_string(scan.intensity.size()) +
                                " intensities");
  if (const std::string why = poseProblem(scan.pose); !why.empty()) throw std::invalid_argument("writeScan: " + why);
  for (const auto& [k, v] : scan.meta)
    if (!isWord(k) || v.find_first_of("\r\n") != std::string::npos)
      throw std::invalid_argument("writeScan: bad meta entry '" + k + "' (key a word, value one line)");
  std::size_t returns = 0;
  for (std::size_t i = 0; i < n; ++i) {
    const auto& p = scan.points[i];
    if (p.allFinite()) ++returns;
    else if (!(std::isnan(p.x()) && std::isnan(p.y()) && std::isnan(p.z())))
      throw std::invalid_argument("writeScan: point " + std::to_string(i) + " is partly or wholly infinite (no return: NaN x y z)");
  }
  if (returns == 0) throw std::invalid_argument("writeScan: the scan has no return");
  return returns;
}

std::string headerStart(const Scan& scan, const char* format_comment) {
  std::string head = "# .PCD v0.7 - Point Cloud Data file format\n# " + std::string(format_comment) + "\n# ess pose_kind " +
                     toString(scan.pose_kind) + "\n";
  if (scan.layout.valid())
    head += "# ess grid azimuth0_deg " + num(scan.layout.azimuth0_deg) + " azimuth_step_deg " + num(scan.layout.azimuth_step_deg) +
            " polar0_deg " + num(scan.layout.polar0_deg) + " polar_step_deg " + num(scan.layout.polar_step_deg) + "\n";
  for (const auto& [k, v] : scan.meta) head += "# meta " + k + " " + v + "\n";
  return head;
}

std::string viewpointLine(const Eigen::Isometry3d& pose) {
  Eigen::Quaterniond q(pose.linear());
  q.normalize();
  const Eigen::Vector3d t = pose.translation();
  return "VIEWPOINT " + num(t.x()) + " " + num(t.y()) + " " + num(t.z()) + " " + num(q.w()) + " " + num(q.x()) + " " +
         num(q.y()) + " " + num(q.z()) + "\n";
}

// Whether scan.range holds the range of every cell and every point is still its range along its
// cell's direction (NaN range: no return), as readScan and snapToStored leave a scan.
bool carriesItsRanges(const Scan& scan, const GridDirs& D) {
  if (scan.range.size() != scan.points.size() || scan.points.size() != scan.rows * scan.cols) return false;
  for (std::size_t r = 0, i = 0; r < scan.rows; ++r)
    for (std::size_t c = 0; c < scan.cols; ++c, ++i) {
      const float d = scan.range[i];
      const Eigen::Vector3f& p = scan.points[i];
      if (std::isnan(d) ? p.allFinite() : !(p.allFinite() && p == D.point(r, c, d))) return false;
    }
  return true;
}

// The range of each cell (NaN: no return) after checking that each point lies along its cell:
// scan.range when every point is still D.point of it, else the points' norms.
ScanFloats rangesOf(const Scan& scan, const GridDirs& D) {
  if (carriesItsRanges(scan, D)) return scan.range;
  const double tol_deg = std::max(scan.layout.azimuth_step_deg, scan.layout.polar_step_deg);
  const double sin_tol = std::sin(std::min(tol_deg, 90.0) * M_PI / 180.0);
  ScanFloats range(scan.points.size(), std::numeric_limits<float>::quiet_NaN());
  for (std::size_t r = 0, i = 0; r < scan.rows; ++r)
    for (std::size_t c = 0; c < scan.cols; ++c, ++i) {
      const Eigen::Vector3f& p = scan.points[i];
      if (!p.allFinite()) continue;
      const Eigen::Vector3d pd = p.cast<double>();
      const double d = pd.norm();
      const Eigen::Vector3d u = D.dir(r, c);
      if (d > 0.0 && (pd.dot(u) <= 0.0 || pd.cross(u).norm() > sin_tol * d))
        throw std::invalid_argument("writeScan: point " + std::to_string(i) + " (row " + std::to_string(r) + ", column " +
                                    std::to_string(c) + ") lies more than " + num(tol_deg) +
                                    " deg off its cell's direction (a wrong grid layout?)");
      range[i] = static_cast<float>(d);
    }
  return range;
}

}  // namespace

std::vector<Eigen::Vector3f> worldPoints(const Scan& scan, const Eigen::Isometry3d& pose) {
  std::vector<Eigen::Vector3f> out;
  if (scan.layout.valid() && scan.rows > 0 && scan.cols > 0) {
    const GridDirs D(scan.layout, scan.rows, scan.cols);
    if (carriesItsRanges(scan, D)) {  // as readScanPoints computes a format-3 file
      const HallKernel K(D, pose);
      out.resize(scan.points.size());
      std::size_t written = 0;
      for (std::size_t r = 0; r < scan.rows; ++r)
        for (std::size_t c0 = 0; c0 < scan.cols; c0 += kSegment) {
          const std::size_t m = std::min(kSegment, scan.cols - c0);
          const float* d = scan.range.data() + r * scan.cols + c0;
          written += K.returnsOf(r, c0, m, d, countReturns(d, m), out.data()->data() + 3 * written);
        }
      out.resize(written);
      return out;
    }
  }
  out.reserve(scan.points.size());
  for (const auto& p : scan.points)
    if (p.allFinite()) out.push_back((pose * p.cast<double>()).cast<float>());
  return out;
}

void snapToStored(Scan& scan) {
  if (!scan.layout.valid()) throw std::invalid_argument("snapToStored: the scan has no valid grid layout");
  if (scan.points.size() != scan.rows * scan.cols) throw std::invalid_argument("snapToStored: the grid's sizes disagree");
  const GridDirs D(scan.layout, scan.rows, scan.cols);
  scan.range = rangesOf(scan, D);
  for (std::size_t r = 0, i = 0; r < scan.rows; ++r)
    for (std::size_t c = 0; c < scan.cols; ++c, ++i)
      if (!std::isnan(scan.range[i])) scan.points[i] = D.point(r, c, scan.range[i]);
}

void writeScan(const std::string& path, const Scan& scan) {
  checkForWrite(path, scan);
  if (!scan.layout.valid())
    throw std::invalid_argument("writeScan: the scan has no valid grid layout (Scan::layout: positive steps, finite numbers)");
  const std::size_t n = scan.rows * scan.cols;
  if (5 * n > std::numeric_limits<std::uint32_t>::max()) throw std::invalid_argument("writeScan: grid too large for a PCD");
  const GridDirs D(scan.layout, scan.rows, scan.cols);
  const ScanFloats range = rangesOf(scan, D);
  std::string head = headerStart(scan, kFormatComment3);
  head += "VERSION 0.7\nFIELDS range intensity\nSIZE 4 1\nTYPE F U\nCOUNT 1 1\n";
  head += "WIDTH " + std::to_string(scan.cols) + "\nHEIGHT " + std::to_string(scan.rows) + "\n";
  head += viewpointLine(scan.pose);
  head += "POINTS " + std::to_string(n) + "\nDATA binary\n";
  std::string content(head.size() + 5 * n, '\0');
  std::memcpy(content.data(), head.data(), head.size());
  char* rec = content.data() + head.size();
  for (std::size_t i = 0; i < n; ++i, rec += 5) {
    std::memcpy(rec, &range[i], 4);
    rec[4] = static_cast<char>(!std::isnan(range[i]) && !scan.intensity.empty() ? scan.intensity[i] : 0);
  }
  writeFileAtomic(path, content);
}

void legacy::writeScanFormat2(const std::string& path, const Scan& scan) {
  checkForWrite(path, scan);
  const std::size_t n = scan.rows * scan.cols;
  std::string head = headerStart(scan, kFormatComment2);
  head += "VERSION 0.7\nFIELDS x y z intensity\nSIZE 4 4 4 1\nTYPE F F F U\nCOUNT 1 1 1 1\n";
  head += "WIDTH " + std::to_string(scan.cols) + "\nHEIGHT " + std::to_string(scan.rows) + "\n";
  head += viewpointLine(scan.pose);
  head += "POINTS " + std::to_string(n) + "\nDATA binary_compressed\n";
  if (13 * n > std::numeric_limits<std::uint32_t>::max()) throw std::invalid_argument("writeScan: grid too large for a PCD");
  std::string raw(13 * n, '\0');
  const float qnan = std::numeric_limits<float>::quiet_NaN();
  char* xs = raw.data();
  char* ys = xs + 4 * n;
  char* zs = ys + 4 * n;
  char* is = zs + 4 * n;
  for (std::size_t i = 0; i < n; ++i) {
    const auto& p = scan.points[i];
    const bool ok = p.allFinite();
    const float v[3] = {ok ? p.x() : qnan, ok ? p.y() : qnan, ok ? p.z() : qnan};
    std::memcpy(xs + 4 * i, &v[0], 4);
    std::memcpy(ys + 4 * i, &v[1], 4);
    std::memcpy(zs + 4 * i, &v[2], 4);
    is[i] = static_cast<char>(ok && !scan.intensity.empty() ? scan.intensity[i] : 0);
  }
  const std::string packed = detail::lzfCompress(raw.data(), raw.size());
  const std::uint32_t sizes[2] = {static_cast<std::uint32_t>(packed.size()), static_cast<std::uint32_t>(raw.size())};
  std::string content;
  content.reserve(head.size() + 8 + packed.size());
  content = head;
  content.append(reinterpret_cast<const char*>(sizes), sizeof sizes);
  content += packed;
  writeFileAtomic(path, content);
}

ScanHeader readScanHeader(const std::string& path) {
  detail::DataFile file(path);
  checkExtension(path);
  return parseHeader(path, file).header;
}

Scan readScan(const std::string& path) {
  detail::DataFile file(path);
  checkExtension(path);
  const Parsed P = parseHeader(path, file);
  Scan s;
  s.rows = P.header.rows;
  s.cols = P.header.cols;
  s.layout = P.header.layout;
  s.pose = P.header.pose;
  s.pose_kind = P.header.pose_kind;
  s.meta = P.header.meta;
  const float qnan = std::numeric_limits<float>::quiet_NaN();
  if (P.header.format == 3) {
    readGrid(path, file, P, s);
    return s;
  }
  const Bytes raw = rawData(path, file, P);
  s.points.assign(P.n, Eigen::Vector3f(qnan, qnan, qnan));
  s.intensity.assign(P.n, 0);
  eachReturn(path, raw, P, [&](std::size_t i, const Eigen::Vector3f& p) {
    s.points[i] = p;
    s.intensity[i] = intensityAt(raw, P, i);
  });
  return s;
}

ScanPoints readScanPoints(const std::string& path, const std::function<bool(const Eigen::Vector3f&)>& keep,
                          const Eigen::Isometry3d* pose) {
  detail::DataFile file(path);
  checkExtension(path);
  const Parsed P = parseHeader(path, file);
  ScanPoints out;
  out.header = P.header;
  out.pose = pose ? *pose : P.header.pose;
  if (const std::string why = poseProblem(out.pose); !why.empty()) throw ParseError(path, 0, "the pose applied to the scan: " + why);
  if (P.header.format == 3) {
    readGridPoints(path, file, P, out.pose, keep, out);
    return out;
  }
  const Bytes raw = rawData(path, file, P);
  const Eigen::Matrix3d Rd = out.pose.linear();
  const Eigen::Vector3d td = out.pose.translation();
  if (!keep) {
    out.points.reserve(P.n);
    adviseHugePages(out.points.data(), P.n * sizeof(Eigen::Vector3f));
  }
  out.points_in_file = eachReturn(path, raw, P, [&](std::size_t, const Eigen::Vector3f& p) {
    const Eigen::Vector3f w = (Rd * p.cast<double>() + td).cast<float>();
    if (!keep || keep(w)) out.points.push_back(w);
  });
  return out;
}

std::size_t exportScanPly(const std::string& scan_path, const std::string& ply_path, const Eigen::Isometry3d* pose) {
  const Scan s = readScan(scan_path);
  const Eigen::Isometry3d T = pose ? *pose : s.pose;
  if (const std::string why = poseProblem(T); !why.empty()) throw std::invalid_argument("exportScanPly: " + why);
  const std::size_t n = s.returns();
  std::string head = "ply\nformat binary_little_endian 1.0\ncomment ess scan " + scan_path.substr(scan_path.find_last_of('/') + 1) +
                     " in the hall frame (metres)\nelement vertex " + std::to_string(n) +
                     "\nproperty float x\nproperty float y\nproperty float z\nproperty uchar intensity\nend_header\n";
  std::string content(head.size() + 13 * n, '\0');
  std::memcpy(content.data(), head.data(), head.size());
  char* rec = content.data() + head.size();
  const std::vector<Eigen::Vector3f> w = worldPoints(s, T);  // what readScanPoints gives, in grid order
  for (std::size_t i = 0, k = 0; i < s.points.size(); ++i) {
    if (!s.hasReturn(i)) continue;
    std::memcpy(rec, w[k++].data(), 12);
    rec[12] = static_cast<char>(s.intensity[i]);
    rec += 13;
  }
  writeFileAtomic(ply_path, content);
  return n;
}

// ---- truth files ----

namespace {
constexpr char kTruthMagic[8] = {'E', 'S', 'S', 'T', 'R', 'U', 'T', 'H'};
constexpr std::uint32_t kTruthVersion = 1;

template <class T>
void put(std::string& s, T v) {
  s.append(reinterpret_cast<const char*>(&v), sizeof v);
}
}  // namespace

void writeScanTruth(const std::string& path, const ScanTruth& t) {
  if (t.labels.size() != t.rows * t.cols)
    throw std::invalid_argument("writeScanTruth: " + std::to_string(t.labels.size()) + " labels for a " + std::to_string(t.rows) +
                                " x " + std::to_string(t.cols) + " grid");
  if (const std::string why = poseProblem(t.pose); !why.empty()) throw std::invalid_argument("writeScanTruth: " + why);
  std::string s(kTruthMagic, sizeof kTruthMagic);
  put(s, kTruthVersion);
  put(s, static_cast<std::uint32_t>(t.rows));
  put(s, static_cast<std::uint32_t>(t.cols));
  Eigen::Quaterniond q(t.pose.linear());
  q.normalize();
  for (double v : {t.pose.translation().x(), t.pose.translation().y(), t.pose.translation().z(), q.w(), q.x(), q.y(), q.z()})
    put(s, v);
  std::string runs;
  std::uint64_t nruns = 0;
  for (std::size_t i = 0; i < t.labels.size();) {
    std::size_t j = i + 1;
    while (j < t.labels.size() && t.labels[j] == t.labels[i] && j - i < 0xFFFFFFFFu) ++j;
    put(runs, t.labels[i]);
    put(runs, static_cast<std::uint32_t>(j - i));
    ++nruns;
    i = j;
  }
  put(s, nruns);
  s += runs;
  writeFileAtomic(path, s);
}

ScanTruth readScanTruth(const std::string& path) {
  const std::string s = readFile(path);
  std::size_t at = 0;
  auto get = [&](auto& v) {
    if (s.size() - at < sizeof v) throw ParseError(path, 0, "truncated truth file");
    std::memcpy(&v, s.data() + at, sizeof v);
    at += sizeof v;
  };
  if (s.size() < sizeof kTruthMagic || std::memcmp(s.data(), kTruthMagic, sizeof kTruthMagic) != 0)
    throw ParseError(path, 0, "not an ESS truth file (no ESSTRUTH magic)");
  at = sizeof kTruthMagic;
  std::uint32_t version = 0, rows = 0, cols = 0;
  get(version);
  if (version != kTruthVersion) throw ParseError(path, 0, "truth file version " + std::to_string(version) + " (expected 1)");
  get(rows);
  get(cols);
  double v[7];
  for (double& x : v) get(x);
  for (double x : v)
    if (!std::isfinite(x)) throw ParseError(path, 0, "the true pose is not finite");
  Eigen::Quaterniond q(v[3], v[4], v[5], v[6]);
  if (std::abs(q.norm() - 1.0) > 1e-3) throw ParseError(path, 0, "the true pose's quaternion is not a rotation");
  q.normalize();
  ScanTruth t;
  t.rows = rows;
  t.cols = cols;
  t.pose.linear() = q.toRotationMatrix();
  t.pose.translation() = Eigen::Vector3d(v[0], v[1], v[2]);
  std::uint64_t nruns = 0;
  get(nruns);
  const std::uint64_t n = static_cast<std::uint64_t>(rows) * cols;
  if (n > kMaxScanCells)
    throw ParseError(path, 0, "a grid of " + std::to_string(rows) + " x " + std::to_string(cols) + " cells is beyond the largest scan (" +
                                  std::to_string(kMaxScanCells) + " cells)");
  if (nruns > n || (s.size() - at) / 8 < nruns) throw ParseError(path, 0, "truncated truth file (label runs)");
  // The runs must cover the grid exactly before the labels are allocated: a few bytes must not
  // make the reader allocate a grid the runs do not describe (found by fuzzing).
  const std::size_t runs_at = at;
  std::uint64_t covered = 0;
  for (std::uint64_t r = 0; r < nruns; ++r) {
    std::int32_t label;
    std::uint32_t len;
    get(label);
    get(len);
    if (len == 0 || len > n - covered) throw ParseError(path, 0, "label runs exceed the grid");
    covered += len;
  }
  if (covered != n) throw ParseError(path, 0, "label runs cover " + std::to_string(covered) + " of " + std::to_string(n) + " cells");
  at = runs_at;
  t.labels.reserve(n);
  for (std::uint64_t r = 0; r < nruns; ++r) {
    std::int32_t label;
    std::uint32_t len;
    get(label);
    get(len);
    t.labels.insert(t.labels.end(), len, label);
  }
  return t;
}

}  // namespace ess::io

// ---- registered poses (poses.csv) ----

namespace ess::io {

const std::vector<std::string>& scanPosesHeader() {
  static const std::vector<std::string> h = {"scan", "status", "x_m", "y_m", "z_m", "qw", "qx", "qy", "qz"};
  return h;
}

std::vector<ScanPoseRow> readScanPoses(const std::string& path) {
  std::vector<int> lines;
  const auto rows = readCsvFile(path, &lines);
  if (rows.empty() || rows[0] != scanPosesHeader())
    throw ParseError(path, rows.empty() ? 0 : lines[0], "expected the header scan,status,x_m,y_m,z_m,qw,qx,qy,qz");
  std::vector<ScanPoseRow> out;
  for (std::size_t k = 1; k < rows.size(); ++k) {
    const auto& r = rows[k];
    const int line = lines[k];
    if (r.size() != 9) throw ParseError(path, line, std::to_string(r.size()) + " fields, expected 9");
    ScanPoseRow p;
    p.scan = r[0];
    p.line = line;
    if (p.scan.empty() || p.scan.find('/') != std::string::npos)
      throw ParseError(path, line, "scan: '" + p.scan + "' is not a scan file's name");
    if (r[1] == "registered") p.registered = true;
    else if (r[1] != "failed") throw ParseError(path, line, "status: '" + r[1] + "' (registered or failed)");
    for (const auto& q : out)
      if (q.scan == p.scan) throw ParseError(path, line, p.scan + " is named twice (line " + std::to_string(q.line) + ")");
    if (p.registered) {
      double v[7];
      for (int i = 0; i < 7; ++i) {
        const std::string& f = r[2 + i];
        char* end = nullptr;
        v[i] = std::strtod(f.c_str(), &end);
        if (f.empty() || *end != '\0') throw ParseError(path, line, scanPosesHeader()[2 + i] + ": '" + f + "' is not a number");
        if (!std::isfinite(v[i])) throw ParseError(path, line, scanPosesHeader()[2 + i] + " is not finite (a NaN pose)");
      }
      Eigen::Quaterniond q(v[3], v[4], v[5], v[6]);
      if (std::abs(q.norm() - 1.0) > 1e-3)
        throw ParseError(path, line, "the quaternion is not a rotation (norm " + num(q.norm()) + ", not 1)");
      q.normalize();
      p.pose.linear() = q.toRotationMatrix();
      p.pose.translation() = Eigen::Vector3d(v[0], v[1], v[2]);
    }
    out.push_back(p);
  }
  return out;
}

void writeScanPoses(const std::string& path, const std::vector<ScanPoseRow>& rows) {
  std::string s = csvRow(scanPosesHeader());
  for (const auto& r : rows) {
    std::vector<std::string> f = {r.scan, r.registered ? "registered" : "failed"};
    if (r.registered) {
      if (const std::string why = poseProblem(r.pose); !why.empty()) throw std::invalid_argument("writeScanPoses: " + r.scan + ": " + why);
      Eigen::Quaterniond q(r.pose.linear());
      q.normalize();
      const Eigen::Vector3d t = r.pose.translation();
      for (double v : {t.x(), t.y(), t.z(), q.w(), q.x(), q.y(), q.z()}) f.push_back(num(v));
    } else {
      f.resize(9);
    }
    s += csvRow(f);
  }
  writeFileAtomic(path, s);
}

}  // namespace ess::io
