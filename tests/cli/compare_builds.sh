#!/usr/bin/env bash
# SPDX-License-Identifier: MIT
# Runs the demo scene (the colour sample and its depth map) through two builds of the tool and
# compares the results (scripts/compare_pfm.py, tolerance 1e-4): R = F(T), the network's P
# (per channel) and F(P). For a cross build against the host's (docs/embedded.md).
#     compare_builds.sh REFERENCE_TOOL TOOL SOURCE_DIR WORK_DIR
set -euo pipefail
ref=$1 tool=$2 src=$3 work=$4
data=$src/examples/data
rm -rf "$work"
mkdir -p "$work/reference" "$work/build"
run_scene() {
  local exe=$1 out=$2
  "$exe" --version | sed -n 1,2p | tr '\n' ' '
  echo
  "$exe" project --image "$data/sample_colour.png" --depth "$data/sample_depth.png" --out "$out/R.pfm" >/dev/null
  "$exe" compensate --target "$data/sample_colour.png" --observed "$out/R.pfm" --out "$out/P.pfm" >/dev/null
  "$exe" project --image "$out/P.pfm" --depth "$data/sample_depth.png" --out "$out/projected_P.pfm" >/dev/null
}
run_scene "$ref" "$work/reference"
run_scene "$tool" "$work/build"
python3 "$src/scripts/compare_pfm.py" "$work/reference" "$work/build" --tolerance 1e-4
