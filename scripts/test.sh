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
export ASAN_OPTIONS="${ASAN_OPTIONS:-detect_leaks=0}"
cd "$build_dir"
ctest --output-on-failure -j "$(nproc 2>/dev/null || echo 2)" --timeout 900 "$@"
