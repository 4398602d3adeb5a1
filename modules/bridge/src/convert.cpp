#include "ess/bridge/convert.hpp"

#include "ess/bridge/validate.hpp"

#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include <cmath>
#include <cstdio>
#include <cstring>
#include <stdexcept>

namespace ess::bridge {

void poseToArrays(const Eigen::Isometry3d& pose, double position[3], double orientation[4]) {
  const Eigen::Vector3d t = pose.translation();
  Eigen::Quaterniond q(pose.linear());
  q.normalize();
  if (q.w() < 0) q.coeffs() = -q.coeffs();
  for (int i = 0; i < 3; ++i) position[i] = t[i];
  orientation[0] = q.w();
  orientation[1] = q.x();
  orientation[2] = q.y();
  orientation[3] = q.z();
}

Result<Eigen::Isometry3d> poseFromArrays(const double position[3], const double orientation[4]) {
  for (int i = 0; i < 3; ++i)
    if (!std::isfinite(position[i])) return Result<Eigen::Isometry3d>::fail("position is not finite");
  for (int i = 0; i < 4; ++i)
    if (!std::isfinite(orientation[i])) return Result<Eigen::Isometry3d>::fail("orientation is not finite");
  Eigen::Quaterniond q(orientation[0], orientation[1], orientation[2], orientation[3]);
  if (std::abs(q.norm() - 1.0) > 1e-3) return Result<Eigen::Isometry3d>::fail("orientation is not a unit quaternion");
  q.normalize();
  Eigen::Isometry3d p = Eigen::Isometry3d::Identity();
  p.linear() = q.toRotationMatrix();
  p.translation() = Eigen::Vector3d(position[0], position[1], position[2]);
  return Result<Eigen::Isometry3d>::ok(p);
}

namespace {
void checkPose(const Eigen::Isometry3d& p, const char* what) {
  if (!p.matrix().allFinite()) throw std::invalid_argument(std::string(what) + ": pose is not finite");
}
template <typename T>
Result<T> rejected(const std::string& why) { return Result<T>::fail(why); }
}  // namespace

ess_msgs::pose_cov_t toLcm(const PoseWithCov& p) {
  checkPose(p.pose, "toLcm(PoseWithCov)");
  ess_msgs::pose_cov_t m;
  m.version = m.kVersion;
  m.utime = p.utime;
  m.frame = p.frame;
  m.child_frame = p.child_frame;
  poseToArrays(p.pose, m.position, m.orientation);
  for (int i = 0; i < 36; ++i) m.covariance[i] = p.covariance(i / 6, i % 6);
  return m;
}

Result<PoseWithCov> fromLcm(const ess_msgs::pose_cov_t& m) {
  if (auto e = validate(m); !e.empty()) return rejected<PoseWithCov>(e);
  PoseWithCov p;
  p.utime = m.utime;
  p.frame = m.frame;
  p.child_frame = m.child_frame;
  p.pose = *poseFromArrays(m.position, m.orientation);
  for (int i = 0; i < 36; ++i) p.covariance(i / 6, i % 6) = m.covariance[i];
  return Result<PoseWithCov>::ok(p);
}

ess_msgs::wheel_odom_t toLcm(const WheelOdometry& o) {
  ess_msgs::wheel_odom_t m;
  m.version = m.kVersion;
  m.utime = o.utime;
  m.seq = o.seq;
  m.x_m = o.x_m;
  m.y_m = o.y_m;
  m.yaw_rad = o.yaw_rad;
  m.v_mps = o.v_mps;
  m.w_radps = o.w_radps;
  m.left_m = o.left_m;
  m.right_m = o.right_m;
  for (int i = 0; i < 9; ++i) m.covariance[i] = o.covariance(i / 3, i % 3);
  return m;
}

Result<WheelOdometry> fromLcm(const ess_msgs::wheel_odom_t& m) {
  if (auto e = validate(m); !e.empty()) return rejected<WheelOdometry>(e);
  WheelOdometry o;
  o.utime = m.utime;
  o.seq = m.seq;
  o.x_m = m.x_m;
  o.y_m = m.y_m;
  o.yaw_rad = m.yaw_rad;
  o.v_mps = m.v_mps;
  o.w_radps = m.w_radps;
  o.left_m = m.left_m;
  o.right_m = m.right_m;
  for (int i = 0; i < 9; ++i) o.covariance(i / 3, i % 3) = m.covariance[i];
  return Result<WheelOdometry>::ok(o);
}

ess_msgs::velocity_cmd_t toLcm(const VelocityCommand& c) {
  ess_msgs::velocity_cmd_t m;
  m.version = m.kVersion;
  m.utime = c.utime;
  m.source = c.source;
  m.v_mps = c.v_mps;
  m.w_radps = c.w_radps;
  m.timeout_us = c.timeout_us;
  return m;
}

Result<VelocityCommand> fromLcm(const ess_msgs::velocity_cmd_t& m) {
  if (auto e = validate(m); !e.empty()) return rejected<VelocityCommand>(e);
  VelocityCommand c;
  c.utime = m.utime;
  c.source = m.source;
  c.v_mps = m.v_mps;
  c.w_radps = m.w_radps;
  c.timeout_us = m.timeout_us;
  return Result<VelocityCommand>::ok(c);
}

ess_msgs::lidar_scan_t toLcm(const RangeImage& r, float range_unit_m) {
  if (r.rows <= 0 || r.cols <= 0) throw std::invalid_argument("toLcm(RangeImage): rows and cols must be positive");
  if (r.elevation_rad.size() != static_cast<std::size_t>(r.rows) ||
      r.range_m.size() != static_cast<std::size_t>(r.rows) * static_cast<std::size_t>(r.cols))
    throw std::invalid_argument("toLcm(RangeImage): elevation_rad or range_m has the wrong size");
  if (!(range_unit_m > 0)) throw std::invalid_argument("toLcm(RangeImage): range_unit_m must be positive");
  checkPose(r.sensor_pose_world, "toLcm(RangeImage)");
  ess_msgs::lidar_scan_t m;
  m.version = m.kVersion;
  m.utime = r.utime;
  m.seq = r.seq;
  m.sensor = r.sensor;
  poseToArrays(r.sensor_pose_world, m.sensor_position, m.sensor_orientation);
  m.min_range_m = r.min_range_m;
  m.max_range_m = r.max_range_m;
  m.range_unit_m = range_unit_m;
  m.azimuth0_rad = r.azimuth0_rad;
  m.rows = r.rows;
  m.cols = r.cols;
  m.elevation_rad = r.elevation_rad;
  m.num_ranges = r.rows * r.cols;
  m.ranges.resize(r.range_m.size());
  const float inv = 1.0f / range_unit_m;
  for (std::size_t i = 0; i < r.range_m.size(); ++i) {
    const float d = r.range_m[i];
    std::uint16_t u = 0;
    if (std::isfinite(d) && d >= r.min_range_m && d <= r.max_range_m) {
      const float q = std::round(d * inv);
      u = (q >= 1.0f && q <= 65535.0f) ? static_cast<std::uint16_t>(q) : 0;
    }
    std::int16_t s;
    std::memcpy(&s, &u, 2);
    m.ranges[i] = s;
  }
  return m;
}

Result<RangeImage> fromLcm(const ess_msgs::lidar_scan_t& m) {
  if (auto e = validate(m); !e.empty()) return rejected<RangeImage>(e);
  RangeImage r;
  r.utime = m.utime;
  r.seq = m.seq;
  r.sensor = m.sensor;
  r.sensor_pose_world = *poseFromArrays(m.sensor_position, m.sensor_orientation);
  r.min_range_m = m.min_range_m;
  r.max_range_m = m.max_range_m;
  r.azimuth0_rad = m.azimuth0_rad;
  r.rows = m.rows;
  r.cols = m.cols;
  r.elevation_rad = m.elevation_rad;
  r.range_m.resize(m.ranges.size());
  for (std::size_t i = 0; i < m.ranges.size(); ++i) {
    std::uint16_t u;
    std::memcpy(&u, &m.ranges[i], 2);
    r.range_m[i] = u == 0 ? 0.0f : static_cast<float>(u) * m.range_unit_m;
  }
  return Result<RangeImage>::ok(std::move(r));
}

ess_msgs::image_t toLcm(const CameraImage& im, bool compress_png) {
  if (im.width <= 0 || im.height <= 0 || (im.channels != 1 && im.channels != 3))
    throw std::invalid_argument("toLcm(CameraImage): bad size or channels");
  const std::size_t n = static_cast<std::size_t>(im.width) * im.height * im.channels;
  if (im.pixels.size() != n) throw std::invalid_argument("toLcm(CameraImage): pixels has the wrong size");
  checkPose(im.camera_pose_world, "toLcm(CameraImage)");
  ess_msgs::image_t m;
  m.version = m.kVersion;
  m.utime = im.utime;
  m.seq = im.seq;
  m.camera = im.camera;
  m.width = im.width;
  m.height = im.height;
  m.encoding = im.channels == 3 ? m.ENC_RGB8 : m.ENC_MONO8;
  m.fx = im.fx;
  m.fy = im.fy;
  m.cx = im.cx;
  m.cy = im.cy;
  poseToArrays(im.camera_pose_world, m.camera_position, m.camera_orientation);
  if (compress_png) {
    cv::Mat mat(im.height, im.width, im.channels == 3 ? CV_8UC3 : CV_8UC1, const_cast<std::uint8_t*>(im.pixels.data()));
    cv::Mat bgr;
    if (im.channels == 3) cv::cvtColor(mat, bgr, cv::COLOR_RGB2BGR); else bgr = mat;
    std::vector<std::uint8_t> buf;
    cv::imencode(".png", bgr, buf);
    m.compression = m.COMP_PNG;
    m.data = std::move(buf);
  } else {
    m.compression = m.COMP_NONE;
    m.data = im.pixels;
  }
  m.size = static_cast<std::int32_t>(m.data.size());
  return m;
}

Result<CameraImage> fromLcm(const ess_msgs::image_t& m) {
  if (auto e = validate(m); !e.empty()) return rejected<CameraImage>(e);
  CameraImage im;
  im.utime = m.utime;
  im.seq = m.seq;
  im.camera = m.camera;
  im.width = m.width;
  im.height = m.height;
  im.channels = m.encoding == m.ENC_RGB8 ? 3 : 1;
  im.fx = m.fx;
  im.fy = m.fy;
  im.cx = m.cx;
  im.cy = m.cy;
  im.camera_pose_world = *poseFromArrays(m.camera_position, m.camera_orientation);
  if (m.compression == m.COMP_PNG) {
    cv::Mat dec;
    try {
      dec = cv::imdecode(m.data, im.channels == 3 ? cv::IMREAD_COLOR : cv::IMREAD_GRAYSCALE);
    } catch (const cv::Exception& e) {
      return rejected<CameraImage>("image_t: PNG does not decode");
    }
    if (dec.empty() || dec.cols != m.width || dec.rows != m.height)
      return rejected<CameraImage>("image_t: PNG does not decode to the stated size");
    if (im.channels == 3) cv::cvtColor(dec, dec, cv::COLOR_BGR2RGB);
    if (!dec.isContinuous()) dec = dec.clone();
    im.pixels.assign(dec.data, dec.data + dec.total() * dec.elemSize());
  } else {
    im.pixels = m.data;
  }
  return Result<CameraImage>::ok(std::move(im));
}

std::string scanChecksum(const io::Scan& scan) {
  std::uint64_t h = 1469598103934665603ULL;
  auto feed = [&h](const void* p, std::size_t n) {
    const auto* b = static_cast<const unsigned char*>(p);
    for (std::size_t i = 0; i < n; ++i) {
      h ^= b[i];
      h *= 1099511628211ULL;
    }
  };
  const std::uint64_t dims[2] = {scan.rows, scan.cols};
  feed(dims, sizeof dims);
  for (std::size_t i = 0; i < scan.points.size(); ++i) {  // the returns (cell index, point, intensity)
    if (!scan.hasReturn(i)) continue;
    const std::uint64_t k = i;
    feed(&k, sizeof k);
    feed(scan.points[i].data(), 3 * sizeof(float));
    if (i < scan.intensity.size()) feed(&scan.intensity[i], 1);
  }
  char hex[17];
  std::snprintf(hex, sizeof hex, "%016llx", static_cast<unsigned long long>(h));
  return std::string("fnv1a64:") + hex;
}

Eigen::Vector3d toPlanar(const Eigen::Isometry3d& pose) {
  const Eigen::Matrix3d R = pose.linear();
  return Eigen::Vector3d(pose.translation().x(), pose.translation().y(), std::atan2(R(1, 0), R(0, 0)));
}

Eigen::Isometry3d fromPlanar(double x_m, double y_m, double yaw_rad, double z_m) {
  Eigen::Isometry3d p = Eigen::Isometry3d::Identity();
  p.linear() = Eigen::AngleAxisd(yaw_rad, Eigen::Vector3d::UnitZ()).toRotationMatrix();
  p.translation() = Eigen::Vector3d(x_m, y_m, z_m);
  return p;
}

}  // namespace ess::bridge
