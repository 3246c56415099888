# Self-test of cmake/walls.cmake: a planning library that reaches Bullet through a sim library
# must stop the configure step naming both (run by tests/walls/link_walls_selftest.sh).
cmake_minimum_required(VERSION 3.22)
project(walls_selftest NONE)
include(${CROPSIM_SOURCE_DIR}/cmake/walls.cmake)
add_library(cropsim_bullet INTERFACE)
add_library(cropsim_sim INTERFACE)
target_link_libraries(cropsim_sim INTERFACE cropsim_bullet)
add_library(cropsim_planning INTERFACE)
if(WALLS_SELFTEST_CROSS)
  target_link_libraries(cropsim_planning INTERFACE $<LINK_ONLY:cropsim_sim>)
endif()
cropsim_check_wall(cropsim_planning "planning: no Bullet" cropsim_bullet)
