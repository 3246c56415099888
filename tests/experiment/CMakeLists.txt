cropsim_test(experiment_tests
  SOURCES experiment_test.cpp runner_test.cpp report_test.cpp
  LIBS cropsim::experiment)
