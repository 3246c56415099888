# trial: the pipeline of one trial; the only library that knows both sim and planning.
add_library(cropsim_trial trial.cpp scene_estimate.cpp look.cpp perceived_estimate.cpp)
add_library(cropsim::trial ALIAS cropsim_trial)
target_link_libraries(cropsim_trial PUBLIC cropsim::core PRIVATE cropsim::sim cropsim::planning cropsim::perception)
