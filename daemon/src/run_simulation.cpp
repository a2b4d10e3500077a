#include "run_simulation.hpp"

#include <cmath>
#include <sstream>
#include <stdexcept>
#include <vector>

#include "csv_output.hpp"
#include "file_streams.hpp"
#include "gaitd/estimator/simulation.hpp"
#include "gaitd/proto/calibration_file.hpp"
#include "offline_pipeline.hpp"
#include "settings_check.hpp"

namespace gaitd::offline {
namespace {

namespace sim = est::sim;

sim::Trajectory make_trajectory(const SimulationOptions& m) {
  sim::TrajectorySettings ts;
  ts.rate_hz = m.rate_hz;
  ts.duration_s = m.duration_s;
  ts.heading_change_rad = m.heading_change_deg * sim::kDeg;
  if (const std::string problem = ts.validate(); !problem.empty()) {
    throw UsageError("simulation: " + one_line(problem));
  }
  return sim::Trajectory(ts);
}

est::CalibrationTable calibration_table(const sim::SensorModel& model,
                                        const std::vector<double>& temps_c) {
  try {
    return model.table(temps_c);
  } catch (const std::invalid_argument& e) {
    throw UsageError(std::string("--sim-calibration-temps: ") + e.what());
  }
}

// The metrics, or "n/a" where nothing could be compared (no stride found).
std::string metrics_text(const sim::Metrics& m) {
  std::ostringstream t;
  t << "RMSE_theta ";
  if (m.n_attitude > 0) {
    t << m.rmse_theta_rad / sim::kDeg << " deg";
  } else {
    t << "n/a";
  }
  t << ", RMSE_d ";
  if (m.n_position > 0) {
    t << m.rmse_d_m * 100.0 << " cm";
  } else {
    t << "n/a";
  }
  return t.str();
}

std::string describe(const SimulationOptions& m) {
  std::ostringstream d;
  d << "gaitd-offline --simulate: " << m.duration_s << " s at " << m.rate_hz << " Hz, " << m.temp_c
    << " degC, quality " << m.quality_name << ", seed " << m.seed << ", heading change "
    << m.heading_change_deg << " deg/stride";
  return d.str();
}

std::string temps_text(const std::vector<double>& temps) {
  std::ostringstream t;
  for (std::size_t i = 0; i < temps.size(); ++i)
    t << (i > 0 ? "," : "") << temps[i];
  return t.str();
}

// The optional --sim-write-* files.
void write_side_files(const SimulationOptions& m, const sim::Recording& rec,
                      const est::CalibrationTable& table) {
  const std::string what = describe(m);
  if (!m.write_sensor.empty()) {
    OutputFile f(m.write_sensor, "sensor file");
    SensorCsvWriter w(f.stream(), what + "\nraw outputs of eq. (10) in volts; temp_c in degC");
    for (const est::RawSample& s : rec.raw)
      w.write(s);
    f.close();
  }
  if (!m.write_truth.empty()) {
    OutputFile f(m.write_truth, "truth file");
    TruthCsvWriter w(f.stream(), what +
                                     "\ntrue attitude (from R onto B) and position in R (m); "
                                     "phase 0 = foot-flat, 1 = motion");
    for (const sim::TruthSample& s : rec.truth)
      w.write(s);
    f.close();
  }
  if (!m.write_calibration.empty()) {
    proto::CalibrationMeta meta;
    meta.sensor = "gaitd-offline simulated IMU";
    meta.description = "true calibration points of the simulated sensor model at " +
                       temps_text(m.calibration_temps_c) + " degC (" + what + ")";
    meta.gyro_unit_note = "V";
    meta.accel_unit_note = "V";
    proto::save_calibration_file(m.write_calibration, table, meta);
  }
}

}  // namespace

int run_simulation(const OfflineOptions& o, std::ostream& log) {
  const SimulationOptions& m = o.sim;
  const sim::Trajectory trajectory = make_trajectory(m);
  const sim::SensorModel model(sim::SensorModelSettings::quality(m.quality));
  const sim::Recording rec = sim::simulate(trajectory, model, m.temp_c, m.seed);
  est::CalibrationTable table = calibration_table(model, m.calibration_temps_c);

  est::EstimatorSettings settings = o.settings;
  settings.rate_hz = m.rate_hz;
  check_settings(settings);
  write_side_files(m, rec, table);

  OutputFiles files(o.strides, o.trajectory, o.early);
  std::vector<est::TrajectoryPoint> estimate;
  estimate.reserve(rec.raw.size());
  OfflinePipeline pipeline(settings, std::move(table), files.outputs(&estimate));
  for (const est::RawSample& s : rec.raw)
    pipeline.feed(s);
  pipeline.finish();
  files.close();

  const sim::Metrics metrics = sim::evaluate(rec.truth, estimate);
  std::ostringstream line;
  line << "gaitd-offline: simulated " << m.duration_s << " s at " << m.rate_hz << " Hz, "
       << m.temp_c << " degC, " << m.quality_name << ", calibrated at "
       << temps_text(m.calibration_temps_c) << " degC: " << pipeline.strides() << " strides, "
       << pipeline.valid_strides() << " valid; " << metrics_text(metrics);
  write_summary(log, line.str(), pipeline.counters());
  return 0;
}

}  // namespace gaitd::offline
