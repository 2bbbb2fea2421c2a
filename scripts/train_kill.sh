#!/usr/bin/env bash
# SPDX-License-Identifier: MIT
# More SIGKILL trials of crash-safe training than the test suite's 10 (tests/cli/train_kill_test.py):
#     scripts/train_kill.sh [TRIALS] [SEED]      (default 50 trials, seed 1; needs a built tool)
# Uses build/tools/prodeb (scripts/setup.sh builds it) and the sample images of examples/data.
set -euo pipefail
cd "$(dirname "$0")/.."
exe=${PRODEB_EXE:-build/tools/prodeb}
[ -x "$exe" ] || { echo "train_kill.sh: $exe not found: run scripts/setup.sh first (or set PRODEB_EXE)" >&2; exit 2; }
exec python3 tests/cli/train_kill_test.py "$exe" examples/data build/train_kill --trials "${1:-50}" --seed "${2:-1}"
