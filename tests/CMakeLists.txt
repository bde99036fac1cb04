# Test support: a main that seeds all randomness, ../shared discovery, temp folders.
add_library(bodyslam_test_support STATIC support/test_support.cc support/test_main.cc)
target_include_directories(bodyslam_test_support PUBLIC "${CMAKE_CURRENT_SOURCE_DIR}")
target_link_libraries(bodyslam_test_support PUBLIC GTest::gtest ${OpenCV_LIBS})
target_compile_definitions(bodyslam_test_support PRIVATE
  BODYSLAM_SOURCE_DIR="${PROJECT_SOURCE_DIR}")

# One folder per module, mirroring src/bodyslam/.
set(BODYSLAM_TEST_EXTRAS cli reliability CACHE STRING
    "Test folders that are not modules (end-to-end CLI and reliability tests)")
string(REPLACE " " ";" BODYSLAM_TEST_EXTRAS "${BODYSLAM_TEST_EXTRAS}")
foreach(module ${BODYSLAM_MODULES} ${BODYSLAM_TEST_EXTRAS})
  add_subdirectory(${module})
endforeach()
