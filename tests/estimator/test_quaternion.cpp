// Properties of the quaternion maths (Sabatini 2005, Appendix and eqs. 3, 4, 8, 12–16).
#include "gaitd/estimator/quaternion.hpp"

#include <gtest/gtest.h>

#include <random>
#include <vector>

namespace gaitd::est {
namespace {

constexpr double kPi = 3.14159265358979323846;
constexpr double kDeg = kPi / 180.0;

Quaternion random_unit(std::mt19937_64& rng) {
  std::normal_distribution<double> n(0.0, 1.0);
  return normalized(Quaternion{n(rng), n(rng), n(rng), n(rng)});
}

Eigen::Vector3d random_vec(std::mt19937_64& rng, double scale) {
  std::uniform_real_distribution<double> u(-scale, scale);
  return {u(rng), u(rng), u(rng)};
}

// q and -q are the same rotation.
void expect_same_rotation(const Quaternion& a, const Quaternion& b, double tol) {
  EXPECT_LT(angle_between(a, b), tol)
      << "a = " << a.coeffs().transpose() << ", b = " << b.coeffs().transpose();
}

TEST(Quaternion, ProductOfUnitQuaternionsIsUnit) {
  std::mt19937_64 rng(1);
  for (int i = 0; i < 1000; ++i) {
    const Quaternion p = random_unit(rng) * random_unit(rng);
    EXPECT_NEAR(norm(p), 1.0, 1e-12);
  }
}

TEST(Quaternion, ProductMatchesEquation12ByComponents) {
  // i ⊗ j = k, j ⊗ k = i, k ⊗ i = j, i ⊗ i = -1 (Hamilton).
  const Quaternion i{0, 1, 0, 0}, j{0, 0, 1, 0}, k{0, 0, 0, 1};
  EXPECT_EQ((i * j).coeffs(), k.coeffs());
  EXPECT_EQ((j * k).coeffs(), i.coeffs());
  EXPECT_EQ((k * i).coeffs(), j.coeffs());
  EXPECT_EQ((i * i).coeffs(), Eigen::Vector4d(-1, 0, 0, 0));
}

TEST(Quaternion, InverseOfEquation14) {
  std::mt19937_64 rng(2);
  for (int i = 0; i < 100; ++i) {
    const Quaternion q{1.5 * random_unit(rng).q0, 2.0 * random_unit(rng).e};  // not unit
    const Quaternion id = q * inverse(q);
    EXPECT_NEAR(id.q0, 1.0, 1e-12);
    EXPECT_NEAR(id.e.norm(), 0.0, 1e-12);
  }
}

TEST(Quaternion, AttitudeMatrixAgreesWithQuaternionRotation) {
  std::mt19937_64 rng(3);
  for (int i = 0; i < 200; ++i) {
    const Quaternion q = random_unit(rng);
    const Eigen::Vector3d x = random_vec(rng, 5.0);
    // Eq. (4) against eq. (16) written out as two products.
    const Quaternion xq{0.0, x};
    const Eigen::Vector3d via_products = (inverse(q) * xq * q).e;
    EXPECT_LT((attitude_matrix(q) * x - via_products).norm(), 1e-12);
    EXPECT_LT((rotate_to_body(q, x) - via_products).norm(), 1e-12);
    EXPECT_LT((rotate_to_ref(q, rotate_to_body(q, x)) - x).norm(), 1e-12);
    EXPECT_LT(
        (attitude_matrix(q) * attitude_matrix(q).transpose() - Eigen::Matrix3d::Identity()).norm(),
        1e-12);
  }
}

TEST(Quaternion, ExpOfZeroRateIsIdentity) {
  const Quaternion q = exp_rotation(Eigen::Vector3d::Zero());
  EXPECT_EQ(q.coeffs(), Eigen::Vector4d(1, 0, 0, 0));
  std::mt19937_64 rng(4);
  const Quaternion a = random_unit(rng);
  const Quaternion b = propagate(a, Eigen::Vector3d::Zero(), 0.005);
  EXPECT_LT((a.coeffs() - b.coeffs()).norm(), 1e-15);
}

TEST(Quaternion, TwoHalfStepsEqualOneFullStep) {
  std::mt19937_64 rng(5);
  for (int i = 0; i < 200; ++i) {
    const Quaternion q = random_unit(rng);
    const Eigen::Vector3d w = random_vec(rng, 10.0);  // up to 10 rad/s per axis
    const double T = 0.02;
    const Quaternion full = propagate(q, w, T);
    const Quaternion half = propagate(propagate(q, w, T / 2), w, T / 2);
    EXPECT_LT((full.coeffs() - half.coeffs()).norm(), 1e-13);
  }
}

TEST(Quaternion, PropagationIsExactForConstantRateAboutABodyAxis) {
  // From a -30° pitch, turn at 90 °/s about the body X axis for 1 s in 200 steps: the result
  // is the pitch followed by a 90° body roll, whatever the step size (closed form of eq. 3).
  const Quaternion q0 = from_euler(0.0, -30.0 * kDeg, 0.0);
  Quaternion q = q0;
  const Eigen::Vector3d w(90.0 * kDeg, 0.0, 0.0);
  for (int k = 0; k < 200; ++k)
    q = propagate(q, w, 1.0 / 200.0);
  const Quaternion expected = q0 * from_axis_angle(Eigen::Vector3d::UnitX(), 90.0 * kDeg);
  expect_same_rotation(q, expected, 1e-12);
  // The rotated body X axis stays where the pitch put it; body Y now points along body Z0.
  EXPECT_LT(
      (rotate_to_ref(q, Eigen::Vector3d::UnitY()) - rotate_to_ref(q0, Eigen::Vector3d::UnitZ()))
          .norm(),
      1e-12);
}

TEST(Quaternion, SmallAngleExpIsAccurate) {
  const Eigen::Vector3d phi(1e-9, -2e-9, 3e-9);
  const Quaternion q = exp_rotation(phi);
  EXPECT_NEAR(norm(q), 1.0, 1e-15);
  EXPECT_NEAR(q.e.x(), 0.5e-9, 1e-24);
  EXPECT_NEAR(rotation_angle(q), phi.norm(), 1e-22);
}

// The series used below 0.1 rad agree with libm to a rounding unit or two, and exp_rotation
// with them is continuous where it switches to the closed form.
TEST(Quaternion, SmallAngleSeriesMatchLibm) {
  for (double x = 0.0; x <= 0.1; x += 1e-4) {
    EXPECT_NEAR(cos_small(x * x), std::cos(x), 3e-16) << x;
    EXPECT_NEAR(sinc_small(x * x), x > 0.0 ? std::sin(x) / x : 1.0, 3e-16) << x;
  }
  const Eigen::Vector3d axis = Eigen::Vector3d(1.0, -2.0, 0.5).normalized();
  const double edge = 2.0 * std::sqrt(kSmallAngleSq);  // |φ| where the series stops
  const Quaternion below = exp_rotation(axis * (edge * (1.0 - 1e-12)));
  const Quaternion above = exp_rotation(axis * (edge * (1.0 + 1e-12)));
  EXPECT_LT((below.coeffs() - above.coeffs()).norm(), 1e-12);
  EXPECT_NEAR(norm(below), 1.0, 2e-16);
}

TEST(Quaternion, RenormalizedEqualsNormalized) {
  std::mt19937_64 rng(11);
  for (int i = 0; i < 1000; ++i) {
    Quaternion q = random_unit(rng) * random_unit(rng);  // unit but for rounding
    EXPECT_LT((renormalized(q).coeffs() - normalized(q).coeffs()).norm(), 3e-16);
    q.q0 *= 1.1;                                     // far from unit: the exact path
    EXPECT_NEAR(norm(renormalized(q)), 1.0, 5e-16);  // as normalized(q)
  }
}

TEST(Slerp, FromIdentityForManyRhoEqualsSlerp) {
  std::mt19937_64 rng(5);
  for (int i = 0; i < 200; ++i) {
    // Error quaternions of every size, small ones (the usual correction) most.
    const double angle = i < 100 ? 1e-3 * i : 0.03 * (i - 100);
    const Quaternion qe = exp_rotation(random_vec(rng, 1.0).normalized() * angle);
    const Quaternion qe_far = i % 2 == 0 ? qe : -qe;  // the other sign: the same rotation
    const SlerpFromIdentity path(qe_far);
    for (double rho = 0.0; rho <= 1.0; rho += 0.05) {
      const Quaternion a = path.at(rho), b = slerp_from_identity(qe_far, rho);
      EXPECT_LT((a.coeffs() - b.coeffs()).norm(), 1e-15) << angle << " " << rho;
    }
  }
}

// The end_interval loop's form of A(q^i(ρ))ᵀ x - g: the same bits as one rotation at a time
// (where the compiler may fuse multiplies and adds, -march with FMA, to the last bits).
TEST(Slerp, RotateToRefManyEqualsOneAtATime) {
#ifdef __FMA__
  constexpr double kTol = 1e-14;
#else
  constexpr double kTol = 0.0;
#endif
  std::mt19937_64 rng(12);
  std::uniform_real_distribution<double> unit(0.0, 1.0);
  const Eigen::Vector3d g(0.0, 0.0, 9.81);
  for (int i = 0; i < 100; ++i) {
    const double angle = 2e-3 * i;  // up to 0.198 rad: small() holds for all of them
    const Quaternion qe = exp_rotation(random_vec(rng, 1.0).normalized() * angle);
    const SlerpFromIdentity path(i % 2 == 0 ? qe : -qe);
    ASSERT_TRUE(path.small()) << angle;
    std::vector<double> rho(37);
    std::vector<Eigen::Vector3d> x(rho.size()), y(rho.size());
    for (std::size_t k = 0; k < rho.size(); ++k) {
      rho[k] = k == 0 ? 0.0 : k + 1 == rho.size() ? 1.0 : unit(rng);
      x[k] = random_vec(rng, 30.0);
    }
    path.rotate_to_ref_many(rho.data(), x.data(), g, y.data(), rho.size());
    for (std::size_t k = 0; k < rho.size(); ++k) {
      const Eigen::Vector3d one = rotate_to_ref(path.at(rho[k]), x[k]) - g;
      EXPECT_LE((y[k] - one).cwiseAbs().maxCoeff(), kTol) << angle << " " << rho[k];
    }
  }
  // A correction beyond the series (about 11.4°) is not taken by the loop.
  EXPECT_FALSE(SlerpFromIdentity(exp_rotation(Eigen::Vector3d(0.0, 0.0, 0.2))).small());
}

TEST(Slerp, HitsBothEnds) {
  std::mt19937_64 rng(6);
  for (int i = 0; i < 100; ++i) {
    const Quaternion a = random_unit(rng), b = random_unit(rng);
    expect_same_rotation(slerp(a, b, 0.0), a, 1e-9);
    expect_same_rotation(slerp(a, b, 1.0), b, 1e-9);
  }
}

TEST(Slerp, TakesTheShortPath) {
  // b and -b are one rotation: interpolating towards -b must not go the long way round.
  const Quaternion a = Quaternion::identity();
  const Quaternion b = from_axis_angle(Eigen::Vector3d::UnitZ(), 40.0 * kDeg);
  const Quaternion mid = slerp(a, -b, 0.5);
  EXPECT_NEAR(rotation_angle(mid), 20.0 * kDeg, 1e-12);
}

TEST(Slerp, AngleGrowsMonotonicallyAndLinearly) {
  const Quaternion qe = from_axis_angle(Eigen::Vector3d(1, 2, -1).normalized(), 70.0 * kDeg);
  double prev = -1.0;
  for (int k = 0; k <= 100; ++k) {
    const double rho = k / 100.0;
    const double angle = rotation_angle(slerp_from_identity(qe, rho));
    EXPECT_GT(angle, prev);
    EXPECT_NEAR(angle, rho * 70.0 * kDeg, 1e-12);  // constant angular speed along the arc
    prev = angle;
  }
}

TEST(Slerp, SmallAngleLimitIsExact) {
  for (double angle : {1e-3, 1e-6, 1e-9, 1e-12, 0.0}) {
    const Quaternion qe = from_axis_angle(Eigen::Vector3d::UnitY(), angle);
    const Quaternion half = slerp_from_identity(qe, 0.5);
    EXPECT_TRUE(half.coeffs().allFinite());
    EXPECT_NEAR(norm(half), 1.0, 1e-15);
    EXPECT_NEAR(rotation_angle(half), 0.5 * angle, 1e-15 + 1e-9 * angle);
  }
}

TEST(Euler, RoundTripAndSigns) {
  std::mt19937_64 rng(7);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  for (int i = 0; i < 200; ++i) {
    const double roll = 3.0 * u(rng), pitch = 1.5 * u(rng), yaw = 3.0 * u(rng);
    const Eigen::Vector3d e = to_euler(from_euler(roll, pitch, yaw));
    EXPECT_NEAR(e[0], roll, 1e-9);
    EXPECT_NEAR(e[1], pitch, 1e-9);
    EXPECT_NEAR(e[2], yaw, 1e-9);
  }
  // Positive pitch turns the toe (+X of B) down, towards -Z of R.
  const Eigen::Vector3d toe = rotate_to_ref(from_euler(0, 30 * kDeg, 0), Eigen::Vector3d::UnitX());
  EXPECT_LT(toe.z(), 0.0);
  // Positive yaw turns +X towards +Y (to the left).
  const Eigen::Vector3d fwd = rotate_to_ref(from_euler(0, 0, 30 * kDeg), Eigen::Vector3d::UnitX());
  EXPECT_GT(fwd.y(), 0.0);
}

TEST(Angles, WrapAngle) {
  EXPECT_NEAR(wrap_angle(3 * kPi / 2), -kPi / 2, 1e-12);
  EXPECT_NEAR(wrap_angle(-3 * kPi / 2), kPi / 2, 1e-12);
  EXPECT_NEAR(wrap_angle(kPi), kPi, 1e-12);
  EXPECT_NEAR(wrap_angle(0.1), 0.1, 1e-15);
}

}  // namespace
}  // namespace gaitd::est
