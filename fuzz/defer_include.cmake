# Fallback used by scripts/fuzz.sh while the top-level CMakeLists.txt has no BODYSLAM_FUZZ option:
# passed as CMAKE_PROJECT_INCLUDE, it includes fuzz/CMakeLists.txt once the whole top-level file
# has been read (so every library target exists). Does nothing once the top level adds fuzz/.
file(READ "${CMAKE_SOURCE_DIR}/CMakeLists.txt" _bodyslam_top)
if(BODYSLAM_FUZZ AND NOT _bodyslam_top MATCHES "add_subdirectory\\(fuzz\\)")
  cmake_language(DEFER DIRECTORY "${CMAKE_SOURCE_DIR}"
                 CALL include "${CMAKE_SOURCE_DIR}/fuzz/CMakeLists.txt")
endif()
