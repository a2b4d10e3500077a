// Temperature-indexed calibration: inverse of eq. (10), interpolation, out-of-range flag.
#include "gaitd/estimator/calibration.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <limits>

namespace gaitd::est {
namespace {

CalibrationPoint point(double temp, double gyro_scale, double gyro_bias, double acc_scale,
                       double acc_bias) {
  CalibrationPoint p;
  p.temp_c = temp;
  p.gyro_scale = gyro_scale * Eigen::Matrix3d::Identity();
  p.gyro_bias = Eigen::Vector3d::Constant(gyro_bias);
  p.accel_scale = acc_scale * Eigen::Matrix3d::Identity();
  p.accel_bias = Eigen::Vector3d::Constant(acc_bias);
  return p;
}

RawSample raw_at(double temp, const Eigen::Vector3d& gyro, const Eigen::Vector3d& acc) {
  RawSample r;
  r.t_s = 1.0;
  r.temp_c = temp;
  r.has_temp = true;
  r.gyro = gyro;
  r.accel = acc;
  return r;
}

CalibrationTable three_points() {
  CalibrationTable t;
  // Given out of order: set_points sorts.
  const std::string err =
      t.set_points({point(35, 3.0, 0.3, 30.0, -1.0), point(15, 1.0, 0.1, 10.0, 1.0),
                    point(25, 2.0, 0.2, 20.0, 0.0)});
  EXPECT_EQ(err, "");
  return t;
}

TEST(Calibration, InvertsTheSensorModelWithAFullMatrix) {
  CalibrationPoint p;
  p.temp_c = 25.0;
  p.gyro_scale << 2.0, 0.1, 0.0, -0.05, 1.9, 0.02, 0.0, 0.03, 2.1;
  p.gyro_bias << 0.3, -0.2, 0.1;
  p.accel_scale << 0.1, 0.001, 0.0, 0.0, 0.102, 0.0, 0.002, 0.0, 0.099;
  p.accel_bias << 1.6, 1.7, 1.5;
  CalibrationTable t;
  ASSERT_EQ(t.set_points({p}), "");
  Calibrator cal(t);
  const Eigen::Vector3d w(0.5, -2.0, 3.0), a(0.3, 2.0, 9.81);
  // Eq. (10) without noise, then its inverse.
  const ImuSample s =
      cal.apply(raw_at(31.0, p.gyro_scale * w + p.gyro_bias, p.accel_scale * a + p.accel_bias));
  EXPECT_LT((s.omega_b - w).norm(), 1e-12);
  EXPECT_LT((s.f_b - a).norm(), 1e-12);
  EXPECT_EQ(s.flags, kSampleOk);  // a single point is "calibrated at T_ref": never flagged
}

TEST(Calibration, InterpolatesPiecewiseLinearly) {
  const CalibrationTable t = three_points();
  bool out = true;
  const CalibrationPoint p20 = t.at(20.0, &out);
  EXPECT_FALSE(out);
  EXPECT_NEAR(p20.gyro_scale(0, 0), 1.5, 1e-12);
  EXPECT_NEAR(p20.gyro_bias.x(), 0.15, 1e-12);
  EXPECT_NEAR(p20.accel_bias.z(), 0.5, 1e-12);
  const CalibrationPoint p32 = t.at(32.5, &out);
  EXPECT_NEAR(p32.accel_scale(1, 1), 27.5, 1e-12);
  EXPECT_NEAR(p32.accel_bias.y(), -0.75, 1e-12);
  // At the points themselves, exactly the points.
  EXPECT_EQ(t.at(25.0).gyro_scale(2, 2), 2.0);
  EXPECT_EQ(t.at(35.0).gyro_scale(2, 2), 3.0);
  EXPECT_EQ(t.at(15.0).gyro_scale(2, 2), 1.0);
}

TEST(Calibration, ClampsAndFlagsOutsideTheTable) {
  Calibrator cal(three_points());
  const Eigen::Vector3d v(3.3, 3.3, 3.3);
  const ImuSample hot = cal.apply(raw_at(40.0, v, v));
  EXPECT_NE(hot.flags & kTempOutOfRange, 0u);
  EXPECT_NEAR(hot.omega_b.x(), (3.3 - 0.3) / 3.0, 1e-12);  // the 35 °C point
  const ImuSample cold = cal.apply(raw_at(5.0, v, v));
  EXPECT_NE(cold.flags & kTempOutOfRange, 0u);
  EXPECT_NEAR(cold.omega_b.x(), (3.3 - 0.1) / 1.0, 1e-12);  // the 15 °C point
  const ImuSample inside = cal.apply(raw_at(30.0, v, v));
  EXPECT_EQ(inside.flags & kTempOutOfRange, 0u);
  EXPECT_NEAR(inside.omega_b.x(), (3.3 - 0.25) / 2.5, 1e-12);
}

TEST(Calibration, UnknownTemperatureUsesReferenceAndFlags) {
  Calibrator cal(three_points());
  RawSample r = raw_at(0.0, Eigen::Vector3d::Constant(2.2), Eigen::Vector3d::Constant(20.0));
  r.has_temp = false;
  const ImuSample s = cal.apply(r);
  EXPECT_NE(s.flags & kTempUnknown, 0u);
  EXPECT_NEAR(s.omega_b.x(), 1.0, 1e-12);  // the 25 °C point: (2.2 - 0.2) / 2
}

TEST(Calibration, NonFiniteInputIsFlaggedNotThrown) {
  Calibrator cal(three_points());
  const double nan = std::numeric_limits<double>::quiet_NaN();
  const ImuSample s = cal.apply(raw_at(25.0, Eigen::Vector3d(nan, 0, 0), Eigen::Vector3d::Zero()));
  EXPECT_NE(s.flags & kNonFinite, 0u);
}

// Each of the seven values (time, three rates, three forces) alone, as a NaN and as either
// infinity; and finite values however large (or negative, or -0) are not flagged.
TEST(Calibration, EachNonFiniteValueIsFlaggedAndNoFiniteOne) {
  Calibrator cal(three_points());
  const double inf = std::numeric_limits<double>::infinity();
  for (const double bad : {std::numeric_limits<double>::quiet_NaN(), inf, -inf}) {
    for (int i = 0; i < 7; ++i) {
      RawSample r = raw_at(25.0, Eigen::Vector3d(0.1, -0.2, 0.3), Eigen::Vector3d(1, 2, 9.8));
      if (i == 0)
        r.t_s = bad;
      else if (i < 4)
        r.gyro[i - 1] = bad;
      else
        r.accel[i - 4] = bad;
      EXPECT_NE(cal.apply(r).flags & kNonFinite, 0u) << "value " << i << " = " << bad;
    }
  }
  const double big = std::numeric_limits<double>::max() / 8.0;
  RawSample r = raw_at(25.0, Eigen::Vector3d(big, -big, -0.0), Eigen::Vector3d(big, big, -big));
  r.t_s = -big;
  EXPECT_EQ(cal.apply(r).flags & kNonFinite, 0u);
}

TEST(Calibration, RejectsBadTablesInWords) {
  CalibrationTable t;
  EXPECT_NE(t.set_points({}).find("no temperature points"), std::string::npos);
  EXPECT_NE(t.set_points({point(25, 1, 0, 1, 0), point(25, 2, 0, 2, 0)}).find("same temperature"),
            std::string::npos);
  EXPECT_NE(t.set_points({point(25, 0.0, 0, 1, 0)}).find("gyro scale matrix is singular"),
            std::string::npos);
  EXPECT_NE(t.set_points({point(25, 1, std::nan(""), 1, 0)}).find("non-finite"), std::string::npos);
  // A failed set_points leaves the table as it was (the default identity point).
  ASSERT_EQ(t.points().size(), 1u);
  EXPECT_EQ(t.points()[0].gyro_scale, Eigen::Matrix3d::Identity());
}

TEST(Calibration, UnitConversion) {
  constexpr double kDegPerRad = 180.0 / 3.14159265358979323846;
  Calibrator cal(CalibrationTable::unit_conversion(kDegPerRad, 1.0 / 9.81));
  const ImuSample s =
      cal.apply(raw_at(25.0, Eigen::Vector3d(90.0, 0, 0), Eigen::Vector3d(0, 0, 1.0)));
  EXPECT_NEAR(s.omega_b.x(), 3.14159265358979323846 / 2, 1e-12);
  EXPECT_NEAR(s.f_b.z(), 9.81, 1e-12);
}

}  // namespace
}  // namespace gaitd::est
