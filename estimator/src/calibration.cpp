#include "gaitd/estimator/calibration.hpp"

#include <algorithm>
#include <cmath>
#include <sstream>

namespace gaitd::est {
namespace {

bool finite(const Eigen::Matrix3d& m) {
  return m.allFinite();
}
bool finite(const Eigen::Vector3d& v) {
  return v.allFinite();
}

// Invertible well enough to turn raw values into physical ones.
bool usable_scale(const Eigen::Matrix3d& k) {
  const double d = k.determinant();
  return std::isfinite(d) && std::abs(d) > 1e-12 * std::pow(k.norm(), 3) && std::abs(d) > 0.0;
}

CalibrationPoint lerp(const CalibrationPoint& a, const CalibrationPoint& b, double t) {
  CalibrationPoint p;
  p.temp_c = a.temp_c + t * (b.temp_c - a.temp_c);
  p.gyro_scale = a.gyro_scale + t * (b.gyro_scale - a.gyro_scale);
  p.gyro_bias = a.gyro_bias + t * (b.gyro_bias - a.gyro_bias);
  p.accel_scale = a.accel_scale + t * (b.accel_scale - a.accel_scale);
  p.accel_bias = a.accel_bias + t * (b.accel_bias - a.accel_bias);
  return p;
}

}  // namespace

std::string CalibrationTable::set_points(std::vector<CalibrationPoint> points) {
  if (points.empty())
    return "the calibration table has no temperature points";
  std::sort(points.begin(), points.end(), [](const CalibrationPoint& a, const CalibrationPoint& b) {
    return a.temp_c < b.temp_c;
  });
  std::ostringstream err;
  for (std::size_t i = 0; i < points.size(); ++i) {
    const CalibrationPoint& p = points[i];
    const std::string where = "point at " + std::to_string(p.temp_c) + " °C";
    if (!std::isfinite(p.temp_c))
      err << "a point has a non-finite temperature\n";
    if (!finite(p.gyro_scale) || !finite(p.gyro_bias) || !finite(p.accel_scale) ||
        !finite(p.accel_bias)) {
      err << where << ": non-finite scale or bias\n";
    }
    if (!usable_scale(p.gyro_scale))
      err << where << ": the gyro scale matrix is singular\n";
    if (!usable_scale(p.accel_scale))
      err << where << ": the accel scale matrix is singular\n";
    if (i > 0 && !(points[i - 1].temp_c < p.temp_c)) {
      err << "two points at the same temperature " << p.temp_c << " °C\n";
    }
  }
  std::string msg = err.str();
  if (!msg.empty()) {
    msg.pop_back();  // the last newline
    return msg;
  }
  points_ = std::move(points);
  return {};
}

CalibrationTable CalibrationTable::unit_conversion(double gyro_raw_per_radps,
                                                   double accel_raw_per_mps2) {
  CalibrationPoint p;
  p.gyro_scale = gyro_raw_per_radps * Eigen::Matrix3d::Identity();
  p.accel_scale = accel_raw_per_mps2 * Eigen::Matrix3d::Identity();
  CalibrationTable t;
  t.points_ = {p};
  return t;
}

CalibrationPoint CalibrationTable::at(double temp_c, bool* out_of_range) const {
  const bool below = temp_c < points_.front().temp_c;
  const bool above = temp_c > points_.back().temp_c;
  if (out_of_range != nullptr)
    *out_of_range = below || above;
  // A single point is used at every temperature: the paper's "calibrated at T_ref".
  if (below || points_.size() == 1)
    return points_.front();
  if (above)
    return points_.back();
  // Piecewise-linear interpolation between the neighbouring points.
  auto hi = std::upper_bound(points_.begin(), points_.end(), temp_c,
                             [](double t, const CalibrationPoint& p) { return t < p.temp_c; });
  if (hi == points_.end())
    return points_.back();  // temp_c equals the last point
  const auto lo = hi - 1;
  const double t = (temp_c - lo->temp_c) / (hi->temp_c - lo->temp_c);
  return lerp(*lo, *hi, t);
}

Calibrator::Calibrator(CalibrationTable table)
    : table_(std::move(table)), several_points_(table_.points().size() > 1) {}

void Calibrator::update_cache(double temp_c) {
  bool out_of_range = false;
  const CalibrationPoint p = table_.at(temp_c, &out_of_range);
  gyro_inv_ = p.gyro_scale.inverse();
  gyro_bias_ = p.gyro_bias;
  accel_inv_ = p.accel_scale.inverse();
  accel_bias_ = p.accel_bias;
  cache_temp_c_ = temp_c;
  cache_flags_ = out_of_range && several_points_ ? std::uint32_t{kTempOutOfRange} : 0u;
}

void Calibrator::apply(const RawSample& raw, ImuSample& s) {
  s.t_s = raw.t_s;
  std::uint32_t flags = raw.flags;
  double temp = raw.temp_c;
  // The common case is the cached temperature again (and so a known, finite one).
  if (!(raw.has_temp && temp == cache_temp_c_)) [[unlikely]] {
    if (!raw.has_temp || !std::isfinite(raw.temp_c)) {
      // Without a temperature the table is used at its reference temperature (25 °C, clamped).
      temp = std::clamp(25.0, table_.min_temp_c(), table_.max_temp_c());
      if (several_points_)
        flags |= kTempUnknown;
    }
    if (temp != cache_temp_c_)  // a NaN cache (none yet) too
      update_cache(temp);
  }
  flags |= cache_flags_;
  s.temp_c = temp;
  // Inverse of eq. (10): ω = K_g^-1 (v_g - o_g), a = K_a^-1 (v_a - o_a).
  s.omega_b = gyro_inv_ * (raw.gyro - gyro_bias_);
  s.f_b = accel_inv_ * (raw.accel - accel_bias_);
  // x·0 is 0 for a finite x and NaN for an infinity or a NaN, so the sum is NaN exactly when
  // one of the seven is not finite: one test instead of seven (IEEE arithmetic, as everywhere
  // in the estimator: no -ffast-math, which would take x·0 for 0).
  const double zero = raw.t_s * 0.0 + ((s.omega_b * 0.0).sum() + (s.f_b * 0.0).sum());
  if (zero != zero)
    flags |= kNonFinite;
  s.flags = flags;
}

}  // namespace gaitd::est
