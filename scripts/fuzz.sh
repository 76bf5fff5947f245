#!/usr/bin/env bash
# Runs every libFuzzer harness (tests/fuzz, docs/fuzzing.md) for SECONDS each, on a copy of its
# seed corpus, JOBS at a time; exits 1 on any finding (crash, leak, timeout, out-of-memory,
# broken contract). The harnesses must already be built (UNDERGROWTH_BUILD_FUZZERS=ON).
#   scripts/fuzz.sh [SECONDS (default 600)] [BUILD_DIR (default build/asan)]
# Environment: JOBS (default: nproc), FUZZ_WORK (default: a new temp folder; kept, and printed,
# when something was found).
set -euo pipefail
cd "$(dirname "$0")/.."
seconds=${1:-600}
build=${2:-build/asan}
jobs=${JOBS:-$(nproc)}
work=${FUZZ_WORK:-$(mktemp -d "${TMPDIR:-/tmp}/undergrowth-fuzz.XXXXXX")}
harnesses=(ply pcd kitti xyz las tum dataset_yaml config raster image)

for h in "${harnesses[@]}"; do
  if [ ! -x "$build/tests/fuzz/fuzz_$h" ]; then
    echo "fuzz.sh: $build/tests/fuzz/fuzz_$h is missing: configure $build with" \
         "-DUNDERGROWTH_BUILD_FUZZERS=ON (docs/fuzzing.md) and build it" >&2
    exit 2
  fi
done

run_one() {  # run_one HARNESS: fuzz one harness; its log is $work/<h>.log
  local h=$1
  mkdir -p "$work/$h/corpus" "$work/$h/artifacts" "$work/$h/tmp"
  cp tests/fuzz/corpus/"$h"/* "$work/$h/corpus/"
  # -timeout: an input taking 10 s is a hang; -rss_limit_mb: one input may not need 2 GB.
  TMPDIR="$work/$h/tmp" ASAN_OPTIONS=detect_leaks=1 UBSAN_OPTIONS=print_stacktrace=1 \
    "$build/tests/fuzz/fuzz_$h" -max_total_time="$seconds" -timeout=10 -rss_limit_mb=2048 \
      -dict="tests/fuzz/$h.dict" -artifact_prefix="$work/$h/artifacts/" -print_final_stats=1 \
      "$work/$h/corpus" >"$work/$h.log" 2>&1
}
export -f run_one
export work build seconds

echo "== fuzzing ${#harnesses[@]} harnesses for ${seconds} s each, $jobs at a time (work: $work)"
status=0
printf '%s\n' "${harnesses[@]}" | xargs -P "$jobs" -I{} bash -c 'run_one {} || echo "fuzz_{} exited $?" >>"$work/failed"' || true
printf '%-13s %12s %9s %8s %s\n' harness executions exec/s corpus findings
for h in "${harnesses[@]}"; do
  execs=$(sed -n 's/^stat::number_of_executed_units: *//p' "$work/$h.log" | tail -1)
  speed=$(sed -n 's/^stat::average_exec_per_sec: *//p' "$work/$h.log" | tail -1)
  # crash-, leak-, timeout- and oom- inputs are findings; slow-unit- ones (> 10 s) are not.
  found=$(find "$work/$h/artifacts" -type f ! -name 'slow-unit-*' | wc -l)
  printf '%-13s %12s %9s %8s %s\n' "$h" "${execs:-?}" "${speed:-?}" \
    "$(find "$work/$h/corpus" -type f | wc -l)" "$found"
  if [ "$found" -ne 0 ]; then
    status=1
    echo "--- fuzz_$h found: $(ls "$work/$h/artifacts" | grep -v '^slow-unit-')"
    grep -m1 -B2 -A30 -E '^==[0-9]+==ERROR|fuzz contract broken|runtime error|SUMMARY' \
      "$work/$h.log" || tail -40 "$work/$h.log"
  fi
done
if [ -s "$work/failed" ]; then
  status=1
  cat "$work/failed"
fi
if [ "$status" -ne 0 ]; then
  echo "fuzz.sh: findings (inputs and logs in $work); reproduce with" \
       "$build/tests/fuzz/fuzz_<h> <artifact>" >&2
  exit 1
fi
[ -n "${FUZZ_WORK:-}" ] || rm -rf "$work"
echo "== fuzzing found nothing"
