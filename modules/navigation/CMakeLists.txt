# Driving on its own (issue #14): the traversability grid from LiDAR points (Sec. 2.5), the global
# path with a cost near obstacles (Sec. 2.5.1), path following by MRPT's reactive navigation
# (CReactiveNavigationSystem behind a pimpl, over plain inputs), stuck detection and safe
# checkpoints (Sec. 2.6), the mission-state machine of Fig. 3.8 (Sec. 3.5.1) and the game pad's
# mapping (Sec. 3.5.2). Pure C++: no LCM, no files, no clock (the caller passes the time).
find_package(mrpt-nav REQUIRED)
ess_add_module(navigation
  SOURCES src/grid.cpp src/planner.cpp src/reactive.cpp src/progress.cpp src/assist.cpp src/mission_fsm.cpp src/gamepad.cpp
  PUBLIC_DEPS ess::common Eigen3::Eigen
  PRIVATE_DEPS mrpt::nav)
