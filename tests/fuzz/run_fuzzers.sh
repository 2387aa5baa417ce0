#!/usr/bin/env bash
# Runs every fuzz target of a built tests/fuzz tree for a bounded time, from its committed corpus
# (docs/fuzzing.md). New inputs go to <build>/corpus-work/<target>/ (the committed corpus is only read);
# a crash, leak, timeout or invariant violation writes <build>/artifacts/<target>-crash-* and makes the
# script exit 1 after all targets ran.
#   tests/fuzz/run_fuzzers.sh <build dir> <seconds per target> [parallel runs] [extra libFuzzer flags...]
set -euo pipefail
build=$1 seconds=$2 parallel=${3:-1}
shift $(( $# < 3 ? $# : 3 ))
here=$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)
targets=(fuzz_canopen_codec fuzz_canopen_master fuzz_ball_packet fuzz_candump_line fuzz_scenario fuzz_catch_config)
export ASAN_OPTIONS=detect_leaks=1:strict_string_checks=1
export UBSAN_OPTIONS=print_stacktrace=1:halt_on_error=1
mkdir -p "$build/artifacts" "$build/logs"

run_one() {
  local t=$1 rc=0
  shift
  mkdir -p "$build/corpus-work/$t"
  nice -n 19 "$build/$t" -max_total_time="$seconds" -timeout=10 -rss_limit_mb=2048 -print_final_stats=1 \
    -artifact_prefix="$build/artifacts/$t-" "$@" "$build/corpus-work/$t" "$here/corpus/$t" \
    > "$build/logs/$t.log" 2>&1 || rc=$?
  echo "$rc" > "$build/logs/$t.rc"
}

running=0
for t in "${targets[@]}"; do
  rm -f "$build/logs/$t.rc" "$build/logs/$t.log"
  if [ ! -x "$build/$t" ]; then
    echo "   $t: not built, skipped"
    continue
  fi
  run_one "$t" "$@" &
  running=$((running + 1))
  if [ "$running" -ge "$parallel" ]; then
    wait -n || true
    running=$((running - 1))
  fi
done
wait
failed=()
for t in "${targets[@]}"; do
  if [ -f "$build/logs/$t.rc" ] && [ "$(cat "$build/logs/$t.rc")" != 0 ]; then failed+=("$t"); fi
done
for t in "${targets[@]}"; do
  [ -f "$build/logs/$t.log" ] || continue
  stats=$(grep -E '^#[0-9]+[[:space:]]+DONE' "$build/logs/$t.log" | tail -1 || true)
  printf '   %-20s %s\n' "$t" "${stats:-"(no DONE line, see $build/logs/$t.log)"}"
done
if [ ${#failed[@]} -ne 0 ]; then
  for t in "${failed[@]}"; do
    echo "== $t FAILED (log: $build/logs/$t.log)"
    grep -E 'ERROR|invariant|SUMMARY|Test unit written' "$build/logs/$t.log" | head -20 || true
  done
  exit 1
fi
