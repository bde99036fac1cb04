bodyslam_add_test(zoe SOURCES zoe_fixture_test.cc DEPS bodyslam::zoe nlohmann_json::nlohmann_json TORCH)

# The Python peer (bench/zoe_peer.py, our own PyTorch implementation used by `bodyslam bench
# depth`) must reproduce the fixtures too: every set it implements (ZoeD_N, ZoeD_K) in
# $BODYSLAM_ZOE_FIXTURES or ../shared/fixtures/zoe. Skipped (exit 77) when /usr/bin/python3 has no
# torch or the fixtures are absent.
set(_zoe_python /usr/bin/python3)
if(EXISTS "${_zoe_python}")
  add_test(NAME zoe.PythonPeerMatchesFixture
           COMMAND "${_zoe_python}" "${PROJECT_SOURCE_DIR}/bench/zoe_peer.py"
                   --check-fixtures-default "${PROJECT_SOURCE_DIR}/../shared/fixtures/zoe"
                   --skip-code 77)
else()
  add_test(NAME zoe.PythonPeerMatchesFixture
           COMMAND "${CMAKE_COMMAND}" -E echo "skipped: ${_zoe_python} is absent")
  set_tests_properties(zoe.PythonPeerMatchesFixture PROPERTIES DISABLED TRUE)
endif()
set_tests_properties(zoe.PythonPeerMatchesFixture PROPERTIES SKIP_RETURN_CODE 77 TIMEOUT 300)
