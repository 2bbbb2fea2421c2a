#!/usr/bin/env bash
# Set-up + main job: installs what is missing, builds everything (Release, this machine's
# instruction set) into build/, and runs the main job.
set -euo pipefail
cd "$(dirname "$0")/.."
scripts/install_deps.sh
jobs=$(nproc 2>/dev/null || echo 2)
cmake -S . -B build -DCMAKE_BUILD_TYPE=Release
cmake --build build -j"$jobs"
echo
if build/tools/prodeb --help | grep -q '^  demo '; then
  build/tools/prodeb demo
else
  build/tools/prodeb selfcheck
fi
