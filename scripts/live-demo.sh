#!/bin/sh
# The README's main command: builds gaitd (Release), then runs the whole live chain for about
# 15 seconds — two simulated foot units (gaitd-sim, the paper's walk, 1.10 m strides, left and
# right foot half a cycle apart) on two pseudo-terminals as USB-serial IMUs would be, gaitd
# reading them with its serial driver, decoder, calibration and estimator, and gaitctl showing
# the strides as they come — then stops gaitd cleanly (SIGTERM) and shows what it stored.
# Everything lives in a temporary directory; nothing is installed.
#   SECONDS_TO_WATCH=30 ./scripts/live-demo.sh    watch longer
set -eu
cd "$(dirname "$0")/.."
cmake --preset release >/dev/null
cmake --build --preset release >/dev/null
bin=build/release/daemon
watch_s=${SECONDS_TO_WATCH:-15}

dir=$(mktemp -d /tmp/gaitd-demo.XXXXXX)
pids=""
cleanup() {
  for p in $pids; do kill "$p" 2>/dev/null || true; done
  wait 2>/dev/null || true
  rm -rf "$dir"
}
trap cleanup EXIT INT TERM

sim_s=$((watch_s + 10))
"$bin/gaitd-sim" --pty "$dir/tty-left" --sensor left_foot:0 --duration "$sim_s" \
  --calibration-out "$dir/left.json" >"$dir/sim-left.log" 2>&1 &
pids="$pids $!"
"$bin/gaitd-sim" --pty "$dir/tty-right" --sensor right_foot:1:0.66 --duration "$sim_s" \
  --seed 2 --calibration-out "$dir/right.json" >"$dir/sim-right.log" 2>&1 &
pids="$pids $!"
for _ in $(seq 100); do
  [ -e "$dir/tty-left" ] && [ -e "$dir/tty-right" ] && [ -e "$dir/left.json" ] && \
    [ -e "$dir/right.json" ] && break
  sleep 0.05
done

cat >"$dir/gaitd.toml" <<TOML
# A configuration for this demo (the full reference: systemd/gaitd.toml).
[daemon]
socket = "$dir/gaitd.sock"
store = "$dir/gaitd.db"
log_level = "info"

[[sensor]]
name = "left_foot"
transport = "uart"
device = "$dir/tty-left"
protocol = "native"
calibration = "$dir/left.json"

[[sensor]]
name = "right_foot"
transport = "uart"
device = "$dir/tty-right"
protocol = "native"
calibration = "$dir/right.json"
TOML

echo "== gaitd (log: plain lines on stderr) =="
"$bin/gaitd" --config "$dir/gaitd.toml" &
gaitd_pid=$!
pids="$pids $gaitd_pid"
for _ in $(seq 100); do
  [ -S "$dir/gaitd.sock" ] && break
  kill -0 "$gaitd_pid" 2>/dev/null || { wait "$gaitd_pid" || exit $?; }
  sleep 0.05
done

echo "== gaitctl watch for ${watch_s} s =="
"$bin/gaitctl" --socket "$dir/gaitd.sock" -x "$watch_s" watch

echo "== gaitctl devices =="
"$bin/gaitctl" --socket "$dir/gaitd.sock" devices

echo "== stopping gaitd (SIGTERM) =="
kill -TERM "$gaitd_pid"
status=0
wait "$gaitd_pid" || status=$?
pids=$(echo "$pids" | sed "s/ $gaitd_pid//")
echo "gaitd exited with status $status"
echo "== the store after the run: strides per foot =="
if command -v sqlite3 >/dev/null 2>&1; then
  sqlite3 "$dir/gaitd.db" \
    "SELECT device, COUNT(*), printf('%.3f m', AVG(length_m)) FROM strides GROUP BY device;"
fi
exit "$status"
