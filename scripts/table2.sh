#!/usr/bin/env bash
# SPDX-License-Identifier: MIT
# The paper's Table 2 at small scale (docs/table2.md): ProDebNet trained with the six designs of the
# projection loss (SSIM, L1, L1+SSIM, each without and with the GAN term) on the same budget and
# seed, then evaluated on the held-out validation split.
#   scripts/table2.sh [OUTDIR]      (default table2-runs/; about 25 minutes on 2 cores)
set -euo pipefail
cd "$(dirname "$0")/.."
out=${1:-table2-runs}
mkdir -p "$out"
prodeb=build/tools/prodeb
[ -x "$prodeb" ] || { echo "build the tool first: scripts/setup.sh" >&2; exit 1; }
models=()
for gan in 0 0.05; do
  for loss in ssim l1 l1+ssim; do
    name=$(echo "$loss" | tr '+' '_')
    [ "$gan" = 0 ] || name="${name}_gan"
    "$prodeb" train --images ../shared/data/images --depths ../shared/data/depth --width 8 --steps 800 --crop 96 \
      --batch 8 --lr 1e-3 --clip 1 --schedule cosine --loss "$loss" --lambda 1 --seed 1 --checkpoint-every 200 \
      --validate-every 400 --validation-samples 32 --threads 2 --gan "$gan" --out "$out/c8_$name.pdnm"
    models+=("$out/c8_$name.pdnm")
  done
done
"$prodeb" eval --images ../shared/data/images --depths ../shared/data/depth --split validation --methods none,prodebnet \
  --models "$(IFS=,; echo "${models[*]}")" --threads-list 2 --repeats 1
