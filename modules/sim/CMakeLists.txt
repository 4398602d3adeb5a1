# Sensor simulation by exact ray tracing of the world's triangle mesh (Intel Embree 3): the
# terrestrial scanner and the LiDAR. Pure computation: no files, no clock, no printing.
# Embree is PRIVATE: its types never appear in the headers (MeshScene is a pimpl).
ess_add_module(sim
  SOURCES src/mesh_scene.cpp src/scan_sim.cpp src/sensor_config.cpp
  PUBLIC_DEPS ess::raycast ess::world ess::common Eigen3::Eigen
  PRIVATE_DEPS embree)
