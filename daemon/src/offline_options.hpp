// The command line of gaitd-offline.
#pragma once

#include <cstdint>
#include <optional>
#include <ostream>
#include <stdexcept>
#include <string>
#include <string_view>
#include <vector>

#include "gaitd/estimator/simulation.hpp"
#include "gaitd/estimator/stride_estimator.hpp"
#include "gaitd/proto/column_spec.hpp"
#include "gaitd/proto/recording_format.hpp"

namespace gaitd::offline {

// A command line that cannot be used (exit code 2).
class UsageError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

struct SimulationOptions {
  double duration_s = 30.0;
  double rate_hz = 200.0;
  double temp_c = 25.0;
  est::sim::ImuQuality quality = est::sim::ImuQuality::kNoiseless;
  std::string quality_name = "noiseless";
  std::uint64_t seed = 1;
  double heading_change_deg = 0.0;                // per stride
  std::vector<double> calibration_temps_c{25.0};  // true points forming the table
  std::string write_sensor;                       // paths; empty = not written
  std::string write_truth;
  std::string write_calibration;
};

struct OfflineOptions {
  bool simulate = false;
  std::string input;                // CSV path or "-"
  std::string candump;              // or a candump -L log of CAN frames (a path)
  int node = -1;                    // with candump: gaitd native CAN node id 0..15
  std::string mapping;              // or a DBC mapping file (proto/can/mappings.md)
  double gyro_raw_per_radps = 0.0;  // from --gyro-unit (when no --calibration)
  double accel_raw_per_mps2 = 0.0;  // from --accel-unit (needs the gravity setting)
  std::string gyro_unit = "deg/s";
  std::string accel_unit = "m/s2";
  double rate_hz = 0.0;     // 0: estimate from the time column (candump: see run_candump.hpp)
  std::string calibration;  // calibration file; empty = unit conversion
  std::string strides = "-";
  std::string trajectory;           // empty = not written
  std::string early;                // early estimates (JSON lines); empty = not written
  est::EstimatorSettings settings;  // rate_hz is filled in later
  SimulationOptions sim;
  // How --input is read (docs/offline-csv.md): --format, --sensor (gaitmap), --columns.
  proto::RecordingFormat format = proto::RecordingFormat::kAuto;
  std::string sensor;
  proto::ColumnSpec columns;
  bool gyro_unit_given = false;   // --gyro-unit given: it overrides a lab export's own unit
  bool accel_unit_given = false;  // --accel-unit given: likewise
};

// Raw units per SI unit for the words of --gyro-unit ("deg/s", "rad/s") and --accel-unit
// ("m/s2", "g"; 1 g = gravity_mps2).
double gyro_raw_per_radps(std::string_view unit);
double accel_raw_per_mps2(std::string_view unit, double gravity_mps2);

// Parses the command line. Returns the options to run with, or nothing when the program
// should exit with *exit_code: 0 after --help, 2 after a usage error (message printed on err
// as one line).
std::optional<OfflineOptions> parse_command_line(int argc, const char* const* argv,
                                                 std::ostream& out, std::ostream& err,
                                                 int* exit_code);

}  // namespace gaitd::offline
