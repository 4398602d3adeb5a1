#include "ess/bridge/validate.hpp"

#include "ess/common/log.hpp"

#include <cmath>
#include <sstream>

namespace ess::bridge {
namespace {

template <typename M>
std::string header(const M& m) {
  if (m.version != M::kVersion)
    return std::string(M::getTypeName()) + ": version " + std::to_string(m.version) + ", expected " +
           std::to_string(M::kVersion);
  if (m.utime < 0) return std::string(M::getTypeName()) + ": negative utime " + std::to_string(m.utime);
  return {};
}

template <typename M>
std::string bad(const M&, const std::string& what) { return std::string(M::getTypeName()) + ": " + what; }

bool finite(const double* v, int n) {
  for (int i = 0; i < n; ++i)
    if (!std::isfinite(v[i])) return false;
  return true;
}

template <typename M>
std::string pose(const M& m, const double* p, const double* q, const std::string& name) {
  if (!finite(p, 3)) return bad(m, name + " position is not finite");
  if (!finite(q, 4)) return bad(m, name + " orientation is not finite");
  const double n = std::sqrt(q[0] * q[0] + q[1] * q[1] + q[2] * q[2] + q[3] * q[3]);
  if (std::abs(n - 1.0) > 1e-3) {
    std::ostringstream s;
    s << name << " orientation is not a unit quaternion (norm " << n << ")";
    return bad(m, s.str());
  }
  return {};
}

template <typename M, typename V>
std::string length(const M& m, const V& v, long long expected, const std::string& name) {
  if (expected < 0) return bad(m, name + ": negative length " + std::to_string(expected));
  if (static_cast<long long>(v.size()) != expected)
    return bad(m, name + " has " + std::to_string(v.size()) + " entries, its length field says " + std::to_string(expected));
  return {};
}

/// A duration field: in [0, max_us].
template <typename M>
std::string duration(const M& m, std::int64_t v, std::int64_t max_us, const std::string& name) {
  if (v < 0) return bad(m, "negative " + name);
  if (v > max_us) return bad(m, name + " " + std::to_string(v) + " beyond its maximum " + std::to_string(max_us));
  return {};
}

#define ESS_CHECK(expr)            \
  do {                             \
    std::string e_ = (expr);       \
    if (!e_.empty()) return e_;    \
  } while (0)

}  // namespace

namespace {
// Big-endian reads over an encoded message (LCM's wire format), for the length prechecks.
struct Reader {
  const unsigned char* p;
  std::size_t n, pos = 0;
  bool ok = true;
  void skip(std::size_t k) {
    if (!ok || n - pos < k) ok = false; else pos += k;
  }
  long long i32() {
    if (!ok || n - pos < 4) { ok = false; return 0; }
    const std::uint32_t v = (std::uint32_t(p[pos]) << 24) | (std::uint32_t(p[pos + 1]) << 16) | (std::uint32_t(p[pos + 2]) << 8) | p[pos + 3];
    pos += 4;
    return static_cast<std::int32_t>(v);
  }
  void str() {
    const long long len = i32();
    if (len < 0) ok = false; else skip(static_cast<std::size_t>(len));
  }
  /// An array of `count` elements of `elem` bytes fits in what is left.
  bool fits(long long count, std::size_t elem) {
    if (!ok || count < 0) return false;
    return static_cast<unsigned long long>(count) * elem <= n - pos;
  }
};
const char* kTooLong = "an array length beyond the message";
}  // namespace

std::string precheck(const ess_msgs::lidar_scan_t*, const void* data, std::size_t size) {
  Reader r{static_cast<const unsigned char*>(data), size};
  r.skip(8 + 2 + 8 + 8);
  r.str();
  r.skip(24 + 32 + 16);
  const long long rows = r.i32();
  r.skip(4);
  if (!r.fits(rows, 4)) return std::string("lidar_scan_t: elevation_rad: ") + kTooLong;
  r.skip(static_cast<std::size_t>(rows) * 4);
  const long long num = r.i32();
  if (!r.fits(num, 2)) return std::string("lidar_scan_t: ranges: ") + kTooLong;
  return {};
}

std::string precheck(const ess_msgs::image_t*, const void* data, std::size_t size) {
  Reader r{static_cast<const unsigned char*>(data), size};
  r.skip(8 + 2 + 8 + 8);
  r.str();
  r.skip(4 + 4 + 1 + 1 + 32 + 24 + 32);
  const long long n = r.i32();
  if (!r.fits(n, 1)) return std::string("image_t: data: ") + kTooLong;
  return {};
}

std::string precheck(const ess_msgs::teleop_t*, const void* data, std::size_t size) {
  Reader r{static_cast<const unsigned char*>(data), size};
  r.skip(8 + 2 + 8);
  const long long a = r.i32();
  if (!r.fits(a, 4)) return std::string("teleop_t: axes: ") + kTooLong;
  r.skip(static_cast<std::size_t>(a) * 4);
  const long long b = r.i32();
  if (!r.fits(b, 1)) return std::string("teleop_t: buttons: ") + kTooLong;
  return {};
}

bool isSafeName(const std::string& name) {
  if (name.empty() || name.size() > 64 || name[0] == '-') return false;
  for (char c : name)
    if (!(std::isalnum(static_cast<unsigned char>(c)) || c == '_' || c == '-')) return false;
  return true;
}

std::string validate(const ess_msgs::pose_cov_t& m) {
  ESS_CHECK(header(m));
  ESS_CHECK(pose(m, m.position, m.orientation, "pose"));
  if (!finite(m.covariance, 36)) return bad(m, "covariance is not finite");
  for (int i = 0; i < 6; ++i)
    if (m.covariance[i * 6 + i] < 0) return bad(m, "covariance has a negative variance");
  return {};
}

std::string validate(const ess_msgs::wheel_odom_t& m) {
  ESS_CHECK(header(m));
  const double v[] = {m.x_m, m.y_m, m.yaw_rad, m.v_mps, m.w_radps, m.left_m, m.right_m};
  if (!finite(v, 7)) return bad(m, "a pose, velocity or wheel travel is not finite");
  if (!finite(m.covariance, 9)) return bad(m, "covariance is not finite");
  return {};
}

std::string validate(const ess_msgs::velocity_cmd_t& m) {
  ESS_CHECK(header(m));
  if (!std::isfinite(m.v_mps) || !std::isfinite(m.w_radps)) return bad(m, "velocity is not finite");
  ESS_CHECK(duration(m, m.timeout_us, kMaxCmdTimeoutUs, "timeout_us"));
  return {};
}

std::string validate(const ess_msgs::lidar_scan_t& m) {
  ESS_CHECK(header(m));
  ESS_CHECK(pose(m, m.sensor_position, m.sensor_orientation, "sensor"));
  if (m.rows <= 0 || m.cols <= 0) return bad(m, "rows and cols must be positive");
  if (static_cast<long long>(m.rows) * m.cols > (1LL << 26)) return bad(m, "rows * cols is absurd");
  ESS_CHECK(length(m, m.elevation_rad, m.rows, "elevation_rad"));
  if (m.num_ranges != m.rows * m.cols)
    return bad(m, "num_ranges " + std::to_string(m.num_ranges) + " != rows * cols " + std::to_string(m.rows * m.cols));
  ESS_CHECK(length(m, m.ranges, m.num_ranges, "ranges"));
  if (!(std::isfinite(m.range_unit_m) && m.range_unit_m > 0)) return bad(m, "range_unit_m must be positive");
  if (!(std::isfinite(m.min_range_m) && std::isfinite(m.max_range_m) && m.min_range_m >= 0 && m.min_range_m < m.max_range_m))
    return bad(m, "bad range limits");
  if (!std::isfinite(m.azimuth0_rad)) return bad(m, "azimuth0_rad is not finite");
  for (float e : m.elevation_rad)
    if (!std::isfinite(e) || std::abs(e) > 1.5708f) return bad(m, "an elevation is not in [-pi/2, pi/2]");
  return {};
}

std::string validate(const ess_msgs::image_t& m) {
  ESS_CHECK(header(m));
  ESS_CHECK(pose(m, m.camera_position, m.camera_orientation, "camera"));
  if (m.width <= 0 || m.height <= 0 || static_cast<long long>(m.width) * m.height > (1LL << 26))
    return bad(m, "bad image size " + std::to_string(m.width) + " x " + std::to_string(m.height));
  if (m.encoding != ess_msgs::image_t::ENC_MONO8 && m.encoding != ess_msgs::image_t::ENC_RGB8)
    return bad(m, "unknown encoding " + std::to_string(m.encoding));
  if (m.compression != ess_msgs::image_t::COMP_NONE && m.compression != ess_msgs::image_t::COMP_PNG)
    return bad(m, "unknown compression " + std::to_string(m.compression));
  ESS_CHECK(length(m, m.data, m.size, "data"));
  if (m.compression == ess_msgs::image_t::COMP_NONE) {
    const long long want = static_cast<long long>(m.width) * m.height * (m.encoding == ess_msgs::image_t::ENC_RGB8 ? 3 : 1);
    if (m.size != want) return bad(m, "raw data has " + std::to_string(m.size) + " bytes, expected " + std::to_string(want));
  }
  const double k[] = {m.fx, m.fy, m.cx, m.cy};
  if (!finite(k, 4) || m.fx <= 0 || m.fy <= 0) return bad(m, "bad intrinsics");
  return {};
}

std::string validate(const ess_msgs::scan_request_t& m) {
  ESS_CHECK(header(m));
  if (!m.name.empty() && !isSafeName(m.name))
    return bad(m, "name '" + ess::log::sanitize(m.name, 80) + "' is not a safe file stem (1-64 of [A-Za-z0-9_-], not starting with '-')");
  return {};
}

std::string validate(const ess_msgs::scan_progress_t& m) {
  ESS_CHECK(header(m));
  if (m.num_sectors <= 0 || m.sector < 0 || m.sector > m.num_sectors) return bad(m, "bad sector counts");
  if (!(m.fraction >= 0.0f && m.fraction <= 1.0f)) return bad(m, "fraction not in [0, 1]");
  ESS_CHECK(duration(m, m.remaining_us, kMaxScanDurationUs, "remaining_us"));
  return {};
}

std::string validate(const ess_msgs::scan_done_t& m) {
  ESS_CHECK(header(m));
  ESS_CHECK(pose(m, m.sensor_position, m.sensor_orientation, "sensor"));
  if (m.path.empty()) return bad(m, "empty path");
  if (m.num_points < 0) return bad(m, "negative num_points");
  ESS_CHECK(duration(m, m.duration_us, kMaxScanDurationUs, "duration_us"));
  return {};
}

std::string validate(const ess_msgs::scan_failed_t& m) {
  ESS_CHECK(header(m));
  if (m.reason.empty()) return bad(m, "empty reason");
  return {};
}

std::string validate(const ess_msgs::nav_goal_t& m) {
  ESS_CHECK(header(m));
  const double v[] = {m.x_m, m.y_m, m.yaw_rad, m.tolerance_m};
  if (!finite(v, 4)) return bad(m, "goal is not finite");
  if (m.tolerance_m < 0) return bad(m, "negative tolerance");
  return {};
}

std::string validate(const ess_msgs::nav_status_t& m) {
  ESS_CHECK(header(m));
  if (m.state < ess_msgs::nav_status_t::IDLE || m.state > ess_msgs::nav_status_t::CANCELLED) return bad(m, "unknown state");
  if (m.reason < ess_msgs::nav_status_t::REASON_NONE || m.reason > ess_msgs::nav_status_t::REASON_STALE_POSE) return bad(m, "unknown reason");
  if (!std::isfinite(m.distance_remaining_m)) return bad(m, "distance is not finite");
  if (!std::isfinite(m.checkpoint_x_m) || !std::isfinite(m.checkpoint_y_m)) return bad(m, "checkpoint is not finite");
  return {};
}

std::string validate(const ess_msgs::nav_command_t& m) {
  ESS_CHECK(header(m));
  if (m.command != ess_msgs::nav_command_t::CANCEL && m.command != ess_msgs::nav_command_t::CLEAR_MAP) return bad(m, "unknown command");
  return {};
}

std::string validate(const ess_msgs::next_sp_request_t& m) {
  ESS_CHECK(header(m));
  if (!std::isfinite(m.x_m) || !std::isfinite(m.y_m)) return bad(m, "position is not finite");
  if (m.sps_done < 0) return bad(m, "negative sps_done");
  return {};
}

std::string validate(const ess_msgs::next_sp_reply_t& m) {
  ESS_CHECK(header(m));
  if (m.status != ess_msgs::next_sp_reply_t::GO && m.status != ess_msgs::next_sp_reply_t::DONE) return bad(m, "unknown status");
  const double v[] = {m.x_m, m.y_m, m.gain};
  if (!finite(v, 3)) return bad(m, "SP or gain is not finite");
  return {};
}

std::string validate(const ess_msgs::mission_state_t& m) {
  ESS_CHECK(header(m));
  if (m.state < 0 || m.state > ess_msgs::mission_state_t::END_OF_EXPERIMENT) return bad(m, "unknown state");
  if (m.previous < 0 || m.previous > ess_msgs::mission_state_t::END_OF_EXPERIMENT) return bad(m, "unknown previous state");
  if (m.sps_done < 0) return bad(m, "negative sps_done");
  if (!std::isfinite(m.target_x_m) || !std::isfinite(m.target_y_m)) return bad(m, "target is not finite");
  return {};
}

std::string validate(const ess_msgs::controller_state_t& m) {
  ESS_CHECK(header(m));
  if (m.mode < 0 || m.mode > 2) return bad(m, "unknown mode");
  if (!std::isfinite(m.v_mps) || !std::isfinite(m.w_radps)) return bad(m, "velocity is not finite");
  return {};
}

std::string validate(const ess_msgs::teleop_t& m) {
  ESS_CHECK(header(m));
  ESS_CHECK(length(m, m.axes, m.num_axes, "axes"));
  ESS_CHECK(length(m, m.buttons, m.num_buttons, "buttons"));
  for (float a : m.axes)
    if (!(a >= -1.0f && a <= 1.0f)) return bad(m, "an axis is not in [-1, 1]");
  return {};
}

std::string validate(const ess_msgs::heartbeat_t& m) {
  ESS_CHECK(header(m));
  if (m.process.empty()) return bad(m, "empty process name");
  return {};
}

std::string validate(const ess_msgs::sim_clock_t& m) {
  ESS_CHECK(header(m));
  if (m.tick < 0) return bad(m, "negative tick");
  ESS_CHECK(duration(m, m.step_us, kMaxClockStepUs, "step_us"));
  if (!std::isfinite(m.rate) || m.rate < 0) return bad(m, "bad rate");
  return {};
}

std::string validate(const ess_msgs::sim_ack_t& m) {
  ESS_CHECK(header(m));
  if (m.process.empty()) return bad(m, "empty process name");
  return {};
}

}  // namespace ess::bridge
