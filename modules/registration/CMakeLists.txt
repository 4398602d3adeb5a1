# Terrestrial scan registration (issue #13): pairwise robust point-to-plane ICP of overlapping scans
# (coarse to fine), a pose graph optimised globally, the block anchored to the prior's hall shell.
# Pure C++ (Eigen, nanoflann): no files, no clock, no LCM.
ess_add_module(registration
  SOURCES src/config.cpp src/cloud.cpp src/pairwise.cpp src/graph.cpp src/anchor.cpp src/register.cpp
  PUBLIC_DEPS ess::world ess::common Eigen3::Eigen
  PRIVATE_DEPS nanoflann::nanoflann Threads::Threads)
