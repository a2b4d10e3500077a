// Test helper: runs the estimator over a simulated walk (Sabatini 2005 §2.3–2.5).
#pragma once

#include <vector>

#include "gaitd/estimator/calibration.hpp"
#include "gaitd/estimator/simulation.hpp"
#include "gaitd/estimator/stride_estimator.hpp"

namespace gaitd::est::testing {

struct SimRun {
  std::vector<StrideResult> strides;
  std::vector<TrajectoryPoint> trajectory;
  std::vector<EarlyStride> early;
  sim::Metrics metrics;
  EstimatorCounters counters;
  std::vector<double> true_onsets;
};

// A calibration point whose gyro part is true at gyro_temp and accelerometer part true at
// accel_temp: the paper's set 1 (both at 25 °C), set 2 (accel at T) and set 3 (gyro at T).
inline CalibrationTable mixed_table(const sim::SensorModel& m, double gyro_temp,
                                    double accel_temp) {
  CalibrationTable t;
  t.set_points({m.mixed_point(gyro_temp, accel_temp)});
  return t;
}

inline SimRun run_sim(const sim::TrajectorySettings& ts, sim::ImuQuality quality, double temp_c,
                      const CalibrationTable& table, EstimatorSettings es, std::uint64_t seed = 1) {
  const sim::Trajectory traj(ts);
  const sim::SensorModel model(sim::SensorModelSettings::quality(quality));
  const sim::Recording rec = sim::simulate(traj, model, temp_c, seed);
  es.rate_hz = ts.rate_hz;
  es.emit_trajectory = true;
  StrideEstimator est(es);
  Calibrator cal(table);
  SimRun out;
  auto take = [&out](const StrideEstimator::Output& o) {
    out.strides.insert(out.strides.end(), o.strides.begin(), o.strides.end());
    out.trajectory.insert(out.trajectory.end(), o.trajectory.begin(), o.trajectory.end());
    out.early.insert(out.early.end(), o.early.begin(), o.early.end());
  };
  for (const RawSample& r : rec.raw)
    take(est.feed(cal.apply(r)));
  take(est.finish());
  out.metrics = sim::evaluate(rec.truth, out.trajectory);
  out.counters = est.counters();
  out.true_onsets = traj.foot_flat_onsets();
  return out;
}

}  // namespace gaitd::est::testing
