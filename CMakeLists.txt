cmake_minimum_required(VERSION 3.18)
project(bodyslam VERSION 0.1.0 LANGUAGES CXX)

# ---------------------------------------------------------------------------
# Build defaults: Release, C++17, ccache when present.
# ---------------------------------------------------------------------------
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()
set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_POSITION_INDEPENDENT_CODE ON)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)

find_program(CCACHE_PROGRAM ccache)
if(CCACHE_PROGRAM)
  set(CMAKE_CXX_COMPILER_LAUNCHER "${CCACHE_PROGRAM}")
  message(STATUS "ccache: ${CCACHE_PROGRAM}")
endif()

option(BODYSLAM_BUILD_TESTS "Build the unit tests" ON)
option(BODYSLAM_SANITIZE "Build with AddressSanitizer + UBSan" OFF)
if(BODYSLAM_SANITIZE)
  add_compile_options(-fsanitize=address,undefined -fno-sanitize-recover=undefined
                      -fno-omit-frame-pointer)
  add_link_options(-fsanitize=address,undefined)
endif()

list(APPEND CMAKE_MODULE_PATH "${CMAKE_CURRENT_SOURCE_DIR}/cmake")
include(BodyslamHelpers)

# ---------------------------------------------------------------------------
# Dependencies (all from Debian 12; see README "Dependencies").
# ---------------------------------------------------------------------------
find_package(Eigen3 3.3 REQUIRED NO_MODULE)
find_package(yaml-cpp REQUIRED)
find_package(OpenCV 4 REQUIRED COMPONENTS core imgproc imgcodecs videoio calib3d features2d rgbd)
find_package(CLI11 REQUIRED)
find_package(nlohmann_json 3 REQUIRED)
# An enum written into JSON is a compile error instead of a silent integer: option enums go in by
# their config names (NameOf, core/options.h).
set_property(TARGET nlohmann_json::nlohmann_json APPEND
             PROPERTY INTERFACE_COMPILE_DEFINITIONS JSON_DISABLE_ENUM_SERIALIZATION=1)
find_package(Torch REQUIRED)
find_package(Ceres REQUIRED)
find_package(Boost 1.74 REQUIRED)
find_package(Threads REQUIRED)

# ---------------------------------------------------------------------------
# Modules: one library each, dependencies pointing downwards only
# (core <- geometry <- io <- sim / models <- training / slam <- eval <- drivers).
# ---------------------------------------------------------------------------
set(BODYSLAM_MODULES core geometry io sim eval models depth training slam datasets bench CACHE STRING
    "Modules to build (all by default; a subset speeds up work on one module)")
# Accept "a b c" as well as "a;b;c" from -DBODYSLAM_MODULES=...
string(REPLACE " " ";" BODYSLAM_MODULES "${BODYSLAM_MODULES}")
foreach(module ${BODYSLAM_MODULES})
  add_subdirectory(src/bodyslam/${module})
endforeach()

# Command drivers (train/, infer/) and the one executable.
add_subdirectory(src/bodyslam/exe)

option(BODYSLAM_FUZZ "libFuzzer targets in fuzz/ (clang; see scripts/fuzz.sh)" OFF)
if(BODYSLAM_FUZZ)
  add_subdirectory(fuzz)
endif()

if(BODYSLAM_BUILD_TESTS)
  enable_testing()
  find_package(GTest REQUIRED)
  include(GoogleTest)
  add_subdirectory(tests)
endif()
