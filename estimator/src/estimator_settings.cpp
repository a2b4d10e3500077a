#include "gaitd/estimator/estimator_settings.hpp"

#include <cmath>
#include <sstream>

namespace gaitd::est {

std::string EstimatorSettings::validate() const {
  std::ostringstream o;
  if (!(rate_hz > 0.0) || !std::isfinite(rate_hz))
    o << "rate_hz must be a positive number\n";
  if (cycles_per_update != 1 && cycles_per_update != 2) {
    o << "cycles_per_update must be 1 (single-cycle) or 2 (double-cycle)\n";
  }
  if (!(gravity_mps2 > 0.0))
    o << "gravity_mps2 must be > 0\n";
  if (!(min_still_s > 0.0))
    o << "min_still_s must be > 0\n";
  if (!(end_still_s >= 0.0 && end_still_s <= 1.0))
    o << "end_still_s must be in [0, 1] s\n";
  if (!(early_still_s == 0.0 || (early_still_s >= min_still_s && early_still_s <= 1.0)))
    o << "early_still_s must be 0 (none) or in [min_still_s, 1] s\n";
  if (!(min_motion_s > 0.0))
    o << "min_motion_s must be > 0\n";
  if (!(preroll_s >= 0.0 && preroll_s <= 0.5))
    o << "preroll_s must be in [0, 0.5] s\n";
  if (!(settle_s >= 0.0 && settle_s < min_still_s)) {
    o << "settle_s must be >= 0 and shorter than min_still_s\n";
  }
  if (!(min_swing_s >= 0.0))
    o << "min_swing_s must be >= 0\n";
  if (!(min_stride_m >= 0.0 && min_stride_m <= 1.0))
    o << "min_stride_m must be in [0, 1] m\n";
  if (!(shuffle_max_lift_m >= 0.0 && shuffle_max_lift_m <= 1.0))
    o << "shuffle_max_lift_m must be in [0, 1] m\n";
  if (!(max_swing_s > min_swing_s) || !std::isfinite(max_swing_s))
    o << "max_swing_s must be a number greater than min_swing_s\n";
  if (!(max_sample_gap_s > 0.0) || !(max_sample_gap_s <= max_swing_s))
    o << "max_sample_gap_s must be > 0 and at most max_swing_s\n";
  if (rate_hz > 0.0 && max_sample_gap_s * rate_hz < 1.0) {
    o << "max_sample_gap_s is shorter than one sample period at rate_hz\n";
  }
  if (!(gyro_bias_sd_radps >= 0.0) || !std::isfinite(gyro_bias_sd_radps))
    o << "gyro_bias_sd_radps must be a number >= 0\n";
  if (!(end_tilt_sd_rad >= 0.0) || !std::isfinite(end_tilt_sd_rad))
    o << "end_tilt_sd_rad must be a number >= 0\n";
  if (!(stance_gravity_tau_s > 0.0))
    o << "stance_gravity_tau_s must be > 0\n";
  if (!(stance_bias_min_s >= 0.0))
    o << "stance_bias_min_s must be >= 0\n";
  if (!(stance_bias_max_sd_radps > 0.0))
    o << "stance_bias_max_sd_radps must be > 0\n";
  if (!(stance_bias_gain > 0.0 && stance_bias_gain <= 1.0))
    o << "stance_bias_gain must be in (0, 1]\n";
  if (!(rest_bias_window_s > 0.0) || !std::isfinite(rest_bias_window_s))
    o << "rest_bias_window_s must be > 0\n";
  if (rate_hz > 0.0 && rest_bias_window_s * rate_hz < 2.0)
    o << "rest_bias_window_s is shorter than two sample periods at rate_hz\n";
  if (!(rest_bias_max_sd_radps > 0.0))
    o << "rest_bias_max_sd_radps must be > 0\n";
  if (!(rest_bias_max_radps > 0.0))
    o << "rest_bias_max_radps must be > 0\n";
  if (!(rest_bias_max_tilt_rad > 0.0))
    o << "rest_bias_max_tilt_rad must be > 0\n";
  const std::string g = gyro_detector.validate();
  if (!g.empty())
    o << g << '\n';
  const std::string h = shoe_detector.validate();
  if (!h.empty())
    o << h << '\n';
  std::string msg = o.str();
  if (!msg.empty())
    msg.pop_back();
  return msg;
}

}  // namespace gaitd::est
