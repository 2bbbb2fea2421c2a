#!/usr/bin/env bash
# The whole test suite: installs what is missing, checks the single header is fresh, then
# builds and runs the tests in these configurations (warnings are errors in all of them):
#   gcc   Release -march=native           everything (tools, examples, the OpenCV interop test and
#                                         example; the benchmarks, which no test runs, get gcc's
#                                         front-end check only), every test; the CLI checks its usage
#                                         texts (PRODEB_CLI_CHECK_USAGE); then the .deb of that build
#                                         is installed, run and removed
#   gcc   aarch64 (NEON), cross-compiled  the core suites, the CLI's quick tests and the embedded
#         and run under qemu-user         example; the demo scene's results against the gcc build's
#   clang ASan+UBSan -march=native        the whole unit suite
#   clang libFuzzer + ASan + UBSan        every fuzz harness for 30 s (scripts/fuzz.sh 30)
#   clang -fsyntax-only                   clang's warnings on the CLI, benchmarks and examples
#   clang ThreadSanitizer -march=native   the concurrency tests (one model, many threads)
#   gcc   -march=x86-64 (SSE2 kernels)    the suites whose code differs per instruction set
#   gcc   scalar fallback                 the same suites, PRODEB_FORCE_SCALAR
#   gcc   Open MPI (PRODEB_WITH_MPI)      the tool's train and eval under mpirun -np 2 and 3 against one process
# Compile time decides the run's length (the library is header-only and template-heavy): the gcc
# suites are unity builds (they halve gcc's build), the clang sanitizer builds are not (clang with
# ASan takes superlinear time on a unity batch: 1866 s against 1289 s of CPU for the files one by
# one), the sanitizer builds use -O1 (their own recommendation) and the gcc configurations -O2, and
# the aarch64 and ASan test runs overlap the next configurations' compiles, so that the whole run
# stays within CI's time.
# `scripts/test.sh quick` runs only the first.
set -euo pipefail
cd "$(dirname "$0")/.."
scripts/install_deps.sh test  # and scripts/check_programs.sh test: every program the run calls, from its package
jobs=$(nproc 2>/dev/null || echo 2)
python3 scripts/amalgamate.py --check

build_config() {
  # build_config DIR TARGETS cmake-args...
  local dir=$1 targets=$2; shift 2
  echo "=== $dir: $*" >&2
  cmake -S . -B "$dir" -DPRODEB_WERROR=ON "$@" >/dev/null
  if [ "$targets" = all ]; then
    cmake --build "$dir" -j"$jobs"
  else
    cmake --build "$dir" -j"$jobs" --target $targets
  fi
}
run_config() {
  # run_config DIR TARGETS CTEST_REGEX cmake-args...: build, then run the tests
  local dir=$1 targets=$2 regex=$3 start=$SECONDS; shift 3
  build_config "$dir" "$targets" "$@"
  (cd "$dir" && ctest --output-on-failure -j1 --timeout 900 -R "$regex")
  echo "=== $dir: $((SECONDS - start)) s" >&2
}
# run_config_overlapped: the same, but the tests run in the background while the next configuration
# compiles (a test run leaves a core idle most of the time); finish_overlapped waits and reports, and
# a script that stops early (a later failure, Ctrl-C) kills them and shows what they printed.
overlapped=()
run_config_overlapped() {
  local dir=$1 targets=$2 regex=$3 start=$SECONDS; shift 3
  build_config "$dir" "$targets" "$@"
  echo "=== $dir: built in $((SECONDS - start)) s; its tests run beside the next configuration" >&2
  (cd "$dir" && exec ctest --output-on-failure -j1 --timeout 900 -R "$regex") >"$dir/ctest-output.log" 2>&1 </dev/null &
  overlapped+=("$dir:$!")
}
stop_overlapped() {
  local entry
  for entry in "${overlapped[@]}"; do
    kill "${entry##*:}" 2>/dev/null || true
    wait "${entry##*:}" 2>/dev/null || true
    echo "=== ${entry%%:*}: tests stopped early; their output so far:" >&2
    cat "${entry%%:*}/ctest-output.log" >&2 || true
  done
}
trap 'stop_overlapped' EXIT
trap 'exit 130' INT TERM
finish_overlapped() {
  local failed=0 entry
  for entry in "${overlapped[@]}"; do
    local status=0
    wait "${entry##*:}" || status=$?
    echo "=== ${entry%%:*}: tests" >&2
    cat "${entry%%:*}/ctest-output.log"
    [ "$status" = 0 ] || { echo "=== ${entry%%:*}: tests FAILED (ctest exit $status)" >&2; failed=1; }
  done
  overlapped=()
  return $failed
}
sanitizer_flags=(-DCMAKE_BUILD_TYPE=Debug "-DCMAKE_CXX_FLAGS_DEBUG=-O1 -g1" -DPRODEB_BUILD_BENCHMARKS=OFF -DPRODEB_BUILD_EXAMPLES=OFF)
core_flags=(-DCMAKE_BUILD_TYPE=Release "-DCMAKE_CXX_FLAGS_RELEASE=-O2 -DNDEBUG" -DPRODEB_BUILD_EXTRA_TESTS=ON
  -DPRODEB_BUILD_BENCHMARKS=OFF -DPRODEB_BUILD_EXAMPLES=OFF -DPRODEB_BUILD_TOOLS=OFF)

