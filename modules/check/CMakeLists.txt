# The installation check (Sec. 3.6.2): density of the measured cloud, per-object pose by ICP,
# shifted-object classification, missing (ray evidence through ess::sim's Embree scene) and unexpected
# equipment. Pure C++ (Eigen, nanoflann): no files, no clock, no LCM.
ess_add_module(check
  SOURCES src/measured.cpp src/reference.cpp src/registration.cpp src/density.cpp src/classify.cpp
          src/config.cpp src/evidence.cpp
  PUBLIC_DEPS ess::world ess::common Eigen3::Eigen
  PRIVATE_DEPS ess::sim nanoflann::nanoflann Threads::Threads)
