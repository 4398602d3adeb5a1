# Localization (thesis Sec. 2.4, 3.6.2, 5.3.2): ICP-SLAM on the OS0 LiDAR with MRPT's CICP on point
# maps, predicted by the wheel odometry; the floor-reflection filter; AprilTag markers fused in an
# EKF on SE(2); degeneracy from the ICP's information matrix; trajectory errors. Pure C++: no LCM,
# no files, no clock. MRPT's types stay in the sources (pimpl).
find_package(mrpt-slam REQUIRED)
find_package(mrpt-maps REQUIRED)
find_package(mrpt-graphs REQUIRED)
find_package(mrpt-graphslam REQUIRED)
ess_add_module(localization
  SOURCES src/localizer.cpp src/config.cpp src/trajectory.cpp
  PUBLIC_DEPS ess::sensors ess::world ess::common Eigen3::Eigen
  PRIVATE_DEPS mrpt::slam mrpt::maps mrpt::poses mrpt::graphslam mrpt::graphs)
