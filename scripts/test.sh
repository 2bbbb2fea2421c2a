#!/usr/bin/env bash
# The whole test suite: installs what is missing, checks the single header is fresh, then
# builds and runs every test in four configurations (warnings are errors in all of them):
#   gcc   Release -march=native            (AVX-512 here)
#   clang Release -march=x86-64            (SSE2)
#   gcc   ASan+UBSan -march=native
#   gcc   scalar fallback (PRODEB_FORCE_SCALAR)
# `scripts/test.sh quick` runs only the first.
set -euo pipefail
cd "$(dirname "$0")/.."
scripts/install_deps.sh
jobs=$(nproc 2>/dev/null || echo 2)
python3 scripts/amalgamate.py --check

run_config() {
  local dir=$1; shift
  echo "=== $dir: $*" >&2
  cmake -S . -B "$dir" -DPRODEB_WERROR=ON "$@" >/dev/null
  cmake --build "$dir" -j"$jobs"
  (cd "$dir" && ctest --output-on-failure -j1 --timeout 900)
}

run_config build-test-gcc-native -DCMAKE_BUILD_TYPE=Release -DCMAKE_CXX_COMPILER=g++ -DPRODEB_MARCH=native
if [ "${1:-}" = "quick" ]; then exit 0; fi
run_config build-test-clang-x86-64 -DCMAKE_BUILD_TYPE=Release -DCMAKE_CXX_COMPILER=clang++ -DPRODEB_MARCH=x86-64 \
  -DPRODEB_BUILD_BENCHMARKS=OFF -DPRODEB_BUILD_EXAMPLES=OFF
run_config build-test-asan -DCMAKE_BUILD_TYPE=RelWithDebInfo -DCMAKE_CXX_COMPILER=g++ -DPRODEB_MARCH=native -DPRODEB_SANITIZE=ON \
  -DPRODEB_BUILD_BENCHMARKS=OFF -DPRODEB_BUILD_EXAMPLES=OFF
run_config build-test-scalar -DCMAKE_BUILD_TYPE=Release -DCMAKE_CXX_COMPILER=g++ -DPRODEB_MARCH=x86-64 -DPRODEB_FORCE_SCALAR=ON \
  -DPRODEB_BUILD_BENCHMARKS=OFF -DPRODEB_BUILD_EXAMPLES=OFF
echo "all test configurations passed" >&2
