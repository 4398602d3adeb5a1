#include "ess/sensors/images.hpp"

#include <cmath>

namespace ess::sensors {

Eigen::Vector3f RangeImage::direction(int r, int c) const {
  const double az = azimuth0_rad + 2.0 * M_PI * c / cols;
  const double el = elevation_rad[static_cast<std::size_t>(r)];
  return Eigen::Vector3f(static_cast<float>(std::cos(el) * std::cos(az)), static_cast<float>(std::cos(el) * std::sin(az)),
                         static_cast<float>(std::sin(el)));
}

std::vector<Eigen::Vector3f> RangeImage::pointsWorld() const {
  std::vector<Eigen::Vector3f> out;
  const Eigen::Matrix3f R = sensor_pose_world.linear().cast<float>();
  const Eigen::Vector3f t = sensor_pose_world.translation().cast<float>();
  for (int r = 0; r < rows; ++r)
    for (int c = 0; c < cols; ++c) {
      const float d = range_m[static_cast<std::size_t>(r) * cols + c];
      if (std::isfinite(d) && d > 0) out.push_back(t + R * (direction(r, c) * d));
    }
  return out;
}

}  // namespace ess::sensors
