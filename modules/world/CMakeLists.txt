# Pure geometry of the hall: meshes, templates, layouts, sampling, voxels. No files, no clock.
ess_add_module(world
  SOURCES src/mesh.cpp src/primitives.cpp src/footprint.cpp src/hall.cpp src/layout.cpp
          src/templates.cpp src/factory_layout.cpp src/scene.cpp src/sampling.cpp
          src/voxel_grid.cpp src/projection.cpp src/disturb.cpp src/robot.cpp
  PUBLIC_DEPS ess::common Eigen3::Eigen)
