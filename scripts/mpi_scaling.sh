#!/usr/bin/env bash
# SPDX-License-Identifier: MIT
# Data-parallel training speed on this machine (docs/benchmarks.md): `prodeb train` as
# 1 process x 1 thread, 1 process x 2 threads, 2 processes x 1 thread (mpirun, with and without the
# overlap of the gradient exchange and the backward), REPEATS runs each, interleaved; prints a
# markdown table of the median images per second and, for the MPI runs, process 0's milliseconds
# per step in the exchange after the backward and during it. Every run ends with the same weights.
#     scripts/mpi_scaling.sh BUILD_DIR [IMAGES DEPTHS] [WIDTH] [CROP] [BATCH] [STEPS] [REPEATS]
# BUILD_DIR: a build with -DPRODEB_WITH_MPI=ON (e.g. build-mpi). Defaults: examples/data twice,
# width 16, crop 128, batch 8, 12 steps, 3 repeats.
set -euo pipefail
cd "$(dirname "$0")/.."
build=${1:?usage: scripts/mpi_scaling.sh BUILD_DIR [IMAGES DEPTHS] [WIDTH] [CROP] [BATCH] [STEPS] [REPEATS]}
images=${2:-examples/data} depths=${3:-examples/data} width=${4:-16} crop=${5:-128} batch=${6:-8} steps=${7:-12} repeats=${8:-3}
prodeb="$build/tools/prodeb"
[ -x "$prodeb" ] || { echo "mpi_scaling.sh: no tool at $prodeb" >&2; exit 2; }
export OMPI_ALLOW_RUN_AS_ROOT=1 OMPI_ALLOW_RUN_AS_ROOT_CONFIRM=1 OMPI_MCA_btl_vader_single_copy_mechanism=none
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
common=(train --images "$images" --depths "$depths" --width "$width" --crop "$crop" --batch "$batch" --steps "$steps"
  --validation-every 0 --validation-samples 0 --checkpoint-every 1000000 --seed 3 --schedule constant)
configs=("1 process x 1 thread|--threads 1" "1 process x 2 threads|--threads 2" "2 processes x 1 thread|mpi --threads 1"
  "2 processes x 1 thread, no overlap|mpi --threads 1 --no-overlap")
declare -A ips wait during
for ((r = 1; r <= repeats; r++)); do
  for i in "${!configs[@]}"; do
    args=${configs[$i]#*|}
    launcher=()
    if [[ $args == mpi* ]]; then launcher=(mpiexec --oversubscribe -np 2 --bind-to none); args=${args#mpi }; fi
    # shellcheck disable=SC2086
    err=$("${launcher[@]}" "$prodeb" "${common[@]}" $args --out "$work/m$i.pdnm" 2>&1 >/dev/null | tr '\r' '\n')
    ips[$i]+="$(grep -o '[0-9.]* img/s' <<<"$err" | tail -1 | cut -d' ' -f1) "
    line=$(grep 'in the gradient exchange' <<<"$err" || true)
    if [ -n "$line" ]; then
      wait[$i]+="$(sed -E 's/.* of which ([0-9.]+) ms.*/\1/' <<<"$line") "
      during[$i]+="$(sed -E 's/.* and ([0-9.]+) ms during.*/\1/' <<<"$line") "
    fi
    cmp -s "$work/m0.pdnm" "$work/m$i.pdnm" || { echo "mpi_scaling.sh: run '${configs[$i]%%|*}' ended with other weights" >&2; exit 1; }
  done
done
median() { tr ' ' '\n' <<<"$1" | grep . | sort -g | awk '{v[NR]=$1} END {print (NR % 2) ? v[(NR+1)/2] : (v[NR/2]+v[NR/2+1])/2}'; }
base=$(median "${ips[0]}")
echo "ProDebNet C=$width, crop $crop, batch $batch, $steps steps, median of $repeats runs ($(nproc) cores)"
echo
echo "| configuration | images/s | speed-up | exchange after the backward, ms/step | during it, ms/step |"
echo "|---|---:|---:|---:|---:|"
for i in "${!configs[@]}"; do
  m=$(median "${ips[$i]}")
  w=${wait[$i]:+$(median "${wait[$i]}")} d=${during[$i]:+$(median "${during[$i]}")}
  printf '| %s | %s | %.2f | %s | %s |\n' "${configs[$i]%%|*}" "$m" "$(awk -v a="$m" -v b="$base" 'BEGIN {print a / b}')" "${w:--}" "${d:--}"
done
