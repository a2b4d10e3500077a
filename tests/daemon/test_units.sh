#!/bin/sh
# Checks gaitd's systemd integration (systemd/, docs/systemd.md) without a running systemd:
#
#   test_units.sh install  SOURCE_DIR BUILD_DIR CMAKE [GAITD_EXE]
#   test_units.sh verify   SOURCE_DIR BUILD_DIR CMAKE [GAITD_EXE]
#   test_units.sh security SOURCE_DIR BUILD_DIR CMAKE [GAITD_EXE]
#
# Each mode first installs BUILD_DIR (`cmake --install --prefix /usr`) into a DESTDIR of its
# own, and checks the units as installed, i.e. with the paths install.cmake wrote into them
# (install: every component, so the whole build must be there; the others: component
# systemd only).
#   install:  the expected files, their paths rewritten for /usr and /usr/local, an edited
#             configuration kept on reinstall, and the sysusers/tmpfiles snippets applied
#             with systemd-sysusers/systemd-tmpfiles --root to the DESTDIR.
#   verify:   `systemd-analyze verify` of both units; any message about a gaitd unit fails.
#             ExecStart= must name an executable file: GAITD_EXE (the built gaitd) if given,
#             else /bin/true.
#   security: `systemd-analyze security --offline=true` of the service; fails above 2.5.
# Exit 77 (skipped) only when systemd-analyze is not installed (Debian package: systemd).
set -eu

mode=${1:?mode: install, verify or security}
src=${2:?source dir}
build=${3:?build dir}
cmake=${4:?cmake}
gaitd_exe=${5:-}
max_exposure=2.5

if ! command -v systemd-analyze >/dev/null 2>&1; then
  echo "SKIP: systemd-analyze not installed (Debian package systemd)"
  exit 77
fi

# (No "gaitd" in this name: verify's messages are matched on it.)
work=$(mktemp -d "${TMPDIR:-/tmp}/units-test.XXXXXX")
trap 'rm -rf "$work"' EXIT
fail() {
  echo "FAIL: $*" >&2
  exit 1
}

# install_to PREFIX DESTDIR [COMPONENT]: cmake --install into DESTDIR (output in
# DESTDIR.log); everything, or only COMPONENT.
install_to() {
  if ! DESTDIR="$2" "$cmake" --install "$build" --prefix "$1" ${3:+--component "$3"} \
       >"$2.log" 2>&1; then
    cat "$2.log" >&2
    fail "cmake --install $build --prefix $1 ${3:+--component $3 }failed"
  fi
}

# has FILE LINE: FILE has exactly this line.
has_line() {
  grep -qxF -- "$2" "$1" || fail "$1: no line '$2'; it has: $(grep -E "^${2%%=*}=" "$1" || true)"
}

# install: everything, as a lab would (the binaries too, so the build must be complete);
# verify and security: only the component "systemd" (the units and snippets).
component=systemd
[ "$mode" != install ] || component=
root="$work/root"
install_to /usr "$root" $component
units="$root/usr/lib/systemd/system"
[ -f "$units/gaitd.service" ] || fail "not installed: /usr/lib/systemd/system/gaitd.service"
[ -f "$units/gaitd.socket" ] || fail "not installed: /usr/lib/systemd/system/gaitd.socket"

