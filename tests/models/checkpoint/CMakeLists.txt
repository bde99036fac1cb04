bodyslam_add_test(checkpoint SOURCES state_dict_reader_test.cc DEPS bodyslam::checkpoint TORCH)
