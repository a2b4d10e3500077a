#!/bin/sh
# run-vcan-test.sh <absolute test binary> [args...]
#
# Runs a test that needs SocketCAN against real virtual CAN interfaces and exits with the
# test's own exit status. How and why: docs/testing-vcan.md and
# /work/shared/design/TESTING-VCAN.md (read its safety rules before changing the guest).
#
#  * Native, when this host's kernel can create a vcan (`ip link add ... type vcan` works,
#    which needs root): creates gaitdvcan0 ... gaitdvcan3 (never touching an existing vcan0),
#    runs the binary, deletes them. Native runs are serialised with flock, because the
#    interfaces are shared by the whole host.
#  * Otherwise inside User-Mode Linux (Debian's user-mode-linux): boots linux.uml with the
#    host root mounted READ-ONLY through hostfs and a generated /bin/sh init (never systemd),
#    under a host-side `timeout`. The guest loads can, can-raw, can-dev and vcan, creates
#    vcan0 ... vcan3 (mtu 72, for CAN FD), runs the binary and writes its output and exit
#    status into a per-run results directory, the only host directory it can write (a second
#    hostfs mount), then powers off. UML instances are independent (own umid and uml_dir per
#    run), so ctest -j runs them in parallel.
#  * Neither: fails (exit 1) with a message. A vcan test is never skipped silently.
#
# The binary sees GAITD_VCAN_IF0 ... GAITD_VCAN_IF3 (the interfaces: IF0 and IF1 for most
# tests, all four for several buses at once), GAITD_VCAN_SPARE (a name free for a test to
# create) and GAITD_VCAN_MODE (native or uml).
#
# Environment (all optional):
#   GAITD_VCAN_MODE      auto (default) | native | uml: force one way (and fail if it cannot work)
#   GAITD_VCAN_TIMEOUT   seconds for the whole guest run, host side (default 120)
#   GAITD_VCAN_MEM       guest memory (default 256M)
#   GAITD_VCAN_UML       the UML kernel (default: linux.uml from PATH)
#   GAITD_VCAN_WORK_DIR  where per-run directories go (default: <binary's dir>/vcan-runs); a
#                        run's directory is removed when the test passes, kept when it fails
#   GAITD_VCAN_KEEP=1    keep the run directory also when the test passes
set -eu

me="run-vcan-test.sh"
say() { printf '%s: %s\n' "$me" "$*" >&2; }
die() {
  printf '%s: FAIL: %s\n' "$me" "$*" >&2
  exit 1
}
now() { date +%s.%N; }
elapsed() { awk -v a="$1" -v b="$2" 'BEGIN { printf "%.2f", b - a }'; }

