set(_map_test_sources block_hash_test.cc marching_cubes_test.cc tsdf_volume_test.cc preview_test.cc)
set(_map_test_deps bodyslam::slam_map)
# The ground-truth comparison needs the synthetic renderer (module sim).
if(TARGET bodyslam::sim)
  list(APPEND _map_test_sources tsdf_synth_test.cc)
  list(APPEND _map_test_deps bodyslam::sim)
endif()
bodyslam_add_test(slam PART map SOURCES ${_map_test_sources} DEPS ${_map_test_deps})
