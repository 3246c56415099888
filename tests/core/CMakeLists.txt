cropsim_test(core_tests
  SOURCES geometry_test.cpp config_test.cpp random_test.cpp
  LIBS cropsim::core)
