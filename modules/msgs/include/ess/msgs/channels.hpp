#pragma once
// The LCM channel names (docs/channels.md lists each one's type, publisher and subscribers) and
// the default LCM URL.

#include <cstdlib>
#include <string>

namespace ess::msgs {

inline constexpr const char* kGroundTruthPose = "GROUND_TRUTH_POSE";  ///< pose_cov_t, simulation only
inline constexpr const char* kLocalizationPose = "LOCALIZATION_POSE"; ///< pose_cov_t
inline constexpr const char* kOdometry = "ODOMETRY";                  ///< wheel_odom_t
inline constexpr const char* kCmdVel = "CMD_VEL";                     ///< velocity_cmd_t
inline constexpr const char* kBaseState = "BASE_STATE";               ///< controller_state_t
inline constexpr const char* kLidarScan = "LIDAR_SCAN";               ///< lidar_scan_t
inline constexpr const char* kCameraImage = "CAMERA_IMAGE";           ///< image_t
inline constexpr const char* kScanRequest = "SCAN_REQUEST";           ///< scan_request_t
inline constexpr const char* kScanProgress = "SCAN_PROGRESS";         ///< scan_progress_t
inline constexpr const char* kScanDone = "SCAN_DONE";                 ///< scan_done_t
inline constexpr const char* kScanFailed = "SCAN_FAILED";             ///< scan_failed_t
inline constexpr const char* kNavGoal = "NAV_GOAL";                   ///< nav_goal_t
inline constexpr const char* kNavStatus = "NAV_STATUS";               ///< nav_status_t
inline constexpr const char* kNavCommand = "NAV_COMMAND";             ///< nav_command_t
inline constexpr const char* kTeleop = "TELEOP";                      ///< teleop_t
inline constexpr const char* kNextSpRequest = "NEXT_SP_REQUEST";      ///< next_sp_request_t
inline constexpr const char* kNextSpReply = "NEXT_SP_REPLY";          ///< next_sp_reply_t
inline constexpr const char* kMissionState = "MISSION_STATE";         ///< mission_state_t
inline constexpr const char* kHeartbeat = "HEARTBEAT";                ///< heartbeat_t
inline constexpr const char* kSimClock = "SIM_CLOCK";                 ///< sim_clock_t
inline constexpr const char* kSimAck = "SIM_ACK";                     ///< sim_ack_t

/// Multicast on the host only (ttl=0): nothing leaves the machine.
inline constexpr const char* kDefaultUrl = "udpm://239.255.76.67:7667?ttl=0";

/// LCM_DEFAULT_URL when set and non-empty, else kDefaultUrl.
inline std::string lcmUrl() {
  const char* u = std::getenv("LCM_DEFAULT_URL");
  return (u && *u) ? std::string(u) : std::string(kDefaultUrl);
}

}  // namespace ess::msgs
