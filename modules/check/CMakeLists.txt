# The installation check (Sec. 3.6.2): density of the measured cloud, per-object pose by ICP,
# shifted-object classification. Pure C++ (Eigen, nanoflann): no files, no clock, no LCM.
ess_add_module(check
  SOURCES src/measured.cpp src/reference.cpp src/registration.cpp src/density.cpp src/classify.cpp
          src/config.cpp
  PUBLIC_DEPS ess::world ess::common Eigen3::Eigen
  PRIVATE_DEPS nanoflann::nanoflann Threads::Threads)
