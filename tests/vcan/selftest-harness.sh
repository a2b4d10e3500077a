#!/bin/sh
# shellcheck disable=SC2016  # the single-quoted $ are meant literally
# Checks run-vcan-test.sh itself (ctest: vcan.harness): the test's exit status and output come
# back from the guest, arguments keep their spaces and quotes, a missing UML, an impossible
# native run or a hung guest fails loudly instead of skipping, and nothing of a killed guest
# runs on on the host. Three guest boots.
set -eu
here=$(cd "$(dirname "$0")" && pwd -P)
runner=$here/run-vcan-test.sh
parent=${GAITD_VCAN_WORK_DIR:-${TMPDIR:-/tmp}}
mkdir -p "$parent"
work=$(mktemp -d "$parent/selftest.XXXXXX")
out=$work/out
trap 'rm -rf "$work"' EXIT
export GAITD_VCAN_WORK_DIR="$work" # run directories kept by failing runs go away with it
failures=0
check() {  # check <description> <condition...>
  what=$1
  shift
  if "$@"; then echo "ok: $what"; else echo "FAILED: $what"; failures=$((failures + 1)); fi
}

# 1. Status, output, arguments and the interfaces, from inside the guest (or natively).
status=0
"$runner" /bin/sh -c 'printf "[%s]\n" "$@"; echo "mode=$GAITD_VCAN_MODE"
  for i in "$GAITD_VCAN_IF0" "$GAITD_VCAN_IF1" "$GAITD_VCAN_IF2" "$GAITD_VCAN_IF3"; do
    ip -o link show dev "$i"; done; exit 3' \
  sh "a b" "it's" '$HOME' >"$out" 2>&1 || status=$?
cat "$out"
check "the test's exit status (3) is the runner's" [ "$status" -eq 3 ]
check "arguments keep spaces" grep -qx '\[a b\]' "$out"
check "arguments keep quotes" grep -qx "\\[it's\\]" "$out"
check "arguments are not expanded" grep -qx '\[\$HOME\]' "$out"
check "the four interfaces exist with mtu 72" [ "$(grep -c 'mtu 72' "$out")" -eq 4 ]
check "the timings are reported" grep -q 'boot .* s, CAN set-up .* s, test .* s' "$out"

# 2. No UML kernel: fails loudly, no skip.
status=0
GAITD_VCAN_MODE=uml GAITD_VCAN_UML=/nonexistent/linux.uml "$runner" /bin/true >"$out" 2>&1 ||
  status=$?
cat "$out"
check "a missing UML kernel fails" [ "$status" -ne 0 ]
check "... with a message" grep -q 'FAIL: no vcan available' "$out"

# 3. Native forced on a kernel without vcan: fails loudly (on a host with vcan it must work).
status=0
GAITD_VCAN_MODE=native "$runner" /bin/true >"$out" 2>&1 || status=$?
cat "$out"
if grep -q 'cannot create a vcan' "$out"; then
  check "forced native on a kernel without vcan fails" [ "$status" -ne 0 ]
else
  check "forced native on a kernel with vcan works" [ "$status" -eq 0 ]
fi

# 4. A guest that does not finish is killed by the host-side timeout and fails the run.
status=0
GAITD_VCAN_TIMEOUT=2 "$runner" /bin/sleep 100 >"$out" 2>&1 || status=$?
cat "$out"
check "a hung test is killed and fails" [ "$status" -ne 0 ]
check "... with a message" grep -Eq 'did not finish within 2 s|timed out after 2 s' "$out"

# 5. Nothing of a killed guest runs on: its processes are host processes under UML's ptrace,
# and killing UML alone lets them go on natively, as root on the host. The guest's command
# says it started, waits past the timeout and then writes a host path (which the guest
# itself cannot: its root is read-only and its /tmp its own).
status=0
escaped=$work/escaped
GAITD_VCAN_TIMEOUT=10 "$runner" /bin/sh -c 'echo guest-command-started; sleep 8; echo escaped > "$1"' \
  sh "$escaped" >"$out" 2>&1 || status=$?
cat "$out"
sleep 4
check "a guest killed by the timeout fails" [ "$status" -ne 0 ]
if grep -q guest-command-started "$out"; then
  check "no process of the killed guest ran on on the host" [ ! -e "$escaped" ]
else
  echo "note: the guest did not start its command within 10 s (a slow host): the check that" \
    "nothing of it runs on was not made"
fi

# 6. A relative path is refused.
status=0
"$runner" true >"$out" 2>&1 || status=$?
check "a relative test path is refused" [ "$status" -ne 0 ]

[ "$failures" -eq 0 ] || { echo "$failures check(s) failed"; exit 1; }
echo "all harness checks passed"
