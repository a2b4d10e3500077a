// The calibration file: a versioned JSON document with one sensor's temperature-indexed
// calibration, the inverse of eq. (10) (see gaitd/estimator/calibration.hpp). The schema is
// specified in proto/calibration-file.md:
//
//   {"format": "gaitd-calibration", "version": 1, "sensor": "left foot",
//    "points": [{"temp_c": 25.0,
//                "gyro":  {"scale": [229.18, 229.18, 229.18], "bias": [1.5, 1.5, 1.5]},
//                "accel": {"scale": [[0.0102, 0, 0], [0, 0.0102, 0], [0, 0, 0.0102]],
//                          "bias": [1.5, 1.5, 1.5]}}]}
//
// Scales are raw units per rad/s (gyro) and per m/s² (accel), a 3-vector (diagonal) or a
// 3×3 array (rows); biases are raw units.
#pragma once

#include <cstddef>
#include <filesystem>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "gaitd/estimator/calibration.hpp"
#include "gaitd/proto/errors.hpp"

namespace gaitd::proto {

inline constexpr std::string_view kCalibrationFormat = "gaitd-calibration";
// The version written when ranges or fit are present; the reader accepts 1 and 2. A file
// without them is written as version 1 (byte-identical to what version-1 writers produced).
inline constexpr int kCalibrationVersion = 2;

// The unit's measurement ranges the table was made for (full scale, ±); 0 = not stated.
struct CalibrationRanges {
  double gyro_dps = 0.0;  // ± full scale of the gyroscope, °/s
  double accel_g = 0.0;   // ± full scale of the accelerometer, g

  friend bool operator==(const CalibrationRanges&, const CalibrationRanges&) = default;
};

// How well one temperature point was fitted (gaitd-calibrate writes it; gaitd ignores it).
struct CalibrationPointFit {
  std::size_t orientations = 0;   // still orientations used for the accelerometer fit
  std::size_t still_samples = 0;  // samples in the still periods used
  std::size_t rotations = 0;      // known-angle rotations used for the gyro scale (0: not fitted)
  double accel_rms_mps2 = 0.0;    // RMS of |a| − g over the still samples, calibrated
  double gyro_still_rms_radps = 0.0;   // RMS of |ω| over the still samples, calibrated
  double gyro_rotation_rms_rad = 0.0;  // RMS of the angle error over the known rotations
  double temp_spread_c = 0.0;          // max − min temperature of the samples in the point

  friend bool operator==(const CalibrationPointFit&, const CalibrationPointFit&) = default;
};

// The optional fields of a calibration file (empty / absent = left out).
struct CalibrationMeta {
  std::string sensor;           // which sensor the file belongs to
  std::string description;      // how and when it was calibrated
  std::string gyro_unit_note;   // the raw gyro unit, e.g. "V" or "LSB"
  std::string accel_unit_note;  // the raw accelerometer unit
  // Version 2. JSON: top-level "ranges": {"gyro_dps": .., "accel_g": ..}.
  std::optional<CalibrationRanges> ranges;
  // Version 2. Empty, or one per point in temperature order (the order of
  // CalibrationTable::points()); JSON: per point "fit": {...} with every key above. A file
  // gives "fit" on every point or on none.
  std::vector<CalibrationPointFit> fit;

  friend bool operator==(const CalibrationMeta&, const CalibrationMeta&) = default;
};

// Parses a calibration document. source_name names the text in error messages (usually the
// file name). Throws ConfigError, whose message names the source and the key path
// ("cal.json: points[2].gyro.scale: expected 3 numbers or a 3×3 array") or, for a JSON
// syntax error, the line ("cal.json:4: JSON syntax error: ..."). meta, when given, receives
// the free-text fields.
est::CalibrationTable parse_calibration_json(std::string_view text, std::string_view source_name,
                                             CalibrationMeta* meta = nullptr);

// Reads and parses a calibration file; throws ConfigError (also when it cannot be read).
est::CalibrationTable load_calibration_file(const std::filesystem::path& path,
                                            CalibrationMeta* meta = nullptr);

// The document for a table, pretty-printed, ending with a newline. Numbers are written with
// enough digits to be read back exactly; a scale matrix without off-diagonal terms is written
// in the diagonal form. Version 1 when meta has neither ranges nor fit, else version 2 (ranges
// values of 0 are left out). Throws std::invalid_argument when meta.fit is neither empty nor
// one entry per point.
std::string write_calibration_json(const est::CalibrationTable& table,
                                   const CalibrationMeta& meta = {});

// Writes write_calibration_json(table, meta) to path; throws ConfigError when it cannot.
void save_calibration_file(const std::filesystem::path& path, const est::CalibrationTable& table,
                           const CalibrationMeta& meta = {});

}  // namespace gaitd::proto
