#!/usr/bin/env bash
# Runs every libFuzzer target for a bounded time (issue 27):
#   bash tests/fuzz/run_fuzzers.sh BUILD/tests/fuzz SECONDS
# First each target replays the kept findings (regressions/TARGET/*: inputs that once crashed or
# hung, now refused cleanly), then it fuzzes from its seed corpus (corpus/TARGET, files the
# tests and the bundled cases use) for SECONDS. A crash, a sanitizer report, an input taking over
# 10 s or an allocation over 1 GiB fails the run; the input is left in WORK/TARGET-findings/.
set -euo pipefail
bin=$1
seconds=${2:-45}
here=$(cd "$(dirname "$0")" && pwd)
work=$(cd "$bin" && pwd)/work
rm -rf "$work"
mkdir -p "$work"
failed=()
for exe in "$bin"/fuzz_*; do
  [ -x "$exe" ] || continue
  name=$(basename "$exe")
  target=${name#fuzz_}
  corpus="$work/$target-corpus"
  findings="$work/$target-findings"
  mkdir -p "$corpus" "$findings"
  [ -d "$here/corpus/$target" ] && cp "$here/corpus/$target"/* "$corpus"/ 2>/dev/null || true
  if [ "$target" = layers ]; then export FLOWSCULPT_FUZZ_LAYER_SEED="$corpus/seed.layers"; fi
  # A fixed seed: the same binary and corpus explore the same inputs, so a CI run repeats the
  # one before it (FLOWSCULPT_FUZZ_SEED=0 asks libFuzzer for a fresh seed).
  opts=(-seed="${FLOWSCULPT_FUZZ_SEED:-1}" -timeout=10 -rss_limit_mb=2560 -malloc_limit_mb=1024
        -artifact_prefix="$findings/")
  regressions=("$here/regressions/$target"/*)
  if [ -e "${regressions[0]}" ]; then
    if ! "$exe" "${opts[@]}" "${regressions[@]}" >"$work/$target-regressions.log" 2>&1; then
      echo "fuzz: $target fails on a kept regression input (see $work/$target-regressions.log)"
      failed+=("$target")
      continue
    fi
  fi
  if "$exe" "${opts[@]}" -max_total_time="$seconds" -print_final_stats=1 "$corpus" \
       >"$work/$target.log" 2>&1; then
    runs=$(grep -o 'stat::number_of_executed_units: *[0-9]*' "$work/$target.log" | grep -o '[0-9]*$' || echo '?')
    echo "fuzz: $target clean, $runs inputs in ${seconds} s, corpus $(ls "$corpus" | wc -l) files"
  else
    echo "fuzz: $target FOUND a failure; input in $findings, log $work/$target.log"
    tail -40 "$work/$target.log"
    failed+=("$target")
  fi
  unset FLOWSCULPT_FUZZ_LAYER_SEED
done
if [ ${#failed[@]} -gt 0 ]; then
  echo "fuzz: failures in ${failed[*]}"
  exit 1
fi