# Everything (library, tools, tests, examples), every test; the benchmarks are configured but
# compiled only by gcc's front end (-fsyntax-only with -Werror): compiling them took a third of
# this configuration's time, and their code paths are compiled in the suites and the tool anyway.
run_config build-test-gcc-native all '^(unit|unit_single_header|unit_opencv|compile_fail_channel_mismatch|compile_ok_channel_control|install_and_consume|cli_.*|example_.*)$' \
  -DCMAKE_BUILD_TYPE=Release "-DCMAKE_CXX_FLAGS_RELEASE=-O2 -DNDEBUG" -DCMAKE_CXX_COMPILER=g++ -DPRODEB_MARCH=native -DPRODEB_OPENCV=ON \
  -DPRODEB_BENCHMARKS_IN_ALL=OFF -DCMAKE_EXPORT_COMPILE_COMMANDS=ON "-DCMAKE_CXX_FLAGS=-DPRODEB_CLI_CHECK_USAGE"
start=$SECONDS
python3 scripts/syntax_check.py build-test-gcc-native benchmarks/
echo "=== build-test-gcc-native benchmarks (syntax): $((SECONDS - start)) s" >&2
if [ "${1:-}" = "quick" ]; then exit 0; fi
# The Debian package of that build: cpack, dpkg -i, the installed tool run from elsewhere, dpkg -r.
start=$SECONDS
scripts/test_deb.sh build-test-gcc-native
echo "=== build-test-gcc-native .deb: $((SECONDS - start)) s" >&2
# aarch64 with NEON kernels (docs/embedded.md), cross-compiled, its tests under qemu-user: the core
# suites (every kernel against its reference), the tool's self-check and error contract, and
# cli_matches_reference: the demo scene through this tool and the gcc build's, R, P and F(P)
# compared. The tool's other tests and the embedded example (no threads, one width: 168 s under
# qemu, the same NEON kernels) check code that is the same on every instruction set and run
# natively above, so only the commands these tests run are compiled (PRODEB_CLI_COMMANDS).
run_config_overlapped build-test-aarch64 "prodeb_tests_core prodeb_cli" '^(unit_core|cli_(version|selfcheck|missing_file|usage_error|matches_reference))$' \
  -DCMAKE_TOOLCHAIN_FILE=cmake/toolchain-aarch64-linux-gnu.cmake -DPRODEB_MARCH=armv8-a "${core_flags[@]}" \
  -DPRODEB_BUILD_TOOLS=ON -DPRODEB_CLI_COMMANDS=compensate,project,selfcheck -DPRODEB_BUILD_EXAMPLES=ON \
  "-DPRODEB_REFERENCE_CLI=$PWD/build-test-gcc-native/tools/prodeb"
