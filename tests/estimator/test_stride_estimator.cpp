// End-to-end tests of the strap-down estimator on the paper's simulation (§2.3–3).
#include "gaitd/estimator/stride_estimator.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <random>
#include <string>
#include <vector>

#include <Eigen/Geometry>

#include "sim_run.hpp"

namespace gaitd::est {
namespace {

using sim::ImuQuality;
using sim::kDeg;
using testing::mixed_table;
using testing::run_sim;

const sim::SensorModel kModel{};  // thermal model, noise levels do not matter for tables

void expect_all_lengths_near(const testing::SimRun& run, double length, double tol) {
  ASSERT_FALSE(run.strides.empty());
  for (const StrideResult& s : run.strides) {
    EXPECT_TRUE(s.valid()) << "stride " << s.index << ": " << stride_reason_string(s.reasons);
    EXPECT_NEAR(s.length_m, length, tol) << "stride " << s.index;
  }
}

class Noiseless : public ::testing::TestWithParam<DetectorKind> {};

TEST_P(Noiseless, At25CEveryStrideWithin1cmAndAttitudeWithin1Degree) {
  EstimatorSettings es;
  es.detector = GetParam();
  const auto run = run_sim({}, ImuQuality::kNoiseless, 25.0, kModel.table({25.0}), es);
  EXPECT_GE(run.strides.size(), 21u);
  EXPECT_LE(run.strides.size(), 23u);
  expect_all_lengths_near(run, 1.10, 0.01);
  EXPECT_LT(run.metrics.rmse_theta_rad, 1.0 * kDeg);
  EXPECT_LT(run.metrics.rmse_d_m, 0.01);
  EXPECT_GT(run.metrics.n_attitude, 5000u);  // nearly every sample of the 30 s walk
  for (const StrideResult& s : run.strides) {
    if (s.index == 0) {
      // The walk starts in the middle of a foot-flat: the first stride starts at t = 0.
      EXPECT_EQ(s.t_start_s, 0.0);
      continue;
    }
    EXPECT_NEAR(s.duration_s, 1.32, 0.02);
    EXPECT_NEAR(s.heading_change_rad, 0.0, 0.2 * kDeg);
    EXPECT_NEAR(s.attitude_end.euler_rad[1], -30.0 * kDeg, 0.1 * kDeg);  // foot-flat pitch
    EXPECT_NEAR(s.max_clearance_m, 0.12, 0.01);
    EXPECT_NEAR(s.speed_mps, 1.10 / 1.32, 0.02);
    EXPECT_NEAR(s.stance_s + s.swing_s, s.duration_s, 1e-9);
  }
}

INSTANTIATE_TEST_SUITE_P(Detectors, Noiseless,
                         ::testing::Values(DetectorKind::kShoe, DetectorKind::kGyro),
                         [](const auto& i) {
                           return std::string(i.param == DetectorKind::kShoe ? "shoe" : "gyro");
                         });

TEST(StrideEstimator, StridesAreConsecutiveAndPositionsAdd) {
  const auto run = run_sim({}, ImuQuality::kNoiseless, 25.0, kModel.table({25.0}), {});
  for (std::size_t i = 1; i < run.strides.size(); ++i) {
    EXPECT_EQ(run.strides[i].index, run.strides[i - 1].index + 1);
    EXPECT_DOUBLE_EQ(run.strides[i].t_start_s, run.strides[i - 1].t_end_s);
    EXPECT_LT((run.strides[i].position_end_r -
               (run.strides[i - 1].position_end_r + run.strides[i].displacement_r))
                  .norm(),
              1e-9);
  }
  // The walk goes along +X of R.
  EXPECT_NEAR(run.strides.back().position_end_r.x(), 1.10 * static_cast<double>(run.strides.size()),
              0.05);
}

// The live attitude follows the walk within the detector's delay: unknown before the first
// alignment, then moving through every swing, close to the truth (noiseless, 25 °C).
TEST(StrideEstimator, LiveAttitudeTracksTheWalk) {
  const sim::Trajectory traj{sim::TrajectorySettings{}};
  const sim::Recording rec = sim::simulate(traj, kModel, 25.0, 1);
  EstimatorSettings es;
  es.rate_hz = 200.0;
  StrideEstimator est(es);
  Calibrator cal(kModel.table({25.0}));
  std::size_t moving = 0, known = 0;
  double worst_deg = 0.0, prev_t = -1.0;
  for (std::size_t k = 0; k < rec.raw.size(); ++k) {
    est.feed(cal.apply(rec.raw[k]));
    const auto& live = est.live_attitude();
    if (!live.known)
      continue;
    ++known;
    moving += live.moving ? 1 : 0;
    EXPECT_GE(live.t_s, prev_t);
    EXPECT_LE(live.t_s, rec.raw[k].t_s);
    EXPECT_GT(live.t_s, rec.raw[k].t_s - 0.2);  // within the detector's window and pre-roll
    prev_t = live.t_s;
    const auto idx = static_cast<std::size_t>(std::lround(live.t_s * 200.0));
    worst_deg = std::max(worst_deg, angle_between(live.att.q, rec.truth[idx].q) / kDegToRad);
  }
  EXPECT_GT(known, rec.raw.size() * 9 / 10);
  EXPECT_GT(moving, known / 4);  // the swing is about 40 % of the cycle
  EXPECT_LT(worst_deg, 2.0);
}

// A step beyond the range of exp_rotation's series (1.5 rad: 30 rad/s at 20 Hz) is propagated
// exactly, by eq. (3) with std::cos and std::sin (append_propagated's general path): each
// step of the live attitude is exp_rotation(ω T) about z to the rounding, where the series
// would be 1.5e-8 off.
TEST(StrideEstimator, StepsBeyondTheSeriesArePropagatedExactly) {
  EstimatorSettings es;
  es.rate_hz = 20.0;
  StrideEstimator est(es);
  const double T = 1.0 / es.rate_hz, w = 30.0;
  const Quaternion step = from_axis_angle(Eigen::Vector3d::UnitZ(), w * T);
  ImuSample s;
  s.f_b = Eigen::Vector3d(0.0, 0.0, 9.81);
  std::size_t checked = 0;
  Quaternion prev_q;
  double prev_t = -1.0;
  for (int k = 0; k < 60; ++k) {
    s.t_s = k * T;
    s.omega_b = k < 40 ? Eigen::Vector3d::Zero() : Eigen::Vector3d(0.0, 0.0, w);
    est.feed(s);
    const auto& live = est.live_attitude();
    // Both ends of the step in the motion, past its first step (which has the mean rate 15).
    if (live.moving && prev_t > 41.5 * T && std::abs(live.t_s - prev_t - T) < 1e-9) {
      const Quaternion d = conjugate(prev_q) * live.att.q;
      const double sign = d.q0 < 0.0 ? -1.0 : 1.0;
      EXPECT_NEAR(sign * d.q0, step.q0, 1e-12) << live.t_s;
      EXPECT_NEAR((sign * d.e - step.e).norm(), 0.0, 1e-12) << live.t_s;
      ++checked;
    }
    if (live.moving) {
      prev_q = live.att.q;
      prev_t = live.t_s;
    }
  }
  EXPECT_GE(checked, 10u);
}

// The paper (§3–4): under the gyroscope's thermal mismatch SLERP lowers the orientation error.
TEST(StrideEstimator, SlerpLowersOrientationErrorUnderGyroMismatch) {
  for (const int cycles : {1, 2}) {
    EstimatorSettings es;
    es.cycles_per_update = cycles;
    es.end_reference = EndReference::kStartAttitude;  // the paper's assumption
    es.stance_alignment = StanceAlignment::kMean;     // and its alignment
    es.end_tilt_sd_rad = 0.0;                         // and its full SLERP
    es.detector = DetectorKind::kGyro;
    const CalibrationTable set2 = mixed_table(kModel, 25.0, 35.0);  // gyro calibrated at 25 °C
    es.slerp = true;
    const auto with = run_sim({}, ImuQuality::kHigh, 35.0, set2, es, 3);
    es.slerp = false;
    const auto without = run_sim({}, ImuQuality::kHigh, 35.0, set2, es, 3);
    EXPECT_LT(with.metrics.rmse_theta_rad, without.metrics.rmse_theta_rad) << cycles << " cycle(s)";
    EXPECT_LT(with.metrics.rmse_d_m, without.metrics.rmse_d_m) << cycles << " cycle(s)";
    RecordProperty("rmse_theta_deg_slerp_" + std::to_string(cycles),
                   std::to_string(with.metrics.rmse_theta_rad / kDeg));
    RecordProperty("rmse_theta_deg_noslerp_" + std::to_string(cycles),
                   std::to_string(without.metrics.rmse_theta_rad / kDeg));
  }
}

// Stance calibration (§4's proposal): calibrated at 25 °C only and walking at 35 °C, the
// gyro reads (k_g(35)/k_g(25)) (ω + b_g(35)) = 1.05 (ω - 15 °/s) per axis; the foot-flats give
// that bias, and subtracting it takes the drift out of the swing.
TEST(StanceCalibration, GyroBiasIsEstimatedAtFootFlat) {
  EstimatorSettings es;
  es.detector = DetectorKind::kGyro;  // its thresholds hold under this bias
  es.end_reference = EndReference::kStartAttitude;
  es.zero_heading = true;
  es.slerp = false;  // the drift shows without the correction
  const CalibrationTable set1 = mixed_table(kModel, 25.0, 25.0);
  const auto plain = run_sim({}, ImuQuality::kFair, 35.0, set1, es, 4);
  es.stance_bias = true;
  const sim::Trajectory traj{};
  const sim::SensorModel model(sim::SensorModelSettings::quality(ImuQuality::kFair));
  const sim::Recording rec = sim::simulate(traj, model, 35.0, 4);
  es.emit_trajectory = true;
  StrideEstimator est(es);
  Calibrator cal(set1);
  std::vector<TrajectoryPoint> traj_out;
  for (const RawSample& r : rec.raw) {
    const auto o = est.feed(cal.apply(r));
    traj_out.insert(traj_out.end(), o.trajectory.begin(), o.trajectory.end());
  }
  const double true_bias = 1.05 * kModel.gyro_bias_dps(35.0) * kDeg;  // rad/s, every axis
  ASSERT_TRUE(est.gyro_bias_known());
  EXPECT_GE(est.counters().bias_updates, 20u);
  EXPECT_EQ(est.counters().bias_rejected, 0u);
  for (int i = 0; i < 3; ++i)
    EXPECT_NEAR(est.gyro_bias()[i], true_bias, 0.3 * kDeg) << "axis " << i;
  const sim::Metrics m = sim::evaluate(rec.truth, traj_out);
  // Without the estimate the swing drifts by 1.05 · 15 °/s · √3 over 0.8 s (about 20°).
  EXPECT_GT(plain.metrics.rmse_theta_rad, 5.0 * kDeg);
  EXPECT_LT(m.rmse_theta_rad, 2.5 * kDeg);
  EXPECT_LT(m.rmse_d_m, 0.5 * plain.metrics.rmse_d_m);
}

// A foot-flat that is not still (here: noise beyond the allowed spread) gives no estimate.
TEST(StanceCalibration, AFootFlatThatIsNotStillGivesNoEstimate) {
  EstimatorSettings es;
  es.detector = DetectorKind::kGyro;
  es.stance_bias = true;
  es.stance_bias_max_sd_radps = 1.0 * kDeg;  // the fair IMU's noise is 2.5 °/s
  const auto run =
      run_sim({}, ImuQuality::kFair, 25.0, CalibrationTable(kModel.table({25.0})), es, 5);
  EXPECT_EQ(run.counters.bias_updates, 0u);
  EXPECT_GE(run.counters.bias_rejected, 20u);
  EXPECT_EQ(run.counters.invalid_strides, 0u);
}

// The accelerometer's gain from |f| = g at rest: a scale error common to the axes (the
// paper's +5 % at 35 °C) no longer stretches the strides.
TEST(StanceCalibration, AccelerometerGainFromGravity) {
  EstimatorSettings es;
  es.end_reference = EndReference::kStartAttitude;
  const CalibrationTable set3 = mixed_table(kModel, 35.0, 25.0);  // accel calibrated at 25 °C
  const auto plain = run_sim({}, ImuQuality::kNoiseless, 35.0, set3, es, 6);
  es.stance_accel_gain = true;
  const auto gained = run_sim({}, ImuQuality::kNoiseless, 35.0, set3, es, 6);
  EXPECT_GE(gained.counters.gain_updates, 20u);
  ASSERT_FALSE(plain.strides.empty());
  ASSERT_FALSE(gained.strides.empty());
  double plain_err = 0.0, gained_err = 0.0;
  for (const StrideResult& s : plain.strides)
    plain_err = std::max(plain_err, std::abs(s.length_m - 1.10));
  for (const StrideResult& s : gained.strides)
    gained_err = std::max(gained_err, std::abs(s.length_m - 1.10));
  // The scale error stretched the strides by about 5 % of 1.10 m; what is left comes from the
  // accelerometer's bias (20 mg per axis), which tilts the alignment.
  EXPECT_GT(plain_err, 0.04);
  EXPECT_LT(gained_err, 0.5 * plain_err);
  EXPECT_LT(gained.metrics.rmse_d_m, 0.5 * plain.metrics.rmse_d_m);
}

// Gyro bias from rest. A subject stands still for `stand_s` (the gyro reading `bias` plus
// white noise, the foot turning about its x axis at `roll_radps`), then walks the paper's
// straight 1.10 m strides for 20 s with the same bias on the gyro.
struct RestRun {
  std::vector<StrideResult> strides;
  EstimatorCounters counters;
  Eigen::Vector3d bias_hat{0, 0, 0};
  bool bias_known = false;
};

RestRun run_rest(const EstimatorSettings& base, const Eigen::Vector3d& bias, double stand_s,
                 double roll_radps = 0.0) {
  sim::TrajectorySettings ts;
  ts.duration_s = 20.0;
  const sim::Trajectory traj(ts);
  EstimatorSettings es = base;
  es.rate_hz = ts.rate_hz;
  StrideEstimator est(es);
  RestRun out;
  auto take = [&out](const StrideEstimator::Output& o) {
    out.strides.insert(out.strides.end(), o.strides.begin(), o.strides.end());
  };
  const Eigen::Vector3d f0 = traj.at(0.0).f_b;
  std::mt19937_64 rng(7);
  std::normal_distribution<double> noise(0.0, 0.3 * kDeg);
  const int n_stand = static_cast<int>(std::lround(stand_s * ts.rate_hz));
  // The stand ends in the attitude the walk starts in: the roll ends at zero.
  for (int k = 0; k < n_stand; ++k) {
    const double t = k / ts.rate_hz;
    const double angle = roll_radps * (t - stand_s);
    ImuSample s;
    s.t_s = t;
    s.omega_b = Eigen::Vector3d(roll_radps, 0, 0) + bias +
                Eigen::Vector3d(noise(rng), noise(rng), noise(rng));
    s.f_b = Eigen::AngleAxisd(-angle, Eigen::Vector3d::UnitX()) * f0;
    s.temp_c = 25.0;
    take(est.feed(s));
  }
  for (const sim::TruthSample& x : traj.samples()) {
    ImuSample s;
    s.t_s = stand_s + x.t_s;
    s.omega_b = x.omega_b + bias;
    s.f_b = x.f_b;
    s.temp_c = 25.0;
    take(est.feed(s));
  }
  take(est.finish());
  out.counters = est.counters();
  out.bias_hat = est.gyro_bias();
  out.bias_known = est.gyro_bias_known();
  return out;
}

double total_heading_deg(const std::vector<StrideResult>& strides) {
  double sum = 0.0;
  for (const StrideResult& s : strides)
    sum += s.heading_change_rad / kDeg;
  return sum;
}

const Eigen::Vector3d kRestBias = Eigen::Vector3d(0.4, -0.3, 0.6) * kDeg;  // rad/s

// Three seconds of standing give the bias; without it the straight walk's heading drifts.
TEST(RestBias, StandingStillGivesTheGyroBias) {
  const RestRun run = run_rest({}, kRestBias, 3.0);
  ASSERT_TRUE(run.bias_known);
  EXPECT_EQ(run.counters.rest_bias_updates, 1u);  // the walk's foot-flats are shorter than 1 s
  EXPECT_GE(run.counters.rest_windows, 2u);
  for (int i = 0; i < 3; ++i)
    EXPECT_NEAR(run.bias_hat[i], kRestBias[i], 0.03 * kDeg) << "axis " << i;
  EstimatorSettings off;
  off.rest_bias = false;
  const RestRun plain = run_rest(off, kRestBias, 3.0);
  EXPECT_FALSE(plain.bias_known);
  ASSERT_GE(run.strides.size(), 10u);
  ASSERT_EQ(plain.strides.size(), run.strides.size());
  // The walk is straight: the heading turned by the bias about the vertical over ~17 s of
  // motion, several degrees, is gone with the estimate.
  EXPECT_GT(std::abs(total_heading_deg(plain.strides)), 3.0);
  EXPECT_LT(std::abs(total_heading_deg(run.strides)), 0.3);
}

// Less than one window of standing is no rest (the stand goes on into the walk's first
// foot-flat; together they are shorter than the 1 s window).
TEST(RestBias, ShortStandIsNotRest) {
  const RestRun run = run_rest({}, kRestBias, 0.3);
  EXPECT_FALSE(run.bias_known);
  EXPECT_EQ(run.counters.rest_windows, 0u);
}

// A foot rolling steadily at 1.5 °/s: quiet, under the largest mean rate, but the
// accelerometer sees it tilt, so it is not taken for a bias.
TEST(RestBias, ASlowlyRollingFootIsNotRest) {
  const RestRun run = run_rest({}, Eigen::Vector3d::Zero(), 3.0, 1.5 * kDeg);
  EXPECT_FALSE(run.bias_known);
  EXPECT_EQ(run.counters.rest_windows, 0u);
  EXPECT_GE(run.counters.rest_windows_rejected, 2u);
  // With the tilt gate opened wide it would be (the gate is what rejects it).
  EstimatorSettings wide;
  wide.rest_bias_max_tilt_rad = 5.0 * kDeg;
  const RestRun fooled = run_rest(wide, Eigen::Vector3d::Zero(), 3.0, 1.5 * kDeg);
  ASSERT_TRUE(fooled.bias_known);
  EXPECT_NEAR(fooled.bias_hat.x(), 1.5 * kDeg, 0.05 * kDeg);
}

// The paper's simulated walk has no rest: nothing changes there.
TEST(RestBias, WalkingFootFlatsAreNotRest) {
  const auto run = run_sim({}, ImuQuality::kNoiseless, 25.0, kModel.table({25.0}), {});
  EXPECT_EQ(run.counters.rest_windows, 0u);
  EXPECT_EQ(run.counters.rest_bias_updates, 0u);
}

// Real feet turn on the ground in a turn. The paper's alignment (mean specific force,
// heading carried over) loses that turn; the tracked alignment carries it with the gyro.
TEST(StanceAlignmentTest, TrackedAlignmentKeepsTheTurnOnTheStanceFoot) {
  sim::TrajectorySettings ts;
  ts.stance_turn_rad = 5.0 * kDeg;  // peak 17 °/s: still a foot-flat to both detectors
  const CalibrationTable cal(kModel.table({25.0}));
  for (const DetectorKind det : {DetectorKind::kShoe, DetectorKind::kGyro}) {
    EstimatorSettings es;
    es.detector = det;
    es.end_still_s = es.min_still_s;  // the interval ends early in the foot-flat: the turn
                                      // is left to the alignment
    const auto tracked = run_sim(ts, ImuQuality::kNoiseless, 25.0, cal, es, 8);
    es.stance_alignment = StanceAlignment::kMean;
    const auto mean = run_sim(ts, ImuQuality::kNoiseless, 25.0, cal, es, 8);
    ASSERT_GE(tracked.strides.size(), 20u);
    ASSERT_EQ(mean.strides.size(), tracked.strides.size());
    for (std::size_t i = 1; i < tracked.strides.size(); ++i) {
      const StrideResult& s = tracked.strides[i];
      EXPECT_TRUE(s.valid());
      EXPECT_NEAR(s.length_m, 1.10, 0.005) << "stride " << i;
      EXPECT_NEAR(s.heading_change_rad, 5.0 * kDeg, 0.2 * kDeg) << "stride " << i;
      const Eigen::Vector3d& d0 = tracked.strides[i - 1].displacement_r;
      const Eigen::Vector3d& d1 = s.displacement_r;
      EXPECT_NEAR(std::atan2(d0.cross(d1).z(), d0.dot(d1)), 5.0 * kDeg, 0.2 * kDeg);
      // The mean alignment loses the turn: every stride keeps the first one's direction.
      EXPECT_NEAR(mean.strides[i].heading_change_rad, 0.0, 0.2 * kDeg);
      const Eigen::Vector3d& m0 = mean.strides[i - 1].displacement_r;
      const Eigen::Vector3d& m1 = mean.strides[i].displacement_r;
      EXPECT_NEAR(std::atan2(m0.cross(m1).z(), m0.dot(m1)), 0.0, 0.2 * kDeg);
    }
  }
}

TEST(StanceCalibration, ZeroHeadingKeepsTheDriftInOneStride) {
  EstimatorSettings es;
  es.end_still_s = es.min_still_s;  // the paper ends the integration at the foot-flat
  es.detector = DetectorKind::kGyro;
  es.end_reference = EndReference::kStartAttitude;
  es.slerp = false;
  const CalibrationTable set1 = mixed_table(kModel, 25.0, 25.0);
  const auto carried = run_sim({}, ImuQuality::kHigh, 35.0, set1, es, 7);
  es.zero_heading = true;
  const auto zeroed = run_sim({}, ImuQuality::kHigh, 35.0, set1, es, 7);
  EXPECT_GT(carried.metrics.rmse_theta_rad, 40.0 * kDeg);
  EXPECT_LT(zeroed.metrics.rmse_theta_rad, 15.0 * kDeg);
}

// The SLERP weight w = σ_d² / (σ_d² + σ_m²): with an exact end reference (σ_m = 0) the whole
// error rotation is spread (the paper); trusting the gyro more spreads less of it, and with a
// gyro whose bias is far larger than assumed the strides get worse.
TEST(StrideEstimator, SlerpWeightTrustsTheGyroAsFarAsItsBiasAllows) {
  EstimatorSettings es;
  es.detector = DetectorKind::kGyro;
  es.end_reference = EndReference::kStartAttitude;
  es.stance_alignment = StanceAlignment::kMean;
  const CalibrationTable set2 = mixed_table(kModel, 25.0, 35.0);  // gyro biased by 15 °/s
  es.end_tilt_sd_rad = 0.0;
  const auto full = run_sim({}, ImuQuality::kHigh, 35.0, set2, es, 9);
  es.end_tilt_sd_rad = 1.0 * kDeg;  // default σ_b = 0.5 °/s: w ≈ 0.13 over a 0.8 s interval
  const auto partial = run_sim({}, ImuQuality::kHigh, 35.0, set2, es, 9);
  es.gyro_bias_sd_radps = 20.0 * kDeg;  // the bias the table left: w ≈ 1
  const auto honest = run_sim({}, ImuQuality::kHigh, 35.0, set2, es, 9);
  ASSERT_FALSE(full.strides.empty());
  ASSERT_EQ(partial.strides.size(), full.strides.size());
  // The reported correction is the whole error rotation in every case; what differs is what
  // is applied.
  EXPECT_NEAR(partial.strides[3].slerp_correction_rad, full.strides[3].slerp_correction_rad,
              0.2 * full.strides[3].slerp_correction_rad);
  EXPECT_GT(partial.metrics.rmse_theta_rad, 3.0 * full.metrics.rmse_theta_rad);
  EXPECT_NEAR(honest.metrics.rmse_theta_rad, full.metrics.rmse_theta_rad,
              0.05 * full.metrics.rmse_theta_rad);
}

// A foot-flat shorter than the pre-roll plus the confirmation (here a 0.5 s pre-roll on the
// walk's 0.54 s foot-flats): the next interval must not reach back into the samples the
// previous one integrated and reported — each sample once in the trajectory, in order, and
// every stride still the right length.
TEST(StrideEstimator, ShortFootFlatsReportEverySampleOnce) {
  EstimatorSettings es;
  es.preroll_s = 0.5;
  const auto run =
      run_sim({}, ImuQuality::kNoiseless, 25.0, CalibrationTable(kModel.table({25.0})), es, 10);
  ASSERT_GE(run.strides.size(), 20u);
  for (std::size_t i = 1; i < run.trajectory.size(); ++i) {
    ASSERT_EQ(run.trajectory[i].sample_index, run.trajectory[i - 1].sample_index + 1)
        << "at point " << i;
  }
  for (const StrideResult& st : run.strides)
    EXPECT_NEAR(st.length_m, 1.10, 0.005) << "stride " << st.index;
}

// A subject who stands before walking, with walking foot-flats that are never quiet (the unit
// vibrates on the shoe, ±1.5 m/s² from sample to sample: T_k of about 2.3 through every
// foot-flat, against γ = 1). The fixed threshold finds no walking foot-flat at all. The
// adaptive one learns the walk's foot-flat level in its first strides, but the rest before
// holds it at γ until the first walking foot-flat has gone by; the look-back
// (find_missed_foot_flats) finds that one inside the motion, so the first two steps are two
// strides of the right length, not one of twice it.
TEST(StrideEstimator, TheFirstFootFlatAfterStandingIsFoundByTheLookBack) {
  sim::TrajectorySettings ts;
  ts.duration_s = 16.0;
  const sim::Trajectory traj(ts);
  const std::vector<sim::TruthSample> truth = traj.samples();
  std::vector<ImuSample> in;
  const int rest_n = 600;  // 3 s standing still
  for (int k = 0; k < rest_n; ++k) {
    ImuSample s;
    s.t_s = k / ts.rate_hz;
    s.omega_b = truth[0].omega_b;
    s.f_b = truth[0].f_b;
    in.push_back(s);
  }
  for (std::size_t k = 0; k < truth.size(); ++k) {
    ImuSample s;
    s.t_s = (rest_n + static_cast<double>(k)) / ts.rate_hz;
    s.omega_b = truth[k].omega_b;
    s.f_b = truth[k].f_b;
    if (truth[k].phase == sim::Phase::kFootFlat)
      s.f_b.x() += k % 2 == 0 ? 1.5 : -1.5;
    in.push_back(s);
  }
  auto strides_of = [&](const EstimatorSettings& es) {
    StrideEstimator est(es);
    std::vector<StrideResult> out;
    for (const ImuSample& s : in) {
      const auto o = est.feed(s);
      out.insert(out.end(), o.strides.begin(), o.strides.end());
    }
    const auto o = est.finish();
    out.insert(out.end(), o.strides.begin(), o.strides.end());
    return out;
  };
  EstimatorSettings fixed;
  fixed.shoe_detector.adaptive = false;
  for (const StrideResult& st : strides_of(fixed))
    EXPECT_FALSE(st.valid()) << "fixed threshold, stride " << st.index;
  const std::vector<StrideResult> strides = strides_of({});
  const std::size_t true_strides = traj.foot_flat_onsets().size();
  ASSERT_GE(true_strides, 10u);
  EXPECT_EQ(strides.size(), true_strides);
  for (const StrideResult& st : strides) {
    EXPECT_TRUE(st.valid()) << "stride " << st.index << ": " << stride_reason_string(st.reasons);
    EXPECT_NEAR(st.length_m, 1.10, 0.03) << "stride " << st.index;
  }
}

TEST(StrideEstimator, DoubleCycleUpdateReportsEveryStride) {
  EstimatorSettings es;
  es.cycles_per_update = 2;
  const auto single = run_sim({}, ImuQuality::kNoiseless, 25.0, kModel.table({25.0}), {});
  const auto dbl = run_sim({}, ImuQuality::kNoiseless, 25.0, kModel.table({25.0}), es);
  // Strides come in pairs; the last odd one has no partner.
  EXPECT_GE(dbl.strides.size() + 1, single.strides.size());
  EXPECT_EQ(dbl.strides.size() % 2, 0u);
  expect_all_lengths_near(dbl, 1.10, 0.02);
  for (std::size_t i = 0; i + 1 < dbl.strides.size(); i += 2) {
    EXPECT_DOUBLE_EQ(dbl.strides[i].slerp_correction_rad, dbl.strides[i + 1].slerp_correction_rad);
  }
}

TEST(StrideEstimator, TurningWalkKeepsHeadingWithMeasuredTiltReference) {
  sim::TrajectorySettings ts;
  ts.heading_change_rad = 10.0 * kDeg;
  EstimatorSettings es;  // default end reference: measured tilt with propagated heading
  const auto run = run_sim(ts, ImuQuality::kHigh, 25.0, kModel.table({25.0}), es, 5);
  expect_all_lengths_near(run, 1.10, 0.03);
  for (const StrideResult& s : run.strides) {
    EXPECT_NEAR(s.heading_change_rad, 10.0 * kDeg, 1.0 * kDeg) << "stride " << s.index;
  }
  // The start-attitude reference (the paper's, for straight walking) forces the heading back
  // at every foot-flat, which is wrong when turning.
  es.end_reference = EndReference::kStartAttitude;
  const auto paper = run_sim(ts, ImuQuality::kHigh, 25.0, kModel.table({25.0}), es, 5);
  EXPECT_LT(run.metrics.rmse_theta_rad, paper.metrics.rmse_theta_rad);
}

TEST(StrideEstimator, TemperatureIndexedTableRemovesThermalError) {
  EstimatorSettings es;
  es.detector = DetectorKind::kGyro;  // finds foot-flat under the 25 °C table's 15 °/s bias
  const auto single = run_sim({}, ImuQuality::kFair, 35.0, kModel.table({25.0}), es, 11);
  const auto indexed =
      run_sim({}, ImuQuality::kFair, 35.0, kModel.table({15, 20, 25, 30, 35}), es, 11);
  EXPECT_LT(indexed.metrics.rmse_theta_rad, single.metrics.rmse_theta_rad);
  EXPECT_LT(indexed.metrics.rmse_d_m, single.metrics.rmse_d_m);
  expect_all_lengths_near(indexed, 1.10, 0.05);
}

// ---- Bad data: counted, an invalid stride with a reason, never a crash. ----

struct Fed {
  std::vector<StrideResult> strides;
  std::vector<EarlyStride> early;
  EstimatorCounters counters;
};

// Feeds the noiseless walk, calling mutate(k, sample) on each calibrated sample first.
template <class F>
Fed feed_mutated(F mutate, EstimatorSettings es = {}) {
  const sim::Trajectory traj{sim::TrajectorySettings{}};
  const sim::SensorModel model{};
  const sim::Recording rec = sim::simulate(traj, model, 25.0, 1);
  Calibrator cal(model.table({25.0}));
  StrideEstimator est(es);
  Fed out;
  for (std::size_t k = 0; k < rec.raw.size(); ++k) {
    ImuSample s = cal.apply(rec.raw[k]);
    if (!mutate(k, s))
      continue;  // false: drop the sample
    const auto o = est.feed(s);
    out.strides.insert(out.strides.end(), o.strides.begin(), o.strides.end());
    out.early.insert(out.early.end(), o.early.begin(), o.early.end());
  }
  const auto o = est.finish();
  out.strides.insert(out.strides.end(), o.strides.begin(), o.strides.end());
  out.counters = est.counters();
  return out;
}

// Every number of a stride (and of an early estimate) is finite: what a client is sent.
bool all_finite(const StrideResult& s) {
  return std::isfinite(s.t_start_s + s.t_heel_off_s + s.t_end_s + s.duration_s + s.stance_s +
                       s.swing_s + s.length_m + s.heading_change_rad + s.max_clearance_m +
                       s.speed_mps + s.slerp_correction_rad) &&
         s.displacement_r.allFinite() && s.position_end_r.allFinite() &&
         std::isfinite(s.attitude_end.q.q0) && s.attitude_end.q.e.allFinite() &&
         s.attitude_end.euler_rad.allFinite();
}
bool all_finite(const EarlyStride& e) {
  return std::isfinite(e.t_s + e.t_start_s + e.t_heel_off_s + e.t_end_s + e.duration_s +
                       e.stance_s + e.swing_s + e.length_m + e.heading_change_rad + e.speed_mps +
                       e.slerp_correction_rad) &&
         e.displacement_r.allFinite();
}

// What one bad sample may cost: the strides it falls in (at most `spoiled`) are invalid for
// `reason`, every other one is as without it, and every number of every stride and early
// estimate is finite.
void expect_spoils_at_most(const Fed& f, std::size_t spoiled, const std::string& reason,
                           const std::string& what) {
  const Fed clean = feed_mutated([](std::size_t, ImuSample&) { return true; });
  std::size_t invalid = 0;
  for (const StrideResult& s : f.strides) {
    EXPECT_TRUE(all_finite(s)) << what << ": stride " << s.index;
    if (s.valid()) {
      EXPECT_NEAR(s.length_m, 1.10, 0.01) << what << ": stride " << s.index;
    } else {
      ++invalid;
      EXPECT_NE(stride_reason_string(s.reasons).find(reason), std::string::npos)
          << what << ": stride " << s.index << " " << stride_reason_string(s.reasons);
    }
  }
  for (const EarlyStride& e : f.early)
    EXPECT_TRUE(all_finite(e)) << what << ": early estimate " << e.index;
  EXPECT_GE(invalid, 1u) << what;
  EXPECT_LE(invalid, spoiled) << what;
  EXPECT_GE(f.strides.size() + spoiled, clean.strides.size()) << what;
  EXPECT_GE(f.early.size() + spoiled + 1, clean.early.size()) << what;
}

// The stride whose motion holds time t.
const StrideResult* stride_at(const Fed& f, double t) {
  for (const StrideResult& s : f.strides) {
    if (s.t_start_s <= t && t <= s.t_end_s)
      return &s;
  }
  return nullptr;
}

// The time of a sample in the middle of the 10th true swing (200 Hz grid).
double mid_swing_time() {
  const sim::Trajectory traj{sim::TrajectorySettings{}};
  const auto onsets = traj.foot_flat_onsets();
  return std::round((onsets[10] - 0.3) * 200.0) / 200.0;
}

TEST(BadData, NaNMakesOneStrideInvalid) {
  const double t_bad = mid_swing_time();
  const Fed f = feed_mutated([&](std::size_t, ImuSample& s) {
    if (std::abs(s.t_s - t_bad) < 1e-6)
      s.omega_b.x() = std::numeric_limits<double>::quiet_NaN();
    return true;
  });
  EXPECT_EQ(f.counters.non_finite, 1u);
  const StrideResult* bad = stride_at(f, t_bad);
  ASSERT_NE(bad, nullptr);
  EXPECT_FALSE(bad->valid());
  EXPECT_EQ(stride_reason_string(bad->reasons), "bad_sample");
  for (const StrideResult& s : f.strides) {
    if (&s == bad)
      continue;
    EXPECT_TRUE(s.valid());
    EXPECT_NEAR(s.length_m, 1.10, 0.01);
    EXPECT_TRUE(std::isfinite(s.position_end_r.norm()));
  }
}

TEST(BadData, FlagsBecomeReasons) {
  const double t_bad = mid_swing_time();
  struct C {
    std::uint32_t flag;
    const char* reason;
  };
  for (const C c : {C{kSaturated, "saturated"}, C{kTempOutOfRange, "temperature_out_of_range"},
                    C{kMissingChannel, "bad_sample"}}) {
    const Fed f = feed_mutated([&](std::size_t, ImuSample& s) {
      if (std::abs(s.t_s - t_bad) < 1e-6)
        s.flags |= c.flag;
      return true;
    });
    const StrideResult* bad = stride_at(f, t_bad);
    ASSERT_NE(bad, nullptr);
    EXPECT_EQ(stride_reason_string(bad->reasons), c.reason);
    std::size_t invalid = 0;
    for (const StrideResult& s : f.strides)
      invalid += s.valid() ? 0 : 1;
    EXPECT_EQ(invalid, 1u) << c.reason;
  }
}

TEST(BadData, TimeGoingBackwardsOrJumping) {
  const double t_bad = mid_swing_time();
  const Fed back = feed_mutated([&](std::size_t, ImuSample& s) {
    if (std::abs(s.t_s - t_bad) < 1e-6)
      s.t_s -= 0.5;
    return true;
  });
  EXPECT_EQ(back.counters.time_backwards, 1u);
  const StrideResult* b = stride_at(back, t_bad);
  ASSERT_NE(b, nullptr);
  EXPECT_EQ(stride_reason_string(b->reasons), "time_discontinuity");

  // Forty samples missing in the middle of a swing (a 200 ms gap, beyond max_sample_gap_s).
  const Fed gap = feed_mutated(
      [&](std::size_t, ImuSample& s) { return !(s.t_s > t_bad && s.t_s < t_bad + 0.2); });
  EXPECT_EQ(gap.counters.time_jumps, 1u);
  EXPECT_EQ(gap.counters.gaps_bridged, 0u);
  const StrideResult* g = stride_at(gap, t_bad);
  ASSERT_NE(g, nullptr);
  EXPECT_EQ(stride_reason_string(g->reasons), "time_discontinuity");
}

// Packet loss up to max_sample_gap_s (0.15 s) is bridged: the stride stays valid, with the
// note "gap" and the samples it lost; the other strides are untouched. What a gap in the
// middle of the simulated swing costs (docs/estimator.md, "Packet loss"): filled from the
// previous cycle (the default) under 0.1 mm; with the straight line 0.3 cm at 50 ms lost,
// 3.9 cm at 100 ms, 11.1 cm at 140 ms.
TEST(BadData, LostSamplesAreBridged) {
  const double t_bad = mid_swing_time();
  const Fed clean = feed_mutated([](std::size_t, ImuSample&) { return true; });
  for (const GapFill fill : {GapFill::kCycle, GapFill::kLine})
    for (const double lost_s : {0.01, 0.05, 0.1, 0.14}) {
      // The samples after t_bad and before t_bad + lost_s (half a period from either, so that
      // rounding does not decide).
      EstimatorSettings es;
      es.gap_fill = fill;
      const Fed f = feed_mutated(
          [&](std::size_t, ImuSample& s) {
            return !(s.t_s > t_bad + 0.0025 && s.t_s < t_bad + lost_s - 0.0025);
          },
          es);
      const double tolerance = fill == GapFill::kCycle ? 0.001 : lost_s <= 0.05 ? 0.01 : 0.13;
      const std::string what =
          std::to_string(lost_s) + " s gap" + (fill == GapFill::kCycle ? ", cycle" : ", line");
      const auto n_lost = static_cast<std::uint32_t>(std::round(lost_s * 200.0)) - 1;
      EXPECT_EQ(f.counters.time_jumps, 0u) << what;
      EXPECT_EQ(f.counters.gaps_bridged, 1u) << what;
      EXPECT_EQ(f.counters.samples_lost, n_lost) << what;
      ASSERT_EQ(f.strides.size(), clean.strides.size()) << what;
      std::size_t noted = 0;
      for (std::size_t i = 0; i < f.strides.size(); ++i) {
        const StrideResult& s = f.strides[i];
        EXPECT_TRUE(s.valid()) << what << ": " << stride_reason_string(s.reasons);
        if (s.notes != kNoteNone) {
          ++noted;
          EXPECT_EQ(stride_note_string(s.notes), "gap") << what;
          EXPECT_EQ(s.samples_lost, n_lost) << what;
          EXPECT_LE(s.t_start_s, t_bad) << what;
          EXPECT_GE(s.t_end_s, t_bad) << what;
          EXPECT_NEAR(s.length_m, clean.strides[i].length_m, tolerance) << what;
        } else {
          EXPECT_EQ(s.samples_lost, 0u) << what;
          EXPECT_NEAR(s.length_m, clean.strides[i].length_m, 1e-6) << what;
        }
      }
      EXPECT_EQ(noted, 1u) << what;
    }
}

// The samples reconstructed in a gap go through the integration but not into the trajectory:
// it has a point for every sample fed, in order, indexed as they were fed; and the gap in a
// foot-flat (filled with the straight line) is bridged like the one in the swing.
TEST(BadData, ReconstructedSamplesAreNotInTheTrajectory) {
  const double t_swing = mid_swing_time(), t_stance = t_swing + 0.45;
  const sim::Trajectory traj{sim::TrajectorySettings{}};
  const sim::SensorModel model{};
  const sim::Recording rec = sim::simulate(traj, model, 25.0, 1);
  Calibrator cal(model.table({25.0}));
  EstimatorSettings es;
  es.emit_trajectory = true;
  StrideEstimator est(es);
  std::vector<double> fed;
  std::vector<TrajectoryPoint> points;
  std::vector<StrideResult> strides;
  auto take = [&](const StrideEstimator::Output& o) {
    points.insert(points.end(), o.trajectory.begin(), o.trajectory.end());
    strides.insert(strides.end(), o.strides.begin(), o.strides.end());
  };
  for (const RawSample& raw : rec.raw) {
    const ImuSample s = cal.apply(raw);
    const bool lost = (s.t_s > t_swing + 0.0025 && s.t_s < t_swing + 0.0575) ||
                      (s.t_s > t_stance + 0.0025 && s.t_s < t_stance + 0.0375);
    if (lost)
      continue;
    fed.push_back(s.t_s);
    take(est.feed(s));
  }
  take(est.finish());
  EXPECT_EQ(est.counters().gaps_bridged, 2u);
  EXPECT_EQ(est.counters().samples_lost, 11u + 7u);
  ASSERT_FALSE(points.empty());
  const std::size_t first = points.front().sample_index;
  for (std::size_t i = 0; i < points.size(); ++i) {
    ASSERT_EQ(points[i].sample_index, first + i) << "at point " << i;
    ASSERT_EQ(points[i].t_s, fed[first + i]) << "at point " << i;
  }
  for (const StrideResult& st : strides) {
    EXPECT_TRUE(st.valid()) << "stride " << st.index;
    EXPECT_NEAR(st.length_m, 1.10, 0.005) << "stride " << st.index;
  }
}

// A counter gap the sensor reports (kCounterGap) within a normal time step is one lost sample,
// bridged; a repeated time stamp followed by a step of two periods is no loss at all.
TEST(BadData, CounterGapsAreBridgedAndRepeatedStampsAreNoLoss) {
  const double t_bad = mid_swing_time();
  const Fed f = feed_mutated([&](std::size_t, ImuSample& s) {
    if (std::abs(s.t_s - t_bad) < 1e-6)
      s.flags |= kCounterGap;
    return true;
  });
  EXPECT_EQ(f.counters.counter_gaps, 1u);
  EXPECT_EQ(f.counters.samples_lost, 1u);
  const StrideResult* g = stride_at(f, t_bad);
  ASSERT_NE(g, nullptr);
  EXPECT_TRUE(g->valid()) << stride_reason_string(g->reasons);
  EXPECT_EQ(stride_note_string(g->notes), "gap");
  double t_prev = 0.0;
  const Fed repeated = feed_mutated([&](std::size_t, ImuSample& s) {
    const double t = s.t_s;
    if (std::abs(t - t_bad) < 1e-6)
      s.t_s = t_prev;  // the stamp of the sample before it
    t_prev = t;
    return true;
  });
  EXPECT_EQ(repeated.counters.gaps_bridged, 0u);
  EXPECT_EQ(repeated.counters.samples_lost, 0u);
  EXPECT_EQ(repeated.counters.time_backwards, 0u);
}

// A finite value no sensor could give (a corrupt field: 1e300 rad/s) is a bad sample like a
// NaN: counted as implausible, replaced by the last good value, one stride invalid. Before,
// 1e160 and more made the attitude NaN for the rest of the walk (and every later stride
// "valid" with null fields), and 1e30 a garbage attitude.
TEST(BadData, ImpossibleValuesAreBadSamples) {
  const double t_bad = mid_swing_time();
  struct C {
    int channel;  // 0..2 ω, 3..5 f
    double value;
  };
  for (const C c : {C{0, 1e300}, C{1, 1e30}, C{2, -5e3}, C{3, 1e200}, C{5, -2e4}, C{4, 1e160}}) {
    const Fed f = feed_mutated([&](std::size_t, ImuSample& s) {
      if (std::abs(s.t_s - t_bad) < 1e-6)
        (c.channel < 3 ? s.omega_b : s.f_b)[c.channel % 3] = c.value;
      return true;
    });
    const std::string what =
        "channel " + std::to_string(c.channel) + " = " + std::to_string(c.value);
    EXPECT_EQ(f.counters.implausible, 1u) << what;
    EXPECT_EQ(f.counters.non_finite, 0u) << what;
    const StrideResult* bad = stride_at(f, t_bad);
    ASSERT_NE(bad, nullptr) << what;
    EXPECT_EQ(stride_reason_string(bad->reasons), "bad_sample") << what;
    expect_spoils_at_most(f, 1, "bad_sample", what);
  }
  // The largest real values are not flagged: 35 rad/s (2000 °/s) and 16 g.
  const Fed big = feed_mutated([&](std::size_t, ImuSample& s) {
    if (std::abs(s.t_s - t_bad) < 1e-6) {
      s.omega_b.y() = 35.0;
      s.f_b.x() = 16 * 9.81;
    }
    return true;
  });
  EXPECT_EQ(big.counters.implausible, 0u);
}

// One time stamp far off (forwards or backwards, by a little or by 1e300 s), or a clock that
// restarts: the strides around it are invalid, the later ones are as without it. Before, a
// forward glitch made every later sample "backwards" (each stride after it invalid), and a
// stamp of 1e300 made every later number NaN.
TEST(BadData, ATimeStampFarOffSpoilsOnlyTheStridesAroundIt) {
  const double t_bad = mid_swing_time();
  for (const double t : {t_bad + 100.0, t_bad + 1e10, 1e300, t_bad - 1e10, -1e300}) {
    const Fed f = feed_mutated([&](std::size_t, ImuSample& s) {
      if (std::abs(s.t_s - t_bad) < 1e-6)
        s.t_s = t;
      return true;
    });
    const std::string what = "time stamp " + std::to_string(t);
    // Forwards: the jump, and the step back from it to the next sample. Backwards: the step
    // back only (the next sample follows the ones before it).
    EXPECT_EQ(f.counters.time_backwards + f.counters.time_jumps, t > t_bad ? 2u : 1u) << what;
    expect_spoils_at_most(f, 2, "time_discontinuity", what);
  }
  // The sensor's clock restarts from zero in the middle of a swing: the strides after it keep
  // the new clock's times.
  const Fed restart = feed_mutated([&](std::size_t, ImuSample& s) {
    if (s.t_s >= t_bad - 1e-6)
      s.t_s -= t_bad;
    return true;
  });
  EXPECT_EQ(restart.counters.time_backwards, 1u);
  expect_spoils_at_most(restart, 2, "time_discontinuity", "clock restart");
  const Fed clean = feed_mutated([](std::size_t, ImuSample&) { return true; });
  ASSERT_FALSE(restart.strides.empty());
  EXPECT_TRUE(restart.strides.back().valid());
  EXPECT_NEAR(restart.strides.back().t_end_s, clean.strides.back().t_end_s - t_bad, 1e-9);
}

// Foot-flats that are never quiet: an accelerometer 12 % off in scale adds (|f| - g)²/σ_a² =
// 1.4 to every T_k, above the fixed γ = 1, and a unit that wobbles on the shoe (1 rad/s at
// 15 Hz) as much again. The fixed threshold of Skog et al. finds no foot-flat in either; the
// adaptive one (ShoeDetectorSettings::adaptive, the default) finds every stride of the walk.
TEST(Detector, TheAdaptiveThresholdFindsFootFlatsThatAreNeverQuiet) {
  const Fed clean = feed_mutated([](std::size_t, ImuSample&) { return true; });
  auto scaled = [](std::size_t, ImuSample& s) {
    s.f_b *= 1.12;
    return true;
  };
  auto wobbling = [](std::size_t, ImuSample& s) {
    s.omega_b.x() += std::sin(2.0 * 3.141592653589793 * 15.0 * s.t_s);
    return true;
  };
  EstimatorSettings fixed;
  fixed.shoe_detector.adaptive = false;
  for (const bool wobble : {false, true}) {
    const std::string what = wobble ? "wobbling unit" : "accelerometer 12 % off";
    const Fed f_fixed = wobble ? feed_mutated(wobbling, fixed) : feed_mutated(scaled, fixed);
    std::size_t valid_fixed = 0;
    for (const StrideResult& s : f_fixed.strides)
      valid_fixed += s.valid() ? 1 : 0;
    EXPECT_EQ(valid_fixed, 0u) << what;
    const Fed f = wobble ? feed_mutated(wobbling) : feed_mutated(scaled);
    // The first foot-flat comes before the levels are learnt; every stride after it.
    EXPECT_GE(f.strides.size() + 1, clean.strides.size()) << what;
    EXPECT_LE(f.strides.size(), clean.strides.size()) << what;
    for (const StrideResult& s : f.strides) {
      EXPECT_TRUE(s.valid()) << what << ": stride " << s.index << " "
                             << stride_reason_string(s.reasons);
      // A scale error of the accelerometer scales the horizontal acceleration, and the
      // stride with it.
      EXPECT_NEAR(s.length_m, wobble ? 1.10 : 1.10 * 1.12, wobble ? 0.03 : 0.05) << what;
    }
  }
}

// A motion that neither moves the foot 10 cm nor lifts it 1.5 cm (a foot turned on the spot)
// is a shuffle: counted, not reported as a stride, and the walk's positions go on through
// it. With min_stride_m = 0 it is a stride.
TEST(Detector, AFootTurnedOnTheSpotIsAShuffleNotAStride) {
  auto run = [](double min_stride_m) {
    EstimatorSettings es;
    es.min_stride_m = min_stride_m;
    StrideEstimator est(es);
    std::vector<StrideResult> strides;
    for (int k = 0; k < 200 * 4; ++k) {
      ImuSample s;
      s.t_s = k / 200.0;
      s.f_b = {0.0, 0.0, 9.81};
      const double t = s.t_s - 1.5;  // 0.4 s of turning about the vertical, from 1.5 s
      if (t >= 0.0 && t < 0.4)
        s.omega_b.z() = 2.0 * std::sin(3.141592653589793 * t / 0.4);
      const auto o = est.feed(s);
      strides.insert(strides.end(), o.strides.begin(), o.strides.end());
    }
    const auto o = est.finish();
    strides.insert(strides.end(), o.strides.begin(), o.strides.end());
    return std::make_pair(strides, est.counters());
  };
  const auto [none, c] = run(0.10);
  EXPECT_TRUE(none.empty());
  EXPECT_EQ(c.shuffles, 1u);
  EXPECT_EQ(c.strides, 0u);
  const auto [one, c0] = run(0.0);
  ASSERT_EQ(one.size(), 1u);
  EXPECT_EQ(c0.shuffles, 0u);
  EXPECT_LT(one[0].length_m, 0.01);
  EXPECT_NEAR(one[0].heading_change_rad, 2.0 * 0.4 * 2.0 / 3.141592653589793, 0.02);
}

// A shuffle in the middle of the walk (the foot turned by 0.38 rad about the vertical while
// flat, in the 10th foot-flat) is folded into the stride that follows it: that stride starts
// at the foot-flat before the shuffle and its heading change is the turn; the walk has as many
// strides as without it.
TEST(Detector, AShuffleIsFoldedIntoTheStrideAfterIt) {
  const sim::Trajectory traj{sim::TrajectorySettings{}};
  const double onset = std::round(traj.foot_flat_onsets()[10] * 200.0) / 200.0;
  const double t0 = onset + 0.1, len = 0.25;  // within the 0.525 s foot-flat
  const Fed clean = feed_mutated([](std::size_t, ImuSample&) { return true; });
  const Fed f = feed_mutated([&](std::size_t, ImuSample& s) {
    const double t = s.t_s - t0;
    if (t >= 0.0 && t < len)
      s.omega_b += 2.0 * std::sin(3.141592653589793 * t / len) * s.f_b.normalized();
    return true;
  });
  const double turn = 2.0 * len * 2.0 / 3.141592653589793;
  EXPECT_EQ(f.counters.shuffles, 1u);
  ASSERT_EQ(f.strides.size(), clean.strides.size());
  std::size_t folded = 0;
  for (std::size_t i = 0; i < f.strides.size(); ++i) {
    const StrideResult& s = f.strides[i];
    EXPECT_TRUE(s.valid()) << i << ": " << stride_reason_string(s.reasons);
    EXPECT_NEAR(s.length_m, clean.strides[i].length_m, 0.01) << i;
    EXPECT_EQ(s.t_start_s, clean.strides[i].t_start_s) << i;
    if (std::abs(s.t_start_s - onset) < 0.02) {  // detected within a few samples
      ++folded;
      EXPECT_NEAR(s.heading_change_rad, turn, 0.01) << i;
      EXPECT_EQ(s.t_pre_ic_s, f.strides[i - 1].t_ic_s) << i;
    } else {
      EXPECT_NEAR(s.heading_change_rad, 0.0, 0.01) << i;
    }
  }
  EXPECT_EQ(folded, 1u);
}

// The gait events of the simulated walk: in order within each stride, the IC before it is the
// previous stride's, and the contact times are the same for every stride of the periodic walk.
TEST(GaitEvents, EveryStrideOfTheWalkHasItsEventsInOrder) {
  const Fed f = feed_mutated([](std::size_t, ImuSample&) { return true; });
  ASSERT_GE(f.strides.size(), 20u);
  for (std::size_t i = 0; i < f.strides.size(); ++i) {
    const StrideResult& s = f.strides[i];
    ASSERT_TRUE(std::isfinite(s.t_fc_s) && std::isfinite(s.t_ic_s)) << "stride " << i;
    EXPECT_LT(s.t_heel_off_s, s.t_fc_s) << "stride " << i;
    EXPECT_LT(s.t_fc_s, s.t_ic_s) << "stride " << i;
    EXPECT_LT(s.t_ic_s, s.t_end_s) << "stride " << i;
    EXPECT_NEAR(s.swing_time_s, s.t_ic_s - s.t_fc_s, 1e-12);
    if (i == 0) {
      EXPECT_TRUE(std::isnan(s.t_pre_ic_s));
      EXPECT_TRUE(std::isnan(s.stride_time_s));
      continue;
    }
    EXPECT_EQ(s.t_pre_ic_s, f.strides[i - 1].t_ic_s) << "stride " << i;
    // The foot-flat onsets are found to a sample (5 ms), the contacts between samples.
    EXPECT_NEAR(s.stride_time_s, s.duration_s, 0.0101) << "stride " << i;
    EXPECT_NEAR(s.stance_time_s + s.swing_time_s, s.stride_time_s, 1e-9) << "stride " << i;
    if (i > 1) {
      EXPECT_NEAR(s.swing_time_s, f.strides[1].swing_time_s, 1e-3) << "stride " << i;
      EXPECT_NEAR(s.stance_time_s, f.strides[1].stance_time_s, 1e-3) << "stride " << i;
    }
  }
}

TEST(BadData, NeverStillGivesTooLongStridesWithBoundedWork) {
  // The foot never stops: after a first foot-flat, a constant rotation for 20 s.
  EstimatorSettings es;
  es.max_swing_s = 2.0;
  StrideEstimator est(es);
  std::vector<StrideResult> strides;
  for (int k = 0; k < 200 * 22; ++k) {
    ImuSample s;
    s.t_s = k / 200.0;
    s.f_b = {0.0, 0.0, 9.81};
    if (k >= 400)
      s.omega_b = {0.0, 3.0, 0.0};
    const auto o = est.feed(s);
    strides.insert(strides.end(), o.strides.begin(), o.strides.end());
  }
  ASSERT_EQ(strides.size(), 1u);  // it never aligns again without a foot-flat
  EXPECT_EQ(stride_reason_string(strides[0].reasons), "too_long");
  // What a caller reads to say so: one foot-flat, at the start, 22 s ago.
  EXPECT_EQ(est.counters().foot_flats, 1u);
  EXPECT_EQ(est.last_foot_flat_t_s(), 0.0);
  EXPECT_NEAR(est.last_sample_t_s(), 22.0 - 1.0 / 200.0, 1e-9);
  EXPECT_NEAR(strides[0].swing_s, 2.0, 0.1);
  EXPECT_EQ(est.counters().too_long, 1u);
  EXPECT_FALSE(est.aligned());
}

TEST(BadData, ShortStridesAreInvalid) {
  EstimatorSettings es;
  es.min_swing_s = 1.0;  // longer than the simulated motion
  const Fed f = feed_mutated([](std::size_t, ImuSample&) { return true; }, es);
  ASSERT_FALSE(f.strides.empty());
  for (const StrideResult& s : f.strides)
    EXPECT_EQ(stride_reason_string(s.reasons), "too_short");
}

// ---- Early estimates (early_still_s) ------------------------------------------------------

// Every stride whose foot-flat lasts long enough gets one early estimate, early_still_s into
// the foot-flat and before the stride itself, with the stride's index and times.
TEST(EarlyStride, OnePerStrideBeforeItWithItsIndexAndTimes) {
  EstimatorSettings es;
  const auto run = run_sim({}, ImuQuality::kHigh, 25.0, kModel.table({25.0}), es, 3);
  ASSERT_GE(run.strides.size(), 20u);
  ASSERT_EQ(run.early.size(), run.strides.size());
  const double period = 1.0 / es.rate_hz;
  for (std::size_t i = 0; i < run.strides.size(); ++i) {
    const EarlyStride& e = run.early[i];
    const StrideResult& s = run.strides[i];
    EXPECT_EQ(e.index, s.index);
    EXPECT_EQ(e.t_start_s, s.t_start_s);
    EXPECT_EQ(e.t_heel_off_s, s.t_heel_off_s);
    EXPECT_EQ(e.t_end_s, s.t_end_s);
    // Made at the early_still_s-th sample of the foot-flat; the stride at the end_still_s-th.
    EXPECT_NEAR(e.t_s - e.t_end_s, es.early_still_s - period, 1e-9) << "stride " << s.index;
    EXPECT_TRUE(e.valid()) << stride_reason_string(e.reasons);
    // Its accuracy is that of a short end window: within 2 cm here, the stride within 1.
    EXPECT_NEAR(e.length_m, 1.10, 0.02) << "stride " << s.index;
    EXPECT_NEAR(e.length_m, s.length_m, 0.02) << "stride " << s.index;
  }
}

// The early estimate is the stride an interval ending early_still_s into the foot-flat gives
// (end_interval's pass over the interval), from running sums: compared on the first stride,
// the one both estimators start alike. Cases with large SLERP corrections (a table for
// 25 °C used at 40 °C, a fair-grade unit, turns) test the second-order terms.
TEST(EarlyStride, MatchesTheStrideOfAnIntervalEndingThere) {
  struct Case {
    const char* name;
    sim::TrajectorySettings ts;
    ImuQuality quality;
    double temp_c;
    bool slerp;
  };
  sim::TrajectorySettings turning;
  turning.heading_change_rad = 20.0 * kDeg;
  turning.stance_turn_rad = 10.0 * kDeg;
  const std::vector<Case> cases = {
      {"noiseless", {}, ImuQuality::kNoiseless, 25.0, true},
      {"high grade at 30 C", {}, ImuQuality::kHigh, 30.0, true},
      {"fair grade at 28 C", {}, ImuQuality::kFair, 28.0, true},
      {"turning, fair grade at 27 C", turning, ImuQuality::kFair, 27.0, true},
      {"no SLERP", {}, ImuQuality::kFair, 28.0, false},
  };
  double largest_correction = 0.0;
  for (const Case& c : cases) {
    for (std::uint64_t seed = 1; seed <= 3; ++seed) {
      EstimatorSettings early_es;
      early_es.slerp = c.slerp;
      EstimatorSettings short_es = early_es;
      short_es.end_still_s = early_es.early_still_s;
      short_es.early_still_s = 0.0;
      const CalibrationTable table(kModel.table({25.0}));
      const auto a = run_sim(c.ts, c.quality, c.temp_c, table, early_es, seed);
      const auto b = run_sim(c.ts, c.quality, c.temp_c, table, short_es, seed);
      EXPECT_TRUE(b.early.empty());
      ASSERT_FALSE(a.early.empty()) << c.name;
      ASSERT_FALSE(b.strides.empty()) << c.name;
      const EarlyStride& e = a.early.front();
      const StrideResult& s = b.strides.front();
      SCOPED_TRACE(std::string(c.name) + ", seed " + std::to_string(seed));
      EXPECT_EQ(e.index, s.index);
      EXPECT_EQ(e.t_end_s, s.t_end_s);
      EXPECT_EQ(e.t_heel_off_s, s.t_heel_off_s);
      EXPECT_NEAR(e.slerp_correction_rad, s.slerp_correction_rad, 1e-12);
      EXPECT_NEAR((e.displacement_r - s.displacement_r).norm(), 0.0, 2e-5);
      EXPECT_NEAR(e.length_m, s.length_m, 2e-5);
      EXPECT_NEAR(e.heading_change_rad, s.heading_change_rad, 1e-9);
      EXPECT_EQ(e.reasons, s.reasons);
      largest_correction = std::max(largest_correction, s.slerp_correction_rad);
    }
  }
  // The cases did exercise the SLERP's terms.
  EXPECT_GT(largest_correction, 2.0 * kDeg);
}

TEST(EarlyStride, NoneWhenOffOrNotBeforeTheStride) {
  auto early_count = [](EstimatorSettings es) {
    return run_sim({}, ImuQuality::kNoiseless, 25.0, kModel.table({25.0}), es, 1).early.size();
  };
  EstimatorSettings es;
  EXPECT_GT(early_count(es), 10u);
  es.early_still_s = 0.0;
  EXPECT_EQ(early_count(es), 0u);
  es.early_still_s = 0.3;  // as late as the stride itself
  EXPECT_EQ(early_count(es), 0u);
  es = {};
  es.cycles_per_update = 2;
  EXPECT_EQ(early_count(es), 0u);
  // A foot-flat shorter than early_still_s ends the interval at its last still sample: the
  // stride comes as soon as an early estimate would, and there is none.
  sim::TrajectorySettings brisk;
  brisk.relative_stance = 0.35;
  es = {};
  es.early_still_s = 0.5;
  es.end_still_s = 0.8;
  const auto run = run_sim(brisk, ImuQuality::kNoiseless, 25.0, kModel.table({25.0}), es, 1);
  EXPECT_GT(run.strides.size(), 10u);
  EXPECT_TRUE(run.early.empty());
}

// set_early switches them off and on at any time, and the strides stay the same.
TEST(EarlyStride, SwitchedOffAndOnTheStridesStayTheSame) {
  const sim::TrajectorySettings ts;
  const sim::Trajectory traj(ts);
  const sim::SensorModel model(sim::SensorModelSettings::quality(ImuQuality::kFair));
  const sim::Recording rec = sim::simulate(traj, model, 25.0, 4);
  const CalibrationTable table(kModel.table({25.0}));
  StrideEstimator always{EstimatorSettings{}}, switched{EstimatorSettings{}};
  Calibrator cal_a(table), cal_s(table);
  std::vector<StrideResult> sa, ss;
  std::vector<EarlyStride> ea, es;
  for (std::size_t i = 0; i < rec.raw.size(); ++i) {
    // Off from the start, on from sample 2003, off again from 4000 (arbitrary samples,
    // mid-motion too).
    if (i == 0)
      switched.set_early(false);
    if (i == 2003)
      switched.set_early(true);
    if (i == 4000)
      switched.set_early(false);
    const auto a = always.feed(cal_a.apply(rec.raw[i]));
    const auto s = switched.feed(cal_s.apply(rec.raw[i]));
    sa.insert(sa.end(), a.strides.begin(), a.strides.end());
    ss.insert(ss.end(), s.strides.begin(), s.strides.end());
    ea.insert(ea.end(), a.early.begin(), a.early.end());
    es.insert(es.end(), s.early.begin(), s.early.end());
  }
  EXPECT_FALSE(switched.early());
  ASSERT_EQ(sa.size(), ss.size());
  for (std::size_t i = 0; i < sa.size(); ++i) {
    EXPECT_EQ(sa[i].length_m, ss[i].length_m) << i;
    EXPECT_EQ(sa[i].displacement_r, ss[i].displacement_r) << i;
  }
  // The switched estimator's early estimates are those of the other made while it was on.
  ASSERT_FALSE(es.empty());
  EXPECT_LT(es.size(), ea.size());
  for (const EarlyStride& e : es) {
    const auto it = std::find_if(ea.begin(), ea.end(),
                                 [&](const EarlyStride& o) { return o.index == e.index; });
    ASSERT_NE(it, ea.end());
    EXPECT_EQ(it->length_m, e.length_m);
    // Made while on; the estimator trails its input by half the detector's window.
    EXPECT_GT(e.t_s, (2003 - 10) / 200.0);
    EXPECT_LT(e.t_s, 4000 / 200.0);
  }
}

// A recording that ends early in a foot-flat (after its early estimate, before the end
// window is full): the stride is kept, ending at the last still sample.
TEST(EarlyStride, TheRecordingEndingInAFootFlatKeepsItsStride) {
  const sim::TrajectorySettings ts;
  const sim::Trajectory traj(ts);
  const sim::SensorModel model(sim::SensorModelSettings::quality(ImuQuality::kNoiseless));
  const sim::Recording rec = sim::simulate(traj, model, 25.0, 1);
  const std::vector<double> onsets = traj.foot_flat_onsets();
  ASSERT_GE(onsets.size(), 6u);
  const double cut = onsets[5] + 0.15;  // the early estimate is out, the stride not yet
  EstimatorSettings es;
  StrideEstimator est(es);
  Calibrator cal(CalibrationTable(kModel.table({25.0})));
  std::vector<StrideResult> strides;
  std::vector<EarlyStride> early;
  auto take = [&](const StrideEstimator::Output& o) {
    strides.insert(strides.end(), o.strides.begin(), o.strides.end());
    early.insert(early.end(), o.early.begin(), o.early.end());
  };
  for (const RawSample& r : rec.raw) {
    if (r.t_s > cut)
      break;
    take(est.feed(cal.apply(r)));
  }
  ASSERT_FALSE(early.empty());
  ASSERT_FALSE(strides.empty());
  EXPECT_EQ(early.back().index, strides.back().index + 1);  // its stride is still to come
  take(est.finish());
  ASSERT_EQ(strides.size(), early.size());
  EXPECT_EQ(strides.back().index, early.back().index);
  EXPECT_TRUE(strides.back().valid());
  EXPECT_NEAR(strides.back().length_m, 1.10, 0.01);
  EXPECT_NEAR(strides.back().t_end_s, onsets[5], 0.05);
}

TEST(StrideEstimatorSettings, ValidateSaysWhatIsWrong) {
  EstimatorSettings s;
  EXPECT_EQ(s.validate(), "");
  s.cycles_per_update = 3;
  s.rate_hz = -1;
  s.max_swing_s = 0.1;
  s.stance_bias_gain = 0.0;
  s.stance_bias_max_sd_radps = -1.0;
  s.early_still_s = 0.01;  // shorter than min_still_s
  const std::string e = s.validate();
  EXPECT_NE(e.find("early_still_s"), std::string::npos);
  EXPECT_NE(e.find("stance_bias_gain"), std::string::npos);
  EXPECT_NE(e.find("stance_bias_max_sd_radps"), std::string::npos);
  EXPECT_NE(e.find("cycles_per_update"), std::string::npos);
  EXPECT_NE(e.find("rate_hz"), std::string::npos);
  EXPECT_NE(e.find("max_swing_s"), std::string::npos);
  EXPECT_THROW(StrideEstimator{s}, std::invalid_argument);
}

TEST(StrideReasons, Words) {
  EXPECT_EQ(stride_reason_string(0), "");
  EXPECT_EQ(stride_reason_string(kTooLong | kSampleCounterGap), "too_long,counter_gap");
}

}  // namespace
}  // namespace gaitd::est
