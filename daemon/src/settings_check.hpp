// Shared by both modes of gaitd-offline: settings checks and the summary line.
#pragma once

#include <string>

#include "gaitd/estimator/stride_estimator.hpp"

namespace gaitd::offline {

// Joins the lines of a multi-line message with "; " (messages are one line).
std::string one_line(std::string text);

// Throws UsageError with settings.validate()'s problems, joined into one line.
void check_settings(const est::EstimatorSettings& settings);

}  // namespace gaitd::offline
