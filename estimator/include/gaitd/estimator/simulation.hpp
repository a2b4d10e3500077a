// The paper's simulation model (Sabatini 2005, §2.3–2.5): a synthetic walking trajectory
// with exact truth, the thermal sensor model of eq. (10), and the performance metrics.
// Pure (Eigen only); the same seed always gives the same data.
#pragma once

#include <Eigen/Core>
#include <cstdint>
#include <random>
#include <string>
#include <vector>

#include "gaitd/estimator/calibration.hpp"
#include "gaitd/estimator/quaternion.hpp"
#include "gaitd/estimator/types.hpp"

namespace gaitd::est::sim {

constexpr double kPi = 3.14159265358979323846;
constexpr double kDeg = kPi / 180.0;

// Gait phase of a truth sample.
enum class Phase : int {
  kFootFlat = 0,  // foot-flat to heel-off: velocity, acceleration and angular velocity null
  kMotion = 1,    // heel-off, swing, heel-strike up to the next foot-flat
};

struct TrajectorySettings {
  double rate_hz = 200.0;              // Hz
  double duration_s = 30.0;            // s
  double stride_time_s = 1.32;         // D_gait, s
  double stride_length_m = 1.10;       // m
  double relative_stance = 0.63;       // stance / stride time
  double foot_flat_pitch_rad = -30.0 * kDeg;  // pitch during foot-flat
  double heading_change_rad = 0.0;     // yaw change per stride (turning), rad
  double clearance_m = 0.12;           // peak height of the sensor above its foot-flat height
  double phase_offset_s = 0.0;         // time shift of the gait cycle (a second foot)
  std::string validate() const;        // empty when valid
};

// The exact state of the sensor at one instant.
struct TruthSample {
  double t_s = 0.0;
  Quaternion q;                        // from R onto B
  Eigen::Vector3d p_r{0, 0, 0};        // position in R, m
  Eigen::Vector3d v_r{0, 0, 0};        // velocity in R, m/s
  Eigen::Vector3d a_r{0, 0, 0};        // acceleration in R, m/s²
  Eigen::Vector3d omega_b{0, 0, 0};    // angular velocity in B, rad/s
  Eigen::Vector3d f_b{0, 0, 0};        // specific force in B, m/s² (eq. 5 with g = 9.81)
  Phase phase = Phase::kFootFlat;
};

class Trajectory {
 public:
  explicit Trajectory(const TrajectorySettings& s = {});  // throws std::invalid_argument
  const TrajectorySettings& settings() const { return s_; }
  TruthSample at(double t_s) const;       // exact, analytic
  std::vector<TruthSample> samples() const;  // at t = k / rate_hz, k = 0 .. duration*rate
  // Foot-flat onsets (s) within [0, duration]: where the true strides begin and end.
  std::vector<double> foot_flat_onsets() const;

 private:
  TrajectorySettings s_;
};

enum class ImuQuality { kNoiseless, kHigh, kFair };  // §2.4

// Eq. (10) with the paper's thermal model (§2.4, Fig. 3). Raw outputs in volts.
struct SensorModelSettings {
  double ref_temp_c = 25.0;            // T_ref: perfectly calibrated here
  double k_g_v_per_dps = 0.004;        // 4 mV/(°/s) at T_ref
  double k_a_v_per_g = 0.100;          // 100 mV/g at T_ref
  double g_mps2 = 9.81;
  double sigma_g_dps = 0.0;            // white noise, °/s (0.5 high, 2.5 fair)
  double sigma_a_mg = 0.0;             // white noise, mg (1 high, 5 fair)
  static SensorModelSettings quality(ImuQuality q);
};

class SensorModel {
 public:
  explicit SensorModel(const SensorModelSettings& s = {});

  // The thermal model, per axis (identical axes):
  double gyro_bias_dps(double temp_c) const;   // −1.15 ΔT − 0.035 ΔT² °/s: +8 at 15, −15 at 35
  double gyro_scale_v_per_dps(double temp_c) const;   // k_g (1 + 0.005 ΔT): ±5 % over 15–35
  double accel_bias_g(double temp_c) const;    // 2 mg/°C × ΔT
  double accel_scale_v_per_g(double temp_c) const;    // k_a (1 + 0.005 ΔT)

  // The true calibration point at a temperature (K and o converted to SI inputs).
  CalibrationPoint true_point(double temp_c) const;
  // A table with the true points at the given temperatures (one point = calibrated at T).
  CalibrationTable table(const std::vector<double>& temps_c) const;

  // One raw sample from a truth sample at temperature temp_c, noise drawn from rng.
  RawSample measure(const TruthSample& truth, double temp_c, std::mt19937_64& rng) const;

 private:
  SensorModelSettings s_;
};

// A whole simulated recording.
struct Recording {
  std::vector<TruthSample> truth;
  std::vector<RawSample> raw;   // same length; counter = sample index, temp = the run's
};
Recording simulate(const Trajectory& traj, const SensorModel& model, double temp_c,
                   std::uint64_t seed);

// §2.5 metrics over the samples where an estimate exists.
struct Metrics {
  double rmse_theta_rad = 0.0;  // RMS of Δθ = 2 arccos(|Δq0|), Δq = q_t^-1 ⊗ q_est
  double rmse_d_m = 0.0;        // RMS of |p_est - p_true|, each relative to its interval start
  std::size_t n_attitude = 0;
  std::size_t n_position = 0;
};
Metrics evaluate(const std::vector<TruthSample>& truth,
                 const std::vector<TrajectoryPoint>& estimate);

}  // namespace gaitd::est::sim
