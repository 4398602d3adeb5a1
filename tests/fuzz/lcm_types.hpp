#pragma once
// The message types of modules/msgs/lcm in one list, shared by the LCM fuzz target and the seed
// writer: an input's first byte picks the type by its index here (modulo the count).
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

#include <tuple>

namespace ess::fuzz {
using LcmTypes = std::tuple<ess_msgs::pose_cov_t, ess_msgs::wheel_odom_t, ess_msgs::velocity_cmd_t, ess_msgs::lidar_scan_t,
                            ess_msgs::image_t, ess_msgs::scan_request_t, ess_msgs::scan_progress_t, ess_msgs::scan_done_t,
                            ess_msgs::scan_failed_t, ess_msgs::nav_goal_t, ess_msgs::nav_status_t, ess_msgs::controller_state_t,
                            ess_msgs::nav_command_t, ess_msgs::next_sp_request_t, ess_msgs::next_sp_reply_t,
                            ess_msgs::mission_state_t, ess_msgs::teleop_t, ess_msgs::heartbeat_t, ess_msgs::sim_clock_t,
                            ess_msgs::sim_ack_t>;
}  // namespace ess::fuzz
