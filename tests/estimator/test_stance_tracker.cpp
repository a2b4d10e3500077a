// StanceTracker: the foot-flat's alignment (tilt, heading) and its tracking (kTracked).
#include "gaitd/estimator/stance_tracker.hpp"

#include <gtest/gtest.h>

#include <cmath>

namespace gaitd::est {
namespace {

constexpr double kG = 9.81;

// The specific force at rest for roll φ and pitch θ: f_b = A(q) [0, 0, g] (eqs. 4, 5).
Eigen::Vector3d at_rest(double roll, double pitch) {
  return rotate_to_body(from_euler(roll, pitch, 0.7), Eigen::Vector3d(0, 0, kG));
}

TEST(StanceTracker, TiltFromTheSpecificForceHeadingAfterTheFirstAlignment) {
  StanceTracker t{EstimatorSettings{}};
  const Eigen::Vector3d f = at_rest(0.2, -0.3);
  // The first alignment: heading zero, whatever it is given.
  Eigen::Vector3d e = to_euler(t.tilt_with_yaw(f, 1.0));
  EXPECT_NEAR(e[0], 0.2, 1e-12);
  EXPECT_NEAR(e[1], -0.3, 1e-12);
  EXPECT_EQ(e[2], 0.0);
  t.heading_known();
  e = to_euler(t.tilt_with_yaw(f, 1.0));
  EXPECT_NEAR(e[2], 1.0, 1e-12);
  t.keep_heading_of(from_euler(0.1, 0.1, -2.0));
  e = to_euler(t.tilt_with_heading(f));
  EXPECT_NEAR(e[0], 0.2, 1e-12);
  EXPECT_NEAR(e[2], -2.0, 1e-12);

  EstimatorSettings s;
  s.zero_heading = true;
  StanceTracker z{s};
  z.heading_known();
  EXPECT_EQ(to_euler(z.tilt_with_yaw(f, 1.0))[2], 0.0);
}

// A foot-flat whose foot rolls at w rad/s (ω_b = [w, 0, 0]) for 1 s at 100 Hz, from the
// attitude `start`: the tracked gravity follows the sensor frame, the mean does not.
template <class Tracker>
void roll_foot(Tracker& t, double w, const Quaternion& start) {
  t.start(start, 0.0);
  for (int k = 0; k <= 100; ++k) {
    ImuSample s;
    s.t_s = k / 100.0;
    s.omega_b = Eigen::Vector3d(w, 0, 0);
    s.f_b = Eigen::Vector3d(0, kG * std::sin(w * s.t_s), kG * std::cos(w * s.t_s));
    t.track(s, true, Eigen::Vector3d::Zero());
  }
}

TEST(StanceTracker, TrackedGravityAndAttitudeFollowARollingFoot) {
  StanceTracker t{EstimatorSettings{}};  // kTracked by default
  t.heading_known();
  const Eigen::Vector3d mean_f = at_rest(0.15, 0.0);  // what the mean would say
  int mean_reads = 0;
  const auto mean = [&] {
    ++mean_reads;
    return mean_f;
  };
  t.start(Quaternion::identity(), 0.0);
  EXPECT_NEAR(to_euler(t.attitude(mean))[0], 0.15, 1e-12);  // no gravity tracked yet
  EXPECT_EQ(mean_reads, 1);
  roll_foot(t, 0.3, from_euler(0.0, 0.0, 0.4));
  const StanceTracker::Inputs in = t.inputs(mean);
  EXPECT_EQ(mean_reads, 1);
  const Eigen::Vector3d e = to_euler(StanceTracker::attitude_of(in));
  EXPECT_NEAR(e[0], 0.3, 1e-9);  // the roll at the end of the foot-flat
  EXPECT_NEAR(e[1], 0.0, 1e-9);
  EXPECT_NEAR(e[2], 0.4, 1e-9);  // the heading it started with, carried by the gyro
  EXPECT_NEAR(yaw_of(in.heading), 0.4, 1e-9);
  EXPECT_NEAR(t.onset_yaw(), 0.4, 1e-15);

  // The same foot with kMean: nothing is tracked, the tilt is the mean's.
  EstimatorSettings s;
  s.stance_alignment = StanceAlignment::kMean;
  StanceTracker m{s};
  m.heading_known();
  m.keep_heading_of(from_euler(0.0, 0.0, -0.5));
  roll_foot(m, 0.3, from_euler(0.0, 0.0, 0.4));
  const Eigen::Vector3d em = to_euler(m.attitude(mean));
  EXPECT_NEAR(em[0], 0.15, 1e-12);
  EXPECT_NEAR(em[2], -0.5, 1e-12);  // the heading carried over, not the tracked one
}

TEST(StanceTracker, ForgetFactorIsExpOfTheStepAndCachedForTheSameStep) {
  EstimatorSettings s;
  s.stance_gravity_tau_s = 0.5;
  StanceTracker t{s};
  EXPECT_EQ(t.forget_factor(0.01), std::exp(-0.01 / 0.5));
  // A step that differs in its last bits gives the cached factor.
  EXPECT_EQ(t.forget_factor(0.01 * (1.0 + 1e-12)), std::exp(-0.01 / 0.5));
  EXPECT_EQ(t.forget_factor(0.02), std::exp(-0.02 / 0.5));
}

TEST(StanceTracker, ResumedGravityIsTrackedOn) {
  StanceTracker t{EstimatorSettings{}};
  t.heading_known();
  t.start(Quaternion::identity(), 1.0);
  ImuSample last;
  last.t_s = 1.0;
  t.resume(at_rest(0.1, 0.2) * 30.0, last);
  const auto no_mean = [] { return Eigen::Vector3d(0, 0, 1); };
  Eigen::Vector3d e = to_euler(t.attitude(no_mean));
  EXPECT_NEAR(e[0], 0.1, 1e-12);
  EXPECT_NEAR(e[1], 0.2, 1e-12);
  // Still samples at the same tilt keep it.
  for (int k = 1; k <= 10; ++k) {
    ImuSample s;
    s.t_s = 1.0 + k / 100.0;
    s.f_b = at_rest(0.1, 0.2);
    t.track(s, true, Eigen::Vector3d::Zero());
  }
  e = to_euler(t.attitude(no_mean));
  EXPECT_NEAR(e[0], 0.1, 1e-12);
  EXPECT_NEAR(e[1], 0.2, 1e-12);
}

}  // namespace
}  // namespace gaitd::est
