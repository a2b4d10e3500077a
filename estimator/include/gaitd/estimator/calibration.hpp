// Temperature-indexed calibration: the inverse of the sensor model eq. (10).
//
//   v_g = K_g ω + o_g + w_g,   v_a = K_a a + o_a + w_a            (10)
//
// K (scale, 3×3: raw units per rad/s or per m/s²; diagonal in the paper, a full matrix
// also carries cross-axis terms) and o (bias, raw units) are known at a set of temperature
// points. For a sample at temperature T they are interpolated piecewise-linearly between
// the neighbouring points, and the sample is inverted:  ω = K_g(T)^-1 (v_g - o_g(T)),
// a = K_a(T)^-1 (v_a - o_a(T)). Outside the table T is clamped to its ends and the sample is
// flagged kTempOutOfRange. A single-point table is the paper's "calibrated at T_ref" case: it
// is used as it is at every temperature and never flags (the user chose not to index it).
#pragma once

#include <Eigen/Core>
#include <Eigen/LU>
#include <cstdint>
#include <limits>
#include <string>
#include <vector>

#include "gaitd/estimator/types.hpp"

namespace gaitd::est {

struct CalibrationPoint {
  double temp_c = 25.0;                                       // °C
  Eigen::Matrix3d gyro_scale = Eigen::Matrix3d::Identity();   // K_g, raw per rad/s
  Eigen::Vector3d gyro_bias = Eigen::Vector3d::Zero();        // o_g, raw
  Eigen::Matrix3d accel_scale = Eigen::Matrix3d::Identity();  // K_a, raw per m/s²
  Eigen::Vector3d accel_bias = Eigen::Vector3d::Zero();       // o_a, raw
};

// Points sorted by temperature, strictly increasing. Build with make() to have it checked.
class CalibrationTable {
 public:
  CalibrationTable() = default;  // one identity point at 25 °C: raw is already SI

  // Sorts the points; returns an empty string when they are usable, otherwise what is
  // wrong, in words (no points, equal temperatures, a singular scale matrix, non-finite
  // values). On error *this is left unchanged.
  std::string set_points(std::vector<CalibrationPoint> points);

  // A single point with diagonal scales and zero biases: raw values in the given physical
  // units (for example deg/s and g), converted to rad/s and m/s².
  static CalibrationTable unit_conversion(double gyro_raw_per_radps, double accel_raw_per_mps2);

  const std::vector<CalibrationPoint>& points() const { return points_; }
  double min_temp_c() const { return points_.front().temp_c; }
  double max_temp_c() const { return points_.back().temp_c; }

  // The interpolated point at T (clamped); *out_of_range is set when T was outside.
  CalibrationPoint at(double temp_c, bool* out_of_range = nullptr) const;

 private:
  std::vector<CalibrationPoint> points_{CalibrationPoint{}};
};

// Applies a table to raw samples. Caches the inverted matrices for the last temperature,
// since the temperature changes slowly compared with the sample rate.
class Calibrator {
 public:
  explicit Calibrator(CalibrationTable table = {});

  // Never throws. Carries the raw sample's flags over and adds kTempOutOfRange /
  // kTempUnknown (the reference point nearest 25 °C is used when the temperature is unknown)
  // and kNonFinite.
  ImuSample apply(const RawSample& raw) {
    ImuSample s;
    apply(raw, s);
    return s;
  }
  void apply(const RawSample& raw, ImuSample& out);  // the same, into out

  const CalibrationTable& table() const { return table_; }

 private:
  void update_cache(double temp_c);  // for a temperature other than the cached one

  CalibrationTable table_;
  bool several_points_ = false;  // table_ has more than one temperature point
  // The temperature the cache below is for; NaN (equal to none) until the first sample.
  double cache_temp_c_ = std::numeric_limits<double>::quiet_NaN();
  std::uint32_t cache_flags_ = 0;  // kTempOutOfRange when it is outside several points
  Eigen::Matrix3d gyro_inv_ = Eigen::Matrix3d::Identity();
  Eigen::Vector3d gyro_bias_ = Eigen::Vector3d::Zero();
  Eigen::Matrix3d accel_inv_ = Eigen::Matrix3d::Identity();
  Eigen::Vector3d accel_bias_ = Eigen::Vector3d::Zero();
};

}  // namespace gaitd::est
