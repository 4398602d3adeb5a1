// Scans as voxel pyramids, the hall shell's samples, and the small numerical pieces.
#include "internal.hpp"

#include "ess/common/rng.hpp"

#include <Eigen/Eigenvalues>

#include <algorithm>
#include <cmath>
#include <functional>
#include <stdexcept>

namespace ess::registration {

using namespace detail;

Eigen::Isometry3d increment(const Vector6d& d) {
  Eigen::Isometry3d X = Eigen::Isometry3d::Identity();
  const Eigen::Vector3d w = d.head<3>();
  const double a = w.norm();
  if (a > 0) X.linear() = Eigen::AngleAxisd(a, w / a).toRotationMatrix();
  X.translation() = d.tail<3>();
  return X;
}

Vector6d incrementOf(const Eigen::Isometry3d& X) {
  const Eigen::AngleAxisd aa(X.rotation());
  Vector6d d;
  d.head<3>() = aa.axis() * aa.angle();
  d.tail<3>() = X.translation();
  return d;
}

const char* toString(LinkStatus s) {
  switch (s) {
    case LinkStatus::Ok: return "ok";
    case LinkStatus::Weak: return "weak";
    case LinkStatus::Failed: return "failed";
    case LinkStatus::Degenerate: return "degenerate";
  }
  return "?";
}

const char* toString(ScanStatus s) { return s == ScanStatus::Registered ? "registered" : "failed"; }

std::size_t RegistrationResult::registered() const {
  std::size_t n = 0;
  for (const auto& s : scans) n += s.status == ScanStatus::Registered;
  return n;
}

namespace detail {

Eigen::Vector3f pcaNormal(const KdTree3f& tree, const std::vector<Eigen::Vector3f>& pts, const Eigen::Vector3f& q, int k,
                          double max_planarity) {
  std::uint32_t idx[64];
  float d2[64];
  const std::size_t n = tree.knn(q, static_cast<std::size_t>(std::min(k, 64)), idx, d2);
  if (n < 4) return Eigen::Vector3f::Zero();
  Eigen::Vector3d mean = Eigen::Vector3d::Zero();
  for (std::size_t i = 0; i < n; ++i) mean += pts[idx[i]].cast<double>();
  mean /= static_cast<double>(n);
  Eigen::Matrix3d C = Eigen::Matrix3d::Zero();
  for (std::size_t i = 0; i < n; ++i) {
    const Eigen::Vector3d d = pts[idx[i]].cast<double>() - mean;
    C.noalias() += d * d.transpose();
  }
  Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> es;
  es.computeDirect(C);
  const auto& ev = es.eigenvalues();  // ascending
  if (!(ev(1) > 0) || ev(0) > max_planarity * ev(1)) return Eigen::Vector3f::Zero();
  return es.eigenvectors().col(0).normalized().cast<float>();
}

Vector6d NormalEquations::solve(double lambda) const {
  if (count < 6) return Vector6d::Zero();
  Matrix6d A = H;
  const double mean_diag = H.diagonal().mean();
  if (!(mean_diag > 0)) return Vector6d::Zero();
  A.diagonal().array() += lambda * mean_diag;
  const Vector6d x = A.ldlt().solve(-b);
  return x.allFinite() ? x : Vector6d::Zero();
}

double normalisedMinEigenvalue(const Matrix6d& H, double weight, double radius_m) {
  if (!(weight > 0)) return 0.0;
  Matrix6d S = Matrix6d::Identity();
  const double r = radius_m > 1e-6 ? radius_m : 1.0;
  S.topLeftCorner<3, 3>() *= 1.0 / r;
  const Matrix6d A = S * H * S / weight;
  Eigen::SelfAdjointEigenSolver<Matrix6d> es(A, Eigen::EigenvaluesOnly);
  return es.eigenvalues()(0);
}

double robustSigma(std::vector<double>& a) {
  if (a.empty()) return 0.0;
  auto mid = a.begin() + static_cast<std::ptrdiff_t>(a.size() / 2);
  std::nth_element(a.begin(), mid, a.end());
  return 1.4826 * *mid;
}

std::vector<int> components(std::size_t n, const std::vector<std::pair<std::size_t, std::size_t>>& edges) {
  std::vector<std::size_t> parent(n);
  for (std::size_t i = 0; i < n; ++i) parent[i] = i;
  std::function<std::size_t(std::size_t)> find = [&](std::size_t x) {
    while (parent[x] != x) x = parent[x] = parent[parent[x]];
    return x;
  };
  for (const auto& [a, b] : edges) {
    const auto ra = find(a), rb = find(b);
    if (ra != rb) parent[std::max(ra, rb)] = std::min(ra, rb);
  }
  std::vector<int> comp(n);
  for (std::size_t i = 0; i < n; ++i) comp[i] = static_cast<int>(find(i));
  return comp;
}

}  // namespace detail

namespace {

// Voxel centroids by open addressing (a scan holds millions of points: std::unordered_map would
// dominate the preparation).
class VoxelTable {
 public:
  explicit VoxelTable(std::size_t expected) { rehash(std::max<std::size_t>(1024, expected * 2)); }
  void add(std::uint64_t key, const Eigen::Vector3d& sum, std::uint32_t count) {
    if ((used_ + 1) * 2 > keys_.size()) rehash(keys_.size() * 2);
    std::size_t s = slot(key);
    while (keys_[s] != kEmpty && keys_[s] != key) s = (s + 1) & mask_;
    if (keys_[s] == kEmpty) {
      keys_[s] = key;
      ++used_;
    }
    sums_[s] += sum;
    counts_[s] += count;
  }
  template <class Fn>
  void forEach(Fn&& fn) const {
    for (std::size_t s = 0; s < keys_.size(); ++s)
      if (keys_[s] != kEmpty) fn(sums_[s], counts_[s]);
  }
  std::size_t size() const { return used_; }

