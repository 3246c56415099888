add_test(NAME Datasets.RecordReplayCheckAndBadInput
         COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/record_replay_test.sh $<TARGET_FILE:cropsim>)
set_tests_properties(Datasets.RecordReplayCheckAndBadInput PROPERTIES TIMEOUT 600)

find_package(OpenCV REQUIRED COMPONENTS core imgproc imgcodecs)
cropsim_test(datasets_import_test SOURCES import_test.cpp
  LIBS cropsim::datasets cropsim::perception opencv_core opencv_imgproc opencv_imgcodecs)
target_compile_definitions(datasets_import_test PRIVATE CROPSIM_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
cropsim_test(datasets_mutation_test SOURCES mutation_test.cpp mutation.cpp LIBS cropsim::datasets)
target_compile_definitions(datasets_mutation_test PRIVATE CROPSIM_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
# The long run (not in ctest): a million mutated inputs per reader.
add_custom_target(datasets_mutation_long
  COMMAND ${CMAKE_COMMAND} -E env CROPSIM_MUTATIONS=1000000 $<TARGET_FILE:datasets_mutation_test>
  DEPENDS datasets_mutation_test USES_TERMINAL)
