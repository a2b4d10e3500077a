// Gait-phase detection: labels every sample "still" (foot-flat, zero velocity) or "moving".
//
// Two detectors:
//  - GyroPhaseDetector: the paper's detector (§2.3, after Sabatini et al. 2004) on one gyro
//    component, the medio-lateral one (B's Y axis when the unit is mounted as in the paper):
//    still while |ω_axis| < still_threshold, moving once |ω_axis| > motion_threshold, the
//    previous label in between (hysteresis). The thresholds are matched to the largest gyro
//    bias expected, so that a biased gyro still finds foot-flat.
//  - ShoeDetector: the stance hypothesis optimal detector (SHOE) of Skog et al. 2010, a GLRT
//    on gyro and accelerometer together over a centred window of W samples:
//        T_k = 1/W Σ_j ( |f_j - g f̄/|f̄||² / σ_a² + |ω_j|² / σ_ω² ),  still when T_k < γ.
//    It uses only vector norms, so it does not depend on how the unit is mounted; the default
//    for real recordings.
//    Adaptive threshold (default): γ_k = max(γ, min(c L_s, sqrt(L_min L_max))). The
//    statistic is summarised in blocks of 0.1 s: L_s is the lower quartile of the blocks'
//    lowest T_k over the last `adaptive_horizon_s` (about two strides), L_min and L_max the
//    lowest and highest T_k there. L_s is the recording's own foot-flat level: its noise
//    floor, an accelerometer whose scale is off (|f| ≠ g adds (|f| - g)²/σ_a² to every T_k),
//    a foot that never quite stops. Where foot-flats are quiet (c L_s ≤ γ) it is the fixed γ
//    of Skog et al.; where they are not, the threshold follows them at c times their level,
//    never above the geometric mean of the quietest and the busiest moment (a swing is not
//    called still). A run of quiet blocks (every T_k below 2γ: standing) enters the levels
//    with its first three blocks only, so that a rest does not hide the level of the walk
//    that follows it. Until half the horizon has been seen, the threshold is γ (the levels
//    of a recording's first 0.1 s may be those of one swing).
//
// Both are streaming: push() takes one sample and returns the sample `delay()` samples
// earlier with its label (the SHOE window is centred, so its decision needs W/2 samples of
// look-ahead); flush() returns the samples still held at the end of a recording. Minimum
// durations of foot-flat and motion are applied by the estimator, not here.
//
// slot() and push_slot() are push_view() without a copy of the sample: the caller writes the
// sample into slot() (the detector's own storage) and push_slot() takes it.
//
// set_gyro_bias(b) makes both test ω - b instead of ω (the estimator's stance estimate of the
// gyro bias, when it makes one); the samples they return are unchanged.
#pragma once

#include <Eigen/Core>
#include <algorithm>
#include <cmath>
#include <cstddef>
#include <limits>
#include <optional>
#include <string>
#include <vector>

#include "gaitd/estimator/quaternion.hpp"
#include "gaitd/estimator/types.hpp"

