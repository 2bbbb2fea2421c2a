#!/usr/bin/env bash
# SPDX-License-Identifier: MIT
# tests/cli/stream_cli.sh PRODEB SOURCE_DIR WORK_DIR: `prodeb stream` end to end (a ctest test), on
# non-square frames (320x192, so that a width/height mix-up cannot pass):
#  1. folder mode, colour frames, observations simulated from a depth map: every frame out, colour
#     PNGs of the frames' size, the summary line;
#  2. folder mode with --observed-frames (here the frames themselves);
#  3. raw mode, rgb24 and gray, stdin -> stdout: the output is exactly N frames long;
#  4. stdin ending inside frame 3: exit 1, the error names it, the two complete frames are written;
#  5. SIGKILL in the middle of a folder run: every frame file written is complete (decodes at the
#     frame size).
set -euo pipefail
exe=$1 src=$2 work=$3
rm -rf "$work"; mkdir -p "$work"
w=320 h=192
frame_bytes=$((w * h * 3))
python3 "$src/scripts/make_frames.py" $w $h depth "$work/depth.pgm"
depth="$work/depth.pgm"
python3 "$src/scripts/make_frames.py" $w $h 4 "$work/in"
png_size() { od -An -tu1 -j16 -N8 "$1" | awk '{print $3*256+$4 "x" $7*256+$8}'; }  # IHDR width, height

"$exe" stream --frames "$work/in" --out "$work/out" --depth "$depth" --threads 2 2> "$work/log1"
cat "$work/log1"
grep -q "prodeb stream: 4 frames of ${w}x${h} (WxH)" "$work/log1"
[ "$(ls "$work/out" | wc -l)" = 4 ]
for f in "$work"/out/*.png; do
  [ "$(od -An -tx1 -j25 -N1 "$f" | tr -d ' ')" = 02 ] || { echo "$f is not an RGB PNG"; exit 1; }
  [ "$(png_size "$f")" = "${w}x${h}" ] || { echo "$f is $(png_size "$f"), expected ${w}x${h}"; exit 1; }
done

"$exe" stream --frames "$work/in" --observed-frames "$work/in" --out "$work/out_observed" 2> "$work/log2"
grep -q "prodeb stream: 4 frames of ${w}x${h} (WxH)" "$work/log2" || { cat "$work/log2"; exit 1; }

python3 "$src/scripts/make_frames.py" $w $h 3 - > "$work/in.raw"
"$exe" stream --size ${w}x${h} --pix-fmt rgb24 --depth "$depth" < "$work/in.raw" > "$work/out.raw" 2> "$work/log3"
cat "$work/log3"
[ "$(stat -c %s "$work/out.raw")" = $((3 * frame_bytes)) ]
cmp -s "$work/in.raw" "$work/out.raw" && { echo "raw output equals the input"; exit 1; }
python3 "$src/scripts/make_frames.py" $w $h 2 - --grey > "$work/grey.raw"
"$exe" stream --size ${w}x${h} --pix-fmt gray --depth "$depth" < "$work/grey.raw" > "$work/grey_out.raw" 2> /dev/null
[ "$(stat -c %s "$work/grey_out.raw")" = $((2 * w * h)) ]

{ head -c $((2 * frame_bytes)) "$work/in.raw"; head -c 1000 "$work/in.raw"; } > "$work/short.raw"
set +e
"$exe" stream --size ${w}x${h} --pix-fmt rgb24 --depth "$depth" < "$work/short.raw" > "$work/short_out.raw" 2> "$work/log4"
rc=$?
set -e
[ "$rc" = 1 ] && grep -q "stdin ended inside frame 3 (1000 of $frame_bytes bytes)" "$work/log4" || { cat "$work/log4"; exit 1; }
[ "$(stat -c %s "$work/short_out.raw")" = $((2 * frame_bytes)) ] || { echo "the complete frames before the cut were not all written"; exit 1; }

python3 "$src/scripts/make_frames.py" $w $h 40 "$work/many"
"$exe" stream --frames "$work/many" --out "$work/killed" --depth "$depth" --threads 1 2> /dev/null &
pid=$!
for _ in $(seq 1 600); do
  [ "$(ls "$work/killed" 2>/dev/null | wc -l)" -ge 3 ] && break
  sleep 0.05
done
kill -9 "$pid" 2>/dev/null || true
wait "$pid" 2>/dev/null || true
n=$(ls "$work/killed" | wc -l)
[ "$n" -ge 3 ] && [ "$n" -lt 40 ] || { echo "killed run wrote $n frames (expected 3..39)"; exit 1; }
for f in "$work"/killed/*.png; do
  "$exe" baseline none --target "$f" --depth "$depth" --out "$work/check.pfm" > /dev/null || { echo "$f is incomplete"; exit 1; }
done
echo "stream: folder, observed frames, raw rgb24 and gray, a cut stdin and SIGKILL checks passed ($n frames complete when killed)"
rm -rf "$work"
