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
#pragma once

#include <cstdint>
#include <span>
#include <string>
#include <variant>
#include <vector>

#include "gaitd/estimator/phase_detector.hpp"
#include "gaitd/estimator/quaternion.hpp"
#include "gaitd/estimator/types.hpp"

namespace gaitd::est {

enum class DetectorKind {
  kGyro,  // the paper's detector on one gyro component (GyroPhaseDetector)
  kShoe,  // mounting-independent zero-velocity detector (ShoeDetector), the default
};

enum class EndReference {
  kStartAttitude,  // q_ref = q_0: the paper's assumption (periodic, planar gait)
  kMeasuredTilt,   // q_ref = tilt from the new foot-flat's accelerometer, heading of q_M
};

struct EstimatorSettings {
  double rate_hz = 200.0;             // nominal sample rate (sizes the detector window), Hz
  DetectorKind detector = DetectorKind::kShoe;
  GyroDetectorSettings gyro_detector;
  ShoeDetectorSettings shoe_detector;
  int cycles_per_update = 1;          // D: 1 = single-cycle, 2 = double-cycle update
  bool slerp = true;                  // apply the SLERP correction (8, 9)
  EndReference end_reference = EndReference::kMeasuredTilt;
  double gravity_mps2 = 9.81;         // |g_r|, m/s²
  double min_still_s = 0.05;          // a foot-flat shorter than this is not a foot-flat
  double min_motion_s = 0.10;         // a motion shorter than this is ignored (noise)
  double min_swing_s = 0.20;          // a stride whose motion is shorter is invalid (too short)
  double max_swing_s = 2.50;          // longer motion: dropped as invalid, re-align (bounds memory)
  double max_sample_gap_s = 0.05;     // larger time step: time jump
  double alignment_window_s = 0.0;    // > 0: align on only the last this many seconds of
                                      // foot-flat; 0 = the whole foot-flat
  bool emit_trajectory = false;       // produce corrected attitude and position per sample

  // Empty when the settings can be used; otherwise every problem, in words, one per line.
  std::string validate() const;
};

// Counted conditions (sensor data never throws).
struct EstimatorCounters {
  std::uint64_t samples = 0;
  std::uint64_t strides = 0;
  std::uint64_t invalid_strides = 0;
  std::uint64_t saturated = 0;
  std::uint64_t counter_gaps = 0;
  std::uint64_t temp_out_of_range = 0;
  std::uint64_t temp_unknown = 0;
  std::uint64_t non_finite = 0;
  std::uint64_t time_backwards = 0;
  std::uint64_t time_jumps = 0;
  std::uint64_t missing_channel = 0;
  std::uint64_t too_long = 0;
  std::uint64_t ignored_motions = 0;  // motions shorter than min_motion_s
};

class StrideEstimator {
 public:
  struct Output {
    std::span<const StrideResult> strides;        // strides completed by this call
    std::span<const TrajectoryPoint> trajectory;  // samples finalised by this call
  };

  // Precondition: settings.validate() is empty (checked; an invalid setting throws
  // std::invalid_argument here, since it is a configuration error, not sensor data).
  explicit StrideEstimator(const EstimatorSettings& settings = {});

  // Feeds one calibrated sample. The returned spans stay valid until the next call.
  Output feed(const ImuSample& sample);

  // End of the recording: finalises the samples the detector still holds. A motion in
  // progress is not a stride (it has no end foot-flat); its samples are reported in the
  // trajectory with the uncorrected attitude.
  Output finish();

  const EstimatorCounters& counters() const { return counters_; }
  const EstimatorSettings& settings() const { return s_; }

  // The attitude of the most recent finalised sample (corrected where known).
  const Attitude& attitude() const { return attitude_; }
  bool aligned() const { return state_ != State::kWaitStill; }

 private:
  enum class State { kWaitStill, kStance, kMotion };

  struct Buffered {
    ImuSample s;
    std::uint64_t index;
    Quaternion q;  // propagated attitude q_k
  };

  void process(const LabelledSample& ls);
  void count_flags(std::uint32_t flags);
  void start_motion();
  void accept_still_sample(const Buffered& b);
  void end_interval(std::size_t m);
  void emit_stance_point(const Buffered& b);
  Quaternion tilt_with_heading(const Eigen::Vector3d& f_mean_b, const Quaternion& heading_src,
                               bool zero_heading) const;
  void reset_stance();

  EstimatorSettings s_;
  std::variant<GyroPhaseDetector, ShoeDetector> detector_;
  EstimatorCounters counters_;
  State state_ = State::kWaitStill;

  // Time checks.
  bool have_prev_t_ = false;
  double prev_t_ = 0.0;
  std::uint64_t next_index_ = 0;

  // Stance (foot-flat) accumulation.
  std::vector<Buffered> stance_;   // the current foot-flat's samples (bounded)
  Eigen::Vector3d f_sum_{0, 0, 0};
  std::size_t f_count_ = 0;
  double stance_onset_t_ = 0.0;
  Quaternion heading_src_;         // attitude whose heading the next alignment inherits
  bool first_alignment_ = true;

  // Motion (integration interval).
  std::vector<Buffered> seg_;      // k = 0..current; bounded by max_swing_s
  std::size_t still_run_ = 0;      // consecutive still labels at the end of seg_
  std::size_t motion_run_ = 0;     // consecutive moving labels seen in stance
  std::uint32_t seg_reasons_ = 0;
  int cycles_in_seg_ = 0;          // foot-flats passed inside this interval (D = 2)
  std::vector<std::size_t> inner_ff_;  // onsets of intermediate foot-flats in seg_
  std::vector<double> inner_heel_off_t_;

  Eigen::Vector3d p_origin_r_{0, 0, 0};  // global position at the start of the interval
  std::uint64_t stride_index_ = 0;
  double prev_stance_onset_t_ = 0.0;

  Attitude attitude_;
  std::vector<StrideResult> out_strides_;
  std::vector<TrajectoryPoint> out_traj_;
};

}  // namespace gaitd::est
