# Off-screen rendering over EGL (MRPT CFBORender; Mesa's software device here, a GPU in the field):
# the camera with AprilTag markers, the depth-rendering LiDAR, marker files and tag detection.
# MRPT's opengl types stay in the sources (pimpl).
find_package(mrpt-opengl REQUIRED)
ess_add_module(render
  SOURCES src/gl.cpp src/markers.cpp
  PUBLIC_DEPS ess::sensors ess::io ess::sim ess::world Eigen3::Eigen
  PRIVATE_DEPS mrpt::opengl mrpt::img apriltag::apriltag apriltag::apriltag-utils opencv_core opencv_imgproc)
