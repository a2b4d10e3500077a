// gaitd-offline --candump: one sensor of a candump -L log (proto/candump-log.md), decoded
// exactly as the daemon decodes a CAN bus (drivers::make_candump_replay_source: the same
// native / DBC decoders and SampleClock), through the offline pipeline.
#pragma once

#include <cstdint>
#include <ostream>
#include <string>

#include "offline_options.hpp"

namespace gaitd::offline {

// What a log says about gaitd's native protocol before anything is decoded.
struct NativeLogScan {
  double rate_hz = 0.0;      // the nominal rate the node's first status / FD frame states; 0 = none
  std::uint16_t nodes = 0;   // bit n: frames of native node n were seen (up to the rate's frame)
  std::uint64_t frames = 0;  // frames read by the scan
};

// Reads the log up to the first status or FD frame of `node` that states a rate (to the end
// when there is none). Throws proto::InputError (unreadable file, malformed line: file:line).
NativeLogScan scan_native_log(const std::string& path, int node);

// Runs the log; writes the strides and the trajectory where the options say, notes and the
// summary line on log. The nominal rate is --rate, else the node's status frames' / the
// mapping's time.rate_hz, else 1 / the median time step of the decoded samples, else 200 Hz
// (with a note). Returns the exit code. Throws proto::FileError (the log, the mapping, the
// calibration) and UsageError.
int run_candump(const OfflineOptions& o, std::ostream& log);

}  // namespace gaitd::offline
