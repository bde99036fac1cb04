# bodyslam_add_library(NAME SOURCES a.cc b.cc DEPS dep1 dep2 [TORCH])
#   Defines library bodyslam_<NAME> (alias bodyslam::<NAME>) with include root src/.
#   TORCH: links torch and uses the shared torch precompiled header.
function(bodyslam_add_library name)
  cmake_parse_arguments(ARG "TORCH" "" "SOURCES;DEPS" ${ARGN})
  add_library(bodyslam_${name} STATIC ${ARG_SOURCES})
  add_library(bodyslam::${name} ALIAS bodyslam_${name})
  target_include_directories(bodyslam_${name} PUBLIC "${PROJECT_SOURCE_DIR}/src")
  target_link_libraries(bodyslam_${name} PUBLIC ${ARG_DEPS})
  target_compile_options(bodyslam_${name} PRIVATE -Wall -Wextra -Wno-unused-parameter)
  if(ARG_TORCH)
    bodyslam_use_torch(bodyslam_${name})
  endif()
endfunction()

# Writes a generated file only when its content changes, so a reconfigure does not force the
# (minutes-long) rebuild of the precompiled header.
function(bodyslam_write_if_changed path content)
  if(EXISTS "${path}")
    file(READ "${path}" old)
    if(old STREQUAL content)
      return()
    endif()
  endif()
  file(WRITE "${path}" "${content}")
endfunction()

function(bodyslam_configure_pch_carrier carrier)
  target_link_libraries(${carrier} PUBLIC "${TORCH_LIBRARIES}")
  target_compile_options(${carrier} PRIVATE -Wno-unused-parameter -Wno-sign-compare)
  target_precompile_headers(${carrier} PRIVATE <torch/torch.h>)
endfunction()

# Links torch into a target and reuses one precompiled header of <torch/torch.h>. Libraries
# (-fPIC) and executables (-fPIE) need separately built headers, so there are two carriers.
function(bodyslam_use_torch target)
  target_link_libraries(${target} PUBLIC "${TORCH_LIBRARIES}")
  target_compile_options(${target} PRIVATE -Wno-unused-parameter -Wno-sign-compare)
  get_target_property(_type ${target} TYPE)
  if(_type STREQUAL "EXECUTABLE")
    set(carrier bodyslam_torch_pch_exe)
    if(NOT TARGET ${carrier})
      bodyslam_write_if_changed("${PROJECT_BINARY_DIR}/torch_pch_exe.cc" "int main() { return 0; }\n")
      add_executable(${carrier} EXCLUDE_FROM_ALL "${PROJECT_BINARY_DIR}/torch_pch_exe.cc")
      bodyslam_configure_pch_carrier(${carrier})
    endif()
  else()
    set(carrier bodyslam_torch_pch)
    if(NOT TARGET ${carrier})
      bodyslam_write_if_changed("${PROJECT_BINARY_DIR}/torch_pch.cc" "// precompiled-header carrier\n")
      add_library(${carrier} STATIC "${PROJECT_BINARY_DIR}/torch_pch.cc")
      bodyslam_configure_pch_carrier(${carrier})
    endif()
  endif()
  target_precompile_headers(${target} REUSE_FROM ${carrier})
  add_dependencies(${target} ${carrier})
endfunction()

# bodyslam_add_test(MODULE [PART name] SOURCES a_test.cc ... DEPS lib1 ... [TORCH])
#   A GoogleTest executable (test_<MODULE>[_<PART>]), its tests registered as
#   "<MODULE>.<Suite>.<Name>" so `ctest -R <MODULE>` selects them. PART lets one module have
#   several executables (e.g. slam's tsdf and filter parts).
function(bodyslam_add_test module)
  cmake_parse_arguments(ARG "TORCH" "PART" "SOURCES;DEPS" ${ARGN})
  set(target test_${module})
  if(ARG_PART)
    set(target test_${module}_${ARG_PART})
  endif()
  add_executable(${target} ${ARG_SOURCES})
  target_link_libraries(${target} PRIVATE ${ARG_DEPS} bodyslam_test_support GTest::gtest)
  target_compile_definitions(${target} PRIVATE
    BODYSLAM_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
    BODYSLAM_BINARY_DIR="${PROJECT_BINARY_DIR}")
  if(ARG_TORCH)
    bodyslam_use_torch(${target})
  endif()
  gtest_discover_tests(${target} TEST_PREFIX "${module}." DISCOVERY_TIMEOUT 120
                       WORKING_DIRECTORY "${PROJECT_BINARY_DIR}")
endfunction()
