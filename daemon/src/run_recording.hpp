// gaitd-offline --input: a CSV recording through the pipeline.
#pragma once

#include <ostream>

#include "offline_options.hpp"

namespace gaitd::offline {

// Runs the recording; writes the strides and the trajectory where the options say and the
// summary line on log. Returns the exit code. Throws proto::FileError and UsageError.
int run_recording(const OfflineOptions& o, std::ostream& log);

}  // namespace gaitd::offline
