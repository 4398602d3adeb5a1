# Simulated drives for the localizer: true poses along a path, Embree OS0 scans on demand, a
# seeded drifting wheel odometry and synthetic marker detections; the run of a localizer over a
# drive with its trajectory errors. Used by tests/localization, the `slam` benchmark and the
# rawlog export. Pure computation (no files, no clock).
ess_add_module(slamdrive
  SOURCES src/drive.cpp
  PUBLIC_DEPS ess::localization ess::sensors ess::sim ess::common Eigen3::Eigen)
