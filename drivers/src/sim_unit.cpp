#include "gaitd/drivers/sim_unit.hpp"

#include <algorithm>
#include <cmath>

namespace gaitd::drivers {
namespace {

std::int16_t to_counts(double volts, bool* saturated) {
  const double c = std::round(volts / kVoltsPerCount);
  if (c >= 32767.0 || c <= -32768.0)
    *saturated = true;
  return static_cast<std::int16_t>(std::clamp(c, -32768.0, 32767.0));
}

// A calibration point in volts turned into counts: K and o scale by 1 / kVoltsPerCount.
est::CalibrationPoint in_counts(est::CalibrationPoint p) {
  p.gyro_scale /= kVoltsPerCount;
  p.gyro_bias /= kVoltsPerCount;
  p.accel_scale /= kVoltsPerCount;
  p.accel_bias /= kVoltsPerCount;
  return p;
}

}  // namespace

SimUnit::SimUnit(const SimUnitSettings& s)
    : s_(s),
      model_(est::sim::SensorModelSettings::quality(s.quality)),
      rec_(est::sim::simulate(est::sim::Trajectory(s.trajectory), model_, s.temp_c, s.seed)),
      unit_cal_(model_.table({s.temp_c})) {}

proto::NativeUartSample SimUnit::native(std::size_t k) const {
  const est::RawSample& r = rec_.raw[k];
  proto::NativeUartSample n;
  n.counter = static_cast<std::uint16_t>(k & 0xFFFFu);
  n.timestamp_us = static_cast<std::uint32_t>(
      static_cast<std::uint64_t>(std::llround(r.t_s * 1e6)) & 0xFFFFFFFFu);
  bool gsat = false, asat = false;
  for (int i = 0; i < 3; ++i) {
    n.gyro[static_cast<std::size_t>(i)] = to_counts(r.gyro[i], &gsat);
    n.accel[static_cast<std::size_t>(i)] = to_counts(r.accel[i], &asat);
  }
  n.temp_centi_c = static_cast<std::int16_t>(std::lround(s_.temp_c * 100.0));
  n.status = static_cast<std::uint8_t>((gsat ? proto::kNativeUartGyroSaturated : 0) |
                                       (asat ? proto::kNativeUartAccelSaturated : 0));
  return n;
}

est::RawSample SimUnit::counts(std::size_t k) const {
  const proto::NativeUartSample n = native(k);
  est::RawSample r;
  r.t_s = rec_.raw[k].t_s;
  r.counter = n.counter;
  r.has_counter = true;
  r.temp_c = n.temp_centi_c / 100.0;
  r.has_temp = true;
  for (int i = 0; i < 3; ++i) {
    r.gyro[i] = n.gyro[static_cast<std::size_t>(i)];
    r.accel[i] = n.accel[static_cast<std::size_t>(i)];
  }
  if (n.status != 0)
    r.flags |= est::kSaturated;
  return r;
}

est::RawSample SimUnit::physical(std::size_t k) const {
  const est::ImuSample s = unit_cal_.apply(rec_.raw[k]);
  est::RawSample out = rec_.raw[k];
  out.gyro = s.omega_b;
  out.accel = s.f_b;
  return out;
}

est::CalibrationTable SimUnit::counts_table(const std::vector<double>& temps_c) const {
  std::vector<est::CalibrationPoint> pts;
  for (double t : temps_c)
    pts.push_back(in_counts(model_.true_point(t)));
  est::CalibrationTable table;
  const std::string err = table.set_points(std::move(pts));
  if (!err.empty())
    throw std::invalid_argument("simulated calibration: " + err);
  return table;
}

}  // namespace gaitd::drivers
