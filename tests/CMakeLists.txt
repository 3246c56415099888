find_package(GTest REQUIRED)
include(GoogleTest)

# cropsim_test(NAME SOURCES... LIBS...): one GoogleTest binary, its tests registered in CTest.
function(cropsim_test name)
  cmake_parse_arguments(T "" "" "SOURCES;LIBS" ${ARGN})
  add_executable(${name} ${T_SOURCES})
  target_link_libraries(${name} PRIVATE ${T_LIBS} GTest::gtest GTest::gtest_main)
  target_compile_definitions(${name} PRIVATE
    CROPSIM_TEST_DATA_DIR="${CMAKE_CURRENT_SOURCE_DIR}/data"
    CROPSIM_BINARY="$<TARGET_FILE:cropsim>")
  gtest_discover_tests(${name} DISCOVERY_TIMEOUT 60)
endfunction()

add_subdirectory(core)
add_subdirectory(planning)
add_subdirectory(sim)
add_subdirectory(experiment)
add_subdirectory(perception)
add_subdirectory(datasets)

# The module walls of architecture.md, checked on every test run.
add_test(NAME Walls.IncludesStayInsideTheirModules
         COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/walls/include_walls_test.sh ${PROJECT_SOURCE_DIR})
add_test(NAME Walls.TheCheckRefusesACrossing
         COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/walls/include_walls_selftest.sh
                 ${CMAKE_CURRENT_SOURCE_DIR}/walls/include_walls_test.sh)
add_test(NAME Walls.LinkAndPrivateHeaderWallsRefuseACrossing
         COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/walls/link_walls_selftest.sh ${PROJECT_SOURCE_DIR}
                 ${CMAKE_CXX_COMPILER} ${CROPSIM_BULLET_INCLUDE_DIR})

# cmake --install gives a working cropsim and an importable cropsim:: package.
add_test(NAME Install.BinaryAndPackageWork
         COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/install/install_test.sh ${PROJECT_BINARY_DIR}
                 ${PROJECT_SOURCE_DIR})
set_tests_properties(Install.BinaryAndPackageWork PROPERTIES TIMEOUT 300)
