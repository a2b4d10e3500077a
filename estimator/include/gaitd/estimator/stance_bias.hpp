// The gyro bias and the accelerometer gain that the foot-flats show, one object owning its
// state in the manner of x-io Fusion's FusionBias: the foot-flat's settled samples go in one
// at a time (add), and at its heel-off (at_heel_off) they give
//  - the gyro bias from rest (EstimatorSettings::rest_bias): the mean rate of the foot-flat's
//    rest windows, windows of rest_bias_window_s whose rate spreads by at most
//    rest_bias_max_sd_radps per axis, whose mean rate is at most rest_bias_max_radps, and
//    whose specific force tilts by at most rest_bias_max_tilt_rad between their two halves;
//  - else the stance estimate of the gyro bias (stance_bias; the paper's §4): the mean rate of
//    the settled samples, when there are stance_bias_min_s of them and their rate spreads by
//    at most stance_bias_max_sd_radps per axis, blended with stance_bias_gain;
//  - the accelerometer gain g / |mean f| (stance_accel_gain), blended the same way.
// The bias is o_g of eq. (10) left by the calibration, in B, rad/s.
#pragma once

#include <Eigen/Core>
#include <cstddef>

#include "gaitd/estimator/estimator_settings.hpp"
#include "gaitd/estimator/types.hpp"

namespace gaitd::est {

class StanceBias {
 public:
  explicit StanceBias(const EstimatorSettings& s);

  // The gyro bias estimate, in B, rad/s (zero until a foot-flat gave one), and whether a
  // foot-flat gave one.
  const Eigen::Vector3d& gyro() const { return b_hat_; }
  bool gyro_known() const { return b_known_; }
  // The accelerometer gain estimate (1 until a foot-flat gave one).
  double accel_gain() const { return gain_hat_; }

  // A foot-flat begins: its sums start empty (the estimates stay).
  void begin_stance() {
    w_sum_.setZero();
    w_sq_sum_.setZero();
    w_count_ = 0;
    rest_window_ = RestWindow{};
    rest_w_sum_.setZero();
    rest_count_ = 0;
  }
  // A foot-flat sample, in order: `settled` when it enters the foot-flat's means (not moving,
  // past the settling time). Held values (bad samples) and saturated ones say nothing about
  // the bias, and break a rest window as an unsettled sample does.
  void add(const ImuSample& s, bool settled, EstimatorCounters& counters) {
    const bool clean = (s.flags & (kNonFinite | kMissingChannel | kSaturated)) == 0;
    if (settled && stance_bias_ && clean) {
      w_sum_ += s.omega_b;
      w_sq_sum_ += s.omega_b.cwiseAbs2();
      ++w_count_;
    }
    if (rest_bias_) {
      if (settled && clean)
        add_rest_sample(s, counters);
      else
        rest_window_ = RestWindow{};  // a rest window is unbroken
    }
  }
  // Heel-off: the foot-flat that ends here updates the estimates; f_sum is the sum of the
  // specific force over its f_count settled samples (in B, m/s²). True when the gyro bias was
  // set (rest wins over the stance estimate).
  bool at_heel_off(const Eigen::Vector3d& f_sum, std::size_t f_count, EstimatorCounters& counters);

 private:
  // stance_bias: the foot-flat's mean rate, if it is still enough.
  bool update_gyro_bias(EstimatorCounters& counters);
  // rest_bias: a settled sample into the current window; a full window is judged.
  void add_rest_sample(const ImuSample& s, EstimatorCounters& counters);
  // rest_bias: the mean rate of the foot-flat's rest windows; false when it had none.
  bool update_rest_bias(EstimatorCounters& counters);
  // stance_accel_gain: |f| = g at rest.
  void update_accel_gain(const Eigen::Vector3d& f_sum, std::size_t f_count,
                         EstimatorCounters& counters);

  // Settings (EstimatorSettings).
  bool stance_bias_, rest_bias_, stance_accel_gain_;
  double stance_bias_max_sd_radps_, stance_bias_gain_;
  double rest_bias_max_sd_radps_, rest_bias_max_radps_, rest_bias_max_tilt_rad_;
  double gravity_mps2_;
  std::size_t bias_min_n_;     // stance_bias_min_s in samples
  std::size_t rest_window_n_;  // rest_bias_window_s in samples, at least 2

  // stance_bias: rate sums over the foot-flat's settled samples.
  Eigen::Vector3d w_sum_{0, 0, 0};
  Eigen::Vector3d w_sq_sum_{0, 0, 0};
  std::size_t w_count_ = 0;
  // rest_bias: the window being filled, and the sum over the foot-flat's rest windows.
  struct RestWindow {
    Eigen::Vector3d w_sum{0, 0, 0};
    Eigen::Vector3d w_sq_sum{0, 0, 0};
    Eigen::Vector3d f_first{0, 0, 0};   // specific force summed over the first half
    Eigen::Vector3d f_second{0, 0, 0};  // and the second
    std::size_t n = 0;
  };
  RestWindow rest_window_;
  Eigen::Vector3d rest_w_sum_{0, 0, 0};
  std::size_t rest_count_ = 0;

  Eigen::Vector3d b_hat_{0, 0, 0};  // estimated gyro bias, rad/s
  bool b_known_ = false;
  double gain_hat_ = 1.0;  // estimated accelerometer gain
  bool gain_known_ = false;
};

}  // namespace gaitd::est
