#!/usr/bin/env bash
# SPDX-License-Identifier: MIT
# The test suite: installs what is missing, checks the single header is fresh, then builds and
# runs the tests of each configuration of CMakePresets.json (warnings are errors in all of them):
#     scripts/test.sh              all of them, in this order
#     scripts/test.sh NAME...      the named ones (each preset also works by hand:
#                                  cmake --preset NAME && cmake --build --preset NAME && ctest --preset NAME)
#     scripts/test.sh quick        gcc alone, without its .deb
#   gcc       gcc -O2 -march=native        everything (library, tool with Open MPI, tests, examples, the
#                                          OpenCV interop test and example), every test, the tool's
#                                          train and eval under mpirun -np 2 and 3 against one process,
#                                          the CLI's usage texts checked (PRODEB_CLI_CHECK_USAGE); gcc's
#                                          front end on the benchmarks; the .deb of this build installed,
#                                          run and removed
#   aarch64   gcc aarch64 (NEON), cross-   the core suites, the CLI's quick tests, the demo scene's
#             compiled, under qemu-user    results against the gcc build's tool
#   asan      clang ASan + UBSan -O1       the whole unit suite; every libFuzzer harness for 30 s from
#                                          its seeds and corpus; clang's front end (its warnings) on the
#                                          CLI, benchmarks and examples
#   tsan      clang ThreadSanitizer -O1    the tests that share one model between threads
#   portable  gcc -march=x86-64            the suites whose code differs per instruction set, on the
#                                          SSE2 kernels and on the scalar fallback (no xsimd)
# Compile time decides the run's length (the library is header-only and template-heavy): the gcc
# suites are unity builds, the sanitizer builds one translation unit a file (clang's time grows
# faster than the batch), and the aarch64 and asan test runs and the fuzzing overlap the next
# configurations' compiles. ccache is used when installed.
set -euo pipefail
cd "$(dirname "$0")/.."
all=(gcc aarch64 asan tsan portable)
quick=0
if [ "$#" = 0 ]; then
  set -- "${all[@]}"
elif [ "$1" = quick ] && [ "$#" = 1 ]; then
  quick=1
  set -- gcc
fi
for name in "$@"; do
  [[ " ${all[*]} " == *" $name "* ]] || { echo "test.sh: no configuration '$name' (the configurations: ${all[*]}, or quick)" >&2; exit 2; }
done
scripts/install_deps.sh test  # and scripts/check_programs.sh test: every program the run calls, from its package
jobs=$(nproc 2>/dev/null || echo 2)
python3 scripts/amalgamate.py --check
launcher=()
if command -v ccache >/dev/null; then launcher=(-DCMAKE_CXX_COMPILER_LAUNCHER=ccache); fi

build_preset() {
  # build_preset NAME [cmake --build args...]: configure and build a configuration
  local name=$1 start=$SECONDS; shift
  echo "=== $name" >&2
  cmake --preset "$name" "${launcher[@]}" >/dev/null
  cmake --build --preset "$name" -j"$jobs" "$@"
  echo "=== $name: built in $((SECONDS - start)) s" >&2
}
test_preset() {
  local start=$SECONDS
  ctest --preset "$1"
  echo "=== $1: tests in $((SECONDS - start)) s" >&2
}
# Background work (a test run leaves a core idle most of the time) runs beside the next
# configuration's compile; finish_background waits and reports, and a script that stops early
# (a later failure, Ctrl-C) kills it and shows what it printed.
background=()
in_background() {
  # in_background LABEL LOG command...
  local label=$1 log=$2; shift 2
  echo "=== $label: runs beside the next configuration" >&2
  ("$@") >"$log" 2>&1 </dev/null &
  background+=("$label:$log:$!")
}
stop_background() {
  local entry pid
  for entry in "${background[@]}"; do
    pid=${entry##*:}
    kill "$pid" 2>/dev/null || true
    wait "$pid" 2>/dev/null || true
    echo "=== ${entry%%:*}: stopped early; its output so far:" >&2
    entry=${entry%:*}
    cat "${entry#*:}" >&2 || true
  done
}
trap 'stop_background' EXIT
trap 'exit 130' INT TERM
finish_background() {
  local failed=0 entry
  for entry in "${background[@]}"; do
    local status=0 pid=${entry##*:} rest=${entry%:*}
    wait "$pid" || status=$?
    echo "=== ${rest%%:*}" >&2
    cat "${rest#*:}"
    [ "$status" = 0 ] || { echo "=== ${rest%%:*}: FAILED (exit $status)" >&2; failed=1; }
  done
  background=()
  return $failed
}

run_gcc() {
  build_preset gcc
  test_preset gcc
  # The benchmarks, which no test runs, get gcc's front end only (a tenth of compiling them).
  python3 scripts/syntax_check.py build-test-gcc benchmarks/
  [ "$quick" = 1 ] && return
  # The Debian package of that build: cpack, dpkg -i, the installed tool run from elsewhere, dpkg -r.
  scripts/test_deb.sh build-test-gcc
}
run_aarch64() {
  # cli_matches_reference compares this tool's results with the gcc build's.
  if [ ! -x build-test-gcc/tools/prodeb ]; then build_preset gcc --target prodeb_cli; fi
  build_preset aarch64
  in_background "aarch64 tests" build-test-aarch64/ctest-output.log ctest --preset aarch64
}
run_asan() {
  build_preset asan
  in_background "asan tests" build-test-asan/ctest-output.log ctest --preset asan
  in_background "fuzzing (asan harnesses, 30 s each)" build-test-asan/fuzz-output.log scripts/fuzz.sh --build-dir build-test-asan 30
  # Clang's warnings on what this configuration does not compile (front-end warnings, as -Wall
  # -Wextra -Wpedantic are).
  local start=$SECONDS
  python3 scripts/syntax_check.py build-test-asan /tools/ /benchmarks/ /examples/
  echo "=== asan: clang front end on the tool, benchmarks and examples in $((SECONDS - start)) s" >&2
}
run_tsan() {
  build_preset tsan
  test_preset tsan
}
run_portable() {
  build_preset portable
  test_preset portable
}
for name in "$@"; do "run_$name"; done
finish_background
echo "all test configurations passed: $* (${SECONDS} s)" >&2
