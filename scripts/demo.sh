#!/bin/sh
# Builds gaitd (Release) and runs the estimator on the built-in simulated walk of
# Sabatini 2005: 30 s at 200 Hz, 1.10 m strides, calibrated at 25 °C. Prints one JSON line
# per stride found, then the orientation and position errors against the exact truth.
# Extra arguments go to gaitd-offline (try --help).
set -eu
cd "$(dirname "$0")/.."
cmake --preset release >/dev/null
cmake --build --preset release >/dev/null
exec ./build/release/daemon/gaitd-offline --simulate "$@"
