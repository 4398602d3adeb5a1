# ESS planning: the Prior-Knowledge phase (and, later, Next-Best-Scan). Pure C++: no LCM, no files,
# no clock.
ess_add_module(ess
  SOURCES src/grid2d_ops.cpp src/visibility.cpp src/ordering.cpp src/pk_phase.cpp src/nbs.cpp
  src/dynamic_model.cpp src/static_model.cpp src/coverage.cpp
  PUBLIC_DEPS ess::raycast ess::world ess::common Eigen3::Eigen)
