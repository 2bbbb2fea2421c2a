#!/usr/bin/env bash
# tools/stream_cli.sh PRODEB SOURCE_DIR WORK_DIR: `prodeb stream` end to end (a ctest test).
#  1. folder mode, colour frames, observations simulated from the sample depth map: every frame out,
#     colour PNGs, the summary line;
#  2. raw mode, rgb24 on stdin -> stdout: the output is exactly N frames long;
#  3. stdin ending inside a frame: exit 1, the error names it;
#  4. SIGKILL in the middle of a folder run: every frame file written is complete (decodes at the
#     frame size) and no other file is left but the writer's hidden temporary file, if any.
set -euo pipefail
exe=$1 src=$2 work=$3
rm -rf "$work"; mkdir -p "$work"
depth="$src/examples/data/sample_depth.png"
python3 "$src/scripts/make_frames.py" 256 256 4 "$work/in"

"$exe" stream --frames "$work/in" --out "$work/out" --depth "$depth" --threads 2 2> "$work/log1"
cat "$work/log1"
grep -q 'prodeb stream: 4 frames of 256x256 (WxH)' "$work/log1"
[ "$(ls "$work/out" | wc -l)" = 4 ]
for f in "$work"/out/*.png; do
  [ "$(od -An -tx1 -j25 -N1 "$f" | tr -d ' ')" = 02 ] || { echo "$f is not an RGB PNG"; exit 1; }
done

python3 "$src/scripts/make_frames.py" 256 256 3 - > "$work/in.raw"
"$exe" stream --size 256x256 --pix-fmt rgb24 --depth "$depth" < "$work/in.raw" > "$work/out.raw" 2> "$work/log2"
cat "$work/log2"
[ "$(stat -c %s "$work/out.raw")" = $((3 * 256 * 256 * 3)) ]
cmp -s "$work/in.raw" "$work/out.raw" && { echo "raw output equals the input"; exit 1; }

head -c 1000 "$work/in.raw" > "$work/short.raw"
set +e
"$exe" stream --size 256x256 --pix-fmt rgb24 --depth "$depth" < "$work/short.raw" > /dev/null 2> "$work/log3"
rc=$?
set -e
[ "$rc" = 1 ] && grep -q 'stdin ended inside frame 1 (1000 of 196608 bytes)' "$work/log3" || { cat "$work/log3"; exit 1; }

python3 "$src/scripts/make_frames.py" 256 256 40 "$work/many"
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
echo "stream: folder, raw, short input and SIGKILL checks passed ($n frames complete when killed)"
rm -rf "$work"