namespace gaitd::est {

struct LabelledSample {
  ImuSample sample;
  bool still = false;
  double statistic = 0.0;  // the detector's test statistic for this sample (for tuning)
};

// push_view()'s result: LabelledSample without the copy of the sample, which stays in the
// detector (or is push_view's argument) and is valid until the next call. sample is null
// while the detector has no labelled sample to give yet.
struct LabelView {
  const ImuSample* sample = nullptr;
  bool still = false;
  double statistic = 0.0;
};

struct GyroDetectorSettings {
  int axis = 1;  // 0 = X, 1 = Y (medio-lateral in the paper), 2 = Z
  double still_threshold_radps = 25.0 * kDegToRad;  // above the paper's largest bias (15 °/s)
  double motion_threshold_radps = 40.0 * kDegToRad;
  std::string validate() const;  // empty when valid, else what is wrong
};

struct ShoeDetectorSettings {
  double window_s = 0.05;           // W in seconds (rounded to an odd number of samples ≥ 3)
  double sigma_accel_mps2 = 1.0;    // σ_a: accelerometer deviation tolerated, m/s²
  double sigma_gyro_radps = 0.6;    // σ_ω: rate tolerated, rad/s (34 °/s)
  double gamma = 1.0;               // γ: threshold on T_k (the floor of the adaptive one)
  double gravity_mps2 = 9.81;       // g, m/s²
  bool adaptive = true;             // adapt γ to the recording's foot-flat level (above)
  double adaptive_horizon_s = 2.0;  // memory of the levels L_s and L_w, s
  double adaptive_factor = 4.0;     // c: the threshold over the foot-flat floor L_s
  std::string validate() const;
};

class GyroPhaseDetector {
 public:
  explicit GyroPhaseDetector(const GyroDetectorSettings& s = {});
  std::size_t delay() const { return 0; }
  std::optional<LabelledSample> push(const ImuSample& s);
  LabelView push_view(const ImuSample& s);
  ImuSample& slot() { return slot_; }
  LabelView push_slot() { return push_view(slot_); }
  std::vector<LabelledSample> flush() { return {}; }
  void set_gyro_bias(const Eigen::Vector3d& b) { bias_ = b; }

 private:
  GyroDetectorSettings s_;
  Eigen::Vector3d bias_{0, 0, 0};  // rad/s
  bool still_ = true;
  ImuSample slot_;
};

class ShoeDetector {
 public:
  // rate_hz: nominal sample rate, to turn window_s into samples.
  ShoeDetector(const ShoeDetectorSettings& s, double rate_hz);
  std::size_t delay() const { return half_; }
  std::size_t window() const { return 2 * half_ + 1; }
  std::optional<LabelledSample> push(const ImuSample& s);
  LabelView push_view(const ImuSample& s) {
    slot() = s;
    LabelView v = push_slot();
    if (v.sample != nullptr && std::isnan(v.statistic))
      v.statistic = statistic_whole_window();
    return v;
  }
  // The estimator's path: slot() is where the next sample goes (written by the caller),
  // push_slot() takes it in. Its label carries no statistic (NaN): push_view() and push()
  // compute it, for tuning; the label is the same.
  // The storage after the window; when the storage is used up, the window is moved to its
  // front first.
  ImuSample& slot() {
    if (first_ + n_ == buf_.size())
      move_window_to_front();
    return buf_[first_ + n_];
  }
  LabelView push_slot();
  std::vector<LabelledSample> flush();
  void set_gyro_bias(const Eigen::Vector3d& b);
  // The threshold the next label is tested against (γ, or the adaptive γ_k).
  double threshold() const { return gamma_k_; }
  bool adaptive() const { return s_.adaptive; }
  // T_k of n samples it labelled before, at(0) … at(n − 1), each over the window centred on
  // it, with the settings and the gyro bias it has now (for a look-back): t[k] for k = half ..
  // n − half − 1, NaN for the others. Running sums, as statistic_whole_window().
  template <class At>
  void statistics(At&& at, std::size_t n, std::vector<double>& t) const {
    t.assign(n, std::numeric_limits<double>::quiet_NaN());
    const std::size_t w = window();
    if (n < w)
      return;
    Eigen::Vector3d sf = Eigen::Vector3d::Zero();
    double sf2 = 0.0, sgt = 0.0;
    const double nw = static_cast<double>(w);
    for (std::size_t j = 0; j < n; ++j) {
      const ImuSample& in = at(j);
      sf += in.f_b;
      sf2 += in.f_b.squaredNorm();
      sgt += gyro_term(in);
      if (j >= w) {
        const ImuSample& out = at(j - w);
        sf -= out.f_b;
        sf2 -= out.f_b.squaredNorm();
        sgt -= gyro_term(out);
      }
      if (j + 1 >= w)
        t[j - half_] = statistic_from(sf, sf2, sgt, nw, inv_w_);
    }
  }

