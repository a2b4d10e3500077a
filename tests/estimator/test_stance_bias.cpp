// StanceBias: the gyro bias and the accelerometer gain from foot-flat samples.
#include "gaitd/estimator/stance_bias.hpp"

#include <gtest/gtest.h>

#include <cmath>

namespace gaitd::est {
namespace {

constexpr double kRate = 100.0;

ImuSample still(double t, const Eigen::Vector3d& w, const Eigen::Vector3d& f = {0, 0, 9.81}) {
  ImuSample s;
  s.t_s = t;
  s.omega_b = w;
  s.f_b = f;
  return s;
}

// n settled samples of rate b plus an alternating ±wobble on x, specific force f.
void feed(StanceBias& bias, EstimatorCounters& c, std::size_t n, const Eigen::Vector3d& b,
          double wobble = 0.0, const Eigen::Vector3d& f = {0, 0, 9.81}) {
  for (std::size_t k = 0; k < n; ++k) {
    const double sign = k % 2 == 0 ? 1.0 : -1.0;
    bias.add(still(static_cast<double>(k) / kRate, b + Eigen::Vector3d(sign * wobble, 0, 0), f),
             true, c);
  }
}

EstimatorSettings settings() {
  EstimatorSettings s;
  s.rate_hz = kRate;
  return s;
}

TEST(StanceBias, RestWindowsGiveTheBias) {
  const Eigen::Vector3d b(0.01, -0.02, 0.005);
  StanceBias bias(settings());  // rest_bias on by default, 1 s windows
  EstimatorCounters c;
  EXPECT_FALSE(bias.gyro_known());
  bias.begin_stance();
  feed(bias, c, 250, b, 0.001);  // two full windows and half of a third
  EXPECT_EQ(c.rest_windows, 2u);
  EXPECT_EQ(c.rest_windows_rejected, 0u);
  const Eigen::Vector3d f_sum(0, 0, 9.81 * 250);
  EXPECT_TRUE(bias.at_heel_off(f_sum, 250, c));
  EXPECT_TRUE(bias.gyro_known());
  EXPECT_EQ(c.rest_bias_updates, 1u);
  EXPECT_NEAR((bias.gyro() - b).norm(), 0.0, 1e-12);
  EXPECT_EQ(bias.accel_gain(), 1.0);  // stance_accel_gain off

  // A foot-flat with no rest window leaves it as it was.
  bias.begin_stance();
  feed(bias, c, 50, Eigen::Vector3d(0.5, 0, 0));
  EXPECT_FALSE(bias.at_heel_off(f_sum, 50, c));
  EXPECT_NEAR((bias.gyro() - b).norm(), 0.0, 1e-12);
}

TEST(StanceBias, WhatIsNotRest) {
  EstimatorCounters c;
  {
    // A mean rate above rest_bias_max_radps (2 °/s) is motion.
    StanceBias bias(settings());
    feed(bias, c, 100, Eigen::Vector3d(0, 0, 3.0 * kDegToRad));
    EXPECT_EQ(c.rest_windows_rejected, 1u);
    EXPECT_FALSE(bias.at_heel_off(Eigen::Vector3d(0, 0, 981), 100, c));
  }
  {
    // A rate that spreads by more than rest_bias_max_sd_radps (2 °/s).
    StanceBias bias(settings());
    feed(bias, c, 100, Eigen::Vector3d::Zero(), 3.0 * kDegToRad);
    EXPECT_EQ(c.rest_windows_rejected, 2u);
    EXPECT_FALSE(bias.at_heel_off(Eigen::Vector3d(0, 0, 981), 100, c));
  }
  {
    // The specific force tilts by 1° between the window's halves: the foot rolls.
    StanceBias bias(settings());
    const double a = 1.0 * kDegToRad;
    feed(bias, c, 50, Eigen::Vector3d::Zero());
    feed(bias, c, 50, Eigen::Vector3d::Zero(), 0.0,
         Eigen::Vector3d(9.81 * std::sin(a), 0, 9.81 * std::cos(a)));
    EXPECT_EQ(c.rest_windows_rejected, 3u);
    EXPECT_FALSE(bias.at_heel_off(Eigen::Vector3d(0, 0, 981), 100, c));
  }
  {
    // A held (non-finite) sample breaks the window: it starts again after it.
    StanceBias bias(settings());
    feed(bias, c, 60, Eigen::Vector3d(0.01, 0, 0));
    ImuSample bad = still(0.6, Eigen::Vector3d(0.01, 0, 0));
    bad.flags = kNonFinite;
    bias.add(bad, true, c);
    feed(bias, c, 60, Eigen::Vector3d(0.01, 0, 0));
    EXPECT_EQ(c.rest_windows, 0u);
    feed(bias, c, 40, Eigen::Vector3d(0.01, 0, 0));
    EXPECT_EQ(c.rest_windows, 1u);
    EXPECT_EQ(c.rest_windows_rejected, 3u);
  }
}

TEST(StanceBias, StanceEstimateIsBlended) {
  EstimatorSettings s = settings();
  s.rest_bias = false;
  s.stance_bias = true;  // stance_bias_min_s 0.1 s = 10 samples, gain 0.5
  StanceBias bias(s);
  EstimatorCounters c;
  bias.begin_stance();
  feed(bias, c, 9, Eigen::Vector3d(0.02, 0, 0));
  EXPECT_FALSE(bias.at_heel_off(Eigen::Vector3d::Zero(), 9, c));  // too short
  EXPECT_EQ(c.bias_rejected, 1u);
  bias.begin_stance();
  feed(bias, c, 20, Eigen::Vector3d(0.02, 0, 0), 0.01);
  EXPECT_TRUE(bias.at_heel_off(Eigen::Vector3d::Zero(), 20, c));
  EXPECT_NEAR(bias.gyro().x(), 0.02, 1e-15);  // the first estimate is taken whole
  bias.begin_stance();
  feed(bias, c, 20, Eigen::Vector3d(0.04, 0, 0));
  EXPECT_TRUE(bias.at_heel_off(Eigen::Vector3d::Zero(), 20, c));
  EXPECT_NEAR(bias.gyro().x(), 0.03, 1e-15);  // then blended with stance_bias_gain
  EXPECT_EQ(c.bias_updates, 2u);
  // Not settled (moving, or settling): not counted.
  bias.begin_stance();
  for (int k = 0; k < 20; ++k)
    bias.add(still(k / kRate, Eigen::Vector3d(1.0, 0, 0)), false, c);
  EXPECT_FALSE(bias.at_heel_off(Eigen::Vector3d::Zero(), 0, c));
  EXPECT_EQ(c.bias_rejected, 2u);
  // Too much spread (stance_bias_max_sd_radps 0.1 rad/s).
  bias.begin_stance();
  feed(bias, c, 20, Eigen::Vector3d::Zero(), 0.2);
  EXPECT_FALSE(bias.at_heel_off(Eigen::Vector3d::Zero(), 20, c));
  EXPECT_EQ(c.bias_rejected, 3u);
  EXPECT_NEAR(bias.gyro().x(), 0.03, 1e-15);
}

TEST(StanceBias, AccelGainFromTheMeanSpecificForce) {
  EstimatorSettings s = settings();
  s.stance_accel_gain = true;
  StanceBias bias(s);
  EstimatorCounters c;
  const double n = 20.0;
  EXPECT_FALSE(bias.at_heel_off(Eigen::Vector3d(0, 0, 9.81 / 1.1 * n), 20, c));
  EXPECT_NEAR(bias.accel_gain(), 1.1, 1e-12);
  EXPECT_EQ(c.gain_updates, 1u);
  // More than 20 % from g: left as it was; so is a foot-flat shorter than stance_bias_min_s.
  bias.at_heel_off(Eigen::Vector3d(0, 0, 9.81 / 1.3 * n), 20, c);
  bias.at_heel_off(Eigen::Vector3d(0, 0, 9.81 * 9), 9, c);
  EXPECT_NEAR(bias.accel_gain(), 1.1, 1e-12);
  bias.at_heel_off(Eigen::Vector3d(0, 0, 9.81 * n), 20, c);
  EXPECT_NEAR(bias.accel_gain(), 1.05, 1e-12);
  EXPECT_EQ(c.gain_updates, 2u);
}

}  // namespace
}  // namespace gaitd::est
