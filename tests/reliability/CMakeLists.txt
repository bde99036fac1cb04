# reliability.*: issue 8 end to end. The interruption, bad-input and determinism tests run the real
# `bodyslam` binary of this build as a subprocess (kill -9 at random moments and mid-checkpoint,
# SIGTERM/SIGINT, a full disk, bad files with their messages checked); the fuzz regression tests
# call the parsers in-process with the inputs libFuzzer found (fuzz/, scripts/fuzz.sh).
bodyslam_add_test(reliability
  SOURCES subprocess.cc reliability_support.cc interruption_test.cc bad_input_test.cc
          fuzz_regression_test.cc
  DEPS bodyslam::io bodyslam::checkpoint bodyslam::core)
target_compile_definitions(test_reliability PRIVATE BODYSLAM_EXE="$<TARGET_FILE:bodyslam>")
add_dependencies(test_reliability bodyslam)