 private:
  // adaptive: T_k of a labelled sample into the levels; γ_k updated once a block.
  void learn(double t) {
    block_min_ = std::min(block_min_, t);
    block_max_ = std::max(block_max_, t);
    if (++block_n_ == block_len_)
      end_block();
  }
  void end_block();
  void move_window_to_front();
  LabelledSample label(std::size_t centre) const;
  double statistic_whole_window() const;
  // The same, inline for push_slot (on every sample's path with the adaptive threshold).
  [[gnu::always_inline]] double statistic_of_sums() const {
    const double n = static_cast<double>(n_);
    return statistic_from(sum_f_, sum_f2_, sum_gt_, n, n_ == window() ? inv_w_ : 1.0 / n);
  }
  // T_k from the sums over a window of n samples (Σ f_j, Σ |f_j|², Σ gyro_term_j), inv_n = 1/n.
  [[gnu::always_inline]] double statistic_from(const Eigen::Vector3d& sf, double sf2, double sgt,
                                               double n, double inv_n) const {
    const double fn = (sf * inv_n).norm();
    // |f̄| = 0: ĝ is the z axis, as in label(): Σ|f_j - g ẑ|² = Σ|f_j|² - 2 g Σf_z + n g².
    const double g = s_.gravity_mps2;
    const double spread = fn > 0.0 ? std::max(0.0, sf2 - n * fn * fn) + n * (fn - g) * (fn - g)
                                   : sf2 - 2.0 * g * sf.z() + n * g * g;
    return (spread * inv_sa2_ + sgt) * inv_n;
  }
  bool still_whole_window() const;
  void recompute_sums();
  double gyro_term(const ImuSample& s) const {
    return (s.omega_b - bias_).squaredNorm() * inv_sg2_;
  }

  ShoeDetectorSettings s_;
  Eigen::Vector3d bias_{0, 0, 0};  // rad/s
  std::size_t half_ = 1;
  double sa2_ = 1.0;      // σ_a², m²/s⁴
  double inv_sa2_ = 1.0;  // 1/σ_a², s⁴/m²
  double inv_sg2_ = 1.0;  // 1/σ_ω², s²/rad²
  double inv_w_ = 1.0;    // 1/W
  // The window, at most 2*half_+1 samples, is buf_[first_, first_ + n_): contiguous, so
  // the sums over it index an array (a deque's indexing cost more than the sums). A new
  // sample goes after the last; when the storage is used up, the window is moved to its
  // front, once every few window lengths.
  std::vector<ImuSample> buf_;
  std::vector<double> gyro_term_;  // |ω_j - b|²/σ_ω² of buf_[j], with the current bias b
  std::size_t first_ = 0, n_ = 0;
  bool fresh_ = false;  // slot() moved the window: push_slot() sums it afresh
  // Running sums over the window, for push(): Σ f_j, Σ |f_j|², Σ gyro_term_j. Each new
  // sample is added and the one leaving subtracted; they are summed afresh whenever the
  // window is moved (every 3 W samples, which bounds the rounding they collect), when the
  // bias changes, and when one is not finite (a huge sample left, say).
  Eigen::Vector3d sum_f_{0, 0, 0};
  double sum_f2_ = 0.0, sum_gt_ = 0.0;
  // adaptive: the lowest and highest T_k of each block of block_len_ samples, for the last
  // blocks_ blocks (a ring), and of the block being filled.
  double gamma_k_ = 1.0;
  std::size_t block_len_ = 1, block_n_ = 0, blocks_ = 1, block_next_ = 0, blocks_full_ = 0;
  std::size_t quiet_run_ = 0;  // consecutive quiet blocks
  double block_min_ = 0.0, block_max_ = 0.0;
  std::vector<double> ring_min_, ring_max_;
  std::vector<double> work_;  // ring_min_'s values in increasing order
};

}  // namespace gaitd::est
