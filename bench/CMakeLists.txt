# The KDL peer: our kinematics are cross-checked and benchmarked against Orocos KDL on a chain
# built by hand from the same urdfdom model. Bench and test only; never linked by libraries.
add_library(cropsim_kdl_peer
  kdl_peer.cpp
)
cropsim_include_root(cropsim_kdl_peer PREFIX bench PUBLIC kdl_peer.h)
target_link_libraries(cropsim_kdl_peer
  PUBLIC cropsim::core
  PRIVATE orocos-kdl urdfdom::urdfdom_model)
target_include_directories(cropsim_kdl_peer PRIVATE ${orocos_kdl_INCLUDE_DIRS})
