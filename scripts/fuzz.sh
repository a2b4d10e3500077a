#!/usr/bin/env bash
# Builds the libFuzzer targets (the `fuzz` preset: clang, ASan + UBSan) and runs each one in
# turn for a bounded time, starting from its committed seed corpus (tests/fuzz/corpus/NAME).
#
#   scripts/fuzz.sh                      every target, 10 s each (CI: about 100 s in all)
#   scripts/fuzz.sh --seconds 300        the long run (issue 7: 5 minutes per target)
#   scripts/fuzz.sh --targets dbc,xbus   some targets only
#
# Options:
#   --seconds N        fuzzing time per target, s (default 10)
#   --targets A,B      targets to run (default: all; names as in tests/fuzz/fuzz_NAME.cpp)
#   --out DIR          where the working corpora, logs and crash inputs go (default: a new
#                      folder under ${TMPDIR:-/tmp}; never inside the repository)
#   --no-build         use the existing build/fuzz
#   --update-corpus    afterwards, merge inputs that add coverage into tests/fuzz/corpus/
#                      (libFuzzer -merge=1; review and keep the committed corpus small)
#
# Prints per target: executions, executions per second, crashes, corpus size, coverage.
# Exits 1 when any target crashed (a crash, a sanitizer report, a failed check, a leak, a
# timeout of one input or running out of memory); the inputs are in OUT/crashes/.
set -euo pipefail

here="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
seconds=10
targets="native_can,dbc,can_signal_decoder,native_uart,xbus,candump,csv,lab_export,client_protocol,config,calibration"
out=""
build=1
update=0
while [[ $# -gt 0 ]]; do
  case "$1" in
    --seconds) seconds="$2"; shift 2 ;;
    --targets) targets="$2"; shift 2 ;;
    --out) out="$2"; shift 2 ;;
    --no-build) build=0; shift ;;
    --update-corpus) update=1; shift ;;
    -h|--help) sed -n '2,22p' "$0" | sed 's/^# \{0,1\}//'; exit 0 ;;
    *) echo "fuzz.sh: unknown option $1 (see --help)" >&2; exit 2 ;;
  esac
done
if ! [[ "$seconds" =~ ^[0-9]+$ ]] || [[ "$seconds" -lt 1 ]]; then
  echo "fuzz.sh: --seconds needs a whole number >= 1" >&2
  exit 2
fi
if [[ -z "$out" ]]; then
  out="$(mktemp -d "${TMPDIR:-/tmp}/gaitd-fuzz.XXXXXX")"
fi
mkdir -p "$out/crashes"
out="$(cd "$out" && pwd)"
case "$out/" in
  "$here"/*) echo "fuzz.sh: --out must be outside the repository ($here)" >&2; exit 2 ;;
esac

bin="$here/build/fuzz/tests/fuzz"
if [[ "$build" -eq 1 ]]; then
  echo "== building the fuzz preset (build/fuzz)"
  start=$(date +%s)
  cmake --preset fuzz -S "$here" >"$out/configure.log" 2>&1 ||
    { cat "$out/configure.log"; exit 1; }
  (cd "$here" && cmake --build --preset fuzz -j "${FUZZ_BUILD_JOBS:-2}") >"$out/build.log" 2>&1 ||
    { tail -50 "$out/build.log"; exit 1; }
  echo "   built in $(( $(date +%s) - start )) s"
fi

# Sanitizer reports end the run with a stack trace; a UBSan finding is fatal (the preset builds
# with -fno-sanitize-recover=undefined).
export ASAN_OPTIONS="${ASAN_OPTIONS:-abort_on_error=1:detect_leaks=1:symbolize=1}"
export UBSAN_OPTIONS="${UBSAN_OPTIONS:-halt_on_error=1:print_stacktrace=1}"

# Per-target libFuzzer options. The client parser must see lines over its 4096-byte limit.
extra_options() {
  case "$1" in
    client_protocol) echo "-max_len=8192" ;;
    config|dbc) echo "-max_len=16384" ;;
    *) echo "-max_len=4096" ;;
  esac
}

failed=0
printf '\n%-20s %12s %10s %8s %8s %8s\n' target executions execs/s crashes corpus cov
IFS=',' read -r -a list <<<"$targets"
for t in "${list[@]}"; do
  exe="$bin/fuzz_$t"
  seeds="$here/tests/fuzz/corpus/$t"
  if [[ ! -x "$exe" ]]; then
    echo "fuzz.sh: no fuzzer $exe (unknown target, or build with the fuzz preset)" >&2
    exit 2
  fi
  work="$out/corpus/$t"
  mkdir -p "$work"
  log="$out/$t.log"
  # The working corpus comes first: libFuzzer adds new inputs to the first folder only, so the
  # committed seeds are read, never written.
  rc=0
  # shellcheck disable=SC2046
  "$exe" -max_total_time="$seconds" -timeout=10 -rss_limit_mb=2048 -print_final_stats=1 \
    -artifact_prefix="$out/crashes/$t-" $(extra_options "$t") "$work" "$seeds" \
    >"$log" 2>&1 || rc=$?
  execs=$(sed -n 's/^stat::number_of_executed_units: *//p' "$log" | tail -1)
  rate=$(sed -n 's/^stat::average_exec_per_sec: *//p' "$log" | tail -1)
  last=$(grep -E '^#[0-9]+' "$log" | tail -1 || true)
  corp=$(sed -n 's/.* corp: \([0-9]*\)\/.*/\1/p' <<<"$last")
  cov=$(sed -n 's/.* cov: \([0-9]*\) .*/\1/p' <<<"$last")
  crashes=$(find "$out/crashes" -maxdepth 1 -name "$t-*" -type f | wc -l)
  if [[ "$rc" -ne 0 && "$crashes" -eq 0 ]]; then
    crashes=1  # died without an artifact (e.g. killed): still a failure
  fi
  printf '%-20s %12s %10s %8s %8s %8s\n' "$t" "${execs:-?}" "${rate:-?}" "$crashes" \
    "${corp:-?}" "${cov:-?}"
  if [[ "$crashes" -ne 0 ]]; then
    failed=1
    echo "   FAILED: see $log" >&2
    grep -m3 -E 'ERROR: |fuzz check failed|runtime error|SUMMARY' "$log" | sed 's/^/   /' >&2 || true
  fi
  if [[ "$update" -eq 1 ]]; then
    "$exe" -merge=1 $(extra_options "$t") "$seeds" "$work" >>"$log" 2>&1 || true
  fi
done

echo
echo "logs, working corpora: $out"
if [[ "$failed" -ne 0 ]]; then
  echo "crash inputs: $out/crashes (reproduce: build/fuzz/tests/fuzz/fuzz_NAME FILE)" >&2
  exit 1
fi
