// early_position: the early estimate's p_M from three sums, against the interval's own
// integration (IntervalIntegrator) of the same samples.
#include "gaitd/estimator/early_estimate.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <vector>

namespace gaitd::est {
namespace {

constexpr double kG = 9.81;

// A 1.1 s motion at 200 Hz, from rest to rest, moving 0.6 m forward and lifting 0.1 m, the
// foot pitching by up to 0.5 rad (its propagated attitudes), with unevenly spaced samples.
std::vector<IntervalSample> stride() {
  std::vector<IntervalSample> seg;
  double t = 0.0;
  for (int k = 0; k <= 220; ++k) {
    const double u = t / 1.1;
    const Eigen::Vector3d a_r(0.6 * 2.0 * kPi / (1.1 * 1.1) * std::sin(2.0 * kPi * u), 0.0,
                              0.1 * 2.0 * kPi / (1.1 * 1.1) * std::sin(2.0 * kPi * u));
    const Quaternion q = from_euler(0.05, 0.5 * std::sin(kPi * u), 0.3);
    ImuSample s;
    s.t_s = 5.0 + t;
    s.f_b = rotate_to_body(q, a_r + Eigen::Vector3d(0, 0, kG));
    seg.emplace_back(s, static_cast<std::uint64_t>(k), q);
    t += k % 3 == 0 ? 0.0045 : 0.0052;
  }
  return seg;
}

TEST(EarlyEstimate, PositionAgreesWithTheIntegratedInterval) {
  const std::vector<IntervalSample> seg = stride();
  const std::size_t m = seg.size() - 1;
  IntervalIntegrator it{EstimatorSettings{}};
  it.fill_xr(seg.data(), seg.size(), 1.0);
  for (const double deg : {0.0, 1.0, 3.0, 7.5}) {
    const Quaternion qe =
        from_axis_angle(Eigen::Vector3d(0.3, -1.0, 0.4).normalized(), deg * kDegToRad);
    it.integrate(seg.data(), m, qe, false);
    const Eigen::Vector3d p = early_position(seg.data(), it.xr(), m, qe, true);
    // To second order in the angle φ: what is left is of the order φ³ (gravity turned by the
    // correction, integrated over the interval) and the trapezoid's last sum (micrometres).
    const double phi = deg * kDegToRad;
    EXPECT_LT((p - it.p(m)).norm(), 0.25 * phi * phi * phi + 5e-6) << deg << " deg";
    EXPECT_GT(p.x(), 0.5);
  }
  // Without the correction the sums give the uncorrected integration.
  const Quaternion qe = from_axis_angle(Eigen::Vector3d::UnitY(), 3.0 * kDegToRad);
  it.integrate(seg.data(), m, Quaternion::identity(), false);
  const Eigen::Vector3d p = early_position(seg.data(), it.xr(), m, qe, false);
  EXPECT_NEAR((p - it.p(m)).norm(), 0.0, 5e-6);
  // ... which a 3° correction moves by centimetres.
  EXPECT_GT((p - early_position(seg.data(), it.xr(), m, qe, true)).norm(), 0.01);
}

}  // namespace
}  // namespace gaitd::est
