// IntervalIntegrator: x_k, the error quaternion (eq. 7) and the corrected integration of an
// interval (eqs. 5, 6, 8, 9).
#include "gaitd/estimator/interval_integrator.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <vector>

namespace gaitd::est {
namespace {

constexpr double kG = 9.81;
constexpr double kRate = 200.0;

// A 1 s motion at 200 Hz, k = 0..200, from rest to rest: a_x(t) = A sin(2π t), so that
// v_x(1) = 0 and p_x(1) = A / (2π). Attitude q everywhere; the accelerometer reads
// f_b = A(q) (a_r + g_r) + A(q) [bias_r, 0, 0] (an error constant in R).
std::vector<IntervalSample> motion(double amp, const Quaternion& q, double bias_r = 0.0) {
  std::vector<IntervalSample> seg;
  for (int k = 0; k <= 200; ++k) {
    const double t = k / kRate;
    const Eigen::Vector3d a_r(amp * std::sin(2.0 * kPi * t) + bias_r, 0, kG);
    ImuSample s;
    s.t_s = 10.0 + t;
    s.f_b = rotate_to_body(q, a_r);
    seg.emplace_back(s, static_cast<std::uint64_t>(k), q);
  }
  return seg;
}

IntervalIntegrator integrated(const std::vector<IntervalSample>& seg, const Quaternion& qe) {
  EstimatorSettings s;
  IntervalIntegrator it(s);
  it.reserve(seg.size());
  it.clear_xr();
  it.fill_xr(seg.data(), seg.size() / 2, 1.0);  // in two parts, as samples come
  it.fill_xr(seg.data(), seg.size(), 1.0);
  it.integrate(seg.data(), seg.size() - 1, qe, false);
  return it;
}

TEST(IntervalIntegrator, SpecificForceInTheReferenceFrame) {
  const Quaternion q = from_axis_angle(Eigen::Vector3d::UnitZ(), 0.5 * kPi);
  ImuSample s;
  s.f_b = Eigen::Vector3d(1, 0, 0);
  const std::vector<IntervalSample> seg{{s, 0, q}, {s, 1, Quaternion::identity()}};
  IntervalIntegrator it{EstimatorSettings{}};
  it.fill_xr(seg.data(), 2, 2.0);
  EXPECT_NEAR((it.xr()[0] - Eigen::Vector3d(0, 2, 0)).norm(), 0.0, 1e-15);
  EXPECT_NEAR((it.xr()[1] - Eigen::Vector3d(2, 0, 0)).norm(), 0.0, 1e-15);
}

TEST(IntervalIntegrator, PositionFromRestToRest) {
  const double amp = 3.0;
  const Quaternion q = from_euler(0.1, -0.2, 1.0);
  const std::vector<IntervalSample> seg = motion(amp, q);
  const IntervalIntegrator it = integrated(seg, Quaternion::identity());
  EXPECT_NEAR(it.p(0).norm(), 0.0, 1e-15);
  EXPECT_NEAR(it.p(200).x(), amp / (2.0 * kPi), 1e-4);  // the trapezoid's error: 4e-5
  EXPECT_NEAR(it.p(200).y(), 0.0, 1e-12);
  EXPECT_NEAR(it.p(200).z(), 0.0, 1e-12);
  // Halfway the foot has covered half the way (the motion is symmetric).
  EXPECT_NEAR(it.p(100).x(), 0.5 * amp / (2.0 * kPi), 1e-4);
  // No correction: q^u_k = q_k.
  EXPECT_NEAR(angle_between(it.qu(150), q), 0.0, 1e-12);

  // A constant error of the acceleration makes the velocity drift linearly: removing that
  // drift (null velocity at both ends) removes it from the position entirely.
  const IntervalIntegrator biased = integrated(motion(amp, q, 0.2), Quaternion::identity());
  EXPECT_NEAR(biased.p(200).x(), it.p(200).x(), 1e-12);
  EXPECT_NEAR(biased.p(100).x(), it.p(100).x(), 1e-12);
}

TEST(IntervalIntegrator, SlerpSpreadsTheCorrectionOverTheInterval) {
  const std::vector<IntervalSample> seg = motion(0.0, Quaternion::identity());
  const double angle = 3.0 * kDegToRad;
  const Quaternion qe = from_axis_angle(Eigen::Vector3d::UnitX(), angle);
  const IntervalIntegrator it = integrated(seg, qe);
  EXPECT_NEAR(angle_between(it.qu(0), Quaternion::identity()), 0.0, 1e-15);
  EXPECT_NEAR(angle_between(it.qu(100), from_axis_angle(Eigen::Vector3d::UnitX(), 0.5 * angle)),
              0.0, 1e-12);
  EXPECT_NEAR(angle_between(it.qu(200), qe), 0.0, 1e-12);
  // The corrected attitudes turn the still foot's specific force away from the vertical, by
  // ρ θ about X: a_y = -g sin(ρ θ) ≈ -g θ t, whose velocity with null velocity at both ends is
  // g θ t (1 - t) / 2, and whose position is g θ (t²/2 - t³/3) / 2 (to the trapezoid's error
  // and sin ρθ ≈ ρθ).
  EXPECT_NEAR(it.p(100).y(), kG * angle / 2.0 * (1.0 / 8.0 - 1.0 / 24.0), 5e-5);
  EXPECT_NEAR(it.p(200).y(), kG * angle / 12.0, 5e-5);
  EXPECT_NEAR(it.p(200).x(), 0.0, 1e-12);

  // A large correction takes the general path (not small()): the same attitudes.
  const Quaternion big = from_axis_angle(Eigen::Vector3d::UnitY(), 40.0 * kDegToRad);
  const IntervalIntegrator it_big = integrated(seg, big);
  EXPECT_NEAR(angle_between(it_big.qu(200), big), 0.0, 1e-12);
  EXPECT_NEAR(
      angle_between(it_big.qu(50), from_axis_angle(Eigen::Vector3d::UnitY(), 10.0 * kDegToRad)),
      0.0, 1e-12);
}

TEST(IntervalIntegrator, ErrorQuaternionWeightedAgainstTheGyro) {
  const Quaternion q_ref = from_axis_angle(Eigen::Vector3d::UnitX(), 2.0 * kDegToRad);
  const Quaternion q_m = from_axis_angle(Eigen::Vector3d::UnitZ(), 0.3);
  EstimatorSettings exact;
  exact.end_tilt_sd_rad = 0.0;  // the paper's exact end condition: w = 1
  double angle = 0.0;
  const Quaternion qe = IntervalIntegrator(exact).error(q_ref, q_m, 1.0, angle);
  EXPECT_NEAR(angle_between(qe * q_m, q_ref), 0.0, 1e-15);
  EXPECT_NEAR(angle, rotation_angle(q_ref * conjugate(q_m)), 1e-15);
  EXPECT_GE(qe.q0, 0.0);  // the short way round

  // Defaults: σ_b = 0.5 °/s over 1 s against σ_m = 1°: w = 0.25 / 1.25 = 0.2.
  const IntervalIntegrator it{EstimatorSettings{}};
  const Quaternion qw = it.error(q_ref, Quaternion::identity(), 1.0, angle);
  EXPECT_NEAR(angle, 2.0 * kDegToRad, 1e-15);  // the angle before the weight
  EXPECT_NEAR(rotation_angle(qw), 0.2 * 2.0 * kDegToRad, 1e-14);
  // A longer interval trusts the gyro less: over 4 s, w = 4 / 5.
  it.error(q_ref, Quaternion::identity(), 4.0, angle);
  EXPECT_NEAR(rotation_angle(it.error(q_ref, Quaternion::identity(), 4.0, angle)),
              0.8 * 2.0 * kDegToRad, 1e-14);
}

}  // namespace
}  // namespace gaitd::est
