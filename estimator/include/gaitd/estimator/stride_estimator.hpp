// Stride-segmented quaternion strap-down integration with SLERP drift correction
// (Sabatini 2005, §2.1–2.2, Fig. 1), as a streaming estimator: calibrated samples in, one at
// a time, strides (and optionally the corrected trajectory) out. Time comes only from the
// samples. Sensor data never throws: bad samples are counted and make their stride invalid.
//
// Per integration interval (one gait cycle, or two with cycles_per_update = 2):
//  1. Alignment during foot-flat: roll and pitch from the averaged accelerometer, heading
//     carried over from the previous stride (zero at the first foot-flat) → q_0.
//  2. Propagation through the motion with the exact step of eq. (3), k = 0..M, where k = 0
//     is the last foot-flat sample and k = M the onset of the next foot-flat.
//  3. End reference q_ref: the start attitude q_0 (the paper's assumption, for its planar
//     simulation), or the tilt measured at the new foot-flat with the propagated heading
//     (default: correct for walking with turns). Error quaternion q^e = q_ref ⊗ q_M^-1 (7).
//  4. SLERP (8) from the identity to q^e, applied to every sample: q^u_k = q^i_k ⊗ q_k (9).
//  5. Gravity compensation (5): a_r,k = q^u_k ⊗ f_b,k ⊗ (q^u_k)^-1 - g_r; trapezoidal
//     velocity with null velocity imposed at both ends by removing the linear drift
//     v_M (t_k - t_0)/(t_M - t_0); trapezoidal position (6).
//
// StrideEstimator holds the state machine (foot-flat, motion), the buffers and the strides'
// records; its parts are units of their own: the foot-flat detectors (phase_detector.hpp),
// the gyro bias and accelerometer gain from the foot-flats (stance_bias.hpp), the alignment
// and the tracking through the foot-flat (stance_tracker.hpp, step 1), the correction and
// integration of an interval (interval_integrator.hpp, steps 3–5), the early estimate
// (early_estimate.hpp), the gait events (gait_events.hpp), a stride's reasons and notes
// (conditions.hpp) and the settings (estimator_settings.hpp).
#pragma once

#include <Eigen/Core>
#include <algorithm>
#include <cstdint>
#include <span>
#include <string>
#include <variant>
#include <vector>

#include "gaitd/estimator/conditions.hpp"
#include "gaitd/estimator/estimator_settings.hpp"
#include "gaitd/estimator/gait_events.hpp"
#include "gaitd/estimator/gap_fill.hpp"
#include "gaitd/estimator/interval_integrator.hpp"
#include "gaitd/estimator/phase_detector.hpp"
#include "gaitd/estimator/quaternion.hpp"
#include "gaitd/estimator/stance_bias.hpp"
#include "gaitd/estimator/stance_tracker.hpp"
#include "gaitd/estimator/types.hpp"

namespace gaitd::est {

class StrideEstimator {
 public:
  struct Output {
    std::span<const StrideResult> strides;        // strides completed by this call
    std::span<const TrajectoryPoint> trajectory;  // samples finalised by this call
    std::span<const EarlyStride> early;           // early estimates made by this call
  };

  // Precondition: settings.validate() is empty (checked; an invalid setting throws
  // std::invalid_argument here, since it is a configuration error, not sensor data).
  explicit StrideEstimator(const EstimatorSettings& settings = {});

  // Feeds one calibrated sample. The returned spans stay valid until the next call.
  Output feed(const ImuSample& sample);
  // The same without a copy of the sample: fill(ImuSample&) writes it where the estimator
  // keeps it (gaitd-offline calibrates into it).
  template <class Fill>
  Output feed_with(Fill&& fill) {
    out_strides_.clear();
    out_traj_.clear();
    out_early_.clear();
    const LabelView v = std::visit(
        [&](auto& d) {
          ImuSample& s = d.slot();
          fill(s);
          check_sample(s);
          if (gap_n_ != 0) [[unlikely]]
            return feed_after_gap(d, s);
          return d.push_slot();
        },
        detector_);
    if (v.sample != nullptr)
      process(*v.sample, v.still);
    return output();
  }

  // What the last feed, feed_with or finish returned, and whether any of it is not empty
  // (without forming the spans, for a caller that feeds a sample at a time and rarely gets
  // anything back).
  Output output() const { return {out_strides_, out_traj_, out_early_}; }
  bool produced() const {
    return !out_strides_.empty() || !out_traj_.empty() || !out_early_.empty();
  }

  // End of the recording: labels and processes the samples the detector still holds. A
  // motion whose end foot-flat had begun (at least min_still_s of it) ends there, as when the
  // foot moves again before the end window is full. A motion in progress has no end
  // foot-flat: it is not a stride, and its samples are not reported in the trajectory.
  Output finish();

