# libFuzzer targets for the parsers that read user files (clang only). Built when the top-level
# project is configured with -DBODYSLAM_FUZZ=ON and CMAKE_CXX_COMPILER=clang++; scripts/fuzz.sh
# does that (with ASan + UBSan + -fsanitize=fuzzer-no-link on every library) and runs each
# target on its seed corpus under fuzz/corpus/<target>/.
#
#   fuzz_checkpoint  raw bytes as a .pt file: zip container + pickle (checkpoint/state_dict_reader)
#   fuzz_pickle      bytes as data.pkl inside a valid torch zip with one storage record
#   fuzz_config      YAML config text + `--set` override lines -> LoadOptions<CycleVoTrainConfig>
#   fuzz_trajectory  TUM and KITTI trajectory text (io/trajectory), intrinsics.yaml (io/sequence)
#   fuzz_image       colour image and 16-bit depth PNG readers (io/image_io)
if(NOT CMAKE_CXX_COMPILER_ID MATCHES "Clang")
  message(FATAL_ERROR "fuzz/: libFuzzer needs clang (configure with -DCMAKE_CXX_COMPILER=clang++)")
endif()

# Works both as a subdirectory and include()d (fuzz/defer_include.cmake): paths from this file.
set(BODYSLAM_FUZZ_DIR "${CMAKE_CURRENT_LIST_DIR}")

function(bodyslam_add_fuzzer name)
  cmake_parse_arguments(ARG "TORCH" "" "SOURCES;DEPS" ${ARGN})
  list(TRANSFORM ARG_SOURCES PREPEND "${BODYSLAM_FUZZ_DIR}/" REGEX "^[^/]")
  add_executable(${name} ${ARG_SOURCES} "${BODYSLAM_FUZZ_DIR}/fuzz_support.cc")
  target_include_directories(${name} PRIVATE "${PROJECT_SOURCE_DIR}/src" "${BODYSLAM_FUZZ_DIR}")
  target_link_libraries(${name} PRIVATE ${ARG_DEPS})
  target_compile_options(${name} PRIVATE -fsanitize=fuzzer)
  target_link_options(${name} PRIVATE -fsanitize=fuzzer)
  if(ARG_TORCH)
    target_link_libraries(${name} PRIVATE "${TORCH_LIBRARIES}")
  endif()
  set_target_properties(${name} PROPERTIES RUNTIME_OUTPUT_DIRECTORY "${PROJECT_BINARY_DIR}/fuzz")
endfunction()

bodyslam_add_fuzzer(fuzz_checkpoint SOURCES checkpoint_fuzz.cc DEPS bodyslam::checkpoint TORCH)
bodyslam_add_fuzzer(fuzz_pickle SOURCES pickle_fuzz.cc DEPS bodyslam::checkpoint TORCH)
bodyslam_add_fuzzer(fuzz_config
  SOURCES config_fuzz.cc
          ${PROJECT_SOURCE_DIR}/src/bodyslam/training/train_options.cc
          ${PROJECT_SOURCE_DIR}/src/bodyslam/models/cyclevo/options.cc
  DEPS bodyslam::core)
bodyslam_add_fuzzer(fuzz_trajectory SOURCES trajectory_fuzz.cc DEPS bodyslam::io)
bodyslam_add_fuzzer(fuzz_image SOURCES image_fuzz.cc DEPS bodyslam::io)
