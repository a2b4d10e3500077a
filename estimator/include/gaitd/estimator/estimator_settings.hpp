// The settings of the stride estimator (StrideEstimator, stride_estimator.hpp) and the
// conditions it counts. Each setting is described here, once; the units that take a part of
// them (stance_bias.hpp, stance_tracker.hpp, interval_integrator.hpp) refer to these names.
#pragma once

#include <algorithm>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <string>

#include "gaitd/estimator/phase_detector.hpp"
#include "gaitd/estimator/quaternion.hpp"

namespace gaitd::est {

enum class DetectorKind {
  kGyro,  // the paper's detector on one gyro component (GyroPhaseDetector)
  kShoe,  // mounting-independent zero-velocity detector (ShoeDetector), the default
};

// How the foot-flat gives the attitude at heel-off (the start of the integration, q_0).
enum class StanceAlignment {
  kMean,     // tilt from the mean specific force of the foot-flat, heading carried over from
             // the end of the previous interval: the paper's alignment (§2.2), right when the
             // foot is still
  kTracked,  // through the foot-flat the gyro carries the attitude and the gravity direction
             // (the specific force averaged in the current sensor frame, with forgetting):
             // right also when the foot rolls or turns on the ground, as real feet do
};

// What stands in for the samples lost in a bridged gap (max_sample_gap_s).
enum class GapFill {
  kLine,   // the straight line between the samples around the gap
  kCycle,  // inside a motion the foot's previous cycle, fitted to the gap (gap_fill.hpp)
};

enum class EndReference {
  kStartAttitude,  // q_ref = q_0: the paper's assumption (periodic, planar gait)
  kMeasuredTilt,   // q_ref = tilt from the new foot-flat's accelerometer, heading of q_M
};

struct EstimatorSettings {
  double rate_hz = 200.0;  // nominal sample rate (sizes the detector window), Hz
  DetectorKind detector = DetectorKind::kShoe;
  GyroDetectorSettings gyro_detector;
  ShoeDetectorSettings shoe_detector;
  int cycles_per_update = 1;  // D: 1 = single-cycle, 2 = double-cycle update
  bool slerp = true;          // apply the SLERP correction (8, 9)
  // How far the end reference is trusted against the gyro (see end_interval): SLERP spreads
  // the fraction w = σ_d² / (σ_d² + σ_m²) of the error rotation (7), σ_d = gyro_bias_sd ×
  // the interval's length, σ_m = end_tilt_sd. end_tilt_sd = 0: w = 1, the paper.
  double gyro_bias_sd_radps = 0.5 * kDegToRad;  // gyro bias left after calibration, rad/s
  double end_tilt_sd_rad = 1.0 * kDegToRad;     // error of the end reference, rad
  EndReference end_reference = EndReference::kMeasuredTilt;
  StanceAlignment stance_alignment = StanceAlignment::kTracked;
  double stance_gravity_tau_s = 1.0;  // kTracked: forgetting time of the gravity average, s
  double gravity_mps2 = 9.81;         // |g_r|, m/s²
  double min_still_s = 0.05;          // a foot-flat shorter than this is not a foot-flat
  double end_still_s = 0.30;  // the interval ends this long into the new foot-flat, or at its
                              // last still sample if it ends sooner (at least min_still_s):
                              // null velocity holds there, and the end tilt is measured
                              // over it
  // An early estimate of each stride (EarlyStride) this long into the new foot-flat, for
  // biofeedback: the stride itself needs end_still_s of it (330 ms from the foot-flat's onset
  // to the announcement by default), the early estimate early_still_s (90 ms). It is the
  // stride the interval would give if it ended there (to second order in the SLERP's angle,
  // from four sums over the interval; the interval goes on to end_still_s). 0 = none;
  // otherwise at least min_still_s. Not made when it would not come before the stride (a
  // foot-flat shorter than early_still_s, or early_still_s >= end_still_s), nor with
  // cycles_per_update = 2.
  double early_still_s = 0.06;
  double settle_s = 0.025;     // foot-flat samples left out of the accelerometer means
                               // after a detected onset (the foot may still settle);
                               // must be shorter than min_still_s
  double preroll_s = 0.025;    // the integration starts this long before the detected
                               // heel-off (the foot may start moving before the
                               // detector says so)
  double min_motion_s = 0.10;  // a motion shorter than this is ignored (noise)
  double min_swing_s = 0.20;   // a stride whose motion is shorter is invalid (too short)
  // A motion that neither moves the foot min_stride_m (horizontally, between the two
  // foot-flats) nor lifts it shuffle_max_lift_m is a shuffle, not a stride: a weight shift, a
  // foot slid or turned on the spot. A step lifts the foot; a shuffle does not. It is
  // integrated like any other (the trajectory goes on through it) and counted
  // (EstimatorCounters::shuffles), but not reported: it is folded into the stride that
  // follows it, whose start, heading change and displacement then run from the foot-flat
  // before the shuffle (a shuffle is part of the stance, like a turn on the stance foot). Not with
  // cycles_per_update = 2, nor for a motion whose early estimate was announced (its stride follows,
  // whatever its length). min_stride_m = 0: every motion is a stride.
  double min_stride_m = 0.10;
  double shuffle_max_lift_m = 0.015;
  double max_swing_s = 2.50;  // longer motion: dropped as invalid, re-align (bounds memory)
  // Packet loss: a time step longer than 1.5 nominal periods is a gap of round(dt × rate) - 1
  // lost samples. Up to max_sample_gap_s it is bridged: the lost samples are reconstructed
  // (kReconstructed; from the foot's previous cycle inside a motion, gap_fill.hpp, else the
  // straight line between the samples around the gap) and go through the detector and the
  // integration like the others, the stride kept with the note kNoteGap and its
  // samples_lost. A longer step is a time jump, and the stride invalid. A sensor counter gap
  // (kCounterGap) is bridged the same way when the time step is within the bound.
  double max_sample_gap_s = 0.15;
  GapFill gap_fill = GapFill::kCycle;
  bool midpoint_rate = true;     // propagate with the mean rate of the two samples
                                 // bounding each step (second order); false = the
                                 // paper's ω_k held over [t_k, t_k+1] (eq. 3 as written)
  bool emit_trajectory = false;  // produce corrected attitude and position per sample