# AddressSanitizer + UBSan (clang: half gcc's compile time with the sanitizers) on the whole unit suite.
run_config_overlapped build-test-clang-asan prodeb_tests '^unit$' -DCMAKE_CXX_COMPILER=clang++ -DPRODEB_MARCH=native \
  -DPRODEB_SANITIZE=ON -DPRODEB_BUILD_TOOLS=OFF -DPRODEB_UNITY_BUILD=OFF "${sanitizer_flags[@]}"
# libFuzzer harnesses (clang, ASan + UBSan; docs/robustness.md): each runs 30 s from its seeds beside
# the next configurations; a crash fails the run (its input is kept in build-fuzz/crashes/).
start=$SECONDS
scripts/fuzz.sh --build-only
echo "=== build-fuzz: built in $((SECONDS - start)) s; the harnesses run beside the next configuration" >&2
(exec scripts/fuzz.sh 30) >build-fuzz/ctest-output.log 2>&1 </dev/null &
overlapped+=("build-fuzz:$!")
# Clang's warnings on the rest (the front end's: -Wall -Wextra -Wpedantic are front-end warnings).
start=$SECONDS
echo "=== build-test-clang-syntax" >&2
cmake -S . -B build-test-clang-syntax -DPRODEB_WERROR=ON -DCMAKE_CXX_COMPILER=clang++ -DPRODEB_MARCH=native \
  -DPRODEB_BUILD_TESTS=OFF -DCMAKE_EXPORT_COMPILE_COMMANDS=ON >/dev/null
python3 scripts/syntax_check.py build-test-clang-syntax
echo "=== build-test-clang-syntax: $((SECONDS - start)) s" >&2
# ThreadSanitizer (clang) on the tests that share one model between threads.
run_config build-test-tsan prodeb_tests_concurrency '^unit_concurrency$' -DCMAKE_CXX_COMPILER=clang++ -DPRODEB_MARCH=native \
  -DPRODEB_SANITIZE_THREAD=ON -DPRODEB_BUILD_EXTRA_TESTS=ON -DPRODEB_BUILD_TOOLS=OFF -DPRODEB_UNITY_BUILD=OFF "${sanitizer_flags[@]}"
# Baseline x86-64 (SSE2 kernels) and the scalar fallback (no xsimd) on the core suites.
run_config build-test-x86-64 prodeb_tests_core '^unit_core$' -DCMAKE_CXX_COMPILER=g++ -DPRODEB_MARCH=x86-64 "${core_flags[@]}"
run_config build-test-scalar prodeb_tests_core '^unit_core$' -DCMAKE_CXX_COMPILER=g++ -DPRODEB_MARCH=x86-64 \
  -DPRODEB_FORCE_SCALAR=ON "${core_flags[@]}"
# Data-parallel training over MPI (issue 13): only the commands its test runs are compiled, and the
# exchange benchmark (which no test runs: compiled only).
run_config build-test-mpi "prodeb_cli bench_gradient_exchange" '^cli_mpi$' -DCMAKE_CXX_COMPILER=g++ -DCMAKE_BUILD_TYPE=Release \
  "-DCMAKE_CXX_FLAGS_RELEASE=-O2 -DNDEBUG" -DPRODEB_MARCH=native -DPRODEB_WITH_MPI=ON -DPRODEB_CLI_COMMANDS=train,eval,selfcheck \
  -DPRODEB_BENCHMARKS_IN_ALL=OFF -DPRODEB_BUILD_EXAMPLES=OFF -DPRODEB_OPENCV=OFF
finish_overlapped
echo "all test configurations passed (${SECONDS} s)" >&2
