# datasets: the on-disk dataset format (record, replay, import). No sim/: replay runs the
# trial's Bullet-free stages (cropsim::trial_stages) on recorded frames.
find_package(OpenCV REQUIRED COMPONENTS core imgproc imgcodecs)
add_library(cropsim_datasets dataset.cpp replay.cpp import.cpp)
add_library(cropsim::datasets ALIAS cropsim_datasets)
target_link_libraries(cropsim_datasets
  PUBLIC cropsim::core
  PRIVATE cropsim::trial_stages cropsim::perception cropsim::planning opencv_core opencv_imgproc
          opencv_imgcodecs)