[ $# -ge 1 ] || die "usage: $me <absolute test binary> [args...]"
bin=$1
shift
case $bin in
  /*) ;;
  *) die "the test binary must be an absolute path (the guest's working directory is /): $bin" ;;
esac
if [ ! -f "$bin" ] || [ ! -x "$bin" ]; then die "not an executable file: $bin"; fi

mode=${GAITD_VCAN_MODE:-auto}
timeout_s=${GAITD_VCAN_TIMEOUT:-120}
mem=${GAITD_VCAN_MEM:-256M}
work_root=${GAITD_VCAN_WORK_DIR:-$(dirname "$bin")/vcan-runs}
case $mode in auto | native | uml) ;; *) die "GAITD_VCAN_MODE must be auto, native or uml: $mode" ;; esac
case $timeout_s in '' | *[!0-9]*) die "GAITD_VCAN_TIMEOUT must be a number of seconds" ;; esac

# Quotes one word for /bin/sh.
shquote() { printf "'%s'" "$(printf '%s' "$1" | sed "s/'/'\\\\''/g")"; }

# ---------------------------------------------------------------------------------------
# Native vcan

native_lock() {
  lock=/run/lock/gaitd-vcan-native.lock
  [ -d /run/lock ] && [ -w /run/lock ] || lock=${TMPDIR:-/tmp}/gaitd-vcan-native.lock
  exec 9>>"$lock"
  flock 9
}

native_probe() {
  command -v ip >/dev/null 2>&1 || { probe_error="ip (iproute2) not found"; return 1; }
  ip link del dev gaitdvcanprobe 2>/dev/null || true  # left by a killed run (we hold the lock)
  if probe_error=$(ip link add dev gaitdvcanprobe type vcan 2>&1); then
    ip link del dev gaitdvcanprobe
    return 0
  fi
  [ -n "$probe_error" ] || probe_error="ip link add failed"
  return 1
}

run_native() {
  if0=gaitdvcan0 if1=gaitdvcan1 if2=gaitdvcan2 if3=gaitdvcan3 spare=gaitdvcan7
  cleanup_native() {
    for i in $if0 $if1 $if2 $if3 $spare; do ip link del dev "$i" 2>/dev/null || true; done
  }
  trap cleanup_native EXIT
  cleanup_native
  for i in $if0 $if1 $if2 $if3; do
    if ! { ip link add dev "$i" type vcan && ip link set dev "$i" mtu 72 up; }; then
      die "cannot create $i natively"
    fi
  done
  say "native vcan ($if0 ... $if3) on $(uname -r)"
  status=0
  GAITD_VCAN_IF0=$if0 GAITD_VCAN_IF1=$if1 GAITD_VCAN_IF2=$if2 GAITD_VCAN_IF3=$if3 \
    GAITD_VCAN_SPARE=$spare GAITD_VCAN_MODE=native \
    timeout --kill-after=10 "$timeout_s" "$bin" "$@" || status=$?
  [ "$status" -ne 124 ] || say "the test timed out after $timeout_s s"
  exit "$status"
}

if [ "$mode" != uml ]; then
  native_lock
  if native_probe; then
    run_native "$@"
  fi
  flock -u 9
  exec 9>&-
  [ "$mode" = auto ] || die "GAITD_VCAN_MODE=native, but this kernel cannot create a vcan: $probe_error"
fi

# ---------------------------------------------------------------------------------------
# User-Mode Linux

uml=${GAITD_VCAN_UML:-linux.uml}
uml_path=$(command -v "$uml" 2>/dev/null) || uml_path=
if [ -z "$uml_path" ] || [ ! -x "$uml_path" ]; then
  native="the host kernel cannot create one (${probe_error:-})"
  [ "$mode" != uml ] || native="native vcan not tried (GAITD_VCAN_MODE=uml)"
  die "no vcan available: $native and the" \
    "User-Mode Linux kernel '$uml' is not installed (Debian package user-mode-linux;" \
    "scripts/setup.sh installs it). Refusing to skip a vcan test."
fi
set -- "$bin" "$@"
modules_ok=
for d in /usr/lib/uml/modules/*/kernel; do
  [ -f "$d/drivers/net/can/vcan.ko" ] && [ -f "$d/net/can/can-raw.ko" ] && modules_ok=$d
done
[ -n "$modules_ok" ] || die "UML's CAN modules (vcan.ko, can-raw.ko) are not under /usr/lib/uml/modules/"
for tool in timeout awk; do
  command -v "$tool" >/dev/null 2>&1 || die "$tool not found on the host"
done

mkdir -p "$work_root"
work_root=$(cd "$work_root" && pwd -P)
run=$(mktemp -d "$work_root/run.XXXXXX")
case $run in
  *[!A-Za-z0-9._/-]*) die "the run directory must be a plain path (it goes on the kernel command line): $run" ;;
esac
results=$run/results
mkdir "$results" "$run/uml"
umid=gaitd-$(basename "$run" | tr -c 'A-Za-z0-9\n' '-')-$$
init=$run/guest-init.sh

cmd=""
for a in "$@"; do cmd="$cmd $(shquote "$a")"; done

