# The one executable. A command's file is compiled in when the library it needs exists; otherwise
# cmd_pending.cc registers it as "not built yet" (listed in --help, exits 1 naming what is missing).
set(exe_sources main.cc common.cc cmd_pending.cc)
set(exe_deps bodyslam::core CLI11::CLI11)
set(exe_defs "")

# command  source file  required library target
set(commands
  "synth|cmd_synth.cc|bodyslam_sim"
  "eval|cmd_eval.cc|bodyslam_eval"
  "train|${PROJECT_SOURCE_DIR}/train/cmd_train.cc|bodyslam_training"
  "export|${PROJECT_SOURCE_DIR}/train/cmd_export.cc|bodyslam_training"
  "ablate|${PROJECT_SOURCE_DIR}/train/cmd_ablate.cc|bodyslam_training"
  "infer|${PROJECT_SOURCE_DIR}/infer/cmd_infer.cc|bodyslam_slam"
  "depth|${PROJECT_SOURCE_DIR}/infer/cmd_depth.cc|bodyslam_depth"
  "bench|cmd_bench.cc|bodyslam_bench"
  "launch|${PROJECT_SOURCE_DIR}/train/cmd_launch.cc|bodyslam_training"
  "convert|cmd_convert.cc|bodyslam_datasets")
foreach(entry ${commands})
  string(REPLACE "|" ";" entry "${entry}")
  list(GET entry 0 cmd)
  list(GET entry 1 src)
  list(GET entry 2 lib)
  if(NOT IS_ABSOLUTE "${src}")
    set(src "${CMAKE_CURRENT_SOURCE_DIR}/${src}")
  endif()
  if(TARGET ${lib} AND EXISTS "${src}")
    list(APPEND exe_sources "${src}")
    list(APPEND exe_deps ${lib})
    string(TOUPPER "${cmd}" CMD)
    list(APPEND exe_defs BODYSLAM_HAVE_${CMD})
    message(STATUS "bodyslam ${cmd}: built")
  else()
    message(STATUS "bodyslam ${cmd}: not built yet")
  endif()
endforeach()

add_executable(bodyslam ${exe_sources})
target_include_directories(bodyslam PRIVATE "${PROJECT_SOURCE_DIR}/src")
target_link_libraries(bodyslam PRIVATE ${exe_deps})
target_compile_definitions(bodyslam PRIVATE ${exe_defs})
set_target_properties(bodyslam PROPERTIES RUNTIME_OUTPUT_DIRECTORY "${PROJECT_BINARY_DIR}")
