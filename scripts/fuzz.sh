#!/usr/bin/env bash
# SPDX-License-Identifier: MIT
# Builds the libFuzzer harnesses (tests/fuzz/fuzz_*.cpp; clang, ASan + UBSan) into build-fuzz/ and
# runs each for SECONDS (default 30) from its seeds: tests/fuzz/corpus/NAME/ (read only) and, for
# the model and checkpoint harnesses, the seeds make_seeds writes. New inputs go to
# build-fuzz/corpus/NAME/, crashes to build-fuzz/crashes/NAME/. Prints per harness the executions,
# edges covered (cov), features (ft) and the CPU time it used; exit status 1 when any harness found
# a crash.
#     scripts/fuzz.sh [--cpu] [SECONDS] [HARNESS...]     e.g. scripts/fuzz.sh 1800 fuzz_image_decode
#     scripts/fuzz.sh --build-only                       builds them (and the seeds), runs nothing
#     scripts/fuzz.sh --build-dir DIR ...                 the harnesses of DIR, a build configured with
#                                                        PRODEB_BUILD_FUZZERS=ON (scripts/test.sh's asan)
# SECONDS is wall time, as libFuzzer's -max_total_time; with --cpu it is the harness's CPU time
# instead (it is stopped with SIGINT once it has used that much), for long runs beside other work,
# e.g. `nice -n 19 scripts/fuzz.sh --cpu 1800 fuzz_model`.
set -euo pipefail
cd "$(dirname "$0")/.."
cpu_mode=0 limit_kind=wall build_only=0 dir=build-fuzz configure=1
if [ "${1:-}" = "--build-dir" ]; then dir=${2:?fuzz.sh: --build-dir needs a directory}; configure=0; shift 2; fi
if [ "${1:-}" = "--cpu" ]; then cpu_mode=1 limit_kind=CPU; shift; fi
if [ "${1:-}" = "--build-only" ]; then build_only=1; shift; fi
seconds=${1:-30}
shift || true
case $seconds in ''|*[!0-9]*) echo "fuzz.sh: SECONDS must be a positive integer, not '$seconds'" >&2; exit 2;; esac
scripts/install_deps.sh test
jobs=$(nproc 2>/dev/null || echo 2)
[ "$configure" = 1 ] && cmake -S . -B build-fuzz -DCMAKE_CXX_COMPILER=clang++ -DCMAKE_BUILD_TYPE=Debug "-DCMAKE_CXX_FLAGS_DEBUG=-O1 -g1" \
  -DPRODEB_BUILD_FUZZERS=ON -DPRODEB_BUILD_TOOLS=OFF -DPRODEB_BUILD_BENCHMARKS=OFF -DPRODEB_BUILD_EXAMPLES=OFF \
  -DPRODEB_UNITY_BUILD=OFF -DPRODEB_OPENCV=OFF -DPRODEB_WERROR=ON >/dev/null
if [ $# -gt 0 ]; then
  harnesses=("$@")
else
  harnesses=()
  for f in tests/fuzz/fuzz_*.cpp; do harnesses+=("$(basename "$f" .cpp)"); done
fi
cmake --build "$dir" -j"$jobs" --target "${harnesses[@]}" prodeb_fuzz_seeds
"$dir/tests/prodeb_fuzz_seeds" "$dir/seeds"
[ "$build_only" = 1 ] && exit 0
failed=0
for h in "${harnesses[@]}"; do
  name=${h#fuzz_}
  mkdir -p "$dir/corpus/$name" "$dir/crashes/$name"
  seeds=()
  [ -d "tests/fuzz/corpus/$name" ] && seeds+=("tests/fuzz/corpus/$name")
  [ -d "$dir/seeds/$name" ] && seeds+=("$dir/seeds/$name")
  log="$dir/$h.log"
  status=0
  wall_limit=$seconds
  [ "$cpu_mode" = 1 ] && wall_limit=$((seconds * 100))
  "$dir/tests/$h" -max_total_time="$wall_limit" -rss_limit_mb=4096 -max_len=2000000 -timeout=60 -print_final_stats=1 \
    -artifact_prefix="$dir/crashes/$name/" "$dir/corpus/$name" "${seeds[@]}" >"$log" 2>&1 &
  pid=$!
  # CPU time (user + system, in clock ticks) of the harness, sampled every 2 s until it ends.
  ticks_per_s=$(getconf CLK_TCK)
  cpu_ticks=0
  interrupted=0
  while kill -0 "$pid" 2>/dev/null; do
    stat=$(cat "/proc/$pid/stat" 2>/dev/null) || break
    stat=${stat##*) }
    read -r -a fields <<<"$stat"
    cpu_ticks=$((fields[11] + fields[12]))
    if [ "$cpu_mode" = 1 ] && [ "$interrupted" = 0 ] && [ $((cpu_ticks / ticks_per_s)) -ge "$seconds" ]; then
      kill -INT "$pid"; interrupted=1
    fi
    sleep 2
  done
  wait "$pid" || status=$?
  # libFuzzer exits 72 when interrupted (SIGINT), which is how a --cpu run ends.
  [ "$interrupted" = 1 ] && [ "$status" = 72 ] && status=0
  summary=$(grep -E '^#[0-9]+[[:space:]].*cov: ' "$log" | tail -1 | grep -oE 'cov: [0-9]+ ft: [0-9]+ corp: [^ ]+' || true)
  runs=$(grep -E '^stat::number_of_executed_units' "$log" | awk '{print $2}' || true)
  cpu="$((cpu_ticks / ticks_per_s)) s CPU"
  if [ "$status" -ne 0 ]; then
    echo "=== $h: FAILED (exit $status); the crash input is in $dir/crashes/$name/:" >&2
    grep -E 'ERROR|SUMMARY|runtime error|Test unit written' "$log" | head -20 >&2 || true
    failed=1
  else
    echo "=== $h: ${seconds} s ${limit_kind} ($cpu), ${runs:-?} executions, ${summary:-no summary line}, no crash" >&2
  fi
done
exit $failed
