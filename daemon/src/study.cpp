#include "study.hpp"

#include <algorithm>
#include <atomic>
#include <cmath>
#include <cstdio>
#include <mutex>
#include <ostream>
#include <sstream>
#include <stdexcept>
#include <thread>

namespace gaitd::study {
namespace {

namespace sim = est::sim;

constexpr double kRefTempC = 25.0;  // T_ref of §2.4

struct MethodInfo {
  Method m;
  const char* name;
};
constexpr MethodInfo kMethods[] = {
    {Method::kPaper, "paper"}, {Method::kGaitd, "gaitd"},  {Method::kTable5, "a5"},
    {Method::kTable3, "a3"},   {Method::kStanceBias, "b"}, {Method::kStanceBiasGain, "b+"},
    {Method::kBoth5, "c5"},    {Method::kBoth3, "c3"},
};

bool uses_table5(Method m) {
  return m == Method::kTable5 || m == Method::kBoth5;
}
bool uses_table3(Method m) {
  return m == Method::kTable3 || m == Method::kBoth3;
}
bool uses_stance_bias(Method m) {
  return m == Method::kStanceBias || m == Method::kStanceBiasGain || m == Method::kBoth5 ||
         m == Method::kBoth3;
}
bool set1_only(Method m) {
  return m == Method::kStanceBias || m == Method::kStanceBiasGain;
}

// Mean and sample SD.
void mean_sd(const std::vector<double>& x, double* mean, double* sd) {
  *mean = 0.0;
  *sd = 0.0;
  if (x.empty())
    return;
  double s = 0.0;
  for (const double v : x)
    s += v;
  *mean = s / static_cast<double>(x.size());
  if (x.size() < 2)
    return;
  double q = 0.0;
  for (const double v : x)
    q += (v - *mean) * (v - *mean);
  *sd = std::sqrt(q / static_cast<double>(x.size() - 1));
}

// Six significant digits: the runs' spread is far larger than that.
std::string fmt_num(double x) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.6g", x == 0.0 ? 0.0 : x);
  return buf;
}

}  // namespace

const char* method_name(Method m) {
  for (const MethodInfo& i : kMethods) {
    if (i.m == m)
      return i.name;
  }
  return "?";
}

bool parse_method(const std::string& s, Method* out) {
  for (const MethodInfo& i : kMethods) {
    if (s == i.name) {
      *out = i.m;
      return true;
    }
  }
  return false;
}

bool runs_sets(Method m) {
  return m == Method::kPaper || m == Method::kGaitd;
}

est::EstimatorSettings estimator_settings(const Variant& v, double rate_hz) {
  est::EstimatorSettings s;
  s.rate_hz = rate_hz;
  s.slerp = v.slerp;
  s.cycles_per_update = v.cycles;
  s.emit_trajectory = true;
  // The walk is straight and its heading known, as the paper assumes ("the yaw angle was
  // estimated to be zero"): every alignment sets the heading to zero and the end reference is
  // the start attitude, so that RMSE_θ does not carry the heading drift that no accelerometer
  // observes (without SLERP it would add up from stride to stride).
  s.end_reference = est::EndReference::kStartAttitude;
  s.zero_heading = true;
  s.detector = est::DetectorKind::kGyro;
  // The simulated foot-flats are truly still, so the paper's alignment (the mean specific
  // force) is exact there; gaitd's tracked alignment, made for real feet that roll on the
  // ground, carries the attitude through the foot-flat with the gyro and needs it calibrated:
  // it is used where the calibration is right at every temperature (a, c).
  // Likewise gaitd's default SLERP weight trusts a calibrated gyro over the end tilt; where
  // the calibration is wrong at the run's temperature the paper's full SLERP is used.
  // So does its long end window (null velocity and the end tilt 0.3 s into the foot-flat, for
  // real feet that still move as they land): where the gyro is biased, the integration ends
  // at the foot-flat's confirmation, as the paper's does at its detection.
  if (!uses_table5(v.method) && !uses_table3(v.method)) {
    s.stance_alignment = est::StanceAlignment::kMean;
    s.end_tilt_sd_rad = 0.0;
    s.end_still_s = s.min_still_s;
  }
  if (v.method == Method::kPaper) {
    s.midpoint_rate = false;  // eq. (3) as written: ω_k held over [t_k, t_k+1]
    s.preroll_s = 0.0;
    s.settle_s = 0.0;
    s.rest_bias = false;  // gaitd's; the simulated walk has no rest for it anyway
  }
  if (v.method == Method::kBoth5 || v.method == Method::kBoth3)
    s.detector = est::DetectorKind::kShoe;
  s.stance_bias = uses_stance_bias(v.method);
  s.stance_accel_gain = v.method == Method::kStanceBiasGain;
  return s;
}

