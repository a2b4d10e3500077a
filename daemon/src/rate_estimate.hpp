// The nominal sample rate of a recording, from its time stamps (EstimatorSettings::rate_hz
// sizes the detector window, so it must be known before the first sample is fed).
#pragma once

#include <span>

namespace gaitd::offline {

// 1 / the median time step of the given (non-decreasing) time stamps, rounded to 0.001 Hz so
// that k/rate time stamps written with finite precision give back the rate they came from.
// When more than half of the steps are zero (repeated time stamps), the mean step over the
// span is used instead. Returns 0 when there is no positive step (fewer than 2 samples, or
// all at one time).
double estimate_rate_hz(std::span<const double> times_s);

}  // namespace gaitd::offline
