add_executable(cropsim
  main.cpp
  cmd_robot.cpp
)
target_link_libraries(cropsim PRIVATE cropsim::core CLI11::CLI11)
