# planning tests
cropsim_test(planning_tests
  SOURCES heuristic_test.cpp navigation_function_test.cpp tcp_path_test.cpp scene_test.cpp
          paper_claims_test.cpp harvest_test.cpp plan_cli_test.cpp
  LIBS cropsim::planning)
add_dependencies(planning_tests cropsim)
