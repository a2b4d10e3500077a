#!/bin/sh
# Builds gaitd with warnings as errors and AddressSanitizer + UBSan, and runs every test.
# This is the README's test command (after scripts/setup.sh) and what CI runs.
set -eu
cd "$(dirname "$0")/.."
cmake --preset ci
cmake --build --preset ci
ctest --preset ci
