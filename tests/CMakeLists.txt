# gtest suite, mirroring modules/. Labels: unit (fast, pure), integration (files, apps), slow.
ess_add_gtest(test_common SOURCES common/test_json.cpp common/test_cli.cpp common/test_params.cpp common/test_kdtree.cpp common/test_rng.cpp
  DEPS ess::common Eigen3::Eigen nanoflann::nanoflann LABELS unit)
ess_add_gtest(test_world SOURCES world/test_mesh.cpp world/test_layout.cpp world/test_sampling.cpp
  world/test_voxels.cpp world/test_disturb.cpp
  DEPS ess::world LABELS unit)
ess_add_gtest(test_world_catalogue SOURCES world/test_catalogue.cpp
  DEPS ess::world LABELS unit)
ess_add_gtest(test_io SOURCES io/test_mesh_io.cpp io/test_cloud_io.cpp io/test_grid_io.cpp io/test_world_io.cpp io/test_sps_csv.cpp
  io/test_codec.cpp io/test_fs.cpp io/test_scan_io.cpp
  DEPS ess::io ess::world ess::octomap LABELS integration)
# The rawlog and LCM-log readers (issue #12): files written by the test with MRPT and lcm::LogFile.
find_package(mrpt-obs REQUIRED)
ess_add_gtest(test_io_logs SOURCES io/test_logs.cpp DEPS ess::io mrpt::obs LABELS unit)
target_include_directories(test_io_logs PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
ess_add_gtest(test_apps SOURCES apps/test_ess_world.cpp
  DEPS ess::pipeline ess::io ess::world LABELS integration TIMEOUT 600 SLOW_FILTER "*Slow.*")
add_dependencies(test_apps ess-world)
ess_add_gtest(test_pk SOURCES ess/test_pk.cpp
  DEPS ess::ess ess::raycast ess::world LABELS unit)
ess_add_gtest(test_apps_plan SOURCES apps/test_ess_plan.cpp
  DEPS ess::io ess::common LABELS integration TIMEOUT 600)
add_dependencies(test_apps_plan ess-plan ess-world)
ess_add_gtest(test_raycast SOURCES raycast/test_raycast.cpp DEPS ess::raycast ess::world ess::octomap LABELS unit)
ess_add_gtest(test_nbs SOURCES ess/test_nbs.cpp DEPS ess::ess ess::raycast ess::world LABELS unit)
ess_add_gtest(test_sim SOURCES sim/test_sim.cpp sim/test_scan_effects.cpp DEPS ess::sim ess::io ess::world LABELS unit)
ess_add_gtest(test_nbs_models SOURCES ess/test_nbs_models.cpp DEPS ess::ess ess::raycast ess::world LABELS unit)
ess_add_gtest(test_apps_offline SOURCES apps/test_ess_offline.cpp
  DEPS ess::io ess::common LABELS integration TIMEOUT 900)
add_dependencies(test_apps_offline ess-offline ess-world)
# LCM processes (issue 6): messages, bridge, nodes in-process over memq://, apps in a private netns.
ess_add_gtest(test_lcm_bridge SOURCES lcm/test_bridge.cpp DEPS ess::bridge LABELS unit)
ess_add_gtest(test_lcm_nodes SOURCES lcm/test_nodes.cpp lcm/test_hardening.cpp DEPS ess::nodes LABELS unit)
target_include_directories(test_lcm_nodes PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
ess_add_gtest(test_lcm_processes SOURCES lcm/test_processes.cpp DEPS ess::nodes ess::io LABELS integration TIMEOUT 300)
target_include_directories(test_lcm_processes PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
add_dependencies(test_lcm_processes ess-launch ess-husky ess-leica ess-renderer ess-slam)
ess_add_gtest(test_check SOURCES check/test_check.cpp DEPS ess::check ess::world LABELS unit)
ess_add_gtest(test_check_real SOURCES check/test_check_real.cpp DEPS ess::check ess::sim ess::world LABELS unit)
ess_add_gtest(test_check_report SOURCES check/test_check_report.cpp DEPS ess::check_job ess::world LABELS unit)
ess_add_gtest(test_apps_check SOURCES check/test_ess_check.cpp
  DEPS ess::nodes ess::sim ess::io ess::world ess::common LABELS integration TIMEOUT 600)
add_dependencies(test_apps_check ess-check)
if(TARGET ess::render)
  ess_add_gtest(test_lcm_render SOURCES lcm/test_render.cpp DEPS ess::render ess::nodes LABELS integration)
  target_include_directories(test_lcm_render PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
  # ess-slam's classes over memq:// and the tool (issue #12).
  ess_add_gtest(test_slam SOURCES lcm/test_slam.cpp DEPS ess::nodes ess::render ess::io LABELS integration TIMEOUT 300)
  target_include_directories(test_slam PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
  add_dependencies(test_slam ess-slam)
  # Marker files with bad input (issue #12): no EGL needed.
  ess_add_gtest(test_markers SOURCES render/test_markers.cpp DEPS ess::render ess::common LABELS unit)
  target_include_directories(test_markers PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
endif()
ess_add_gtest(test_launch SOURCES launch/test_launch.cpp DEPS ess::launch ess::common LABELS unit)
# Fault injection's grammar, draws, bus and schedule (issue #16 item 3).
ess_add_gtest(test_faults SOURCES lcm/test_faults.cpp DEPS ess::launch ess::nodes ess::common LABELS unit)
target_include_directories(test_faults PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
target_include_directories(test_launch PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
# The supervisor as a process in a private netns (issue #11: the logger's restarts, their decay)
# (and the heartbeats it accepts, issue #11 items 1 and 16: ess-test-heartbeat is a child sending
# authenticated heartbeats, OK or FAILED "stalled").
add_executable(ess-test-heartbeat launch/heartbeat_child.cpp)
target_link_libraries(ess-test-heartbeat PRIVATE ess::nodes ess::msgs)
set_target_properties(ess-test-heartbeat PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR}/tests)
ess_add_gtest(test_launch_supervisor SOURCES launch/test_supervisor.cpp DEPS ess::common ess::msgs ess::nodes LABELS integration TIMEOUT 120)
target_include_directories(test_launch_supervisor PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
add_dependencies(test_launch_supervisor ess-launch ess-test-heartbeat)
ess_add_gtest(test_lcm_apps_cli SOURCES lcm/test_apps_cli.cpp DEPS ess::common LABELS integration)
target_include_directories(test_lcm_apps_cli PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
add_dependencies(test_lcm_apps_cli ess-launch ess-husky ess-leica ess-renderer ess-nav ess-controller ess-teleop ess-planner ess-slam ess-trial)
# The mission core (issue 10): its protocol (pure), and driven by hand on the cell world.
ess_add_gtest(test_mission SOURCES mission/test_mission_protocol.cpp DEPS ess::mission LABELS unit)
ess_add_gtest(test_mission_offline SOURCES mission/test_mission.cpp
  DEPS ess::mission ess::pipeline ess::io LABELS integration TIMEOUT 300)
# Layering: no module's public header includes a header private to a module (modules/*/src/).
add_test(NAME public_headers_include_no_private_header
  COMMAND ${CMAKE_COMMAND} -DSOURCE_DIR=${PROJECT_SOURCE_DIR} -P ${PROJECT_SOURCE_DIR}/cmake/CheckPublicHeaders.cmake)
set_tests_properties(public_headers_include_no_private_header PROPERTIES LABELS unit)
# Layering: ess::render is an algorithm module below the processes: it never uses ess::nodes.
add_test(NAME render_does_not_use_nodes
  COMMAND ${CMAKE_COMMAND} -DSOURCE_DIR=${PROJECT_SOURCE_DIR} -DMODULE=render -DFORBIDDEN=nodes
          -P ${PROJECT_SOURCE_DIR}/cmake/CheckModuleDoesNotUse.cmake)
set_tests_properties(render_does_not_use_nodes PROPERTIES LABELS unit)
ess_add_gtest(test_draw SOURCES draw/test_draw.cpp DEPS ess::draw LABELS unit)
# The configuration layer across the tools (issue 10): committed files, unknown keys, [robot].
ess_add_gtest(test_params_files SOURCES apps/test_params_files.cpp
  DEPS ess::pipeline ess::nodes ess::check_job ess::io LABELS integration TIMEOUT 300)
add_dependencies(test_params_files ess-plan ess-offline ess-check ess-world ess-husky ess-leica ess-renderer ess-launch ess-bench ess-nav ess-controller ess-teleop ess-planner ess-slam ess-register ess-report ess-naex)
# Every main() under apps/ (benchmarks aside) is wiring: at most 150 lines.
add_test(NAME apps_mains_are_wiring
  COMMAND ${CMAKE_COMMAND} -DSOURCE_DIR=${PROJECT_SOURCE_DIR} -DMAX_LINES=150 -P ${PROJECT_SOURCE_DIR}/cmake/CheckMainLength.cmake)
set_tests_properties(apps_mains_are_wiring PROPERTIES LABELS unit)
# Localization (issue #12): the localizer on simulated drives in the cell and corridor worlds.
if(TARGET ess::render)
  ess_add_gtest(test_localization SOURCES localization/test_localization.cpp
    DEPS ess::slamdrive ess::localization ess::render ess::io ess::world LABELS integration)
  target_include_directories(test_localization PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
endif()

# Scan registration (issue #13): simulated scans of the cell world and a corridor.
ess_add_gtest(test_registration SOURCES registration/test_registration.cpp
  DEPS ess::registration ess::sim ess::io ess::world LABELS unit)
ess_add_gtest(test_apps_register SOURCES registration/test_ess_register.cpp
  DEPS ess::registration ess::sim ess::io ess::world ess::common LABELS integration TIMEOUT 600)
add_dependencies(test_apps_register ess-register)

# PCL reads the scan files (docs/scan-format.md). VTK kept out as in apps/ess-bench.
set(CMAKE_DISABLE_FIND_PACKAGE_VTK ON)
find_package(PCL 1.13 QUIET COMPONENTS common io)
if(PCL_FOUND)
  ess_add_gtest(test_scan_pcl SOURCES io/test_scan_pcl.cpp DEPS ess::io LABELS unit)
  target_include_directories(test_scan_pcl SYSTEM PRIVATE ${PCL_INCLUDE_DIRS})
  target_link_libraries(test_scan_pcl PRIVATE ${PCL_COMMON_LIBRARIES} ${PCL_IO_LIBRARIES})
endif()

# Navigation, the mission-state controller and teleop (issue #14).
ess_add_gtest(test_navigation SOURCES navigation/test_navigation.cpp navigation/test_mission_fsm.cpp navigation/test_grid_clear.cpp DEPS ess::navigation LABELS unit)
ess_add_gtest(test_nav_nodes SOURCES navigation/test_nav_nodes.cpp navigation/test_mission_run.cpp navigation/test_teleop.cpp navigation/test_nav_recovery.cpp DEPS ess::nodes ess::navigation LABELS integration)
target_include_directories(test_nav_nodes PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
ess_add_gtest(test_nav_processes SOURCES navigation/test_nav_processes.cpp DEPS ess::nodes LABELS integration TIMEOUT 120)
target_include_directories(test_nav_processes PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
add_dependencies(test_nav_processes ess-husky ess-renderer ess-nav)
# The robot mission's report (issue #15): a run directory the test writes.
ess_add_gtest(test_mission_report SOURCES mission_report/test_mission_report.cpp
  DEPS ess::mission_report ess::nodes ess::io ess::world ess::sim LABELS integration)
# The whole mission through the launcher in a private network namespace (issue #15).
ess_add_gtest(test_mission_netns SOURCES lcm/test_mission_netns.cpp DEPS ess::mission_report ess::bridge ess::io
  LABELS integration TIMEOUT 500)
target_include_directories(test_mission_netns PRIVATE ${CMAKE_CURRENT_SOURCE_DIR} ${CMAKE_CURRENT_SOURCE_DIR}/lcm)
add_dependencies(test_mission_netns ess-launch ess-husky ess-leica ess-renderer ess-slam ess-nav ess-controller ess-planner)
# The same mission with each process killed once (issue #16 item 2).
ess_add_gtest(test_mission_kill_netns SOURCES lcm/test_mission_kill_netns.cpp DEPS ess::mission_report ess::bridge ess::io
  LABELS integration TIMEOUT 500)
target_include_directories(test_mission_kill_netns PRIVATE ${CMAKE_CURRENT_SOURCE_DIR} ${CMAKE_CURRENT_SOURCE_DIR}/lcm)
add_dependencies(test_mission_kill_netns ess-launch ess-husky ess-leica ess-renderer ess-slam ess-nav ess-controller ess-planner)
# The replay datasets against their golden outputs (issue #16 item 1).
ess_add_gtest(test_replay SOURCES replay/test_replay.cpp DEPS ess::replay ess::io ess::msgs ess::common LABELS integration TIMEOUT 300)
target_include_directories(test_replay PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
# ...and through the command line, as docs/replay.md shows it.
add_test(NAME replay.cli_check_cell COMMAND ess-replay check ${PROJECT_SOURCE_DIR}/datasets/replay/cell)
set_tests_properties(replay.cli_check_cell PROPERTIES LABELS integration PASS_REGULAR_EXPRESSION "cell: the same as ")
add_test(NAME replay.cli_print_params COMMAND ess-replay --print-params ${PROJECT_SOURCE_DIR}/datasets/replay/cell)
set_tests_properties(replay.cli_print_params PROPERTIES LABELS unit PASS_REGULAR_EXPRESSION "count_fraction = 0.02")
add_test(NAME replay.cli_help COMMAND ess-replay --help)
set_tests_properties(replay.cli_help PROPERTIES LABELS unit PASS_REGULAR_EXPRESSION "usage: ess-replay check")
# The same mission under injected faults (issue #16 item 3).
ess_add_gtest(test_mission_faults_netns SOURCES lcm/test_mission_faults_netns.cpp DEPS ess::mission_report ess::bridge ess::io
  LABELS integration TIMEOUT 500)
target_include_directories(test_mission_faults_netns PRIVATE ${CMAKE_CURRENT_SOURCE_DIR} ${CMAKE_CURRENT_SOURCE_DIR}/lcm)
add_dependencies(test_mission_faults_netns ess-launch ess-husky ess-leica ess-renderer ess-slam ess-nav ess-controller ess-planner)
# The online ESS planner (issue #15): its protocol, and a mission in the cell world in-process.
ess_add_gtest(test_planner SOURCES navigation/test_planner.cpp DEPS ess::nodes ess::navigation ess::pipeline ess::io LABELS integration)
target_include_directories(test_planner PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
# The Naex-like baseline (issue #15 item 3): its pure parts, and a run of the simulated robot in the
# small hall (in-process over memq://).
ess_add_gtest(test_naex SOURCES naex/test_naex.cpp DEPS ess::naex LABELS unit)
ess_add_gtest(test_naex_run SOURCES naex/test_naex_run.cpp DEPS ess::naex_job ess::nodes LABELS integration TIMEOUT 300)
target_include_directories(test_naex_run PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
# The fuzz targets (issue #16 item 4): here each runs its seed corpus and regression inputs once.
add_subdirectory(fuzz)
