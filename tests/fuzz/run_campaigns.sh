#!/usr/bin/env bash
# Runs a libFuzzer campaign per parser and prints a Markdown table of the figures (docs/FUZZING.md).
#   tests/fuzz/run_campaigns.sh SECONDS [TARGET...]     (default: every target)
# Needs build/fuzz (cmake --preset fuzz && cmake --build build/fuzz --target fuzz_<name>...) and
# the seed generator of the release build (build/release/tests/fuzz_seed_corpus).
# Working corpora grow in build/fuzz/corpus/<name>; crashes land in build/fuzz/artifacts/<name>/
# (add each one, once fixed, to tests/fuzz/regressions/<name>/).
set -euo pipefail
seconds=${1:?usage: run_campaigns.sh SECONDS [TARGET...]}
shift
targets=("$@")
if ((${#targets[@]} == 0)); then
  targets=(xt32 vlp16 vlp16_position pose can_mapping candump mcap las ply pcd toml)
fi
root=$(cd "$(dirname "$0")/../.." && pwd)
seeds=$root/build/fuzz/seeds_$$  # per run: campaigns may run side by side
"$root/build/release/tests/fuzz_seed_corpus" "$seeds" "$root/../shared/data" "$root" >/dev/null
echo "| target | seconds run | executions | execs/s | coverage (edges) | features | corpus | new crashes/leaks/timeouts/OOM |"
echo "|---|---|---|---|---|---|---|---|"
for t in "${targets[@]}"; do
  corpus=$root/build/fuzz/corpus/$t
  artifacts=$root/build/fuzz/artifacts/$t/
  mkdir -p "$corpus" "$artifacts"
  log=$root/build/fuzz/campaign_$t.log
  status=0
  start=$(date +%s)
  marker=$(mktemp)
  "$root/build/fuzz/tests/fuzz_$t" -max_total_time="$seconds" -rss_limit_mb=2048 -timeout=10 \
    -max_len=65536 -print_final_stats=1 -artifact_prefix="$artifacts" "$corpus" "$seeds/$t" \
    $([ -d "$root/tests/fuzz/corpus/$t" ] && echo "$root/tests/fuzz/corpus/$t") \
    >"$log" 2>&1 || status=$?
  elapsed=$(($(date +%s) - start))
  execs=$(grep -o 'stat::number_of_executed_units: *[0-9]*' "$log" | grep -o '[0-9]*$' || echo "?")
  rate=$(grep -o 'stat::average_exec_per_sec: *[0-9]*' "$log" | grep -o '[0-9]*$' || echo "?")
  last=$(grep -E '^#[0-9]+' "$log" | tail -1)
  cov=$(sed -n 's/.*cov: \([0-9]*\).*/\1/p' <<<"$last")
  ft=$(sed -n 's/.*ft: \([0-9]*\).*/\1/p' <<<"$last")
  corp=$(sed -n 's/.*corp: \([0-9]*\/[0-9a-zA-Z]*\).*/\1/p' <<<"$last")
  found=$(find "$artifacts" -type f -newer "$marker" | wc -l)  # new in this run
  rm -f "$marker"
  echo "| $t | $elapsed | $execs | $rate | $cov | $ft | $corp | $found (exit $status) |"
done
rm -rf "$seeds"
