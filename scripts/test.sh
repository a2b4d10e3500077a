#!/bin/sh
# Builds gaitd with warnings as errors and AddressSanitizer + UBSan and runs every test; then
# builds the SocketCAN tests again without ASan (which cannot run inside User-Mode Linux) and
# runs them on virtual CAN (tests/vcan/run-vcan-test.sh: natively, or in a UML guest).
# This is the README's test command (after scripts/setup.sh) and what CI runs.
# Then every libFuzzer target runs for 10 s from its seed corpus (scripts/fuzz.sh, the fuzz
# preset: clang, ASan + UBSan); the 5-minute runs are by hand: scripts/fuzz.sh --seconds 300.
# The sanitizer builds use -O1 -g1 (the optimisation AddressSanitizer suggests, line tables
# for its reports): about a fifth less compile time than -O2 -g, on a run bounded at 30 min.
set -eu
cd "$(dirname "$0")/.."
cmake --preset ci
cmake --build --preset ci
ctest --preset ci
cmake --preset ci-vcan
cmake --build --preset ci-vcan
ctest --preset ci-vcan
./scripts/fuzz.sh --seconds 10
