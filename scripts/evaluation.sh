#!/usr/bin/env bash
# SPDX-License-Identifier: MIT
# Regenerates the measurements of docs/evaluation.md (CSV and SVG under docs/eval/, the markdown
# tables on stdout): every method side by side on procedural and on real depth maps, the shipped
# model under every blur family, network + refinement against a cold Zhang-Nayar start, and the
# colour modes against each other (without and with colour mixing and chromatic defocus).
#   scripts/evaluation.sh [C8_MODEL]   (C8_MODEL: the c8_ssim.pdnm of scripts/table2.sh, default
#                                       table2-runs/c8_ssim.pdnm; about 25 minutes on 2 cores, run it
#                                       on a quiet machine: the tables quote run times)
set -euo pipefail
cd "$(dirname "$0")/.."
c8=${1:-table2-runs/c8_ssim.pdnm}
prodeb=build/tools/prodeb
[ -x "$prodeb" ] || { echo "build the tool first: scripts/setup.sh" >&2; exit 1; }
[ -f "$c8" ] || { echo "no C=8 model '$c8': run scripts/table2.sh first" >&2; exit 1; }
data=../shared/data
mkdir -p docs/eval
run() { echo "\$ prodeb eval $*" >&2; "$prodeb" eval "$@"; }
echo "## procedural depth maps"
run --images "$data/images" --max-images 6 --depths procedural --procedural 1 --models "$c8" \
  --threads-list 1,2 --repeats 3 --csv docs/eval/procedural_256.csv --plot docs/eval/procedural_256.svg
echo "## validation split"
run --images "$data/images" --depths "$data/depth" --split validation \
  --methods none,zhang-nayar,wiener,upper-limit,closed-form,prodebnet --models "$c8" \
  --threads-list 1,2 --repeats 3 --csv docs/eval/validation_256.csv
echo "## blur families"
run --images "$data/images" --depths "$data/depth" --split validation \
  --methods none,zhang-nayar,prodebnet --blur gauss,pillbox,anisotropic,subsurface,mixture \
  --threads-list 2 --repeats 1 --no-calibration --csv docs/eval/families_256.csv
echo "## network + refinement"
run --images "$data/images" --depths "$data/depth" --split validation --focus-values median \
  --methods none,zhang-nayar,upper-limit,prodebnet,prodebnet+zn --threads-list 2 --repeats 1 --no-calibration \
  --csv docs/eval/refinement_256.csv --plot docs/eval/refinement_256.svg
echo "## colour modes"
run --images "$data/images" --depths "$data/depth" --split validation --focus-values median \
  --methods none,zhang-nayar,wiener,prodebnet --colour luma,per-channel,grey --threads-list 1 --repeats 1 \
  --csv docs/eval/colour_256.csv
echo "## colour modes, with colour mixing and chromatic defocus"
run --images "$data/images" --depths "$data/depth" --split validation --focus-values median \
  --methods none,zhang-nayar,wiener,prodebnet --colour luma,per-channel --threads-list 1 --repeats 1 \
  --colour-mixing 0.9,0.08,0.02,0.05,0.85,0.1,0.01,0.12,0.87 --channel-blur 0.8,1,1.3 \
  --csv docs/eval/colour_mixing_256.csv
