#!/bin/bash
# Kill and resume (issue 8): `sylva run --replay REC --store STORE` is killed with SIGKILL at KILLS
# random moments and restarted on the same store each time, as systemd's Restart=on-failure would.
# Passes if
#   - every restart resumes with at least as many stored payloads as the store held before the
#     kill (nothing acknowledged is lost; the count is read from the store by `sylva export`),
#   - the last, uninterrupted run ends the mission (exit 0, the store marked finished), and
#   - its tree list matches an uninterrupted run's: the same number of trees (within TREE_SLACK),
#     every reference tree found within POS_TOL_M, and DBH within DBH_TOL_M where both have one.
#   kill_resume.sh SYLVA RECORDING CONFIG WORKDIR SPEED [KILLS]
# The tolerances are docs/RUNTIME.md's: a resumed mission re-associates the restored clusters under
# the final poses in one pass, so small differences in association order are expected.
set -u
sylva=$1 recording=$2 config=$3 work=$4 speed=$5 kills=${6:-20}
POS_TOL_M=0.05 DBH_TOL_M=0.01 TREE_SLACK=1
rm -rf "$work" && mkdir -p "$work"
fail() { echo "FAIL: $*"; exit 1; }
RANDOM=$$

# A kill may come after a run has ended its mission (the restarts skip what is stored, so later
# runs are short): that run exits 0, the store is marked finished and the next run moves it aside
# and begins a new mission, which the remaining kills interrupt.

# The uninterrupted reference (also through a store, to compare like with like).
t0=$(date +%s.%N)
"$sylva" run --replay "$recording" --speed "$speed" --config "$config" --reconstruct-all \
  --store "$work/ref_store" --out "$work/ref" >"$work/ref.log" 2>&1 || { cat "$work/ref.log"; fail "reference run"; }
t1=$(date +%s.%N)
ref_ms=$(awk -v a="$t0" -v b="$t1" 'BEGIN { printf "%d", (b - a) * 1000 }')
ref_payloads=$(sed -n 's/.* \([0-9]*\) payloads, [0-9]* trees.*/\1/p' "$work/ref.log" | head -1)
echo "reference: ${ref_ms} ms, $ref_payloads payloads"

# Stored payloads, as `sylva export --store` reads them (0 when there is no store yet).
stored() {
  [ -d "$work/store" ] || { echo 0; return; }
  "$sylva" export --store "$work/store" --out "$work/probe" --config "$config" 2>&1 |
    sed -n 's/.* \([0-9][0-9]*\) payloads.*/\1/p' | head -1
}

before=0 resumed_runs=0 completed=0 moved=0
for i in $(seq 1 "$kills"); do
  "$sylva" run --replay "$recording" --speed "$speed" --config "$config" --reconstruct-all \
    --store "$work/store" --out "$work/out" >"$work/run_$i.log" 2>&1 &
  pid=$!
  # A random moment in the reference run's duration (start-up included).
  sleep "$(awk -v r=$RANDOM -v ms="$ref_ms" 'BEGIN { printf "%.3f", r / 32768 * ms / 1000 }')"
  kill -KILL $pid 2>/dev/null
  wait $pid 2>/dev/null
  status=$?
  if [ $status -eq 0 ]; then
    # The run ended the mission before the kill came: the next run begins a new one. It may have
    # resumed a stored mission first, which counts (the kill times are random).
    grep -q "resumed the mission" "$work/run_$i.log" && resumed_runs=$((resumed_runs + 1))
    echo "kill $i: came after the mission's end (exit 0): a new mission begins"
    completed=$((completed + 1)) before=0
    continue
  fi
  [ $status -eq 137 ] || { cat "$work/run_$i.log"; fail "run $i exited $status before its kill"; }
  # Killed after it had marked the mission ended (or while moving an ended one aside): the store
  # was moved aside and a new mission began.
  aside=$(ls -d "$work"/store.finished-* 2>/dev/null | wc -l)
  if [ "$aside" -gt "$moved" ]; then
    echo "kill $i: the run had begun a new mission (the previous one was marked ended)"
    moved=$aside before=0
  fi
  if grep -q "resumed the mission" "$work/run_$i.log"; then
    resumed_runs=$((resumed_runs + 1))
    n=$(sed -n 's/.*resumed the mission in .*: \([0-9]*\) payloads.*/\1/p' "$work/run_$i.log")
    [ "$n" -ge "$before" ] || fail "run $i resumed $n payloads, the store held $before before"
  fi
  after=$(stored)
  [ -n "$after" ] || fail "cannot read the store after kill $i"
  [ "$after" -ge "$before" ] || fail "kill $i: the store holds $after payloads, it held $before"
  echo "kill $i: store holds $after payloads"
  before=$after
done
[ "$resumed_runs" -ge 1 ] || fail "no restart resumed anything: the kills all came before the first payload"

# The last run, uninterrupted, ends the mission.
"$sylva" run --replay "$recording" --speed "$speed" --config "$config" --reconstruct-all \
  --store "$work/store" --out "$work/out" >"$work/final.log" 2>&1 || { cat "$work/final.log"; fail "final run"; }
cat "$work/final.log"
final=$(stored)
[ "$final" -ge "$before" ] || fail "the final store holds $final payloads, it held $before"

awk -F, -v pos="$POS_TOL_M" -v dbh="$DBH_TOL_M" -v slack="$TREE_SLACK" \
  -f "$(dirname "$0")/compare_trees.awk" "$work/ref/trees.csv" "$work/out/trees.csv" || {
  # Which runs resumed what: a resume bound behind its payloads shows as "scans after" a stamp
  # older than the payloads it resumed.
  grep -H "resumed the mission\|a new mission begins" "$work"/run_*.log "$work/final.log"
  fail "the resumed tree list differs from the reference"
}
echo "ok: $kills kills ($resumed_runs restarts resumed, $completed runs ended before their kill), final store $final payloads (reference $ref_payloads)"
