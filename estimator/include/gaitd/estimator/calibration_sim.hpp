// A simulated calibration session from the paper's thermal sensor model (simulation.hpp,
// SensorModel: eq. 10 with bias and scale against temperature, Fig. 3): what a lab records to
// build a calibration table, with the exact answer known (SensorModel::true_point).
//
// One procedure, at each temperature:
//   still z up; known rotations about x, y and z (rotation_deg each, returning to z up, with
//   a still period after each); then the unit set down in turn with +x, +y, −x, −y, −z up
//   (90° moves), and, with tilted, in four tilted orientations (gravity along (1,1,0),
//   (1,0,1), (0,1,1), (1,−1,−1) normalised, which make the axis-misalignment terms of the
//   ellipsoid fit observable). Every still period lasts still_s, every move move_s, every
//   rotation rotation_s. Moves and rotations follow the minimum-jerk profile
//   s(τ) = 10τ³ − 15τ⁴ + 6τ⁵ about a fixed body axis, so ω_b = ṡ φ exactly and ∫ω dt = φ.
//   A still period reads f_b = A g_r (a_r = 0), ω = 0.
// Constant temperatures: one recording per temperature. Warming: one recording in which the
// procedure repeats while the temperature rises linearly, warming_step_c per procedure,
// from temps_c.front() to temps_c.back(); the procedure at temps_c.front() + i step is
// centred on that temperature (fit it with --temps and a tolerance of step / 2).
// The noise comes from SensorModel::measure with one std::mt19937_64 seeded with seed for the
// whole session: the same settings give the same data.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "gaitd/estimator/calibration_fit.hpp"
#include "gaitd/estimator/simulation.hpp"
#include "gaitd/estimator/types.hpp"

namespace gaitd::est::sim {

struct CalibrationSessionSettings {
  std::vector<double> temps_c{15.0, 20.0, 25.0, 30.0, 35.0};  // °C
  ImuQuality quality = ImuQuality::kHigh;
  double rate_hz = 200.0;       // Hz
  double still_s = 3.0;         // each still period, s
  double move_s = 1.5;          // each 90° move between orientations, s
  double rotation_s = 2.0;      // each known rotation, s
  double rotation_deg = 360.0;  // angle of the known rotations about x, y, z, °
  bool tilted = true;           // the four tilted orientations too
  bool warming = false;         // one slowly warming recording instead of one per temperature
  double warming_step_c = 0.5;  // warming: temperature rise per procedure, °C
  std::uint64_t seed = 1;
  // Empty when valid; otherwise the problems, in words.
  std::string validate() const;
};

struct CalibrationSession {
  std::vector<std::vector<RawSample>> recordings;  // raw volts with temp_c; counter = index
  std::vector<std::vector<TruthSample>> truth;     // the same length as each recording
  std::vector<double> recording_temps_c;  // the temperature of each recording (warming: NaN)
  // The rotations a user declares for these recordings, in order (for FitSettings).
  std::vector<cal::KnownRotation> rotations;
  // "x:360" ... as gaitd-calibrate's --rotation takes them, in order.
  std::vector<std::string> rotation_args;
  std::size_t orientations_per_procedure = 0;
  std::size_t procedures = 0;  // repetitions of the procedure over all recordings
};

// Throws std::invalid_argument with validate()'s words (or the sensor model's) when invalid.
CalibrationSession simulate_calibration(const CalibrationSessionSettings& s);

}  // namespace gaitd::est::sim
