#!/bin/bash
# SIGTERM handling of `sylva run`: the first SIGTERM finishes the queued data, writes the outputs
# and exits 0; a second one exits at once with 143.
#   sigterm.sh SYLVA RECORDING CONFIG WORKDIR
set -u
sylva=$1 recording=$2 config=$3 work=$4
rm -rf "$work" && mkdir -p "$work"
# Waits (up to 120 s) until the daemon says it is running, then 2 s more: the signal then arrives
# while packets are flowing, not while the recording is being opened.
wait_running() {
  for _ in $(seq 1 1200); do
    grep -q "running:" "$1" 2>/dev/null && { sleep 2; return 0; }
    sleep 0.1
  done
  echo "FAIL: the daemon never reported running"; cat "$1"; exit 1
}

# One SIGTERM, a few seconds into a real-time replay.
"$sylva" run --replay "$recording" --speed 1 --config "$config" --out "$work/once" >"$work/once.log" 2>&1 &
pid=$!
wait_running "$work/once.log"
kill -TERM $pid
wait $pid
status=$?
cat "$work/once.log"
if [ $status -ne 0 ]; then echo "FAIL: exit status $status after one SIGTERM, expected 0"; exit 1; fi
grep -q "stop requested" "$work/once.log" || { echo "FAIL: no 'stop requested' message"; exit 1; }
grep -q "scans (0 dropped)" "$work/once.log" || { echo "FAIL: scans dropped before the stop"; exit 1; }
grep -Eq "[1-9][0-9]* scans" "$work/once.log" || { echo "FAIL: no scan processed before the stop"; exit 1; }
for f in trees.csv stem_curve.csv terrain.csv timings.json marteloscope.gpkg trees.las stems.ply terrain.ply dtm.tif; do
  [ -s "$work/once/$f" ] || { echo "FAIL: $f not written after SIGTERM"; exit 1; }
done

# Two SIGTERMs: the second one does not wait for the flush.
"$sylva" run --replay "$recording" --speed 1 --config "$config" --out "$work/twice" >"$work/twice.log" 2>&1 &
pid=$!
wait_running "$work/twice.log"
kill -TERM $pid
sleep 0.05
kill -TERM $pid
wait $pid
status=$?
cat "$work/twice.log"
if [ $status -ne 143 ]; then echo "FAIL: exit status $status after two SIGTERMs, expected 143"; exit 1; fi
echo "ok: SIGTERM handled"
