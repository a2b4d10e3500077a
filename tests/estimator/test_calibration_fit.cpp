// The calibration fit (calibration_fit.hpp) on exact data and on the simulated calibration
// session of the paper's thermal sensor model (calibration_sim.hpp), and its error results.
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <cmath>
#include <cstdio>
#include <vector>

#include "gaitd/estimator/calibration_fit.hpp"
#include "gaitd/estimator/calibration_sim.hpp"
#include "gaitd/estimator/simulation.hpp"

namespace {

using namespace gaitd::est;
using ::testing::HasSubstr;

constexpr double kG = 9.81;

// Gravity directions: the six ±axis ones and eight tilted ones.
std::vector<Eigen::Vector3d> directions() {
  std::vector<Eigen::Vector3d> d = {{1, 0, 0},  {-1, 0, 0}, {0, 1, 0},
                                    {0, -1, 0}, {0, 0, 1},  {0, 0, -1}};
  for (int sx : {-1, 1}) {
    for (int sy : {-1, 1}) {
      for (int sz : {-1, 1})
        d.push_back(Eigen::Vector3d(sx, sy, sz).normalized());
    }
  }
  return d;
}

TEST(GravityEllipsoid, RecoversASymmetricScaleWithMisalignmentFromExactData) {
  // Gains of 0.01 V per m/s², cross-axis terms up to 3 %, offsets of 10–40 % of 1 g.
  Eigen::Matrix3d k;
  k << 0.0102, 0.0003, -0.0002, 0.0003, 0.0097, 0.0001, -0.0002, 0.0001, 0.0105;
  const Eigen::Vector3d o(0.03, -0.01, 0.04);
  std::vector<Eigen::Vector3d> means;
  for (const auto& d : directions())
    means.push_back(k * (kG * d) + o);
  const cal::EllipsoidFit f = cal::fit_gravity_ellipsoid(means, {}, kG);
  ASSERT_EQ(f.error, "");
  EXPECT_TRUE(f.full);
  EXPECT_LT((f.scale - k).cwiseAbs().maxCoeff(), 1e-12);
  EXPECT_LT((f.bias - o).cwiseAbs().maxCoeff(), 1e-12);
  EXPECT_LT(f.rms_mps2, 1e-10);
}

TEST(GravityEllipsoid, FixesTheRotationGaugeToASymmetricScale) {
  // K R fits gravity as well as K: the fit returns the symmetric factor of K Kᵀ.
  Eigen::Matrix3d k_sym;
  k_sym << 0.0102, 0.0003, 0.0, 0.0003, 0.0097, 0.0002, 0.0, 0.0002, 0.0105;
  const Eigen::Matrix3d r = Eigen::AngleAxisd(0.05, Eigen::Vector3d(1, 2, 3).normalized()).matrix();
  const Eigen::Matrix3d k = k_sym * r;
  const Eigen::Vector3d o(-0.02, 0.01, 0.005);
  std::vector<Eigen::Vector3d> means;
  std::vector<double> weights;
  for (const auto& d : directions()) {
    means.push_back(k * (kG * d) + o);
    weights.push_back(static_cast<double>(100 + 10 * means.size()));
  }
  const cal::EllipsoidFit f = cal::fit_gravity_ellipsoid(means, weights, kG);
  ASSERT_EQ(f.error, "");
  EXPECT_LT((f.scale - f.scale.transpose()).cwiseAbs().maxCoeff(), 1e-15);
  EXPECT_LT((f.scale - k_sym).cwiseAbs().maxCoeff(), 1e-12);
  EXPECT_LT((f.bias - o).cwiseAbs().maxCoeff(), 1e-12);
}

TEST(GravityEllipsoid, SixAxisOrientationsGiveADiagonalScale) {
  const Eigen::Vector3d kd(0.0102, 0.0097, 0.0105);
  const Eigen::Vector3d o(0.03, -0.01, 0.04);
  std::vector<Eigen::Vector3d> means;
  const auto d = directions();
  for (std::size_t i = 0; i < 6; ++i)
    means.push_back(kd.asDiagonal() * (kG * d[i]) + o);
  const cal::EllipsoidFit f = cal::fit_gravity_ellipsoid(means, {}, kG);
  ASSERT_EQ(f.error, "");
  EXPECT_FALSE(f.full);
  EXPECT_LT((f.scale - Eigen::Matrix3d(kd.asDiagonal())).cwiseAbs().maxCoeff(), 1e-12);
  EXPECT_LT((f.bias - o).cwiseAbs().maxCoeff(), 1e-12);

  means.pop_back();
  EXPECT_THAT(cal::fit_gravity_ellipsoid(means, {}, kG).error,
              HasSubstr("need at least 6 orientations, got 5"));
}

TEST(ParseRotation, AxisAndDegrees) {
  const auto r = cal::parse_rotation("-y:90");
  ASSERT_TRUE(r);
  EXPECT_EQ(r->axis, Eigen::Vector3d(0, -1, 0));
  EXPECT_NEAR(r->angle_rad, sim::kPi / 2, 1e-15);
  EXPECT_TRUE(cal::parse_rotation("Z:-360"));
  for (const char* bad : {"", "x", "x:", "w:90", "x:0", "x:ninety", "xy:90", "x:90deg", ":90"})
    EXPECT_FALSE(cal::parse_rotation(bad)) << bad;
}

// ── The simulated session ────────────────────────────────────────────────────────────────

cal::FitSettings settings_for(const sim::CalibrationSession& s) {
  cal::FitSettings fs;
  fs.rotations = s.rotations;
  return fs;
}

// Recovered against true, with tolerances from the noise (σ of the model's IMU class):
//   gyro bias, per axis:   5 k_g σ_g / √N          (N = the point's still samples)
//   accel bias, per axis:  6 k_a σ_a / √(N / n_o)  (n_o orientations: one orientation's mean)
//   accel scale, element:  6 k_a σ_a / √(N / n_o) / 1 g   (relative to the gain, the same)
//   gyro scale, element:   5 k_g σ_θ / θ, σ_θ² = σ_g² (T_r + 2 m) Δt + (σ_g (T_r + 2 m))² / n_s
//     (noise integrated over the rotation T_r and both margins m, and the error of the
//     interpolated bias: two still means of n_s samples each, over the same time)
// plus, for a warming recording, the model's drift over the point's temperature spread.
void expect_recovers(const sim::CalibrationSessionSettings& ss, const cal::FitResult& r,
                     const cal::FitSettings& fs, std::size_t points) {
  ASSERT_TRUE(r.ok()) << r.error;
  ASSERT_EQ(r.points.size(), points);
  const sim::SensorModel model(sim::SensorModelSettings::quality(ss.quality));
  const auto& ms = model.settings();
  std::printf(
      "  T degC | gyro bias V: fit   true      | gyro scale V/(rad/s): fit  true | "
      "accel bias V: fit    true    | accel scale V/(m/s2): fit true\n");
  for (const cal::PointResult& p : r.points) {
    const double t = p.point.temp_c;
    const CalibrationPoint truth = model.true_point(t);
    const double kg = model.gyro_scale_v_per_dps(t), ka = model.accel_scale_v_per_g(t);
    const double n = static_cast<double>(p.still_samples);
    const double n_o = n / static_cast<double>(p.orientations);
    const double dt = 1.0 / ss.rate_hz;
    const double span = ss.rotation_s + 2 * fs.rotation_margin_s;
    const double n_s = (ss.still_s - fs.still.window_s) * ss.rate_hz;
    const double sigma_theta_dps_s = std::sqrt(ms.sigma_g_dps * ms.sigma_g_dps * span * dt +
                                               std::pow(ms.sigma_g_dps * span, 2) / n_s);
    // Drift of the model over the point's temperature spread (0 at a constant temperature).
    const double dT = p.temp_spread_c;
    const double drift_gb = kg * (1.15 + 0.07 * std::abs(t - 25.0) + 0.05) * dT;  // V
    const double drift_ab = ka * 0.002 * dT;                                      // V
    const double drift_k = 0.005 * dT;                                            // relative
    const double tol_gb = 5 * kg * ms.sigma_g_dps / std::sqrt(n) + drift_gb;
    const double tol_ab = 6 * ka * 1e-3 * ms.sigma_a_mg / std::sqrt(n_o) + drift_ab;
    const double tol_as = 6 * 1e-3 * ms.sigma_a_mg / std::sqrt(n_o) + 2 * drift_k;
    const double tol_gs = 5 * sigma_theta_dps_s / ss.rotation_deg + 2 * drift_k;
    std::printf("  %6.2f | %+.6f %+.6f | %.6f %.6f | %+.6f %+.6f | %.7f %.7f\n", t,
                p.point.gyro_bias.x(), truth.gyro_bias.x(), p.point.gyro_scale(0, 0),
                truth.gyro_scale(0, 0), p.point.accel_bias.x(), truth.accel_bias.x(),
                p.point.accel_scale(0, 0), truth.accel_scale(0, 0));
    EXPECT_EQ(p.orientations, ss.tilted ? 10u : 6u);
    EXPECT_EQ(p.rotations, 3u);
    EXPECT_EQ(p.accel_full, ss.tilted);
    EXPECT_TRUE(p.gyro_full);
    EXPECT_LT((p.point.gyro_bias - truth.gyro_bias).cwiseAbs().maxCoeff(), tol_gb) << t;
    EXPECT_LT((p.point.accel_bias - truth.accel_bias).cwiseAbs().maxCoeff(), tol_ab) << t;
    EXPECT_LT(
        (p.point.accel_scale - truth.accel_scale).cwiseAbs().maxCoeff() / truth.accel_scale(0, 0),
        tol_as)
        << t;
    EXPECT_LT(
        (p.point.gyro_scale - truth.gyro_scale).cwiseAbs().maxCoeff() / truth.gyro_scale(0, 0),
        tol_gs)
        << t;
    // The residuals are the noise: RMS |ω| = √3 σ_g, RMS(|a| − g) = σ_a (within 20 %).
    EXPECT_NEAR(p.gyro_still_rms_radps, std::sqrt(3.0) * ms.sigma_g_dps * sim::kDeg,
                0.2 * std::sqrt(3.0) * ms.sigma_g_dps * sim::kDeg + drift_gb / kg * sim::kDeg);
    EXPECT_NEAR(p.accel_rms_mps2, 1e-3 * ms.sigma_a_mg * kG, 0.2 * 1e-3 * ms.sigma_a_mg * kG);
  }
}

TEST(CalibrationFit, NoiselessSessionIsRecoveredExactly) {
  sim::CalibrationSessionSettings ss;
  ss.quality = sim::ImuQuality::kNoiseless;
  ss.temps_c = {15, 25, 35};
  const sim::CalibrationSession s = sim::simulate_calibration(ss);
  const cal::FitResult r = cal::fit_calibration(s.recordings, settings_for(s));
  ASSERT_TRUE(r.ok()) << r.error;
  ASSERT_EQ(r.points.size(), 3u);
  const sim::SensorModel model;
  for (const cal::PointResult& p : r.points) {
    const CalibrationPoint truth = model.true_point(p.point.temp_c);
    EXPECT_NEAR(p.point.temp_c, std::round(p.point.temp_c), 1e-9);
    EXPECT_LT((p.point.gyro_bias - truth.gyro_bias).norm(), 1e-12);
    EXPECT_LT((p.point.accel_bias - truth.accel_bias).norm(), 1e-12);
    EXPECT_LT((p.point.accel_scale - truth.accel_scale).norm() / truth.accel_scale(0, 0), 1e-10);
    // The rotations' integral is a sum over 200 Hz samples of a smooth profile.
    EXPECT_LT((p.point.gyro_scale - truth.gyro_scale).norm() / truth.gyro_scale(0, 0), 1e-9);
  }
}

TEST(CalibrationFit, HighAndFairSessionsRecoverTheModelWithinTheNoise) {
  for (const auto q : {sim::ImuQuality::kHigh, sim::ImuQuality::kFair}) {
    sim::CalibrationSessionSettings ss;
    ss.quality = q;
    ss.temps_c = {15, 25, 35};
    ss.seed = 11;
    const sim::CalibrationSession s = sim::simulate_calibration(ss);
    const cal::FitSettings fs = settings_for(s);
    const cal::FitResult r = cal::fit_calibration(s.recordings, fs);
    std::printf("quality %s, three temperatures, 10 orientations, 3 rotations each:\n",
                sim::quality_name(q));
    expect_recovers(ss, r, fs, 3);
  }
}

TEST(CalibrationFit, SixOrientationsGiveADiagonalAccelerometerScale) {
  sim::CalibrationSessionSettings ss;
  ss.tilted = false;
  ss.temps_c = {20, 30};
  const sim::CalibrationSession s = sim::simulate_calibration(ss);
  const cal::FitSettings fs = settings_for(s);
  const cal::FitResult r = cal::fit_calibration(s.recordings, fs);
  std::printf("quality high, six orientations:\n");
  expect_recovers(ss, r, fs, 2);
  for (const auto& p : r.points) {
    EXPECT_EQ(p.point.accel_scale(0, 1), 0.0);
    EXPECT_EQ(p.point.accel_scale(1, 2), 0.0);
  }
}

TEST(CalibrationFit, SlowlyWarmingRecordingWithRequestedTemperatures) {
  sim::CalibrationSessionSettings ss;
  ss.warming = true;
  ss.temps_c = {20, 25};
  ss.warming_step_c = 0.5;  // per procedure (about a minute)
  ss.rate_hz = 100;
  const sim::CalibrationSession s = sim::simulate_calibration(ss);
  ASSERT_EQ(s.recordings.size(), 1u);
  EXPECT_EQ(s.procedures, 11u);
  cal::FitSettings fs = settings_for(s);
  fs.temps_c = {20, 22.5, 25};
  fs.temp_tolerance_c = 0.25;
  const cal::FitResult r = cal::fit_calibration(s.recordings, fs);
  std::printf("quality high, warming 0.5 degC per procedure:\n");
  expect_recovers(ss, r, fs, 3);
  for (const auto& p : r.points) {
    EXPECT_NEAR(p.point.temp_c, std::round(2 * p.point.temp_c) / 2, 0.1);
    EXPECT_GT(p.temp_spread_c, 0.3);
    EXPECT_LT(p.temp_spread_c, 0.5);
  }
  EXPECT_EQ(r.rotations_found, 33u);
}

TEST(StillDetection, FindsTheSimulatedStillPeriods) {
  sim::CalibrationSessionSettings ss;
  ss.quality = sim::ImuQuality::kFair;
  ss.temps_c = {25};
  const sim::CalibrationSession s = sim::simulate_calibration(ss);
  const cal::StillSettings st;
  const cal::StillDetection d = cal::detect_still(s.recordings[0], st);
  ASSERT_EQ(d.error, "");
  EXPECT_NEAR(d.rate_hz, 200.0, 1e-6);
  // The true still intervals: runs of exactly zero angular velocity.
  std::vector<std::pair<std::size_t, std::size_t>> truth;
  const auto& tr = s.truth[0];
  for (std::size_t k = 0; k < tr.size();) {
    if (tr[k].omega_b.norm() != 0.0) {
      ++k;
      continue;
    }
    std::size_t e = k;
    while (e < tr.size() && tr[e].omega_b.norm() == 0.0)
      ++e;
    truth.emplace_back(k, e);
    k = e;
  }
  ASSERT_EQ(truth.size(), 13u);  // 10 orientations and 3 after the rotations
  ASSERT_EQ(d.periods.size(), truth.size());
  for (std::size_t i = 0; i < truth.size(); ++i) {
    const auto& p = d.periods[i];
    // Inside the true interval but for the first and last 50 ms of the moves (the
    // minimum-jerk start turns the unit by 0.007° in its first 2 %: below any noise), and
    // missing at most the half window and 0.15 s at each end.
    const std::size_t slack = static_cast<std::size_t>(0.05 * ss.rate_hz);
    EXPECT_GE(p.begin + slack, truth[i].first) << i;
    EXPECT_LE(p.end, truth[i].second + slack) << i;
    const double lost_s =
        (static_cast<double>(truth[i].second - truth[i].first) - static_cast<double>(p.samples())) /
        ss.rate_hz;
    EXPECT_LT(lost_s, st.window_s + 0.3) << i;
  }
}

// ── Bad input ────────────────────────────────────────────────────────────────────────────

sim::CalibrationSession one_point_session(double still_s = 3.0, double rate_hz = 200.0) {
  sim::CalibrationSessionSettings ss;
  ss.temps_c = {25};
  ss.still_s = still_s;
  ss.rate_hz = rate_hz;
  return sim::simulate_calibration(ss);
}

TEST(CalibrationFitErrors, FewerThanSixOrientations) {
  sim::CalibrationSession s = one_point_session();
  // Keep z up, its rotation, x up and its rotation: 2 orientations (0 .. 17.5 s).
  s.recordings[0].resize(static_cast<std::size_t>(17.5 * 200));
  cal::FitSettings fs;
  const cal::FitResult r = cal::fit_calibration(s.recordings, fs);
  EXPECT_EQ(r.error,
            "point at 25.0 °C: found 2 distinct orientations, need at least 6 (the unit held "
            "still with each axis up and with each axis down: ±x, ±y, ±z)");
  EXPECT_TRUE(r.points.empty());
}

TEST(CalibrationFitErrors, NoStillPeriods) {
  // The paper's walk: foot-flats of 0.54 s, never still for 1 s.
  const sim::Trajectory traj;
  const sim::SensorModel model(sim::SensorModelSettings::quality(sim::ImuQuality::kHigh));
  const sim::Recording rec = sim::simulate(traj, model, 25.0, 3);
  const cal::FitResult r = cal::fit_calibration({rec.raw}, {});
  EXPECT_THAT(r.error, HasSubstr("no still periods: the unit is never held still for 1.00 s "
                                 "(the longest still stretch is 0."));
}

TEST(CalibrationFitErrors, TooFewStillSamples) {
  // 2 s still periods at 50 Hz: about 75 still samples per orientation, 100 needed.
  const sim::CalibrationSession s = one_point_session(2.0, 50.0);
  const cal::FitResult r = cal::fit_calibration(s.recordings, settings_for(s));
  EXPECT_THAT(r.error, HasSubstr("point at 25.0 °C: too few still samples: an orientation has "));
  EXPECT_THAT(r.error, HasSubstr(", need 100 (hold each orientation longer)"));
}

TEST(CalibrationFitErrors, RequestedTemperatureNotCovered) {
  const sim::CalibrationSession s = one_point_session();
  cal::FitSettings fs = settings_for(s);
  fs.temps_c = {25, 40};
  EXPECT_EQ(cal::fit_calibration(s.recordings, fs).error,
            "requested temperature 40.0 °C: no still periods within ±1.00 °C (the still periods "
            "cover 25.0 to 25.0 °C)");
}

TEST(CalibrationFitErrors, MissingTemperatureAndTooFewSamples) {
  sim::CalibrationSession s = one_point_session();
  s.recordings[0][7].has_temp = false;
  EXPECT_EQ(cal::fit_calibration(s.recordings, {}).error,
            "recording 1: sample 8 has no temperature (a temperature per sample, the temp_c "
            "column, is needed)");
  s.recordings[0].resize(100);
  s.recordings[0][7].has_temp = true;
  EXPECT_EQ(cal::fit_calibration(s.recordings, {}).error,
            "recording 1: too few samples: 100 at 200.0 Hz, need at least 301 (the 0.50 s still "
            "window and a 1.00 s still period)");
  EXPECT_EQ(cal::fit_calibration({}, {}).error, "no recordings");
}

TEST(CalibrationFitErrors, RotationsThatDoNotMatch) {
  const sim::CalibrationSession s = one_point_session();
  cal::FitSettings fs = settings_for(s);
  fs.rotations.pop_back();
  EXPECT_EQ(cal::fit_calibration(s.recordings, fs).error,
            "found 3 known rotations (motions that start and end in the same orientation), which "
            "is not a multiple of the 2 rotations given (the list repeats for each procedure)");
  fs.rotations = {*cal::parse_rotation("x:360"), *cal::parse_rotation("y:360"),
                  *cal::parse_rotation("z:360")};
  EXPECT_THAT(cal::fit_calibration(s.recordings, fs).error,
              HasSubstr("known rotation 1 (recording 1 at "));
  EXPECT_THAT(cal::fit_calibration(s.recordings, fs).error,
              HasSubstr(" s) turned about +z, not as given (rotation 1 of the list): check the "
                        "order of the rotations"));
  // Without rotations the gyro scale is the nominal one, with a note.
  fs.rotations.clear();
  fs.nominal_gyro_scale = 0.2 * Eigen::Matrix3d::Identity();
  const cal::FitResult r = cal::fit_calibration(s.recordings, fs);
  ASSERT_TRUE(r.ok()) << r.error;
  EXPECT_EQ(r.points[0].point.gyro_scale, fs.nominal_gyro_scale);
  EXPECT_EQ(r.points[0].rotations, 0u);
  EXPECT_THAT(r.notes, ::testing::Contains(HasSubstr("3 motions look like known rotations")));
}

}  // namespace
