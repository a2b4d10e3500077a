// Gait-phase detection on the simulated walk: every stride found, none extra.
#include "gaitd/estimator/phase_detector.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <random>
#include <string>
#include <vector>

#include "sim_run.hpp"

namespace gaitd::est {
namespace {

using sim::ImuQuality;

struct Case {
  DetectorKind detector;
  ImuQuality quality;
  double temp_c;
};

std::string name_of(const Case& c) {
  const char* q[] = {"noiseless", "high", "fair"};
  return std::string(c.detector == DetectorKind::kShoe ? "shoe" : "gyro") + "_" +
         q[static_cast<int>(c.quality)] + "_" + std::to_string(static_cast<int>(c.temp_c)) + "C";
}

class EveryStride : public ::testing::TestWithParam<Case> {};

// Each true stride (between consecutive true foot-flat onsets) is matched by exactly one
// estimated stride whose end lies within 60 ms of the true onset, and nothing else is found.
TEST_P(EveryStride, FoundAndNoneExtra) {
  const Case c = GetParam();
  const sim::SensorModel model(sim::SensorModelSettings::quality(c.quality));
  EstimatorSettings es;
  es.detector = c.detector;
  // The gyro detector: calibrated at 25 °C only (the paper's set 1), so at 35 °C the gyro is
  // 15 °/s off, which its thresholds are matched to. SHOE, which tests all three gyro axes
  // (√3 · 15 °/s of bias there) and the accelerometer's magnitude (5 % scale error), needs
  // the temperature-indexed table away from 25 °C.
  const CalibrationTable table =
      c.detector == DetectorKind::kGyro ? model.table({25.0}) : model.table({15, 20, 25, 30, 35});
  const auto run = testing::run_sim({}, c.quality, c.temp_c, table, es, 7);
  const std::vector<double>& onsets = run.true_onsets;
  ASSERT_GE(onsets.size(), 20u);
  // The first true onset starts the first stride; the walk begins mid foot-flat.
  std::size_t matched = 0;
  for (const StrideResult& s : run.strides) {
    double best = 1e9;
    for (double t : onsets)
      best = std::min(best, std::abs(s.t_end_s - t));
    EXPECT_LT(best, 0.06) << "stride " << s.index << " ends at " << s.t_end_s;
    if (best < 0.06)
      ++matched;
  }
  // Strides end at every true onset after the first motion.
  std::size_t expected = 0;
  for (double t : onsets) {
    if (t > 0.5)
      ++expected;  // an onset preceded by a motion inside the recording
  }
  EXPECT_EQ(run.strides.size(), expected);
  EXPECT_EQ(matched, run.strides.size());
}

INSTANTIATE_TEST_SUITE_P(Detectors, EveryStride,
                         ::testing::Values(Case{DetectorKind::kShoe, ImuQuality::kNoiseless, 25},
                                           Case{DetectorKind::kShoe, ImuQuality::kHigh, 25},
                                           Case{DetectorKind::kShoe, ImuQuality::kFair, 25},
                                           Case{DetectorKind::kShoe, ImuQuality::kFair, 35},
                                           Case{DetectorKind::kShoe, ImuQuality::kFair, 15},
                                           Case{DetectorKind::kGyro, ImuQuality::kNoiseless, 25},
                                           Case{DetectorKind::kGyro, ImuQuality::kHigh, 25},
                                           Case{DetectorKind::kGyro, ImuQuality::kFair, 25},
                                           Case{DetectorKind::kGyro, ImuQuality::kFair, 35},
                                           Case{DetectorKind::kGyro, ImuQuality::kFair, 15}),
                         [](const ::testing::TestParamInfo<Case>& i) { return name_of(i.param); });

TEST(GyroPhaseDetector, HysteresisBetweenThresholds) {
  GyroDetectorSettings s;
  s.still_threshold_radps = 0.4;
  s.motion_threshold_radps = 0.7;
  GyroPhaseDetector d(s);
  auto label = [&d](double wy) {
    ImuSample x;
    x.omega_b = {0.0, wy, 0.0};
    return d.push(x)->still;
  };
  EXPECT_TRUE(label(0.1));
  EXPECT_TRUE(label(0.6));    // between the thresholds: stays still
  EXPECT_FALSE(label(-0.8));  // |ω| above the motion threshold
  EXPECT_FALSE(label(0.5));   // between: stays moving
  EXPECT_TRUE(label(0.3));
  EXPECT_FALSE(label(std::numeric_limits<double>::quiet_NaN()));
}

TEST(ShoeDetector, CentredWindowDelayAndFlush) {
  ShoeDetectorSettings s;
  s.window_s = 0.05;
  ShoeDetector d(s, 200.0);
  EXPECT_EQ(d.window(), 11u);
  EXPECT_EQ(d.delay(), 5u);
  int labelled = 0;
  for (int k = 0; k < 20; ++k) {
    ImuSample x;
    x.t_s = k * 0.005;
    x.f_b = {0.0, 0.0, 9.81};
    x.omega_b = (k == 12) ? Eigen::Vector3d(0, 0, 5.0) : Eigen::Vector3d::Zero();
    const auto out = d.push(x);
    if (!out)
      continue;
    EXPECT_NEAR(out->sample.t_s, (k - 5) * 0.005, 1e-12);  // delayed by W/2
    // Samples whose window holds the 5 rad/s spike are moving, the others still.
    const int centre = k - 5;
    EXPECT_EQ(out->still, std::abs(centre - 12) > 5) << "centre " << centre;
    ++labelled;
  }
  const auto rest = d.flush();
  EXPECT_EQ(labelled + static_cast<int>(rest.size()), 20);
  EXPECT_TRUE(rest.back().still);
}

// T_k by its definition (Skog et al. 2010), for the running sums to be checked against.
double shoe_statistic(const std::vector<ImuSample>& w, const ShoeDetectorSettings& s,
                      const Eigen::Vector3d& bias) {
  Eigen::Vector3d f_mean = Eigen::Vector3d::Zero();
  for (const ImuSample& x : w)
    f_mean += x.f_b;
  f_mean /= static_cast<double>(w.size());
  const Eigen::Vector3d g_dir = f_mean.normalized();
  double t = 0.0;
  for (const ImuSample& x : w) {
    t +=
        (x.f_b - s.gravity_mps2 * g_dir).squaredNorm() / (s.sigma_accel_mps2 * s.sigma_accel_mps2) +
        (x.omega_b - bias).squaredNorm() / (s.sigma_gyro_radps * s.sigma_gyro_radps);
  }
  return t / static_cast<double>(w.size());
}

// The statistic from running sums equals the definition over the whole window, through
// stillness and strong motion, a bias change, and a sample too large to square (whose window
// reads as motion, and after which the sums recover).
TEST(ShoeDetector, RunningSumsEqualTheDefinition) {
  ShoeDetectorSettings s;
  ShoeDetector d(s, 200.0);
  const std::size_t w = d.window();
  std::mt19937_64 rng(7);
  std::normal_distribution<double> n(0.0, 1.0);
  std::vector<ImuSample> all;
  Eigen::Vector3d bias = Eigen::Vector3d::Zero();
  std::size_t checked = 0, still = 0, huge_seen = 0;
  for (std::size_t k = 0; k < 5000; ++k) {
    const bool moving = (k / 150) % 2 == 1;
    ImuSample x;
    x.t_s = static_cast<double>(k) * 0.005;
    const double a = moving ? 6.0 : 0.05, g = moving ? 4.0 : 0.01;
    x.f_b = Eigen::Vector3d(0.3, -1.2, 9.7) + a * Eigen::Vector3d(n(rng), n(rng), n(rng));
    x.omega_b = Eigen::Vector3d(0.02, -0.01, 0.03) + g * Eigen::Vector3d(n(rng), n(rng), n(rng));
    if (k == 2000)
      x.f_b.x() = 1e200;  // |f|² overflows
    if (k == 3000) {
      bias = Eigen::Vector3d(0.02, -0.01, 0.03);
      d.set_gyro_bias(bias);
    }
    all.push_back(x);
    const LabelView v = d.push_view(x);
    if (v.sample == nullptr)
      continue;
    const std::size_t centre = k - d.delay();
    ASSERT_EQ(v.sample->t_s, all[centre].t_s);
    if (k + 1 < w)
      continue;  // the first windows are shorter
    const std::vector<ImuSample> win(all.end() - static_cast<std::ptrdiff_t>(w), all.end());
    if (k >= 2000 && k < 2000 + w) {
      EXPECT_FALSE(v.still) << k;
      ++huge_seen;
      continue;
    }
    const double t = shoe_statistic(win, s, bias);
    EXPECT_NEAR(v.statistic, t, 1e-9 * std::max(1.0, t)) << "sample " << k;
    EXPECT_EQ(v.still, t < s.gamma) << "sample " << k;
    still += v.still ? 1 : 0;
    ++checked;
  }
  EXPECT_EQ(huge_seen, w);
  EXPECT_GT(checked, 4900u);
  EXPECT_GT(still, 2000u);  // both labels were exercised
  EXPECT_LT(still, checked - 2000);
}

// The label the estimator takes (slot() and push_slot(), decided without the square root
// that T_k needs) is T_k < γ by the definition, on windows whose T_k sweeps slowly across γ,
// and on windows whose mean specific force is zero (ĝ undefined: the z axis), either side.
TEST(ShoeDetector, LabelWithoutTheStatisticIsTheStatisticsLabel) {
  for (const double sigma_a : {1.0, 20.0}) {
    ShoeDetectorSettings s;
    s.adaptive = false;  // the fixed threshold's path (the adaptive one forms T_k)
    s.sigma_accel_mps2 = sigma_a;
    ShoeDetector fast(s, 200.0), slow(s, 200.0);
    const std::size_t w = fast.window();
    std::mt19937_64 rng(11);
    std::normal_distribution<double> n(0.0, 1.0);
    std::vector<ImuSample> all;
    std::size_t checked = 0, still = 0, near = 0;
    for (std::size_t k = 0; k < 20000; ++k) {
      ImuSample x;
      x.t_s = static_cast<double>(k) * 0.005;
      // The noise's scale sweeps through the threshold (T_k = γ near 0.55 σ_a).
      const double scale = 0.55 * sigma_a * (1.0 + 0.5 * std::sin(static_cast<double>(k) * 0.003));
      x.f_b = Eigen::Vector3d(0.3, -1.2, 9.7) + scale * Eigen::Vector3d(n(rng), n(rng), n(rng));
      x.omega_b = 0.1 * Eigen::Vector3d(n(rng), n(rng), n(rng));
      if (k >= 10000 && k < 10100)  // free fall: the window's mean is zero
        x.f_b.setZero();
      all.push_back(x);
      fast.slot() = x;
      const LabelView v = fast.push_slot();
      const LabelView ref = slow.push_view(x);
      ASSERT_EQ(v.sample != nullptr, ref.sample != nullptr);
      if (v.sample == nullptr)
        continue;
      EXPECT_TRUE(std::isnan(v.statistic));
      EXPECT_EQ(v.still, ref.still) << k;
      if (k + 1 < w)
        continue;
      const std::vector<ImuSample> win(all.end() - static_cast<std::ptrdiff_t>(w), all.end());
      const bool zero_mean = k >= 10000 + w - 1 && k < 10100;
      const double t = zero_mean ? (s.gravity_mps2 * s.gravity_mps2 / (sigma_a * sigma_a) +
                                    [&] {
                                      double gt = 0.0;
                                      for (const ImuSample& y : win)
                                        gt += y.omega_b.squaredNorm() /
                                              (s.sigma_gyro_radps * s.sigma_gyro_radps);
                                      return gt / static_cast<double>(w);
                                    }())
                                 : shoe_statistic(win, s, Eigen::Vector3d::Zero());
      if (zero_mean) {
        EXPECT_EQ(v.still, sigma_a > 10.0) << k;  // g²/σ_a² is 96 or 0.24 against γ = 1
      }
      if (std::abs(t - s.gamma) < 1e-9)
        continue;  // within rounding of γ: either label
      EXPECT_EQ(v.still, t < s.gamma) << "sample " << k << ", T_k " << t;
      near += std::abs(t - s.gamma) < 0.05 ? 1 : 0;
      still += v.still ? 1 : 0;
      ++checked;
    }
    EXPECT_GT(checked, 19000u);
    EXPECT_GT(near, 200u) << "σ_a " << sigma_a;  // the sweep crossed γ closely
    EXPECT_GT(still, 1000u) << "σ_a " << sigma_a;
    EXPECT_LT(still, checked - 1000) << "σ_a " << sigma_a;
  }
}

// The adaptive threshold on a walk whose foot-flats never get below T = 2 (a constant
// 0.85 rad/s: |ω|²/σ_ω² = 2) and whose swings reach 178 (8 rad/s), after a second of quiet
// standing: γ at first; once the walk fills the horizon, c L_s = 4 × 2 = 8 (below the cap
// √(2 × 178) = 19); each label is T_k < threshold(); every foot-flat sample but the edges of
// the blocks that mix stance and swing is still, and no swing sample is.
TEST(ShoeDetector, TheAdaptiveThresholdFollowsTheFootFlatLevel) {
  ShoeDetectorSettings s;
  ShoeDetector d(s, 100.0);
  ShoeDetectorSettings fixed_s;
  fixed_s.adaptive = false;
  ShoeDetector fixed(fixed_s, 100.0);
  std::size_t stance_still = 0, stance_n = 0, swing_still = 0, fixed_still = 0;
  double gamma_walk = 0.0;
  for (int k = 0; k < 100 * 12; ++k) {
    const double t = k / 100.0;
    ImuSample x;
    x.t_s = t;
    x.f_b = {0.0, 0.0, 9.81};
    const double phase = std::fmod(t - 1.0, 1.0);  // stance 0.6 s, swing 0.4 s, from 1 s
    const bool swing = t >= 1.0 && phase >= 0.6;
    if (t >= 1.0)
      x.omega_b = {0.0, swing ? 8.0 : std::sqrt(2.0) * 0.6, 0.0};
    const double gamma = d.threshold();
    const LabelView v = d.push_view(x);
    const LabelView vf = fixed.push_view(x);
    if (v.sample == nullptr)
      continue;
    EXPECT_EQ(v.still, v.statistic < gamma) << t;
    if (t < 0.9) {
      EXPECT_EQ(gamma, 1.0) << t;
    }
    const double tc = v.sample->t_s, pc = std::fmod(tc - 1.0, 1.0);
    if (tc < 4.0)
      continue;  // the horizon (2 s) is the walk's
    fixed_still += vf.still ? 1 : 0;
    gamma_walk = gamma;
    if (pc >= 0.1 && pc < 0.5) {
      ++stance_n;
      stance_still += v.still ? 1 : 0;
    } else if (pc >= 0.65 && pc < 0.95) {
      swing_still += v.still ? 1 : 0;
    }
  }
  EXPECT_NEAR(gamma_walk, 8.0, 0.5);
  EXPECT_EQ(stance_still, stance_n);
  EXPECT_EQ(swing_still, 0u);
  EXPECT_EQ(fixed_still, 0u);  // γ = 1 never sees this walk's foot-flats
}

TEST(DetectorSettings, ValidateInWords) {
  GyroDetectorSettings g;
  g.axis = 3;
  g.motion_threshold_radps = 0.1;
  const std::string e = g.validate();
  EXPECT_NE(e.find("axis"), std::string::npos);
  EXPECT_NE(e.find("motion threshold"), std::string::npos);
  ShoeDetectorSettings s;
  s.gamma = -1;
  EXPECT_NE(s.validate().find("gamma"), std::string::npos);
  EXPECT_EQ(ShoeDetectorSettings{}.validate(), "");
  EXPECT_EQ(GyroDetectorSettings{}.validate(), "");
}

}  // namespace
}  // namespace gaitd::est
