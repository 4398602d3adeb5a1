# The sensors as the processes see them: what they produce (range and camera images, plain data)
# and the interfaces the renderer drives (LidarSource, CameraSource), with the Embree LiDAR.
# Pure computation: no LCM, no files. ess::render implements the interfaces over EGL; ess::nodes
# drives them.
ess_add_module(sensors
  SOURCES src/images.cpp src/embree_lidar.cpp
  PUBLIC_DEPS ess::sim ess::common Eigen3::Eigen
  PRIVATE_DEPS ess::raycast)
