# Files: meshes (OBJ/PLY), clouds (PCD/PLY), grids (.bt, RLE grid, PGM map), world directories,
# scans, parameter files (ess/io/params_file.hpp, the configuration layer of ess/common/params.hpp).
ess_add_module(io
  SOURCES src/mesh_io.cpp src/cloud_io.cpp src/grid_io.cpp src/world_io.cpp src/fs.cpp src/scan_io.cpp src/legacy_scan_io.cpp src/lzf.cpp src/codec.cpp
          src/ply_codec.cpp src/pcd_codec.cpp src/params_file.cpp src/sps_csv.cpp src/csv.cpp
  PUBLIC_DEPS ess::world ess::common
  PRIVATE_DEPS ess::octomap)
