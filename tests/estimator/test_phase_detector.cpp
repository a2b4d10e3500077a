// Gait-phase detection on the simulated walk: every stride found, none extra.
#include "gaitd/estimator/phase_detector.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <string>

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