est::CalibrationTable calibration(const Variant& v, const sim::SensorModel& model, double temp_c) {
  if (uses_table5(v.method))
    return model.table({15.0, 20.0, 25.0, 30.0, 35.0});
  if (uses_table3(v.method))
    return model.table({15.0, 25.0, 35.0});
  // The paper's sets (§3); kStanceBias is calibrated as set 1.
  const int set = runs_sets(v.method) ? v.set : 1;
  const double gyro_t = set == 3 ? temp_c : kRefTempC;
  const double accel_t = set == 2 ? temp_c : kRefTempC;
  est::CalibrationTable t;
  const std::string err = t.set_points({model.mixed_point(gyro_t, accel_t)});
  if (!err.empty())
    throw std::logic_error("study calibration: " + err);
  return t;
}

std::string calibration_name(const Variant& v) {
  if (uses_table5(v.method))
    return "table15-20-25-30-35";
  if (uses_table3(v.method))
    return "table15-25-35";
  switch (runs_sets(v.method) ? v.set : 1) {
    case 2:
      return "gyro25C+accelT";
    case 3:
      return "gyroT+accel25C";
    default:
      return "25C";
  }
}

std::string GridSettings::validate() const {
  std::ostringstream o;
  if (methods.empty())
    o << "no method\n";
  if (imus.empty())
    o << "no IMU\n";
  if (temps_c.empty())
    o << "no temperature\n";
  for (const double t : temps_c) {
    if (!std::isfinite(t) || t < -40.0 || t > 85.0) {
      o << "temperature " << t << " degC is outside -40..85\n";
    }
  }
  if (slerp.empty())
    o << "neither SLERP nor NO-SLERP\n";
  if (cycles.empty())
    o << "no cycle count\n";
  for (const int c : cycles) {
    if (c != 1 && c != 2)
      o << "cycles must be 1 or 2, not " << c << '\n';
  }
  if (runs < 1)
    o << "runs must be >= 1\n";
  sim::TrajectorySettings ts;
  ts.rate_hz = rate_hz;
  ts.duration_s = duration_s;
  if (const std::string e = ts.validate(); !e.empty())
    o << e << '\n';
  std::string s = o.str();
  if (!s.empty())
    s.pop_back();
  return s;
}

std::vector<Variant> GridSettings::variants() const {
  std::vector<Variant> out;
  for (const Method m : methods) {
    std::vector<int> sets{0};
    if (runs_sets(m))
      sets = {1, 2, 3};
    else if (set1_only(m))
      sets = {1};
    for (const int set : sets) {
      for (const bool sl : slerp) {
        for (const int c : cycles)
          out.push_back({m, set, sl, c});
      }
    }
  }
  return out;
}