  // Early estimates on (as early_still_s says) or off, from now on: a caller that has no
  // use for them (no client watches EARLY, no --early file) saves their cost. The strides
  // are the same either way. An estimate is made from the interval's samples when its time
  // comes, so switching on in the middle of a motion is safe.
  void set_early(bool on) { early_n_ = on ? early_n_setting_ : 0; }
  bool early() const { return early_n_ != 0; }

  const EstimatorCounters& counters() const { return counters_; }
  const EstimatorSettings& settings() const { return s_; }

  // The attitude of the most recent finalised sample (corrected where known).
  // The accessors below compute the attitude (and its Euler angles) when read, not per
  // sample: they update a cache, so they must not be called from two threads at once.
  const Attitude& attitude() const {
    refresh_attitudes();
    return attitude_;
  }

  // The newest attitude the estimator has, for live display: during a motion the propagated
  // q_k of eq. (3) before its SLERP correction (the correction needs the end foot-flat), in
  // a foot-flat the aligned attitude. It trails the input by the detector's window.
  struct LiveAttitude {
    Attitude att;
    double t_s = 0.0;     // time of the sample it belongs to, s
    bool moving = false;  // inside an integration interval
    bool known = false;   // false until the first alignment
  };
  const LiveAttitude& live_attitude() const {
    refresh_attitudes();
    return live_;
  }
  // live_attitude().known and .t_s, without computing the attitude.
  bool live_attitude_known() const { return live_.known; }
  double live_attitude_t_s() const { return live_.t_s; }
  bool aligned() const { return state_ != State::kWaitStill; }
  // The onset of the newest foot-flat, s (NaN before the first), and the time of the newest
  // sample checked, s (NaN before the first): a caller tells "walking, but no foot-flat
  // found for a long time" from them (the detector cannot see this unit's foot-flats).
  double last_foot_flat_t_s() const { return counters_.foot_flats > 0 ? stance_onset_t_ : kNaN; }
  double last_sample_t_s() const { return have_prev_ ? prev_t_ : kNaN; }

  // The gyro bias subtracted from the rate (stance_bias), in B, rad/s; zero until a
  // foot-flat has given an estimate.
  const Eigen::Vector3d& gyro_bias() const { return bias_.gyro(); }
  bool gyro_bias_known() const { return bias_.gyro_known(); }
  // The gain applied to the specific force (stance_accel_gain); 1 until estimated.
  double accel_gain() const { return bias_.accel_gain(); }

 private:
  enum class State {
    kWaitStill,  // no foot-flat yet (start, or after a dropped interval): not aligned
    kStance,     // in a foot-flat: accumulating the accelerometer for the alignment
    kMotion,     // inside an integration interval (propagating)
  };

  using Buffered = IntervalSample;  // a sample with its index and propagated attitude

  // A time step for the integrations, t1 - t0 (s) within [0, max_swing_s]: a sample whose
  // time went backwards is a zero-length step, and a gap longer than a motion may last is
  // integrated as max_swing_s. Either makes the stride invalid (time_discontinuity); the
  // bound keeps what is integrated across a corrupt time stamp finite.
  double step_s(double t1, double t0) const { return std::clamp(t1 - t0, 0.0, s_.max_swing_s); }
  void process(const ImuSample& sample, bool still);
  // A gap of gap_n_ lost samples before s (in the detector's slot): the samples reconstructed
  // (make_gap_samples) go in first, then s.
  template <class Detector>
  [[gnu::noinline]] LabelView feed_after_gap(Detector& d, ImuSample& s) {
    const ImuSample after = s;
    make_gap_samples(after);
    for (const GapPoint& p : gap_out_) {
      ImuSample& g = d.slot();
      g.t_s = p.t_s;
      g.omega_b = p.omega_b;
      g.f_b = p.f_b;
      g.temp_c = after.temp_c;
      g.flags = kGap | kReconstructed;
      g.lost = 0;
      const LabelView v = d.push_slot();
      if (v.sample != nullptr)
        process(*v.sample, v.still);
    }
    d.slot() = after;
    return d.push_slot();
  }
  void make_gap_samples(const ImuSample& after);
  [[gnu::noinline]] void process_outside_motion(const ImuSample& sample, std::uint64_t index,
                                                bool still);
  void check_sample(ImuSample& s);
  void on_still_in_stance(const ImuSample& s, std::uint64_t index);
  void on_moving_in_stance(const ImuSample& s, std::uint64_t index);
  void on_sample_in_motion(const ImuSample& s, std::uint64_t index, bool still);
  [[gnu::noinline]] void on_sample_in_motion_general(const ImuSample& s, std::uint64_t index,
                                                     bool still);
  void start_motion();
  void find_missed_foot_flats(std::size_t onset);
  void append_propagated(const ImuSample& s, std::uint64_t index);
  [[gnu::noinline]] void append_propagated_general(const ImuSample& s, std::uint64_t index);
  Eigen::Vector3d step_rotation(const ImuSample& prev, const ImuSample& s) const;
  void append_with(const ImuSample& s, std::uint64_t index, Quaternion q);
  void end_interval(std::size_t onset);
  void report_strides(std::size_t onset, std::size_t m, const Quaternion& qu_m, double correction);
  void report_trajectory(std::size_t onset, std::size_t m);
  void make_early(std::size_t onset);
  Quaternion end_error(const Eigen::Vector3d& f_r, std::size_t m, double& angle) const;
  void drop_interval();
  void begin_stance(const ImuSample& s, std::uint64_t index, bool use_accel, bool emitted = false);
  void add_to_stance(const ImuSample& s, std::uint64_t index, bool use_accel, bool emitted = false);
  Eigen::Vector3d stance_mean_f() const;
  void emit_stance_point(const Buffered& b);
  void refresh_attitudes() const;

