#!/bin/bash
# `sylva run` with sources.backend = "live" on real loopback sockets, end to end: the daemon binds
# a LiDAR UDP port and a pose Unix socket, `sylva replay` sends a recording's packets and poses to
# them at SPEED x the recorded timing, and the mission ends by sources.live_idle_end_s. Passes if
# the daemon exits 0 after the idle end, every packet and pose sent was received (0 lost, 0 corrupt,
# 0 bad on loopback), no scan was dropped and trees.csv lists trees.
#   live_e2e.sh SYLVA RECORDING BASE_CONFIG WORKDIR SPEED
# BASE_CONFIG holds the test settings (no mlockall, normal scheduling); the [sources], [lidar] and
# [poses] tables are appended here. The LiDAR port is a random one in 20000-59999, retried when
# it is taken (the daemon then exits 2 naming lidar.data_port).
set -u
sylva=$1 recording=$2 base=$3 work=$4 speed=$5
idle_s=2
rm -rf "$work" && mkdir -p "$work"
fail() { echo "FAIL: $*"; echo "--- daemon ---"; cat "$work/daemon.log" 2>/dev/null;
         echo "--- sender ---"; cat "$work/sender.log" 2>/dev/null; exit 1; }

# Starts the daemon on a free port: sets $pid and $port, or fails.
start_daemon() {
  for _ in 1 2 3 4 5; do
    port=$((20000 + RANDOM % 40000))
    {
      cat "$base"
      printf '[sources]\nbackend = "live"\nlive_idle_end_s = %s\n' "$idle_s"
      printf '[lidar]\nbind_address = "127.0.0.1"\ndata_port = %s\n' "$port"
      printf '[poses]\nsocket_path = "%s/poses.sock"\nudp_port = 0\n' "$work"
    } >"$work/live.toml"
    "$sylva" run --config "$work/live.toml" --reconstruct-all --out "$work/out" >"$work/daemon.log" 2>&1 &
    pid=$!
    for _ in $(seq 1 1200); do  # up to 120 s (a Debug+ASan start-up is slow)
      grep -q "running:" "$work/daemon.log" && return 0
      if ! kill -0 $pid 2>/dev/null; then
        wait $pid
        grep -q "bind: Address already in use" "$work/daemon.log" && continue 2
        fail "the daemon exited before running"
      fi
      sleep 0.1
    done
    kill -KILL $pid
    fail "the daemon never reported running"
  done
  fail "no free LiDAR port found in 5 tries"
}

start_daemon
grep -q "running: live: lidar udp 127.0.0.1:$port (hesai_xt32), poses unix $work/poses.sock" \
  "$work/daemon.log" || fail "the daemon does not report the bound sockets"
"$sylva" replay --recording "$recording" --udp "127.0.0.1:$port" --poses-unix "$work/poses.sock" \
  --speed "$speed" >"$work/sender.log" 2>&1 || fail "sylva replay failed"
# The daemon ends by itself idle_s after the last datagram; give it 90 s for the final payload.
for _ in $(seq 1 900); do
  kill -0 $pid 2>/dev/null || break
  sleep 0.1
done
if kill -0 $pid 2>/dev/null; then kill -KILL $pid; fail "the daemon did not end after the idle time"; fi
wait $pid
status=$?
cat "$work/sender.log" "$work/daemon.log"
[ $status -eq 0 ] || fail "daemon exit status $status, expected 0"
grep -q "refused" "$work/sender.log" && fail "the sender saw refused datagrams"
grep -q "nothing received for $idle_s s (sources.live_idle_end_s): mission ended" "$work/daemon.log" ||
  fail "the mission did not end by the idle time"

# Every packet and pose datagram sent arrived, and nothing was lost or corrupt.
sent_packets=$(sed -n 's/^  packets \([0-9]*\),.*/\1/p' "$work/sender.log")
sent_poses=$(sed -n 's/.*(\([0-9]*\) pose datagrams).*/\1/p' "$work/sender.log")
sent_graphs=$(sed -n 's/.*pose-graph updates \([0-9]*\) (.*/\1/p' "$work/sender.log")
[ -n "$sent_packets" ] && [ "$sent_packets" -gt 0 ] || fail "the sender sent no packet"
[ -n "$sent_poses" ] && [ "$sent_poses" -gt 0 ] || fail "the sender sent no pose datagram"
grep -Eq "live lidar: $sent_packets datagrams: $sent_packets packets, 0 truncated, 0 oversized, 0 corrupt, 0 duplicates, 0 stale; 0 lost, 0 reordered, 0 kernel drops" \
  "$work/daemon.log" || fail "live lidar counters: expected all $sent_packets packets, none lost or corrupt"
grep -Eq "live poses: $sent_poses datagrams: [0-9]+ odometry, $sent_graphs graph updates, 0 bad, 0 unsupported, 0 truncated; 0 lost, 0 reordered, 0 duplicates" \
  "$work/daemon.log" || fail "live pose counters: expected all $sent_poses datagrams, none bad or lost"
grep -q "$sent_packets packets (0 bad, 0 lost), [1-9][0-9]* scans (0 dropped)" "$work/daemon.log" ||
  fail "the daemon's summary: expected $sent_packets packets decoded and no scan dropped"
rows=$(grep -c . "$work/out/trees.csv" 2>/dev/null || echo 0)
[ "$rows" -ge 2 ] || fail "no tree in trees.csv"

# The same recording processed offline (lockstep): the daemon's trees must match it. Identical
# packets and poses make identical scans and payloads, so the tolerance is small: positions
# within 1 cm, DBH within 2 mm, tree counts equal (docs/RUNTIME.md).
"$sylva" process --recording "$recording" --config "$base" --reconstruct-all --out "$work/process" >"$work/process.log" 2>&1 ||
  { cat "$work/process.log"; fail "sylva process failed"; }
if cmp -s "$work/process/trees.csv" "$work/out/trees.csv"; then
  echo "trees.csv identical to sylva process's"
else
  awk -F, -v pos=0.01 -v dbh=0.002 -v slack=0 -f "$(dirname "$0")/compare_trees.awk" \
    "$work/process/trees.csv" "$work/out/trees.csv" || fail "the live trees differ from sylva process's"
fi
echo "ok: live back-end at ${speed}x: $sent_packets packets, $sent_poses pose datagrams, $((rows - 1)) trees"
