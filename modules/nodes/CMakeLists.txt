# The processes' classes (thin mains in apps/ess-* wire them): the simulated Husky base, the
# terrestrial-scanner trigger, the online ESS planner (over ess::mission), the renderer (and its map picture), the simulation clock, the heartbeat and the bus
# helpers, the localization process (SlamCore/SlamNode, over ess::localization). Tests drive them in-process over memq://. The diff-drive model is pure (no LCM) and
# usable alone; the sensors the renderer drives are in ess::sensors.
find_package(mrpt-kinematics REQUIRED)
ess_add_module(nodes
  SOURCES src/app.cpp src/bus.cpp src/faults.cpp src/command_arbiter.cpp src/controller.cpp src/nav.cpp src/planner.cpp src/teleop.cpp src/diff_drive.cpp src/husky.cpp src/leica.cpp src/renderer.cpp src/map_picture.cpp src/params.cpp src/pose_gate.cpp
          src/slam_node.cpp src/trial.cpp src/naex_node.cpp src/world_faults.cpp
  PUBLIC_DEPS ess::mission ess::naex ess::navigation ess::localization ess::sensors ess::bridge ess::msgs ess::sim ess::io ess::world ess::common Eigen3::Eigen
  PRIVATE_DEPS ess::pipeline mrpt::kinematics opencv_core opencv_imgproc opencv_imgcodecs)
