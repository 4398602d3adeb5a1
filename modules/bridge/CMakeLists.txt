# Pure conversions between the LCM messages (ess::msgs) and the core types (Eigen poses,
# ess::io::ScanData, range images), with validation: a malformed message is rejected with a
# reason, never a crash. No LCM transport here (only the generated message types).
ess_add_module(bridge
  SOURCES src/convert.cpp src/validate.cpp
  PUBLIC_DEPS ess::sensors ess::msgs ess::io ess::common Eigen3::Eigen
  PRIVATE_DEPS opencv_core opencv_imgproc opencv_imgcodecs)
