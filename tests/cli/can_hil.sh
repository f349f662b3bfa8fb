#!/bin/bash
# Hardware-in-the-loop CAN, end to end: `sylva run` with can.interface = "unix:WORK/can.sock"
# listens on a Unix SOCK_SEQPACKET socket; `sylva replay --can-log LOG --can-unix WORK/can.sock`
# re-sends a candump -l log written here (heartbeats with a 1 s gap, battery, wheels, an unmapped
# id, a remote frame, error frames: controller, bus-off, restart) at its recorded timing and reads
# back the daemon's status frames. MODE "replay": the daemon replays RECORDING itself (--replay,
# 1x) and the log is sent alone; MODE "live": the daemon runs the live back-ends and one
# `sylva replay` sends the recording's packets (UDP), poses (Unix socket) and the CAN log together.
# Passes if the daemon exits 0 and counted every frame of the log in its class, saw two heartbeat
# losses (the gap, and the end of the log), and the sender received status frames at about
# can.status_period_s.
#   can_hil.sh SYLVA RECORDING BASE_CONFIG WORKDIR MODE
set -u
sylva=$1 recording=$2 base=$3 work=$4 mode=$5
rm -rf "$work" && mkdir -p "$work"
fail() { echo "FAIL: $*"; echo "--- daemon ---"; cat "$work/daemon.log" 2>/dev/null;
         echo "--- sender ---"; cat "$work/sender.log" 2>/dev/null; exit 1; }

# The log: 0x100 heartbeat+state at 10 Hz over 0-2 s and 3-4 s, 0x101 battery and 0x102 wheels at
# 1 Hz, one unmapped 0x333, one remote 0x100, three error frames.
log="$work/robot.log"
{
  for t in $(seq 0 20) $(seq 30 40); do printf '(%d.%06d) can0 100#01%02X\n' $((1000 + t / 10)) $((t % 10 * 100000)) $((t % 4)); done
  for s in 0 1 2 3 4; do printf '(%d.050000) can0 101#2C01\n' $((1000 + s)); done
  for s in 0 1 2 3; do printf '(%d.070000) can0 102#18FCE803\n' $((1000 + s)); done
  printf '(1001.500000) can0 333#010203\n'
  printf '(1001.600000) can0 100#R\n'
  printf '(1002.200000) can0 20000004#0004000000000000\n'
  printf '(1003.500000) can0 20000040#0000000000000000\n'
  printf '(1003.600000) can0 20000100#0000000000000000\n'
} | sort >"$log"
heartbeats=32 batteries=5 wheels=4
data_frames=$((heartbeats + batteries + wheels + 1 + 1))  # + unmapped + remote
mapped=$((heartbeats + batteries + wheels))

start_daemon() {
  port=$((20000 + RANDOM % 40000))
  {
    cat "$base"
    printf '[can]\ninterface = "unix:%s/can.sock"\nstatus_period_s = 0.1\nheartbeat_timeout_s = 0.5\n' "$work"
    if [ "$mode" = live ]; then
      printf '[sources]\nbackend = "live"\nlive_idle_end_s = 2\n'
      printf '[lidar]\nbind_address = "127.0.0.1"\ndata_port = %s\n' "$port"
      printf '[poses]\nsocket_path = "%s/poses.sock"\nudp_port = 0\n' "$work"
    fi
  } >"$work/can.toml"
  if [ "$mode" = live ]; then
    "$sylva" run --config "$work/can.toml" --out "$work/out" >"$work/daemon.log" 2>&1 &
  else
    "$sylva" run --config "$work/can.toml" --replay "$recording" --speed 1 --out "$work/out" \
      >"$work/daemon.log" 2>&1 &
  fi
  pid=$!
  for _ in $(seq 1 1200); do  # up to 120 s (a Debug+ASan start-up is slow)
    grep -q "running:" "$work/daemon.log" && return 0
    if ! kill -0 $pid 2>/dev/null; then
      wait $pid
      grep -q "bind: Address already in use" "$work/daemon.log" && return 1
      fail "the daemon exited before running"
    fi
    sleep 0.1
  done
  kill -KILL $pid
  fail "the daemon never reported running"
}
for try in 1 2 3 4 5; do
  start_daemon && break
  [ $try -eq 5 ] && fail "no free LiDAR port in 5 tries"
