# The Naex-like baseline (thesis Sec. 2.6, issue #15 item 3): continuous LiDAR-only frontier
# exploration over the traversability grid (frontier cells clustered, a goal chosen by reward over
# path cost, re-planned as the map grows, a follower that backs up to the previous checkpoint when
# stuck, the return to the start) and the 2 cm point map of the LiDAR scans. Pure C++: no LCM, no
# files, no clock (the caller passes the time).
ess_add_module(naex
  SOURCES src/point_map.cpp src/frontier.cpp src/explorer.cpp
  PUBLIC_DEPS ess::navigation ess::common Eigen3::Eigen)
