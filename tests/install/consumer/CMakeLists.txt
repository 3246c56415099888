# A researcher's own program against an installed cropsim: find_package and the cropsim:: targets.
cmake_minimum_required(VERSION 3.22)
project(cropsim_consumer LANGUAGES C CXX)
set(CMAKE_CXX_STANDARD 20)
find_package(cropsim REQUIRED)
add_executable(consumer main.cpp)
target_link_libraries(consumer PRIVATE cropsim::planning)
