#include "ess/raycast/scanner_model.hpp"

#include <cmath>
#include <stdexcept>

namespace ess::raycast {

namespace {
constexpr double kDeg = 3.14159265358979323846 / 180.0;

void require(bool ok, const std::string& field, const std::string& why) {
  if (!ok) throw std::invalid_argument("ScannerModel: " + field + " " + why);
}
}  // namespace

void ScannerModel::checkValid() const {
  require(h_res_deg > 0.0 && std::isfinite(h_res_deg), "h_res_deg", "must be positive");
  require(v_res_deg > 0.0 && std::isfinite(v_res_deg), "v_res_deg", "must be positive");
  require(h_fov_deg > 0.0 && h_fov_deg <= 360.0, "h_fov_deg", "must be in (0, 360]");
  require(v_fov_deg > 0.0 && v_fov_deg <= 360.0, "v_fov_deg", "must be in (0, 360]");
  require(min_range_m >= 0.0 && std::isfinite(min_range_m), "min_range_m", "must be >= 0");
  require(max_range_m > min_range_m && std::isfinite(max_range_m), "max_range_m",
          "must be larger than min_range_m");
  require(std::isfinite(sensor_height_m), "sensor_height_m", "must be finite");
}

void declare(params::Schema& s, ScannerModel& m) {
  s.number("h_fov_deg", m.h_fov_deg, "deg", {0, 360, true, false}, "horizontal field of view");
  s.number("v_fov_deg", m.v_fov_deg, "deg", {0, 360, true, false},
           "vertical field of view (above 180: from the zenith down, the BLK360's 300)");
  s.number("h_res_deg", m.h_res_deg, "deg", {0, 45, true, false}, "horizontal angular step of a scan");
  s.number("v_res_deg", m.v_res_deg, "deg", {0, 45, true, false}, "vertical angular step of a scan");
  s.number("min_range_m", m.min_range_m, "m", params::nonNegative(), "nearer returns are not measured");
  s.number("max_range_m", m.max_range_m, "m", params::positive(), "farther returns are not measured");
  s.check([&m] {
    if (!(m.max_range_m > m.min_range_m)) throw std::invalid_argument("max_range_m must exceed min_range_m");
  });
}

std::pair<double, double> ScannerModel::polarRangeDeg() const {
  if (v_fov_deg <= 180.0) return {90.0 - 0.5 * v_fov_deg, 90.0 + 0.5 * v_fov_deg};
  return {0.0, 0.5 * v_fov_deg};
}

ScannerModel ScannerModel::terrestrial(double res_deg, double height_m) {
  ScannerModel m;
  m.name = "terrestrial";
  m.h_fov_deg = 360.0;
  m.v_fov_deg = 300.0;
  m.h_res_deg = res_deg;
  m.v_res_deg = res_deg;
  m.min_range_m = 0.6;
  m.max_range_m = 60.0;
  m.sensor_height_m = height_m;
  return m;
}

ScannerModel ScannerModel::lidar(double h_res_deg, double v_res_deg, double height_m) {
  ScannerModel m;
  m.name = "lidar";
  m.h_fov_deg = 360.0;
  m.v_fov_deg = 90.0;
  m.h_res_deg = h_res_deg;
  m.v_res_deg = v_res_deg;
  m.min_range_m = 0.3;
  m.max_range_m = 50.0;
  m.sensor_height_m = height_m;
  return m;
}

std::vector<Eigen::Vector3f> directionSet(const ScannerModel& model) {
  model.checkValid();
  // Counts with a small tolerance so that e.g. 360 / (360 / 2048) gives exactly 2048 columns and
  // 90 / (90 / 127) gives 128 rows despite rounding.
  const double cols = model.h_fov_deg / model.h_res_deg;
  const auto n_theta = static_cast<long>(std::ceil(cols - 1e-6));  // theta in [-h/2, h/2)
  const auto [phi_lo, phi_hi] = model.polarRangeDeg();
  const auto n_phi = static_cast<long>(std::floor((phi_hi - phi_lo) / model.v_res_deg + 1e-6)) + 1;  // ends included
  std::vector<double> ct(static_cast<std::size_t>(n_theta)), st(static_cast<std::size_t>(n_theta));
  for (long i = 0; i < n_theta; ++i) {
    const double theta = (-0.5 * model.h_fov_deg + static_cast<double>(i) * model.h_res_deg) * kDeg;
    ct[static_cast<std::size_t>(i)] = std::cos(theta);
    st[static_cast<std::size_t>(i)] = std::sin(theta);
  }
  std::vector<Eigen::Vector3f> out;
  out.reserve(static_cast<std::size_t>(n_theta * n_phi));
  for (long r = 0; r < n_phi; ++r) {
    const double phi = std::min(phi_lo + static_cast<double>(r) * model.v_res_deg, phi_hi) * kDeg;
    const double sp = std::sin(phi), cp = std::cos(phi);
    for (long i = 0; i < n_theta; ++i)
      out.emplace_back(static_cast<float>(sp * ct[static_cast<std::size_t>(i)]),
                       static_cast<float>(sp * st[static_cast<std::size_t>(i)]), static_cast<float>(cp));
  }
  return out;
}

std::vector<Eigen::Vector3f> unitSphere(double res_deg) {
  ScannerModel m;
  m.name = "unit-sphere";
  m.h_fov_deg = 360.0;
  m.v_fov_deg = 360.0;  // polar range [0, 180]
  m.h_res_deg = res_deg;
  m.v_res_deg = res_deg;
  return directionSet(m);
}

}  // namespace ess::raycast
