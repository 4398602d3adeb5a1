ess_add_app(bench SOURCES main.cpp bench_raycast.cpp bench_pk.cpp bench_pk_exact.cpp bench_nbs_models.cpp bench_sim.cpp bench_check.cpp bench_registration.cpp bench_lcm.cpp bench_scan_io.cpp bench_slam.cpp slam_drive.cpp bench_nav.cpp bench_mrpt_icp_slam.cpp bench_offline.cpp bench_naex.cpp bench_faults.cpp DEPS ess::mission_report ess::naex_job ess::register_job ess::registration ess::navigation ess::slamdrive ess::localization ess::render ess::nodes ess::bridge ess::check_job ess::pipeline ess::ess ess::raycast ess::sim ess::octomap ess::io ess::world ess::common)

# PCL ICP: the baseline of check_factory (project rule: speeds as ratios against PCL ICP measured in
# the same run). Only the registration chain is needed; VTK, which PCL's config would look for (and
# link) for its 2-D and visualisation parts, is kept out: configuring takes 2 s instead of 15 s,
# and PCL_LIBRARIES then holds the PCL libraries, Boost and FLANN only.
set(CMAKE_DISABLE_FIND_PACKAGE_VTK ON)
find_package(PCL 1.13 REQUIRED QUIET COMPONENTS common kdtree search registration)
target_include_directories(ess-bench SYSTEM PRIVATE ${PCL_INCLUDE_DIRS})
target_link_libraries(ess-bench PRIVATE ${PCL_COMMON_LIBRARIES} ${PCL_KDTREE_LIBRARIES} ${PCL_SEARCH_LIBRARIES}
  ${PCL_REGISTRATION_LIBRARIES})
# GCC 12 reports false -Warray-bounds positives inside PCL's Eigen code instantiated there.
set_source_files_properties(bench_check.cpp bench_registration.cpp PROPERTIES COMPILE_OPTIONS -Wno-array-bounds)
