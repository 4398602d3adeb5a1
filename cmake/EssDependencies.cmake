# Every dependency is a Debian 12 package installed by scripts/setup.

find_package(Eigen3 3.3 REQUIRED NO_MODULE)
find_package(octomap REQUIRED)
find_package(OpenCV REQUIRED COMPONENTS core imgproc imgcodecs)
find_package(mrpt-config REQUIRED)
find_package(mrpt-poses REQUIRED)
find_package(embree 3 REQUIRED)
find_package(apriltag REQUIRED)
find_package(Threads REQUIRED)
find_package(nanoflann REQUIRED)  # header-only kd-tree of modules/check (libnanoflann-dev)

# OctoMap ships variables, not targets: wrap them.
if(NOT TARGET ess_octomap)
  add_library(ess_octomap INTERFACE)
  target_include_directories(ess_octomap SYSTEM INTERFACE ${OCTOMAP_INCLUDE_DIRS})
  target_link_libraries(ess_octomap INTERFACE ${OCTOMAP_LIBRARIES})
  add_library(ess::octomap ALIAS ess_octomap)
endif()

# LCM 1.3.1 has no CMake config: lcm-gen from a custom command, -llcm (its lcm.pc needs glib).
find_program(LCM_GEN lcm-gen REQUIRED)
find_library(LCM_LIBRARY lcm REQUIRED)
find_path(LCM_INCLUDE_DIR lcm/lcm-cpp.hpp REQUIRED)

if(ESS_BUILD_TESTS)
  find_package(GTest REQUIRED)
  include(GoogleTest)
endif()
