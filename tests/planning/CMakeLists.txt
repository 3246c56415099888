cropsim_test(ik_tests
  SOURCES pose_ik_test.cpp trajectory_ik_test.cpp ik_cli_test.cpp
  LIBS cropsim::planning)
target_compile_definitions(ik_tests PRIVATE
  CROPSIM_SHARED_TEST_DATA_DIR="${PROJECT_SOURCE_DIR}/tests/data")
