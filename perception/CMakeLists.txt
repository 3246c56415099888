# perception: depth frames → cylinders and spheroids → PerceivedScene; OctoMap occupancy.
# core/ (its DistanceField seam), PCL, OpenCV, OctoMap: no Bullet, no planning.
find_package(PCL 1.10 REQUIRED COMPONENTS common io features search kdtree sample_consensus
             segmentation filters)
find_package(octomap REQUIRED)
find_package(dynamicEDT3D REQUIRED)
find_package(OpenCV REQUIRED COMPONENTS core imgproc imgcodecs)

# The pipeline in stages over a private perception/pipeline_internal.h: frame_points (colour
# classes, normals), stem_axes (slab voting), stem_fit (cylinders), fruit_fit (spheroids),
# association; none includes PCL (io.cpp does, for PCD files; pcl_method.cpp, perception.method
# pcl; and the peers).
add_library(cropsim_perception
  association.cpp
  fitting.cpp
  frame_points.cpp
  fruit_blobs.cpp
  fruit_fit.cpp
  io.cpp
  occupancy.cpp
  pcl_method.cpp
  perceived_scene.cpp
  pipeline.cpp
  stem_axes.cpp
  stem_fit.cpp
)
add_library(cropsim::perception ALIAS cropsim_perception)
# Public headers; pipeline_internal.h stays private.
cropsim_include_root(cropsim_perception PREFIX perception PUBLIC
  fitting.h io.h occupancy.h perceived_scene.h pipeline.h)
# Only perception's own sources may include perception/pipeline_internal.h.
target_compile_definitions(cropsim_perception PRIVATE CROPSIM_BUILDING_PERCEPTION)
target_link_libraries(cropsim_perception
  PUBLIC cropsim::core
  PRIVATE opencv_core opencv_imgproc opencv_imgcodecs ${PCL_LIBRARIES} ${OCTOMAP_LIBRARIES}
          ${DYNAMICEDT3D_LIBRARIES})
target_include_directories(cropsim_perception SYSTEM PRIVATE ${PCL_INCLUDE_DIRS}
  ${OCTOMAP_INCLUDE_DIRS} ${DYNAMICEDT3D_INCLUDE_DIRS})
target_compile_definitions(cropsim_perception PRIVATE ${PCL_DEFINITIONS})

# Peers for `cropsim bench perception` (PCL's recipe, CGAL's Efficient RANSAC); CGAL stays in
# peers/cgal_ransac.cpp.
find_package(CGAL REQUIRED)
add_library(cropsim_perception_peers peers/pcl_recipe.cpp peers/cgal_ransac.cpp)
target_link_libraries(cropsim_perception_peers
  PUBLIC cropsim::perception
  PRIVATE ${PCL_LIBRARIES} CGAL::CGAL)
target_include_directories(cropsim_perception_peers SYSTEM PRIVATE ${PCL_INCLUDE_DIRS})
cropsim_include_root(cropsim_perception_peers PREFIX perception PUBLIC peers/peers.h)
target_compile_definitions(cropsim_perception_peers PRIVATE ${PCL_DEFINITIONS})