 private:
  static constexpr std::uint64_t kEmpty = ~0ULL;
  std::size_t slot(std::uint64_t k) const { return static_cast<std::size_t>((k * 0x9E3779B97F4A7C15ULL) >> shift_); }
  void rehash(std::size_t cap) {
    std::size_t c = 1;
    int bits = 0;
    while (c < cap) c <<= 1, ++bits;
    std::vector<std::uint64_t> ok = std::move(keys_);
    std::vector<Eigen::Vector3d> os = std::move(sums_);
    std::vector<std::uint32_t> oc = std::move(counts_);
    keys_.assign(c, kEmpty);
    sums_.assign(c, Eigen::Vector3d::Zero());
    counts_.assign(c, 0);
    mask_ = c - 1;
    shift_ = 64 - bits;
    used_ = 0;
    for (std::size_t s = 0; s < ok.size(); ++s)
      if (ok[s] != kEmpty) add(ok[s], os[s], oc[s]);
  }
  std::vector<std::uint64_t> keys_;
  std::vector<Eigen::Vector3d> sums_;
  std::vector<std::uint32_t> counts_;
  std::size_t mask_ = 0, used_ = 0;
  int shift_ = 64;
};

}  // namespace

PreparedScan::PreparedScan(std::string name, const std::vector<Eigen::Vector3f>& pts, const Eigen::Isometry3d& pose,
                           const RegistrationConfig& c, std::uint64_t seed)
    : impl_(std::make_unique<Impl>()) {
  if (!pose.matrix().allFinite()) throw std::invalid_argument(name + ": the estimated pose is not finite");
  impl_->name = std::move(name);
  impl_->initial_pose = pose;
  impl_->normal_neighbours = c.normal_neighbours;
  impl_->max_planarity = c.max_planarity;
  const std::size_t L = c.voxel_levels_m.size();
  impl_->levels.resize(L);
  // Finest level from the raw points, coarser ones from its sums (exact centroids).
  const float r2min = static_cast<float>(c.min_range_m * c.min_range_m), r2max = static_cast<float>(c.max_range_m * c.max_range_m);
  std::vector<VoxelTable> tables;
  tables.reserve(L);
  for (std::size_t l = 0; l < L; ++l) tables.emplace_back(l + 1 == L ? pts.size() / 4 : 1024);
  {
    const double inv = 1.0 / c.voxel_levels_m[L - 1];
    for (const auto& p : pts) {
      if (!p.allFinite()) continue;
      const float r2 = p.squaredNorm();
      if (r2 < r2min || r2 > r2max) continue;
      ++impl_->raw_points;
      tables[L - 1].add(voxelKey(p, inv), p.cast<double>(), 1);
    }
  }
  for (std::size_t l = L - 1; l-- > 0;) {
    const double inv = 1.0 / c.voxel_levels_m[l];
    tables[l + 1].forEach([&](const Eigen::Vector3d& s, std::uint32_t n) {
      const Eigen::Vector3f centroid = (s / n).cast<float>();
      tables[l].add(voxelKey(centroid, inv), s, n);
    });
  }
  for (std::size_t l = 0; l < L; ++l) {
    auto& lv = impl_->levels[l];
    lv.voxel_m = c.voxel_levels_m[l];
    lv.points.reserve(tables[l].size());
    tables[l].forEach([&](const Eigen::Vector3d& s, std::uint32_t n) { lv.points.push_back((s / n).cast<float>()); });
    lv.tree = std::make_unique<KdTree3f>(lv.points);
    // The fixed moving-side subset: a partial Fisher-Yates shuffle.
    std::vector<std::uint32_t> idx(lv.points.size());
    for (std::uint32_t i = 0; i < idx.size(); ++i) idx[i] = i;
    const std::size_t m = std::min<std::size_t>(idx.size(), static_cast<std::size_t>(c.max_source_points));
    Rng rng(seed * 1000003ULL + l);
    for (std::size_t i = 0; i < m; ++i) std::swap(idx[i], idx[i + rng.index(idx.size() - i)]);
    idx.resize(m);
    std::sort(idx.begin(), idx.end());
    lv.sample = std::move(idx);
    lv.sample_normals.reserve(m);
    for (auto i : lv.sample)
      lv.sample_normals.push_back(pcaNormal(*lv.tree, lv.points, lv.points[i], c.normal_neighbours, c.max_planarity));
  }
  const double inv = 1.0 / c.overlap_voxel_m;
  for (const auto& p : impl_->levels[0].points) impl_->overlap_cells.push_back(voxelKey((pose * p.cast<double>()).cast<float>(), inv));
  std::sort(impl_->overlap_cells.begin(), impl_->overlap_cells.end());
  impl_->overlap_cells.erase(std::unique(impl_->overlap_cells.begin(), impl_->overlap_cells.end()), impl_->overlap_cells.end());
}

PreparedScan::~PreparedScan() = default;
PreparedScan::PreparedScan(PreparedScan&&) noexcept = default;
PreparedScan& PreparedScan::operator=(PreparedScan&&) noexcept = default;
const std::string& PreparedScan::name() const { return impl_->name; }
const Eigen::Isometry3d& PreparedScan::initialPose() const { return impl_->initial_pose; }
std::size_t PreparedScan::levels() const { return impl_->levels.size(); }
double PreparedScan::voxel(std::size_t l) const { return impl_->levels.at(l).voxel_m; }
const std::vector<Eigen::Vector3f>& PreparedScan::points(std::size_t l) const { return impl_->levels.at(l).points; }
const std::vector<std::uint32_t>& PreparedScan::sample(std::size_t l) const { return impl_->levels.at(l).sample; }
const std::vector<Eigen::Vector3f>& PreparedScan::sampleNormals(std::size_t l) const {
  return impl_->levels.at(l).sample_normals;
}
std::size_t PreparedScan::rawPoints() const { return impl_->raw_points; }

HallShell::HallShell(const world::Mesh& mesh, double density, std::uint64_t seed) : impl_(std::make_unique<Impl>()) {
  Rng rng(seed);
  for (std::size_t f = 0; f < mesh.faces.size(); ++f) {
    const auto& F = mesh.faces[f];
    const Eigen::Vector3d a = mesh.vertices[F[0]], b = mesh.vertices[F[1]], cc = mesh.vertices[F[2]];
    const Eigen::Vector3d cr = (b - a).cross(cc - a);
    const double area = 0.5 * cr.norm();
    if (!(area > 0)) continue;
    const Eigen::Vector3f n = cr.normalized().cast<float>();
    const double want = area * density;
    std::size_t k = static_cast<std::size_t>(want);
    if (rng.uniform() < want - static_cast<double>(k)) ++k;
    for (std::size_t s = 0; s < k; ++s) {
      double u = rng.uniform(), v = rng.uniform();
      if (u + v > 1) u = 1 - u, v = 1 - v;
      impl_->points.push_back((a + u * (b - a) + v * (cc - a)).cast<float>());
      impl_->normals.push_back(n);
    }
  }
  impl_->tree = std::make_unique<KdTree3f>(impl_->points);
}

HallShell HallShell::fromScene(const world::Scene& prior, const RegistrationConfig& c) {
  return HallShell(prior.shell, c.shell_density_per_m2, c.seed);
}

HallShell::~HallShell() = default;
HallShell::HallShell(HallShell&&) noexcept = default;
HallShell& HallShell::operator=(HallShell&&) noexcept = default;
std::size_t HallShell::size() const { return impl_->points.size(); }

}  // namespace ess::registration
