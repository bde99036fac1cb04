bodyslam_add_library(core
  SOURCES error.cc config.cc file_util.cc log.cc timer.cc runtime_options.cc
  DEPS yaml-cpp opencv_core Threads::Threads)

# bodyslam::source_commit: SourceCommit() from a file generated at every build.
set(BODYSLAM_COMMIT_CC "${CMAKE_CURRENT_BINARY_DIR}/source_commit.cc")
add_custom_target(bodyslam_source_commit_file
  COMMAND "${CMAKE_COMMAND}" -DSOURCE_DIR=${PROJECT_SOURCE_DIR} -DOUT=${BODYSLAM_COMMIT_CC}
          -P "${PROJECT_SOURCE_DIR}/cmake/SourceCommit.cmake"
  BYPRODUCTS "${BODYSLAM_COMMIT_CC}"
  COMMENT "source commit")
bodyslam_add_library(source_commit SOURCES "${BODYSLAM_COMMIT_CC}" DEPS)
add_dependencies(bodyslam_source_commit bodyslam_source_commit_file)
