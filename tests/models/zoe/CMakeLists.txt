bodyslam_add_test(zoe SOURCES zoe_fixture_test.cc DEPS bodyslam::zoe nlohmann_json::nlohmann_json TORCH)