  EstimatorSettings s_;
  std::variant<GyroPhaseDetector, ShoeDetector> detector_;
  std::size_t end_n_ = 1;
  std::size_t early_n_ = 0;          // foot-flat samples before the early estimate; 0 = none
  std::size_t early_n_setting_ = 0;  // early_n_ as the settings give it (set_early)
  std::size_t min_still_n_ = 1, min_motion_n_ = 1, max_seg_n_ = 1, settle_n_ = 0, preroll_n_ = 0;
  EstimatorCounters counters_;
  State state_ = State::kWaitStill;

  // Sample checks.
  bool have_prev_ = false;
  double prev_t_ = 0.0;
  double gap_step_s_ = 0.0;  // a step longer than this (1.5 nominal periods) lost samples
  double half_period_s_ = 0.0;
  std::uint32_t short_steps_ = 0;  // steps under half a period since the last full one
  double back_t_ = 0.0;            // the time of the last sample that went backwards, s
  bool back_pending_ = false;      // that sample was the previous one
  Eigen::Vector3d last_good_omega_{0, 0, 0};
  Eigen::Vector3d last_good_f_{0, 0, 0};
  // A gap being bridged: the samples lost (0: none), the sample before it; the fill's work
  // arrays. The cycle a gap in a motion is filled from is prev_seg_ (below).
  std::uint32_t gap_n_ = 0;
  GapPoint gap_before_;
  std::vector<GapPoint> gap_fit_, gap_out_;
  std::uint64_t next_index_ = 0;

  // Foot-flat: running mean of the accelerometer for the alignment.
  std::vector<Buffered> candidate_;  // still samples before a first foot-flat is confirmed
  std::vector<Buffered> pending_;    // moving samples in stance, before heel-off is confirmed
  Eigen::Vector3d f_sum_{0, 0, 0};
  std::size_t f_count_ = 0;
  // The gyro bias and accelerometer gain from the foot-flats (their rate sums).
  StanceBias bias_;
  Eigen::Vector3d b_int_{0, 0, 0};  // the bias subtracted in the current interval, rad/s
  double gain_int_ = 1.0;           // the gain applied in the current interval
  struct StanceEntry {
    Buffered b;
    bool use_accel = true;  // enters the accelerometer mean
    bool emitted = false;   // already in the trajectory output
  };
  // A first-in first-out ring of fixed capacity (no allocation once sized).
  template <class T>
  class Ring {
   public:
    void reset(std::size_t capacity) {
      v_.assign(capacity, T{});
      head_ = n_ = 0;
    }
    std::size_t size() const { return n_; }
    bool empty() const { return n_ == 0; }
    void clear() { head_ = n_ = 0; }
    T& operator[](std::size_t i) { return v_[slot(i)]; }
    const T& operator[](std::size_t i) const { return v_[slot(i)]; }
    T& front() { return v_[head_]; }
    T& push_back() {  // the new last element (its old contents are overwritten by the caller)
      if (n_ == v_.size())
        grow();
      return v_[slot(n_++)];
    }
    void pop_front() {
      head_ = head_ + 1 == v_.size() ? 0 : head_ + 1;
      --n_;
    }

   private:
    std::size_t slot(std::size_t i) const {
      const std::size_t p = head_ + i;
      return p >= v_.size() ? p - v_.size() : p;
    }
    void grow() {
      std::vector<T> w(2 * v_.size() + 1);
      for (std::size_t i = 0; i < n_; ++i)
        w[i] = std::move((*this)[i]);
      v_.swap(w);
      head_ = 0;
    }
    std::vector<T> v_;
    std::size_t head_ = 0, n_ = 0;
  };
  Ring<StanceEntry> recent_;  // the newest preroll_n_ + 1 foot-flat samples
  double stance_onset_t_ = 0.0;
  Conditions stance_cond_;  // of the foot-flat's samples
  // The foot-flat's alignment, and its attitude and gravity tracked through it (kTracked).
  StanceTracker stance_;
  bool defer_tracking_ = false;  // add_to_stance leaves the tracking to end_interval

