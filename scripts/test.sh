#!/usr/bin/env bash
# Installs what is missing, configures, builds and runs every test (CTest + GoogleTest).
#   scripts/test.sh              Release build in build/
#   scripts/test.sh --sanitize   ASan + UBSan build in build-asan/
#   scripts/test.sh -R zoe       extra arguments go to ctest (here: only the ZoeDepth tests)
set -euo pipefail
source "$(dirname "${BASH_SOURCE[0]}")/common.sh"

build_dir="$BODYSLAM_ROOT/build"
cmake_args=()
if [ "${1:-}" = "--sanitize" ]; then
  shift
  build_dir="$BODYSLAM_ROOT/build-asan"
  cmake_args+=(-DBODYSLAM_SANITIZE=ON -DCMAKE_BUILD_TYPE=RelWithDebInfo)
fi

bodyslam_install_missing
bodyslam_build "$build_dir" "${cmake_args[@]}"

echo "== running tests"
# Leaks are checked; the suppressions are third-party leaks only (scripts/lsan.supp says which).
export ASAN_OPTIONS="${ASAN_OPTIONS:-detect_leaks=1}"
export LSAN_OPTIONS="${LSAN_OPTIONS:-suppressions=$BODYSLAM_ROOT/scripts/lsan.supp:print_suppressions=0}"
export UBSAN_OPTIONS="${UBSAN_OPTIONS:-print_stacktrace=1:halt_on_error=1}"
# OpenCV's gphoto2 camera backend (tried when FFmpeg cannot open a video) leaks in libgphoto2.
export OPENCV_VIDEOIO_PRIORITY_GPHOTO2=0
cd "$build_dir"
ctest --output-on-failure -j "$(nproc 2>/dev/null || echo 2)" --timeout 900 "$@"
