#!/usr/bin/env bash
# SPDX-License-Identifier: MIT
# Set-up + main job: installs what is missing, builds the command-line tool (Release, this
# machine's instruction set) into build/, and runs the main job. Tests, benchmarks and examples
# are built by scripts/test.sh (or by a plain `cmake --build build`).
set -euo pipefail
cd "$(dirname "$0")/.."
scripts/install_deps.sh
jobs=$(nproc 2>/dev/null || echo 2)
# -O2: as fast as -O3 for prodeb's kernels (docs/benchmarks.md) and a fifth quicker to compile.
cmake -S . -B build -DCMAKE_BUILD_TYPE=Release "-DCMAKE_CXX_FLAGS_RELEASE=-O2 -DNDEBUG"
cmake --build build -j"$jobs" --target prodeb_cli
echo
if build/tools/prodeb --help | grep -q '^  demo '; then
  build/tools/prodeb demo
else
  build/tools/prodeb selfcheck
fi
