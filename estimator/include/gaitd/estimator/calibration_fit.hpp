// Building a temperature-indexed calibration table from recordings (gaitd-calibrate).
// Pure (Eigen only, no I/O); data problems are returned as results with a message, never
// thrown. The procedure and the equations are in docs/calibration.md.
//
// Input: one or more raw recordings (RawSample, sensor units, with temperature) of the unit
// held still in at least six orientations (±x, ±y, ±z up), repeated at several temperatures,
// with optional known-angle rotations between still periods.
//
// 1. Still periods (detect_still). For every sample k, the variance of each raw channel over
//    a centred window of window_s is summed over the three axes, separately for the gyro
//    (s_g) and the accelerometer (s_a). The data's own noise floor is a low quantile
//    (floor_quantile) of s_g and s_a over the recording; a sample is still when both are
//    below threshold_factor × their floor (plus 1e-12 × the channels' mean square, so that
//    noiseless data works). Runs of still samples lasting at least min_duration_s are the
//    still periods. The rule needs at least a floor_quantile fraction of the recording to
//    be still; a rotation at constant rate for longer than the window looks still (each
//    rotation must start and stop, as by hand).
// 2. Temperature points: with requested temperatures, the still periods whose mean
//    temperature is within ± temp_tolerance_c of one; otherwise clusters of the still
//    periods' mean temperatures (a new point at a jump of more than cluster_gap_c or when a
//    point would span more than cluster_span_c). A point is at the mean temperature of the
//    still samples it uses.
// 3. Orientations: within a point, the still periods grouped by the direction of their mean
//    raw accelerometer (centred and normalised by the spread of all still means, so that
//    offsets and unequal gains do not matter), orientation_tolerance_deg apart.
// 4. Accelerometer (fit_gravity_ellipsoid): |K_a⁻¹ (m_j − o_a)| = g for every orientation
//    mean m_j. K_a is determined only up to a rotation (K_a R fits as well); the gauge is a
//    symmetric positive-definite K_a (the frame nearest the raw axes). With 9 or more
//    orientations in general position the full symmetric K_a is fitted (gains and axis
//    misalignment / cross-axis terms); with 6 to 8 (e.g. only ±x, ±y, ±z) a diagonal K_a.
//    A linear least-squares quadric fit gives the start, a Levenberg–Marquardt refinement
//    of the residuals |K_a⁻¹ (m_j − o_a)| − g (weighted by √samples) the result.
// 5. Gyroscope bias o_g: the mean raw gyro of the point's still samples.
// 6. Gyroscope scale: a known rotation is a motion between two consecutive still periods of
//    one recording that start and end in the same orientation (a full turn about any axis, or
//    a turn about the vertical) and whose integrated rate is at least min_rotation_fraction of
//    the median of the orientation-changing moves. The rotations given in FitSettings are
//    one procedure's, in the order they occur; the list repeats over all recordings (so the
//    number found must be a multiple of it), and each rotation must turn about its given
//    axis (the integrated raw rate along θ u, which assumes positive gains). For each, Φ = Σ (v_g −
//    o_g(t)) Δt from rotation_margin_s before the end of the first still period to
//    rotation_margin_s after the start of the next, with o_g(t) interpolated linearly between the
//    two still periods' means (this follows a drifting bias), and Φ = K_g θ u. Rotations about all
//    three axes give the full 3×3 K_g = Φ Xᵀ (X Xᵀ)⁻¹ (X: the columns θ u); otherwise each axis
//    with a rotation gets a diagonal term and the others keep nominal_gyro_scale.
#pragma once

#include <Eigen/Core>
#include <array>
#include <cstddef>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "gaitd/estimator/calibration.hpp"
#include "gaitd/estimator/types.hpp"