case "$mode" in
install)
  for f in usr/lib/sysusers.d/gaitd.conf usr/lib/tmpfiles.d/gaitd.conf \
           usr/share/doc/gaitd/systemd.md; do
    [ -f "$root/$f" ] || fail "not installed: /$f"
  done
  has_line "$units/gaitd.service" "ExecStart=/usr/bin/gaitd --config /etc/gaitd/gaitd.toml"
  has_line "$units/gaitd.service" "Documentation=file:/usr/share/doc/gaitd/systemd.md"
  has_line "$units/gaitd.socket" "ListenStream=/run/gaitd/gaitd.sock"
  if [ -n "$gaitd_exe" ]; then
    [ -x "$root/usr/bin/gaitd" ] || fail "not installed: /usr/bin/gaitd (ExecStart= names it)"
  fi
  cmp -s "$src/systemd/gaitd.sysusers" "$root/usr/lib/sysusers.d/gaitd.conf" ||
    fail "/usr/lib/sysusers.d/gaitd.conf differs from systemd/gaitd.sysusers"

  # The configuration: only when the example exists in the tree (it is someone else's file).
  if [ -f "$src/systemd/gaitd.toml" ]; then
    conf="$root/etc/gaitd/gaitd.toml"
    cmp -s "$src/systemd/gaitd.toml" "$conf" || fail "/etc/gaitd/gaitd.toml: not the example"
    cmp -s "$src/systemd/gaitd.toml" "$root/usr/share/doc/gaitd/gaitd.toml.example" ||
      fail "/usr/share/doc/gaitd/gaitd.toml.example: not the example"
    # A reinstall keeps the lab's edits.
    echo "# edited by the lab" >>"$conf"
    install_to /usr "$root"
    tail -n 1 "$conf" | grep -qxF "# edited by the lab" ||
      fail "a reinstall overwrote the edited /etc/gaitd/gaitd.toml"
  else
    echo "note: systemd/gaitd.toml is not in the tree yet; configuration not checked"
  fi

  # Another prefix: the paths follow it (GNUInstallDirs: /usr/local/etc, not /etc).
  local_root="$work/local"
  install_to /usr/local "$local_root" systemd
  has_line "$local_root/usr/local/lib/systemd/system/gaitd.service" \
    "ExecStart=/usr/local/bin/gaitd --config /usr/local/etc/gaitd/gaitd.toml"
  has_line "$local_root/usr/local/lib/systemd/system/gaitd.socket" \
    "Documentation=file:/usr/local/share/doc/gaitd/systemd.md"
  if [ -f "$src/systemd/gaitd.toml" ]; then
    [ -f "$local_root/usr/local/etc/gaitd/gaitd.toml" ] ||
      fail "--prefix /usr/local: /usr/local/etc/gaitd/gaitd.toml not installed"
  fi

  # The snippets, applied to the DESTDIR as to a host.
  mkdir -p "$root/etc"
  systemd-sysusers --root="$root" >"$work/sysusers.log" 2>&1 ||
    { cat "$work/sysusers.log" >&2; fail "systemd-sysusers --root rejected the snippet"; }
  grep -q '^gaitd:x:[0-9]*:[0-9]*:gait lab daemon:/var/lib/gaitd:' "$root/etc/passwd" ||
    fail "systemd-sysusers made no user gaitd: $(cat "$root/etc/passwd")"
  grep -q '^gaitd:x:[0-9]*:' "$root/etc/group" || fail "systemd-sysusers made no group gaitd"
  if [ "$(id -u)" -eq 0 ]; then
    systemd-tmpfiles --root="$root" --create >"$work/tmpfiles.log" 2>&1 ||
      { cat "$work/tmpfiles.log" >&2; fail "systemd-tmpfiles --root --create failed"; }
    gid=$(sed -n 's/^gaitd:x:\([0-9]*\):.*/\1/p' "$root/etc/group")
    for d in var/lib/gaitd var/lib/gaitd/recordings; do
      [ "$(stat -c '%a %g' "$root/$d")" = "750 $gid" ] ||
        fail "/$d: $(stat -c '%a %U:%G' "$root/$d"), want 750 gaitd:gaitd"
    done
  else
    # Not root: systemd-tmpfiles cannot chown to gaitd. Its lines are still read (a bad
    # line fails), with every item filtered out by a prefix that matches none.
    systemd-tmpfiles --root="$root" --create --prefix=/nonexistent ||
      fail "systemd-tmpfiles rejected tmpfiles.d/gaitd.conf"
    echo "note: not root; tmpfiles.d/gaitd.conf read, not applied"
  fi
  echo "installed files and paths OK"
  ;;

verify)
  # A copy of the installed units whose ExecStart= names an executable that exists here.
  exe=${gaitd_exe:-/bin/true}
  mkdir "$work/units"
  cp "$units/gaitd.socket" "$work/units/"
  sed "s|^ExecStart=/usr/bin/gaitd |ExecStart=$exe |" "$units/gaitd.service" \
    >"$work/units/gaitd.service"
  grep -q "^ExecStart=$exe " "$work/units/gaitd.service" || fail "ExecStart= not rewritten"
  # Warnings are printed at "info" and above; verify exits 0 on most of them (an unknown key,
  # a bad value), so its messages are what counts. It also reports on other units it loads
  # (targets, modprobe@): only lines about gaitd's units fail the test.
  set +e
  out=$(cd "$work/units" && SYSTEMD_LOG_LEVEL=info SYSTEMD_LOG_COLOR=0 \
        systemd-analyze verify ./gaitd.socket ./gaitd.service 2>&1)
  rc=$?
  set -e
  [ -z "$out" ] || printf '%s\n' "$out"
  ours=$(printf '%s\n' "$out" | grep -i 'gaitd' || true)
  [ -z "$ours" ] || fail "systemd-analyze verify reports on gaitd's units"
  [ "$rc" -eq 0 ] || fail "systemd-analyze verify exited with $rc"
  echo "systemd-analyze verify: gaitd.socket gaitd.service OK (ExecStart=$exe)"
  ;;

security)
  set +e
  out=$(SYSTEMD_LOG_COLOR=0 systemd-analyze security --offline=true --no-pager \
        "$units/gaitd.service" 2>&1)
  rc=$?
  set -e
  line=$(printf '%s\n' "$out" | grep 'Overall exposure level for gaitd.service:' || true)
  if [ -z "$line" ]; then
    printf '%s\n' "$out" >&2
    fail "systemd-analyze security (exit $rc) printed no overall exposure"
  fi
  # "→ Overall exposure level for gaitd.service: 1.2 OK 🙂"
  exposure=$(printf '%s\n' "$line" | sed 's/.*gaitd\.service: *\([0-9.]*\) *\([A-Z]*\).*/\1/')
  verdict=$(printf '%s\n' "$line" | sed 's/.*gaitd\.service: *\([0-9.]*\) *\([A-Z]*\).*/\2/')
  echo "systemd-analyze security: gaitd.service exposure $exposure $verdict"
  if awk -v e="$exposure" -v m="$max_exposure" 'BEGIN { exit !(e + 0 > m + 0) }'; then
    printf '%s\n' "$out" | grep '✗' >&2 || true
    fail "exposure $exposure is above $max_exposure"
  fi
  ;;

*)
  fail "unknown mode $mode"
  ;;
esac