  // Stance estimate of the gyro bias (proposed in the paper's §4, after Williamson and
  // Andrews 2001): while the foot is flat its true rate is zero, so at each heel-off the mean
  // rate of the foot-flat's settled samples is taken as the bias o_g of eq. (10) left by the
  // calibration, and subtracted from the rate through the coming motion and from the
  // detector's input. Estimates are blended across foot-flats with stance_bias_gain. A
  // foot-flat shorter than stance_bias_min_s, or whose rate spreads by more than
  // stance_bias_max_sd_radps on an axis (a foot rolling over, not still), leaves it as it was.
  bool stance_bias = false;
  double stance_bias_min_s = 0.10;         // settled foot-flat time needed for an estimate, s
  double stance_bias_max_sd_radps = 0.10;  // largest SD of the rate per axis (5.7 °/s), rad/s
  double stance_bias_gain = 0.5;           // weight of a new estimate in (0, 1]; the first is 1
  // Gyro bias from rest (on by default): a subject standing still gives the best view of the
  // bias there is, and a calibration table cannot know a unit's turn-on bias. The settled
  // samples of a foot-flat are cut into consecutive windows of rest_bias_window_s; a window
  // is rest when its rate spreads by at most rest_bias_max_sd_radps per axis, its mean rate
  // is at most rest_bias_max_radps (larger is motion, not bias), and the tilt the
  // accelerometer sees between its two halves is at most rest_bias_max_tilt_rad (a foot
  // rolling slowly is not at rest; this gate does not lean on the gyro). At heel-off the
  // mean rate of the foot-flat's rest windows replaces the bias estimate (o_g of eq. 10):
  // it is subtracted from the rate through the following motions and foot-flats and from
  // the detector's input, until the next rest. Walking foot-flats (under 0.7 s) are shorter
  // than a window and leave it alone; where rest and stance_bias both apply, rest wins.
  bool rest_bias = true;
  double rest_bias_window_s = 1.0;                  // length of a rest window, s
  double rest_bias_max_sd_radps = 2.0 * kDegToRad;  // largest SD of the rate per axis, rad/s
  double rest_bias_max_radps = 2.0 * kDegToRad;     // largest mean rate per axis, rad/s
  double rest_bias_max_tilt_rad = 0.5 * kDegToRad;  // largest tilt between the halves, rad
  // In-use accelerometer gain (after Lötters et al. 1998, also proposed in §4): at rest |f|
  // is g, so the same foot-flats give the gain g / |mean f| applied to the specific force
  // through the coming motion (blended with stance_bias_gain; a foot-flat whose |mean f|
  // is more than 20 % from g leaves it as it was). It corrects a scale error common to the
  // three axes (the paper's model); a per-axis one only along the foot-flat's vertical.
  bool stance_accel_gain = false;
  // Every alignment sets the heading to zero instead of carrying it over: the paper's
  // assumption for its straight simulated walk (§4: "the yaw angle was estimated to be
  // zero"). Only for walks known to be straight.
  bool zero_heading = false;

  // Empty when the settings can be used; otherwise every problem, in words, one per line.
  std::string validate() const;
};

// A duration in samples at rate_hz: the nearest whole number, at least 1.
inline std::size_t samples_for(double seconds, double rate_hz) {
  return static_cast<std::size_t>(std::max(1.0, std::round(seconds * rate_hz)));
}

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
  std::uint64_t implausible = 0;  // samples with a channel beyond kMaxPlausible* (types.hpp)
  std::uint64_t time_backwards = 0;
  std::uint64_t time_jumps = 0;
  std::uint64_t gaps_bridged = 0;  // gaps of lost samples bridged (max_sample_gap_s)
  std::uint64_t samples_lost = 0;  // samples missing in them
  std::uint64_t missing_channel = 0;
  std::uint64_t too_long = 0;
  std::uint64_t ignored_motions = 0;        // motions shorter than min_motion_s
  std::uint64_t shuffles = 0;               // motions shorter than min_stride_m (not strides)
  std::uint64_t foot_flats = 0;             // foot-flats found (the first, and each interval's end)
  std::uint64_t bias_updates = 0;           // foot-flats that updated the gyro bias (stance_bias)
  std::uint64_t bias_rejected = 0;          // foot-flats too short or not still enough for it
  std::uint64_t gain_updates = 0;           // foot-flats that updated the accelerometer gain
  std::uint64_t rest_bias_updates = 0;      // foot-flats with rest that set the gyro bias
  std::uint64_t rest_windows = 0;           // rest windows found (rest_bias)
  std::uint64_t rest_windows_rejected = 0;  // full windows that were not rest
};

}  // namespace gaitd::est