done
grep -q "peripherals: can unix:$work/can.sock" "$work/daemon.log" || fail "the daemon does not name its CAN socket"
if [ "$mode" = live ]; then
  "$sylva" replay --recording "$recording" --udp "127.0.0.1:$port" --poses-unix "$work/poses.sock" \
    --can-log "$log" --can-unix "$work/can.sock" --can-linger-s 0.3 >"$work/sender.log" 2>&1 ||
    fail "sylva replay --recording --can-log failed"
  grep -Eq "refused [1-9]|datagrams refused" "$work/sender.log" &&
    fail "the sender saw refused datagrams or frames"
else
  "$sylva" replay --can-log "$log" --can-unix "$work/can.sock" --can-linger-s 0.3 >"$work/sender.log" 2>&1 ||
    fail "sylva replay --can-log failed"
fi
for _ in $(seq 1 900); do
  kill -0 $pid 2>/dev/null || break
  sleep 0.1
done
if kill -0 $pid 2>/dev/null; then kill -KILL $pid; fail "the daemon did not end with its recording"; fi
wait $pid
status=$?
cat "$work/sender.log" "$work/daemon.log"
[ $status -eq 0 ] || fail "daemon exit status $status, expected 0"

# The sender sent everything and heard the daemon's status frames (about 10 per second of its
# 4.3 s; at least 25 allows for a loaded machine).
grep -q "can frames $((data_frames + 3)) (3 error frames), refused 0" "$work/sender.log" ||
  fail "the sender did not send all $((data_frames + 3)) frames"
status_frames=$(sed -n 's/.* frames, \([0-9]*\) status frames;.*/\1/p' "$work/sender.log")
[ -n "$status_frames" ] && [ "$status_frames" -ge 25 ] && [ "$status_frames" -le 60 ] ||
  fail "status frames received: '$status_frames', expected about 43 at can.status_period_s = 0.1"
# The daemon counted every frame in its class.
grep -q "can: $data_frames frames: $mapped mapped, 1 unmapped, 0 short, 1 remote; 0 bad; 3 error frames: 1 bus-off, 1 controller, 0 protocol, 0 no-ack, 0 lost arbitration, 0 transceiver, 1 restarts; 2 heartbeat losses;" \
  "$work/daemon.log" || fail "the daemon's CAN counters"
sent=$(sed -n 's/.*heartbeat losses; \([0-9]*\) status frames sent, 0 refused.*/\1/p' "$work/daemon.log")
[ -n "$sent" ] && [ "$sent" -ge "$status_frames" ] || fail "the daemon sent '$sent' status frames, fewer than received"
grep -Eq "can: robot base: heartbeat 1 \($heartbeats updates\), state [0-3] \($heartbeats updates\), battery_v 3 \($batteries updates\), wheel_left_mps -1 \($wheels updates\), wheel_right_mps 1 \($wheels updates\)" \
  "$work/daemon.log" || fail "the robot base's signals"
grep -q "robot base heartbeat lost" "$work/daemon.log" || fail "no heartbeat-loss warning"
grep -q "warning: bus-off" "$work/daemon.log" || fail "no bus-off warning"
grep -q "a peer connected" "$work/daemon.log" && grep -q "the peer closed" "$work/daemon.log" ||
  fail "the daemon did not see the sender connect and leave"
[ -e "$work/can.sock" ] && fail "the daemon left its socket file behind"
echo "ok: CAN HIL ($mode): $((data_frames + 3)) frames counted, $status_frames status frames back"
