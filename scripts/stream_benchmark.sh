#!/usr/bin/env bash
# SPDX-License-Identifier: MIT
# Frames per second of `prodeb stream` (raw mode, stdin -> stdout, observations simulated from a
# static synthetic depth map) at 256x256, 640x360 and 1280x720, grey and colour (per-channel), for the
# shipped model (C=16) and a C=8 model (weights from a 1-step training: the speed does not depend on
# them), then the 300-frame 640x360 sequence of the acceptance test in folder mode.
# Usage: scripts/stream_benchmark.sh [PRODEB] [THREADS]   (default build/tools/prodeb, all cores)
set -euo pipefail
cd "$(dirname "$0")/.."
exe=${1:-build/tools/prodeb}
threads=${2:-0}
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
"$exe" train --images examples/data --depths examples/data --width 8 --steps 1 --batch 1 --crop 32 \
  --validation-every 0 --validation-samples 0 --out "$work/c8.pdnm" 2>/dev/null
echo "| size | colour | model | frames | frames/s | mean ms | p95 ms |"
echo "| --- | --- | --- | ---: | ---: | ---: | ---: |"
for size in 256x256 640x360 1280x720; do
  w=${size%x*} h=${size#*x}
  python3 scripts/make_frames.py "$w" "$h" depth "$work/depth.pgm"
  case $size in 256x256) n=40 ;; 640x360) n=20 ;; *) n=8 ;; esac
  for fmt in gray rgb24; do
    python3 scripts/make_frames.py "$w" "$h" "$n" - $([ $fmt = gray ] && echo --grey) > "$work/in.raw"
    for model in default c8; do
      margs=()
      [ $model = c8 ] && margs=(--model "$work/c8.pdnm")
      "$exe" stream --size "$size" --pix-fmt $fmt --depth "$work/depth.pgm" --threads "$threads" "${margs[@]}" \
        < "$work/in.raw" > /dev/null 2> "$work/log"
      line=$(grep 'frames of' "$work/log")
      fps=$(sed -E 's/.*: ([0-9.]+) frames\/s.*/\1/' <<< "$line")
      mean=$(sed -E 's/.*mean ([0-9.]+) ms.*/\1/' <<< "$line")
      p95=$(sed -E 's/.*percentile ([0-9.]+) ms.*/\1/' <<< "$line")
      echo "| $size | $([ $fmt = gray ] && echo grey || echo per-channel) | $([ $model = c8 ] && echo C=8 || echo 'C=16 (shipped)') | $n | $fps | $mean | $p95 |"
    done
  done
done
echo
echo "The 300-frame 640x360 sequence (scripts/make_frames.py 640 360 300 DIR --grey), folder mode, shipped model:"
python3 scripts/make_frames.py 640 360 300 "$work/seq" --grey
python3 scripts/make_frames.py 640 360 depth "$work/depth.pgm"
"$exe" stream --frames "$work/seq" --out "$work/out" --depth "$work/depth.pgm" --threads "$threads" 2>&1 | tail -1
