# gtest suite, mirroring modules/. Labels: unit (fast, pure), integration (files, apps), slow.
ess_add_gtest(test_common SOURCES common/test_json.cpp common/test_cli.cpp
  DEPS ess::common LABELS unit)
ess_add_gtest(test_world SOURCES world/test_mesh.cpp world/test_layout.cpp world/test_sampling.cpp
  world/test_voxels.cpp world/test_disturb.cpp
  DEPS ess::world LABELS unit)
ess_add_gtest(test_world_catalogue SOURCES world/test_catalogue.cpp
  DEPS ess::world LABELS unit)