RunResult run_one(const Variant& v, const sim::SensorModel& model, const sim::Recording& rec,
                  double temp_c, double rate_hz) {
  est::StrideEstimator est(estimator_settings(v, rate_hz));
  est.set_early(false);  // the study scores the trajectory; the strides are the same without
  est::Calibrator cal(calibration(v, model, temp_c));
  std::vector<est::TrajectoryPoint> traj;
  traj.reserve(rec.raw.size());
  for (const est::RawSample& r : rec.raw) {
    const est::StrideEstimator::Output o =
        est.feed_with([&](est::ImuSample& s) { cal.apply(r, s); });
    traj.insert(traj.end(), o.trajectory.begin(), o.trajectory.end());
  }
  const est::StrideEstimator::Output o = est.finish();
  traj.insert(traj.end(), o.trajectory.begin(), o.trajectory.end());
  const sim::Metrics m = sim::evaluate(rec.truth, traj);
  RunResult r;
  r.has_estimate = m.n_attitude > 0 && m.n_position > 0;
  r.rmse_theta_deg = m.rmse_theta_rad / sim::kDeg;
  r.rmse_d_cm = m.rmse_d_m * 100.0;
  r.strides = est.counters().strides;
  r.invalid_strides = est.counters().invalid_strides;
  return r;
}

std::vector<Cell> run_grid(const GridSettings& g,
                           const std::function<void(std::size_t, std::size_t)>& progress) {
  if (const std::string e = g.validate(); !e.empty())
    throw std::invalid_argument("study grid: " + e);
  const std::vector<Variant> variants = g.variants();
  const std::size_t nv = variants.size();
  const std::size_t nt = g.temps_c.size();
  const auto nr = static_cast<std::size_t>(g.runs);
  const std::size_t units = g.imus.size() * nt * nr;  // one recording each

  sim::TrajectorySettings ts;
  ts.rate_hz = g.rate_hz;
  ts.duration_s = g.duration_s;
  const sim::Trajectory traj(ts);

  // results[(unit) * nv + variant], unit = (imu * nt + temp) * nr + run.
  std::vector<RunResult> results(units * nv);
  std::atomic<std::size_t> next{0};
  std::mutex progress_mutex;
  std::size_t done = 0;
  auto worker = [&] {
    for (;;) {
      const std::size_t u = next.fetch_add(1);
      if (u >= units)
        return;
      const std::size_t run = u % nr;
      const std::size_t ti = (u / nr) % nt;
      const std::size_t ii = u / (nr * nt);
      const sim::SensorModel model(sim::SensorModelSettings::quality(g.imus[ii]));
      const double temp = g.temps_c[ti];
      const sim::Recording rec = sim::simulate(traj, model, temp, g.seed + run);
      for (std::size_t vi = 0; vi < nv; ++vi)
        results[u * nv + vi] = run_one(variants[vi], model, rec, temp, g.rate_hz);
      if (progress) {
        const std::lock_guard<std::mutex> lock(progress_mutex);
        progress(++done, units);
      }
    }
  };
  unsigned threads = g.threads != 0 ? g.threads : std::max(1u, std::thread::hardware_concurrency());
  threads = static_cast<unsigned>(std::min<std::size_t>(threads, units));
  std::vector<std::thread> pool;
  for (unsigned i = 1; i < threads; ++i)
    pool.emplace_back(worker);
  worker();
  for (std::thread& t : pool)
    t.join();

  std::vector<Cell> cells;
  cells.reserve(g.imus.size() * nt * nv);
  for (std::size_t ii = 0; ii < g.imus.size(); ++ii) {
    for (std::size_t ti = 0; ti < nt; ++ti) {
      for (std::size_t vi = 0; vi < nv; ++vi) {
        Cell c;
        c.variant = variants[vi];
        c.imu = g.imus[ii];
        c.temp_c = g.temps_c[ti];
        c.runs = g.runs;
        c.seed_first = g.seed;
        c.seed_last = g.seed + nr - 1;
        std::vector<double> th, d, st, inv;
        for (std::size_t r = 0; r < nr; ++r) {
          const RunResult& rr = results[((ii * nt + ti) * nr + r) * nv + vi];
          c.per_run.push_back(rr);
          st.push_back(static_cast<double>(rr.strides));
          inv.push_back(static_cast<double>(rr.invalid_strides));
          if (!rr.has_estimate) {
            ++c.runs_without_estimate;
            continue;
          }
          th.push_back(rr.rmse_theta_deg);
          d.push_back(rr.rmse_d_cm);
        }
        mean_sd(th, &c.theta_mean_deg, &c.theta_sd_deg);
        mean_sd(d, &c.d_mean_cm, &c.d_sd_cm);
        double unused = 0.0;
        mean_sd(st, &c.strides_mean, &unused);
        mean_sd(inv, &c.invalid_mean, &unused);
        cells.push_back(std::move(c));
      }
    }
  }
  return cells;
}