namespace gaitd::est::cal {

struct StillSettings {
  double window_s = 0.5;          // centred moving window of the variance, s
  double min_duration_s = 1.0;    // shortest still period kept, s
  double floor_quantile = 0.05;   // the noise floor: this quantile of the window variances
  double threshold_factor = 4.0;  // still while the window variance < factor × floor
};

struct StillPeriod {
  std::size_t recording = 0;  // index into the recordings
  std::size_t begin = 0;      // first sample, index into the recording
  std::size_t end = 0;        // one past the last sample
  double t_begin_s = 0.0;     // time of the first sample, s
  double t_end_s = 0.0;       // time of the last sample, s
  double mean_temp_c = 0.0;   // °C
  double min_temp_c = 0.0;
  double max_temp_c = 0.0;
  Eigen::Vector3d mean_gyro{0, 0, 0};   // raw
  Eigen::Vector3d mean_accel{0, 0, 0};  // raw
  std::size_t samples() const { return end - begin; }
  double t_mid_s() const { return 0.5 * (t_begin_s + t_end_s); }
};

struct StillDetection {
  std::vector<StillPeriod> periods;  // in time order
  double rate_hz = 0.0;              // 1 / the median time step
  double gyro_threshold = 0.0;       // raw², on the window variance summed over the axes
  double accel_threshold = 0.0;      // raw²
  double longest_still_s = 0.0;      // longest run below both thresholds (kept or not), s
  std::string error;                 // empty when the detection could run
};

// Still periods of one recording (rule at the top of this file). Errors: too few samples for
// the window, no usable time stamps, bad settings.
StillDetection detect_still(const std::vector<RawSample>& recording, const StillSettings& s,
                            std::size_t recording_index = 0);

// A rotation of known angle about an axis of the sensor, right-handed.
struct KnownRotation {
  Eigen::Vector3d axis{0, 0, 1};  // unit vector in the sensor frame
  double angle_rad = 0.0;         // rad, may be negative
};

// "x:360", "-y:90", "z:-180" (axis x, y or z with an optional sign; angle in degrees,
// non-zero). Nothing for anything else.
std::optional<KnownRotation> parse_rotation(std::string_view text);

// The gravity ellipsoid fit on orientation means (raw accelerometer).
struct EllipsoidFit {
  Eigen::Matrix3d scale = Eigen::Matrix3d::Identity();  // K_a, raw per m/s², symmetric
  Eigen::Vector3d bias = Eigen::Vector3d::Zero();       // o_a, raw
  bool full = false;      // symmetric K with cross terms (else diagonal)
  double rms_mps2 = 0.0;  // weighted RMS of |K⁻¹(m − o)| − g over the means, m/s²
  int iterations = 0;     // Levenberg–Marquardt iterations
  std::string error;      // empty on success
};

// means: the orientations' mean raw vectors (at least 6); weights: their sample counts (or
// empty: all 1). allow_full: fit the symmetric K when there are ≥ 9 means in general position.
EllipsoidFit fit_gravity_ellipsoid(const std::vector<Eigen::Vector3d>& means,
                                   const std::vector<double>& weights, double g_mps2,
                                   bool allow_full = true);

struct FitSettings {
  StillSettings still;
  double g_mps2 = 9.81;           // local gravity, m/s²
  std::vector<double> temps_c;    // requested points, °C; empty = automatic clustering
  double temp_tolerance_c = 1.0;  // requested: still periods within ± this, °C
  double cluster_gap_c = 1.0;     // automatic: a new point after a jump larger than this, °C
  double cluster_span_c = 3.0;    // automatic: ... or when a point would span more, °C
  double orientation_tolerance_deg = 10.0;
  std::size_t min_orientation_samples = 100;  // still samples each orientation needs
  std::size_t min_orientations = 6;           // below this a point is an error
  std::vector<KnownRotation> rotations;       // one procedure's, in order; repeats
  double rotation_margin_s = 0.5;             // integration reaches this far into the still, s
  double min_rotation_fraction = 0.2;
  // K_g for the axes no rotation measures, raw per rad/s (identity: raw already in rad/s).
  Eigen::Matrix3d nominal_gyro_scale = Eigen::Matrix3d::Identity();
};

// One fitted temperature point. The fields after `point` are those of
// proto::CalibrationPointFit.
struct PointResult {
  CalibrationPoint point;
  std::size_t orientations = 0;        // still orientations used for the accelerometer fit
  std::size_t still_samples = 0;       // samples in the still periods used
  std::size_t rotations = 0;           // known rotations used for the gyro scale
  double accel_rms_mps2 = 0.0;         // RMS of |a| − g over the still samples, calibrated
  double gyro_still_rms_radps = 0.0;   // RMS of |ω| over the still samples, calibrated
  double gyro_rotation_rms_rad = 0.0;  // RMS of |K_g⁻¹ Φ − θ u| over the known rotations
  double temp_spread_c = 0.0;          // max − min temperature of the still samples
  // Not in the file:
  std::size_t still_periods = 0;
  bool accel_full = false;                 // K_a with cross-axis terms (≥ 9 orientations)
  bool gyro_full = false;                  // K_g full 3×3 (rotations about three axes)
  std::array<bool, 3> gyro_axis_fitted{};  // diagonal term from a rotation (else nominal)
};

struct FitResult {
  std::string error;                // empty on success: what is missing, in words
  std::vector<PointResult> points;  // by temperature
  std::vector<std::string> notes;   // things the user should know (not errors)
  std::vector<StillPeriod> still;   // every still period found, recording by recording
  std::size_t rotations_found = 0;  // motions recognised as known rotations
  bool ok() const { return error.empty(); }
  // The table of the points (set_points has checked it; empty table when !ok()).
  CalibrationTable table() const;
};

// Still detection, points, orientations and the fits of every point (see the top of this
// file). Errors (in FitResult::error): no recordings / no samples, samples without a
// temperature, too few samples, no still periods, a requested temperature with no still
// periods, a point with fewer than min_orientations orientations or an orientation with too
// few still samples, rotations found not a multiple of those given or about another axis, and fits
// that fail.
FitResult fit_calibration(const std::vector<std::vector<RawSample>>& recordings,
                          const FitSettings& s);

}  // namespace gaitd::est::cal
