# The ESS mission as a step-able object (Sec. 3.4): what to do next, fed with what happened. Pure
# C++ over the planning cores: no LCM, no files, no clock, no ground truth. Driven by ess-offline
# (simulated scans) and, over LCM, by the online planner. zlib compresses the models of a saved
# state (saveState) in memory.
find_package(ZLIB REQUIRED)
ess_add_module(mission
  SOURCES src/config.cpp src/mission_core.cpp src/mission_state.cpp
  PUBLIC_DEPS ess::ess ess::raycast ess::world ess::common Eigen3::Eigen
  PRIVATE_DEPS ZLIB::ZLIB)
