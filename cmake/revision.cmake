# Writes OUT (version.cpp) from IN with the source tree's git revision at *build* time, so a
# record's header never names an older commit than the binary was built from (configure-time
# revisions went stale after every commit without a reconfigure). "-dirty" marks a build with
# uncommitted changes. OUT is rewritten only when its text changes (no needless relinks).
#   cmake -DSOURCE_DIR=... -DIN=version.cpp.in -DOUT=.../version.cpp -DPROJECT_VERSION=...
#         -DCMAKE_BUILD_TYPE=... -P revision.cmake
execute_process(COMMAND git rev-parse --short HEAD WORKING_DIRECTORY ${SOURCE_DIR}
                OUTPUT_VARIABLE CROPSIM_GIT_REVISION OUTPUT_STRIP_TRAILING_WHITESPACE
                RESULT_VARIABLE rc ERROR_QUIET)
if(NOT rc EQUAL 0 OR NOT CROPSIM_GIT_REVISION)
  set(CROPSIM_GIT_REVISION "unknown")
else()
  execute_process(COMMAND git diff --quiet HEAD -- WORKING_DIRECTORY ${SOURCE_DIR}
                  RESULT_VARIABLE dirty ERROR_QUIET)
  if(dirty EQUAL 1)
    string(APPEND CROPSIM_GIT_REVISION "-dirty")
  endif()
endif()
configure_file(${IN} ${OUT}.new @ONLY)
file(READ ${OUT}.new text)
if(EXISTS ${OUT})
  file(READ ${OUT} old)
else()
  set(old "")
endif()
if(NOT text STREQUAL old)
  file(RENAME ${OUT}.new ${OUT})
else()
  file(REMOVE ${OUT}.new)
endif()