  // Integration interval: k = 0 .. current, bounded by max_seg_n_.
  std::vector<Buffered> seg_;
  std::vector<Buffered> prev_seg_;  // the interval before seg_ (empty: none to fill from)
  double cycle_period_s_ = 0.0;     // its last stride's duration, s
  // Its x_k (kept beside seg_, same indices, so that the foot-flat's buffers do not carry
  // them; they may trail seg_ until fill_xr), its correction and its integration (eqs. 5–9).
  IntervalIntegrator interval_;
  Conditions seg_cond_;                      // of the interval's samples
  std::size_t heel_off_k_ = 0;               // index in seg_ of the detected heel-off
  std::size_t still_run_ = 0;                // consecutive still labels at the end
  std::size_t motion_run_ = 0;               // consecutive moving labels (inner stance, D = 2)
  bool inner_stance_ = false;                // D = 2: inside the intermediate foot-flat
  std::vector<std::size_t> inner_ff_;        // D = 2: onsets of intermediate foot-flats
  std::vector<std::size_t> inner_heel_off_;  // D = 2: the heel-offs that follow them

  double last_swing_s_ = 0.0;    // the last stride's swing_s (0 before the first), s
  double motion_gamma_ = 0.0;    // the detector's threshold at the heel-off (SHOE)
  std::vector<double> relabel_;  // find_missed_foot_flats: T_k of the interval's samples
  bool early_done_ = false;      // the early estimate of this interval was made (early_still_s)
  bool early_out_ = false;       // and announced (so its stride is reported, shuffle or not)
  // Gait events: the finder's work arrays, and the last stride's IC and foot-flat onset (its
  // t_end_s), for the next stride's t_pre_ic_s.
  GaitEventFinder events_;
  double last_ic_t_ = kNaN;
  // Shuffles since the last stride, folded into the next one: from the onset of the
  // foot-flat before the first of them, its heading, their displacement and conditions.
  struct Fold {
    bool on = false;
    double t_start = 0.0, yaw = 0.0;
    Eigen::Vector3d d{0, 0, 0};
    Conditions cond;
  };
  Fold fold_;
  double last_end_t_ = kNaN;
  // Where a stride begins (first_stride_start), and what it takes from there.
  struct StrideStart {
    double t_s;           // t_start_s, s
    double yaw_rad;       // the heading there, rad
    Eigen::Vector3d d_r;  // displacement before its own motion (shuffles folded in), in R, m
    Conditions cond;      // its conditions (and those of the shuffles folded in)
    double t_pre_ic_s;    // the IC before it, s (NaN: not known)
  };
  // The last stride's IC, when `t_start` is where it ended (the strides are contiguous).
  double pre_ic_at(double t_start) const { return t_start == last_end_t_ ? last_ic_t_ : kNaN; }
  template <class YawAtStart>
  StrideStart first_stride_start(YawAtStart&& yaw_at_start) const;
  template <class Stride>
  void describe_stride(Stride& r, const StrideStart& st, double t_heel_off, double t_end,
                       const Eigen::Vector3d& d_r, double yaw_end, double correction) const;
  GaitEventTimes stride_events(std::size_t from, std::size_t to);
  std::vector<EarlyStride> out_early_;

  // The strides of an interval (end_interval; kept to avoid allocations per stride).
  struct Bounds {
    std::size_t start, heel_off, end_time, end_state;
  };
  std::vector<Bounds> bounds_;

  Eigen::Vector3d p_origin_r_{0, 0, 0};        // position at the start of the interval, in R
  std::uint64_t stance_seg_origin_index_ = 0;  // interval the current foot-flat belongs to
  Eigen::Vector3d stance_p_seg_{0, 0, 0};      // its end position relative to that interval
  std::uint64_t stride_index_ = 0;

  // attitude_ and live_ are completed when read (refresh_attitudes): a foot-flat sample
  // leaves the inputs of its attitude (att_in_), a motion sample its quaternion.
  mutable Attitude attitude_;
  mutable LiveAttitude live_;
  mutable bool att_q_pending_ = false;     // attitude_.q is still to be computed from att_in_
  mutable bool att_euler_stale_ = false;   // attitude_.euler_rad is not that of attitude_.q
  mutable bool live_from_att_ = false;     // live_.att is attitude_ (a foot-flat sample)
  mutable bool live_euler_stale_ = false;  // live_.att.euler_rad is not that of live_.att.q
  StanceTracker::Inputs att_in_;
  std::vector<StrideResult> out_strides_;
  std::vector<TrajectoryPoint> out_traj_;
};

}  // namespace gaitd::est
