# cyclevo: the CycleVO networks (encoder, pose tail, conditioning, decoder, generator, PatchGAN)
# and losses in LibTorch. options.h is torch-free (config, CLI and docs include it).
bodyslam_add_library(cyclevo
  SOURCES options.cc networks.cc dense_flow.cc dense_flow_kernel.cc losses.cc fast_layers.cc winograd_conv.cc
  DEPS bodyslam::core bodyslam::geometry_torch TORCH)
# fast_layers.cc runs at::parallel_for (OpenMP in LibTorch's headers) and `omp simd` loops: it
# needs -fopenmp, which the shared precompiled header was not built with.
set_source_files_properties(fast_layers.cc PROPERTIES COMPILE_OPTIONS "-fopenmp"
                            SKIP_PRECOMPILE_HEADERS ON)
# Link libgomp itself (LibTorch's own OpenMP runtime) without giving every file -fopenmp.
find_package(OpenMP REQUIRED COMPONENTS CXX)
target_link_libraries(bodyslam_cyclevo PRIVATE ${OpenMP_CXX_LIBRARIES})
# winograd_conv.cc asks oneDNN (Debian's libdnnl, the library LibTorch's CPU convolutions run on)
# for its Winograd convolution primitives.
# Found by header and library, not through dnnl-config.cmake: that one requires OpenCL's
# development files (Debian's build has a GPU runtime we do not use; dnnl.hpp does not need them).
find_path(DNNL_INCLUDE_DIR oneapi/dnnl/dnnl.hpp REQUIRED)
find_library(DNNL_LIBRARY NAMES dnnl REQUIRED)
target_include_directories(bodyslam_cyclevo SYSTEM PRIVATE ${DNNL_INCLUDE_DIR})
target_link_libraries(bodyslam_cyclevo PRIVATE ${DNNL_LIBRARY})
