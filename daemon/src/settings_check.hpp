// Shared by both modes of gaitd-offline: settings checks and the summary line.
#pragma once

#include <string>

#include "gaitd/estimator/stride_estimator.hpp"

namespace gaitd::offline {

// Joins the lines of a multi-line message with "; " (messages are one line).
std::string one_line(std::string text);

// text with each estimator setting that gaitd-offline has an option for named by the option:
// "early_still_s must be ... [min_still_s, 1] s" is "--early-still must be ... [--min-still,
// 1] s". Settings without an option (rate_hz, say) keep their names.
std::string with_option_names(std::string text);

// Throws UsageError with settings.validate()'s problems, joined into one line, the settings
// named by gaitd-offline's options.
void check_settings(const est::EstimatorSettings& settings);

}  // namespace gaitd::offline
