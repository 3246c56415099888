# sim tests: the Bullet world (compliance, tracking, collisions, divergence) and the trial
# pipeline end to end (library and the cropsim binary).
cropsim_test(sim_tests
  SOURCES world_test.cpp trial_test.cpp convergence_test.cpp depth_camera_test.cpp
          estimate_test.cpp options_test.cpp greenhouse_test.cpp gripper_trial_test.cpp
          plant_contact_test.cpp enum_names_test.cpp planner_keys_test.cpp look_test.cpp
          bullet_ray_reference_test.cpp
  LIBS cropsim::sim cropsim::trial cropsim::planning cropsim::experiment cropsim::core)
add_dependencies(sim_tests cropsim)
# look_test drives the look's view choice (trial/look.h, private to the trial module).
target_include_directories(sim_tests PRIVATE $<TARGET_PROPERTY:cropsim_trial,CROPSIM_PRIVATE_ROOT>)
# The CLI's runner-to-pipeline adapter, compiled in from src/cli (it is part of the program).
cropsim_test(trial_adapter_tests
  SOURCES trial_adapter_test.cpp ${PROJECT_SOURCE_DIR}/src/cli/trial_adapter.cpp
  LIBS cropsim::trial cropsim::experiment cropsim::core)
target_include_directories(trial_adapter_tests PRIVATE $<TARGET_PROPERTY:cropsim,CROPSIM_PRIVATE_ROOT>)