# The guest mounts its own tmpfs on /tmp and /run, which hides a checkout or build tree the
# host keeps there (CI may clone under /tmp): such trees are mounted again at the same path,
# read-only, from the host.
repo=$(cd "$(dirname "$0")/../.." && pwd)
remount=""
for d in "$repo" "$(dirname "$bin")"; do
  case $d in
    "$repo"/* ) [ "$d" = "$repo" ] || continue ;;
  esac
  case $d in
    /tmp | /tmp/* | /run | /run/*)
      remount="$remount
mkdir -p $(shquote "$d") && mount -r -t hostfs none $(shquote "$d") -o $(shquote "$d") ||
  setup_failed $(shquote "cannot mount the host's $d read-only")" ;;
  esac
done

# The guest's init. It runs as PID 1 in the guest, as root over a read-only host root:
# it writes only to its own tmpfs mounts and to $results (the hostfs mount below).
# The guest's processes are host processes that UML runs under ptrace. When the UML kernel
# dies (the host-side timeout kills it), they are let go and go on running natively on the
# host, as root: an init that went on then mounted tmpfs over the host's /tmp and /run, and
# its power-off would have powered off the host. So UML runs in a PID and mount namespace of
# its own where the host allows it (isolate, below: nothing of the guest outlives it, and
# its mounts stay in the namespace), and the init checks that it is in the guest (UML's
# /proc/cpuinfo) before anything that changes the system, and stops otherwise.
cat >"$init" <<EOF
#!/bin/sh
# Generated by tests/vcan/run-vcan-test.sh for one run; PID 1 of a User-Mode Linux guest.
export PATH=/usr/sbin:/usr/bin:/sbin:/bin
export HOME=/tmp LC_ALL=C.UTF-8
in_guest() { grep -qs '^vendor_id.*User Mode Linux' /proc/cpuinfo; }
guest_off() { in_guest || exit 1; sync; poweroff -f; echo o > /proc/sysrq-trigger; sleep 10; }
# The host's /proc (through hostfs) until the guest's own is mounted: only this mount comes
# before the check.
mount -t proc proc /proc
in_guest || exit 1
mount -t sysfs sysfs /sys
mount -t tmpfs -o mode=1777 tmpfs /tmp
mount -t tmpfs -o mode=0755 tmpfs /run
mkdir -p /run/gaitd-results
if ! mount -t hostfs none /run/gaitd-results -o $results; then
  echo "gaitd-vcan guest: cannot mount the results directory $results"
  guest_off
fi
R=/run/gaitd-results
date +%s.%N > \$R/t-init
setup_failed() {
  echo "\$1" > \$R/setup-error
  echo "gaitd-vcan guest: \$1"
  guest_off
}
$remount
M=/usr/lib/uml/modules/\$(uname -r)/kernel
[ -d "\$M" ] || setup_failed "no modules for the guest kernel \$(uname -r) under /usr/lib/uml/modules"
for m in net/can/can.ko net/can/can-raw.ko drivers/net/can/dev/can-dev.ko drivers/net/can/vcan.ko; do
  insmod "\$M/\$m" 2>> \$R/setup.log || setup_failed "insmod \$M/\$m failed: \$(tail -n 1 \$R/setup.log)"
done
for i in vcan0 vcan1 vcan2 vcan3; do
  { ip link add dev \$i type vcan && ip link set dev \$i mtu 72 up; } 2>> \$R/setup.log ||
    setup_failed "cannot create \$i: \$(tail -n 1 \$R/setup.log)"
done
uname -r > \$R/guest-kernel
export GAITD_VCAN_IF0=vcan0 GAITD_VCAN_IF1=vcan1 GAITD_VCAN_IF2=vcan2 GAITD_VCAN_IF3=vcan3
export GAITD_VCAN_SPARE=vcan7 GAITD_VCAN_MODE=uml
export UBSAN_OPTIONS=print_stacktrace=1:halt_on_error=1
cd /tmp
date +%s.%N > \$R/t-test
$cmd > \$R/output.log 2>&1 < /dev/null
echo \$? > \$R/status.part && mv \$R/status.part \$R/status
date +%s.%N > \$R/t-done
guest_off
EOF
chmod 0755 "$init"

# Kills what is left of this run's UML (by its unique umid): UML's helper processes can
# outlive a killed kernel process, stopped under ptrace.
sweep_uml() {
  for p in $(pgrep -f -- "umid=$umid( |\$)" 2>/dev/null || true); do
    kill -KILL "$p" 2>/dev/null || true
  done
}

# The process tree of this run: the pid given and all its descendants (the UML kernel, its
# helpers, and the guest's processes, which UML runs as host processes under ptrace).
run_tree() {
  ps -eo pid=,ppid= | awk -v root="$1" '
    { parent[$1] = $2 }
    END { for (p in parent) { q = p; while (q != root && q in parent && q > 1) q = parent[q]
                              if (q == root) print p } }'
}
# Stops the whole tree first and only then kills it. Killing the UML kernel while its
# guest's processes run would let them go (they are its ptrace tracees) to run on natively
# on the host, as root, for as long as they live; stopped, they die with the SIGKILL.
kill_run() {
  pids=$(run_tree "$1")
  [ -n "$pids" ] || return 0
  # shellcheck disable=SC2086  # one pid per word
  kill -STOP $pids 2>/dev/null || true
  # shellcheck disable=SC2086
  kill -KILL $pids 2>/dev/null || true
}

# The guest in a PID and mount namespace of its own where the host allows it: a guest
# process that kill_run missed dies when the namespace's first process (UML) does, and its
# mounts stay in the namespace. The host-side timeout is a watchdog that calls kill_run.
isolate=""
if unshare --pid --fork --mount --mount-proc --kill-child /bin/true 2>/dev/null; then
  isolate="unshare --pid --fork --mount --mount-proc --kill-child"
else
  say "no PID and mount namespace for the guest (unshare failed): the init's own checks" \
    "keep a guest process that outlives UML from changing the host"
fi
t0=$(now)
# shellcheck disable=SC2086  # $isolate is a command and its options, or nothing
$isolate "$uml_path" mem="$mem" root=/dev/root rootfstype=hostfs \
  rootflags=/ ro init="$init" con=null con0=fd:0,fd:1 umid="$umid" uml_dir="$run/uml" \
  </dev/null >"$run/console.log" 2>&1 &
uml_pid=$!
(
  sleep "$timeout_s"
  : >"$run/timed-out"
  kill_run "$uml_pid"
) </dev/null >/dev/null 2>&1 &
watchdog=$!
trap 'kill_run "$uml_pid"; kill_run "$watchdog"; sweep_uml; say "interrupted; run directory kept: $run"; exit 130' INT TERM HUP
uml_status=0
wait "$uml_pid" || uml_status=$?
kill_run "$watchdog"
wait "$watchdog" 2>/dev/null || true
trap - INT TERM HUP
sweep_uml
t1=$(now)

if [ -s "$results/output.log" ]; then
  cat "$results/output.log"
  if grep -q 'Shadow memory range interleaves with an existing memory mapping' "$results/output.log"; then
    say "AddressSanitizer cannot run inside User-Mode Linux (the guest's address space is too" \
      "small for its shadow memory): build this test without -fsanitize=address, as" \
      "tests/drivers/can.cmake does; UBSan works"
  fi
fi

fail_run() {
  printf '%s: FAIL: %s\n' "$me" "$*" >&2
  say "last lines of the guest console ($run/console.log):"
  tail -n 25 "$run/console.log" >&2 || true
  say "run directory kept: $run"
  exit 1
}
if [ -e "$run/timed-out" ]; then
  fail_run "the UML guest did not finish within $timeout_s s (GAITD_VCAN_TIMEOUT) and was killed"
fi
[ ! -s "$results/setup-error" ] || fail_run "guest set-up failed: $(cat "$results/setup-error")"
[ -f "$results/t-init" ] || fail_run "the UML guest did not start its init (exit status $uml_status)"
status=$(cat "$results/status" 2>/dev/null || true)
case $status in
  '' | *[!0-9]*) fail_run "the guest reported no exit status for the test (UML exit status $uml_status)" ;;
esac

boot=$(elapsed "$t0" "$(cat "$results/t-init")")
setup=$(elapsed "$(cat "$results/t-init")" "$(cat "$results/t-test")")
test_time=$(elapsed "$(cat "$results/t-test")" "$(cat "$results/t-done")")
total=$(elapsed "$t0" "$t1")
say "User-Mode Linux $(cat "$results/guest-kernel" 2>/dev/null): boot $boot s, CAN set-up $setup s," \
  "test $test_time s, total $total s; test exit status $status"
if [ "$status" -eq 0 ] && [ "${GAITD_VCAN_KEEP:-0}" != 1 ]; then
  rm -rf "$run"
else
  say "run directory kept: $run"
fi
exit "$status"