void write_cells_csv(std::ostream& out, const GridSettings& g, const std::vector<Cell>& cells,
                     const std::string& comment) {
  std::istringstream lines(comment);
  for (std::string l; std::getline(lines, l);)
    out << "# " << l << '\n';
  out << "method,set,calibration,detector,stance_bias,slerp,cycles,imu,sigma_g_dps,sigma_a_mg,"
         "temp_c,rate_hz,duration_s,runs,seed_first,seed_last,rmse_theta_mean_deg,"
         "rmse_theta_sd_deg,rmse_d_mean_cm,rmse_d_sd_cm,strides_mean,invalid_strides_mean,"
         "runs_without_estimate\n";
  for (const Cell& c : cells) {
    const est::EstimatorSettings es = estimator_settings(c.variant, g.rate_hz);
    const sim::SensorModelSettings ms = sim::SensorModelSettings::quality(c.imu);
    out << method_name(c.variant.method) << ',' << c.variant.set << ','
        << calibration_name(c.variant) << ','
        << (es.detector == est::DetectorKind::kShoe ? "shoe" : "gyro") << ','
        << (es.stance_bias ? 1 : 0) << ',' << (c.variant.slerp ? 1 : 0) << ',' << c.variant.cycles
        << ',' << sim::quality_name(c.imu) << ',' << fmt_num(ms.sigma_g_dps) << ','
        << fmt_num(ms.sigma_a_mg) << ',' << fmt_num(c.temp_c) << ',' << fmt_num(g.rate_hz) << ','
        << fmt_num(g.duration_s) << ',' << c.runs << ',' << c.seed_first << ',' << c.seed_last
        << ',' << fmt_num(c.theta_mean_deg) << ',' << fmt_num(c.theta_sd_deg) << ','
        << fmt_num(c.d_mean_cm) << ',' << fmt_num(c.d_sd_cm) << ',' << fmt_num(c.strides_mean)
        << ',' << fmt_num(c.invalid_mean) << ',' << c.runs_without_estimate << '\n';
  }
}

void write_runs_csv(std::ostream& out, const std::vector<Cell>& cells) {
  out << "method,set,slerp,cycles,imu,temp_c,run,seed,rmse_theta_deg,rmse_d_cm,has_estimate,"
         "strides,invalid_strides\n";
  for (const Cell& c : cells) {
    for (std::size_t r = 0; r < c.per_run.size(); ++r) {
      const RunResult& rr = c.per_run[r];
      out << method_name(c.variant.method) << ',' << c.variant.set << ','
          << (c.variant.slerp ? 1 : 0) << ',' << c.variant.cycles << ',' << sim::quality_name(c.imu)
          << ',' << fmt_num(c.temp_c) << ',' << r << ',' << (c.seed_first + r) << ','
          << fmt_num(rr.rmse_theta_deg) << ',' << fmt_num(rr.rmse_d_cm) << ','
          << (rr.has_estimate ? 1 : 0) << ',' << rr.strides << ',' << rr.invalid_strides << '\n';
    }
  }
}

const Cell* find_cell(const std::vector<Cell>& cells, Method m, int set, bool slerp, int cycles,
                      sim::ImuQuality imu, double temp_c) {
  for (const Cell& c : cells) {
    if (c.variant.method == m && c.variant.set == set && c.variant.slerp == slerp &&
        c.variant.cycles == cycles && c.imu == imu && std::abs(c.temp_c - temp_c) < 1e-9) {
      return &c;
    }
  }
  return nullptr;
}

}  // namespace gaitd::study
