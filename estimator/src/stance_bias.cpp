#include "gaitd/estimator/stance_bias.hpp"

#include <algorithm>
#include <cmath>

namespace gaitd::est {

StanceBias::StanceBias(const EstimatorSettings& s)
    : stance_bias_(s.stance_bias),
      rest_bias_(s.rest_bias),
      stance_accel_gain_(s.stance_accel_gain),
      stance_bias_max_sd_radps_(s.stance_bias_max_sd_radps),
      stance_bias_gain_(s.stance_bias_gain),
      rest_bias_max_sd_radps_(s.rest_bias_max_sd_radps),
      rest_bias_max_radps_(s.rest_bias_max_radps),
      rest_bias_max_tilt_rad_(s.rest_bias_max_tilt_rad),
      gravity_mps2_(s.gravity_mps2),
      bias_min_n_(samples_for(s.stance_bias_min_s, s.rate_hz)),
      rest_window_n_(std::max<std::size_t>(2, samples_for(s.rest_bias_window_s, s.rate_hz))) {}

bool StanceBias::at_heel_off(const Eigen::Vector3d& f_sum, std::size_t f_count,
                             EstimatorCounters& counters) {
  bool set = rest_bias_ && update_rest_bias(counters);
  if (!set && stance_bias_)
    set = update_gyro_bias(counters);
  if (stance_accel_gain_)
    update_accel_gain(f_sum, f_count, counters);
  return set;
}

// The foot-flat that ends at this heel-off estimates the gyro bias: its true rate is zero.
bool StanceBias::update_gyro_bias(EstimatorCounters& counters) {
  if (w_count_ < bias_min_n_ || w_count_ < 2) {
    ++counters.bias_rejected;
    return false;
  }
  const double n = static_cast<double>(w_count_);
  const Eigen::Vector3d mean = w_sum_ / n;
  const Eigen::Vector3d var = ((w_sq_sum_ - n * mean.cwiseAbs2()) / (n - 1.0)).cwiseMax(0.0);
  const double max_var = stance_bias_max_sd_radps_ * stance_bias_max_sd_radps_;
  if (!mean.allFinite() || var.maxCoeff() > max_var) {
    ++counters.bias_rejected;
    return false;
  }
  const double gain = b_known_ ? stance_bias_gain_ : 1.0;
  b_hat_ += gain * (mean - b_hat_);
  b_known_ = true;
  ++counters.bias_updates;
  return true;
}

void StanceBias::add_rest_sample(const ImuSample& s, EstimatorCounters& counters) {
  RestWindow& r = rest_window_;
  r.w_sum += s.omega_b;
  r.w_sq_sum += s.omega_b.cwiseAbs2();
  (2 * r.n < rest_window_n_ ? r.f_first : r.f_second) += s.f_b;
  if (++r.n < rest_window_n_)
    return;
  const double n = static_cast<double>(r.n);
  const Eigen::Vector3d mean = r.w_sum / n;
  const Eigen::Vector3d var = ((r.w_sq_sum - n * mean.cwiseAbs2()) / (n - 1.0)).cwiseMax(0.0);
  const double cos_tilt = r.f_first.normalized().dot(r.f_second.normalized());
  const bool rest = mean.allFinite() && var.allFinite() &&
                    var.maxCoeff() <= rest_bias_max_sd_radps_ * rest_bias_max_sd_radps_ &&
                    mean.cwiseAbs().maxCoeff() <= rest_bias_max_radps_ &&
                    cos_tilt >= std::cos(rest_bias_max_tilt_rad_);
  if (rest) {
    rest_w_sum_ += r.w_sum;
    rest_count_ += r.n;
    ++counters.rest_windows;
  } else {
    ++counters.rest_windows_rejected;
  }
  r = RestWindow{};
}

bool StanceBias::update_rest_bias(EstimatorCounters& counters) {
  if (rest_count_ == 0)
    return false;
  b_hat_ = rest_w_sum_ / static_cast<double>(rest_count_);
  b_known_ = true;
  ++counters.rest_bias_updates;
  return true;
}

void StanceBias::update_accel_gain(const Eigen::Vector3d& f_sum, std::size_t f_count,
                                   EstimatorCounters& counters) {
  if (f_count < bias_min_n_)
    return;
  const double fn = (f_sum / static_cast<double>(f_count)).norm();
  const double gain = gravity_mps2_ / fn;
  if (!std::isfinite(gain) || gain < 1.0 / 1.2 || gain > 1.0 / 0.8)
    return;
  gain_hat_ += (gain_known_ ? stance_bias_gain_ : 1.0) * (gain - gain_hat_);
  gain_known_ = true;
  ++counters.gain_updates;
}

}  // namespace gaitd::est
