#!/usr/bin/env bash
# Builds the libFuzzer targets of fuzz/ with clang + ASan + UBSan (every library instrumented
# with -fsanitize=fuzzer-no-link) in build-fuzz/ and runs each one for SECONDS (default 300) on a
# working copy of its seed corpus (fuzz/corpus/<name>/ -> build-fuzz/corpus/<name>/).
#   scripts/fuzz.sh              every target, 300 s each
#   scripts/fuzz.sh 60           every target, 60 s each
#   scripts/fuzz.sh 60 config    only fuzz_config (names: checkpoint pickle config trajectory image)
# Crashes, leaks, timeouts (> 10 s for one input) and OOMs (> 2 GB) are written to
# build-fuzz/artifacts/<name>/ and make the script exit 1; the summary lists runs and coverage.
# Reproduce one: build-fuzz/fuzz/fuzz_<name> build-fuzz/artifacts/<name>/crash-...
set -euo pipefail
source "$(dirname "${BASH_SOURCE[0]}")/common.sh"

seconds="${1:-300}"
shift || true
targets=("$@")
[ ${#targets[@]} -gt 0 ] || targets=(checkpoint pickle config trajectory image)
build_dir="${BODYSLAM_FUZZ_BUILD:-$BODYSLAM_ROOT/build-fuzz}"
jobs="${BODYSLAM_JOBS:-$(nproc 2>/dev/null || echo 2)}"

command -v clang++ >/dev/null || bodyslam_install_missing clang
ls /usr/lib/llvm-*/lib/clang/*/lib/linux/libclang_rt.fuzzer-x86_64.a >/dev/null 2>&1 ||
  bodyslam_install_missing "libclang-rt-$(clang++ --version | sed -n 's/.*version \([0-9]*\).*/\1/p' | head -1)-dev"

flags="-fsanitize=address,undefined,fuzzer-no-link -fno-sanitize-recover=undefined -fno-omit-frame-pointer -g"
# Adds fuzz/ itself while the top-level CMakeLists.txt does not (a no-op once it does).
extra=("-DCMAKE_PROJECT_INCLUDE=$BODYSLAM_ROOT/fuzz/defer_include.cmake")
if [ ! -f "$build_dir/CMakeCache.txt" ]; then
  echo "== configuring $build_dir (clang, ASan + UBSan + libFuzzer)"
  cmake -S "$BODYSLAM_ROOT" -B "$build_dir" -DCMAKE_BUILD_TYPE=RelWithDebInfo \
    -DCMAKE_C_COMPILER=clang -DCMAKE_CXX_COMPILER=clang++ \
    "-DCMAKE_CXX_FLAGS=$flags" "-DCMAKE_EXE_LINKER_FLAGS=-fsanitize=address,undefined" \
    -DBODYSLAM_FUZZ=ON -DBODYSLAM_BUILD_TESTS=OFF "-DBODYSLAM_MODULES=core;geometry;io;models" \
    "${extra[@]}" >/dev/null
fi
fuzzers=()
for t in "${targets[@]}"; do fuzzers+=("fuzz_$t"); done
echo "== building ${fuzzers[*]} ($jobs jobs)"
cmake --build "$build_dir" -j "$jobs" --target "${fuzzers[@]}"

export ASAN_OPTIONS="${ASAN_OPTIONS:-detect_leaks=1:allocator_may_return_null=1}"
export UBSAN_OPTIONS="${UBSAN_OPTIONS:-print_stacktrace=1:halt_on_error=1}"
# LibTorch's own leak on corrupt zips (see the file) is not ours.
export LSAN_OPTIONS="${LSAN_OPTIONS:-suppressions=$BODYSLAM_ROOT/scripts/lsan.supp:print_suppressions=0}"
status=0
summary=()
for t in "${targets[@]}"; do
  corpus="$build_dir/corpus/$t"
  artifacts="$build_dir/artifacts/$t"
  mkdir -p "$corpus" "$artifacts"
  cp -n "$BODYSLAM_ROOT/fuzz/corpus/$t/"* "$corpus/" 2>/dev/null || true
  log="$build_dir/fuzz_$t.log"
  echo "== fuzz_$t for ${seconds} s (log: $log)"
  set +e
  "$build_dir/fuzz/fuzz_$t" -max_total_time="$seconds" -timeout=10 -rss_limit_mb=2048 \
    -max_len=65536 -print_final_stats=1 -artifact_prefix="$artifacts/" "$corpus" >"$log" 2>&1
  rc=$?
  set -e
  runs=$(sed -n 's/^stat::number_of_executed_units: *//p' "$log" | tail -1)
  cov=$(grep -o 'cov: [0-9]*' "$log" | tail -1 | cut -d' ' -f2)
  found=$(ls "$artifacts" | wc -l)
  if [ "$rc" -ne 0 ] || [ "$found" -ne 0 ]; then
    status=1
    summary+=("fuzz_$t: FAILED (exit $rc, ${runs:-?} runs, cov ${cov:-?}, artifacts in $artifacts)")
    grep -m3 -E 'ERROR: (AddressSanitizer|LeakSanitizer|libFuzzer)|runtime error|SUMMARY' "$log" || true
  else
    summary+=("fuzz_$t: ok, ${seconds} s, ${runs:-?} runs, cov ${cov:-?}, corpus $(ls "$corpus" | wc -l) inputs")
  fi
done
echo "== summary"
printf '  %s\n' "${summary[@]}"
exit $status
