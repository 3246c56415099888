# planning: IK (and, from the planning issue, the workspace planners). Core only: no Bullet, no PCL.
add_library(cropsim_planning
  ik.cpp
)
add_library(cropsim::planning ALIAS cropsim_planning)
target_link_libraries(cropsim_planning PUBLIC cropsim::core)
