// gaitd-offline --simulate: the paper's simulated walk through the same pipeline.
#pragma once

#include <ostream>

#include "offline_options.hpp"

namespace gaitd::offline {

// Simulates, optionally writes the sensor recording, truth and calibration table, runs the
// estimator and writes the strides and a summary with RMSE_theta and RMSE_d on log. Returns
// the exit code. Throws proto::FileError and UsageError.
int run_simulation(const OfflineOptions& o, std::ostream& log);

}  // namespace gaitd::offline
