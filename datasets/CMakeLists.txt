# datasets: the on-disk dataset format (record, replay, import). No sim/: replay runs the
# trial's Bullet-free stages (cropsim::trial_stages) on recorded frames.
find_package(OpenCV REQUIRED COMPONENTS core imgproc imgcodecs)
add_library(cropsim_datasets dataset.cpp replay.cpp import.cpp bag.cpp external_detector.cpp)
add_library(cropsim::datasets ALIAS cropsim_datasets)
cropsim_include_root(cropsim_datasets PREFIX datasets PUBLIC
  bag.h dataset.h external_detector.h import.h replay.h)
target_link_libraries(cropsim_datasets
  # perception is public: external_detector.h hands out perception::PerceivedScene.
  PUBLIC cropsim::core cropsim::perception
  PRIVATE cropsim::trial_stages cropsim::planning opencv_core opencv_imgproc
          opencv_imgcodecs)

# ROS 1 bags through Debian's rosbag_storage (tools/install-deps); only bag.cpp includes ROS.
set(CROPSIM_ROS_LIBS rosbag_storage roslz4 rostime roscpp_serialization cpp_common
    console_bridge boost_filesystem class_loader ament_index_cpp bz2)
set(CROPSIM_ROS_INCLUDES /usr/include/pluginlib /usr/include/class_loader /usr/include/rcpputils
    /usr/include/rcutils /usr/include/ament_index_cpp)
# The ROS 1 message headers use std::allocator<void>::rebind, removed in C++20: C++17 here.
set_source_files_properties(bag.cpp PROPERTIES INCLUDE_DIRECTORIES "${CROPSIM_ROS_INCLUDES}"
                            COMPILE_OPTIONS "-std=c++17")
target_link_libraries(cropsim_datasets PRIVATE ${CROPSIM_ROS_LIBS})
