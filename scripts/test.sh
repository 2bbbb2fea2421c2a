#!/usr/bin/env bash
# The whole test suite: installs what is missing, checks the single header is fresh, then
# builds and runs every test in five configurations (warnings are errors in all of them):
#   gcc   Release -march=native            (AVX-512 here)
#   clang Release -march=x86-64            (SSE2)
#   gcc   ASan+UBSan -march=native
#   clang ThreadSanitizer -march=native    the concurrency tests (one model, many threads)
#   gcc   scalar fallback (PRODEB_FORCE_SCALAR), core suites
# `scripts/test.sh quick` runs only the first.
set -euo pipefail
cd "$(dirname "$0")/.."
scripts/install_deps.sh
jobs=$(nproc 2>/dev/null || echo 2)
python3 scripts/amalgamate.py --check

run_config() {
  # run_config DIR TARGETS CTEST_REGEX cmake-args...
  local dir=$1 targets=$2 regex=$3; shift 3
  echo "=== $dir: $*" >&2
  cmake -S . -B "$dir" -DPRODEB_WERROR=ON "$@" >/dev/null
  if [ "$targets" = all ]; then
    cmake --build "$dir" -j"$jobs"
  else
    cmake --build "$dir" -j"$jobs" --target $targets
  fi
  (cd "$dir" && ctest --output-on-failure -j1 --timeout 900 -R "$regex")
}

# Everything (library, tools, tests, benchmarks, examples), every test.
run_config build-test-gcc-native all '^(unit|unit_single_header|compile_fail_channel_mismatch|compile_ok_channel_control|install_and_consume)$' -DCMAKE_BUILD_TYPE=Release -DCMAKE_CXX_COMPILER=g++ -DPRODEB_MARCH=native
if [ "${1:-}" = "quick" ]; then exit 0; fi
# Clang, baseline x86-64 (SSE2 kernels): the CLI and the whole unit suite.
run_config build-test-clang-x86-64 'prodeb_tests prodeb_cli' '^unit$' -DCMAKE_BUILD_TYPE=Release -DCMAKE_CXX_COMPILER=clang++ \
  -DPRODEB_MARCH=x86-64 -DPRODEB_BUILD_BENCHMARKS=OFF -DPRODEB_BUILD_EXAMPLES=OFF
# AddressSanitizer + UBSan on the unit tests (AVX-512 kernels).
run_config build-test-asan prodeb_tests '^unit$' -DCMAKE_BUILD_TYPE=RelWithDebInfo -DCMAKE_CXX_COMPILER=g++ -DPRODEB_MARCH=native \
  -DPRODEB_SANITIZE=ON -DPRODEB_BUILD_BENCHMARKS=OFF -DPRODEB_BUILD_EXAMPLES=OFF -DPRODEB_BUILD_TOOLS=OFF
# ThreadSanitizer (clang) on the tests that share one model between threads.
run_config build-test-tsan prodeb_tests_concurrency '^unit_concurrency$' -DCMAKE_BUILD_TYPE=RelWithDebInfo -DCMAKE_CXX_COMPILER=clang++ \
  -DPRODEB_MARCH=native -DPRODEB_SANITIZE_THREAD=ON -DPRODEB_BUILD_EXTRA_TESTS=ON -DPRODEB_BUILD_BENCHMARKS=OFF -DPRODEB_BUILD_EXAMPLES=OFF \
  -DPRODEB_BUILD_TOOLS=OFF
# The scalar fallback (no xsimd) on the core suites.
run_config build-test-scalar prodeb_tests_core '^unit_core$' -DCMAKE_BUILD_TYPE=Release -DCMAKE_CXX_COMPILER=g++ -DPRODEB_MARCH=x86-64 \
  -DPRODEB_FORCE_SCALAR=ON -DPRODEB_BUILD_EXTRA_TESTS=ON -DPRODEB_BUILD_BENCHMARKS=OFF -DPRODEB_BUILD_EXAMPLES=OFF -DPRODEB_BUILD_TOOLS=OFF
echo "all test configurations passed" >&2
