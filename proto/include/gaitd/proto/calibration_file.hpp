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

#include <filesystem>
#include <string>
#include <string_view>

#include "gaitd/estimator/calibration.hpp"
#include "gaitd/proto/errors.hpp"

namespace gaitd::proto {

inline constexpr std::string_view kCalibrationFormat = "gaitd-calibration";
inline constexpr int kCalibrationVersion = 1;

// The free-text fields of a calibration file; all optional (empty = left out).
struct CalibrationMeta {
  std::string sensor;           // which sensor the file belongs to
  std::string description;      // how and when it was calibrated
  std::string gyro_unit_note;   // the raw gyro unit, e.g. "V" or "LSB"
  std::string accel_unit_note;  // the raw accelerometer unit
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
// in the diagonal form.
std::string write_calibration_json(const est::CalibrationTable& table,
                                   const CalibrationMeta& meta = {});

// Writes write_calibration_json(table, meta) to path; throws ConfigError when it cannot.
void save_calibration_file(const std::filesystem::path& path, const est::CalibrationTable& table,
                           const CalibrationMeta& meta = {});

}  // namespace gaitd::proto
