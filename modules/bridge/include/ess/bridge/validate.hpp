#pragma once
// validate(msg): empty when the message is well-formed, else the reason (naming the type and the
// field): a version other than kVersion, a negative time, an array whose length disagrees with its
// length field, a non-finite number, a non-unit quaternion, a value out of its range.

#include <ess_msgs/controller_state_t.hpp>
#include <ess_msgs/heartbeat_t.hpp>
#include <ess_msgs/image_t.hpp>
#include <ess_msgs/lidar_scan_t.hpp>
#include <ess_msgs/mission_state_t.hpp>
#include <ess_msgs/nav_command_t.hpp>
#include <ess_msgs/nav_goal_t.hpp>
#include <ess_msgs/nav_status_t.hpp>
#include <ess_msgs/next_sp_reply_t.hpp>
#include <ess_msgs/next_sp_request_t.hpp>
#include <ess_msgs/pose_cov_t.hpp>
#include <ess_msgs/scan_done_t.hpp>
#include <ess_msgs/scan_failed_t.hpp>
#include <ess_msgs/scan_progress_t.hpp>
#include <ess_msgs/scan_request_t.hpp>
#include <ess_msgs/sim_ack_t.hpp>
#include <ess_msgs/sim_clock_t.hpp>
#include <ess_msgs/teleop_t.hpp>
#include <ess_msgs/velocity_cmd_t.hpp>
#include <ess_msgs/wheel_odom_t.hpp>

#include <cstdint>
#include <string>

namespace ess::bridge {

/// The documented maxima of the duration fields (docs/channels.md): a message beyond one is
/// rejected like a NaN, so that no single message can switch a dead-man or a schedule off.
inline constexpr std::int64_t kMaxCmdTimeoutUs = 1'000'000;         ///< velocity_cmd_t.timeout_us: 1 s
inline constexpr std::int64_t kMaxClockStepUs = 60'000'000;         ///< sim_clock_t.step_us: 60 s ([clock] step_ms)
inline constexpr std::int64_t kMaxScanDurationUs = 3'600'000'000;   ///< scan_progress_t.remaining_us, scan_done_t.duration_us: 1 h

std::string validate(const ess_msgs::pose_cov_t& m);
std::string validate(const ess_msgs::wheel_odom_t& m);
std::string validate(const ess_msgs::velocity_cmd_t& m);
std::string validate(const ess_msgs::lidar_scan_t& m);
std::string validate(const ess_msgs::image_t& m);
std::string validate(const ess_msgs::scan_request_t& m);
std::string validate(const ess_msgs::scan_progress_t& m);
std::string validate(const ess_msgs::scan_done_t& m);
std::string validate(const ess_msgs::scan_failed_t& m);
std::string validate(const ess_msgs::nav_goal_t& m);
std::string validate(const ess_msgs::nav_status_t& m);
std::string validate(const ess_msgs::controller_state_t& m);
std::string validate(const ess_msgs::nav_command_t& m);
std::string validate(const ess_msgs::next_sp_request_t& m);
std::string validate(const ess_msgs::next_sp_reply_t& m);
std::string validate(const ess_msgs::mission_state_t& m);
std::string validate(const ess_msgs::teleop_t& m);
std::string validate(const ess_msgs::heartbeat_t& m);
std::string validate(const ess_msgs::sim_clock_t& m);
std::string validate(const ess_msgs::sim_ack_t& m);

/// Before decoding: the length fields of the types with variable arrays (lidar_scan_t, image_t,
/// teleop_t) must fit in the buffer, so that a forged length cannot make the decoder allocate
/// gigabytes. Empty when plausible (or the type has no variable array), else the reason.
std::string precheck(const ess_msgs::lidar_scan_t*, const void* data, std::size_t size);
std::string precheck(const ess_msgs::image_t*, const void* data, std::size_t size);
std::string precheck(const ess_msgs::teleop_t*, const void* data, std::size_t size);
template <typename T>
std::string precheck(const T*, const void*, std::size_t) { return {}; }

/// A scan file stem: 1-64 characters of [A-Za-z0-9_-], not starting with '-'.
bool isSafeName(const std::string& name);

}  // namespace ess::bridge
