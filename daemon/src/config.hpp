// gaitd's configuration: one TOML file (/etc/gaitd/gaitd.toml by default), documented key by
// key in docs/configuration.md, with a complete example in systemd/gaitd.toml.
//
//   [daemon]      socket, store, logging, client limits
//   [estimator]   the stride estimator's settings, shared by every sensor
//   [[sensor]]    one table per sensor: its transport (can, uart, replay, sim) and its keys
//
// Everything is checked when the file is read, so that the daemon fails at start-up with one
// line naming the file, the line and the key ("gaitd.toml:12: sensor[1].node: ...") rather
// than later: unknown keys, wrong types, values out of range, keys missing or not used by a
// sensor's transport, clashes between sensors, calibration and mapping files that do not
// load or (calibration) do not match the sensor's declared ranges and temperatures, estimator
// settings that EstimatorSettings::validate() rejects. Relative paths in the
// file are relative to the file's folder.
#pragma once

#include <Eigen/Core>
#include <cstddef>
#include <cstdint>
#include <filesystem>
#include <optional>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

#include "gaitd/estimator/calibration.hpp"
#include "gaitd/estimator/simulation.hpp"
#include "gaitd/estimator/stride_estimator.hpp"
#include "gaitd/proto/calibration_file.hpp"
#include "gaitd/proto/errors.hpp"

namespace gaitd::daemon {

inline constexpr const char* kDefaultConfigPath = "/etc/gaitd/gaitd.toml";

enum class Transport { kCan, kUart, kReplay, kSim };
std::string_view to_string(Transport t);  // "can", "uart", "replay", "sim"

// transport = "sim": the paper's simulated walk, generated inside gaitd in real time.
struct SimConfig {
  double temp_c = 25.0;  // the unit's temperature during the walk, °C
  est::sim::ImuQuality quality = est::sim::ImuQuality::kNoiseless;
  std::string quality_name = "noiseless";  // noiseless | high | fair
  std::uint64_t seed = 1;                  // noise seed
  double stride_length_m = 1.10;           // m
  double stride_time_s = 1.32;             // s
  double heading_change_deg = 0.0;         // heading change per stride (turning), °
  double phase_offset_s = 0.0;             // delay of the gait cycle (a second foot), s
  double duration_s = 0.0;                 // length of the walk, s; 0 = forever (restarts)
  // The temperatures whose true calibration points form the table gaitd uses when the sensor
  // has no calibration file, °C (25 = calibrated at T_ref only, as in the paper).
  std::vector<double> calibration_temps_c{25.0};
};

struct SensorConfig {
  std::string name;  // [A-Za-z0-9_-]{1,32}, unique
  Transport transport = Transport::kSim;

  // can (and replay of a candump log: node or mapping)
  std::string interface;  // "can0"
  int node = -1;          // native protocol: node id 0..15; -1 with a mapping
  std::string mapping;    // DBC mapping file (proto/can/mappings.md) instead of node; resolved
  bool fd = false;        // CAN FD frames (every sensor of one interface agrees)

  // uart
  std::string device;  // "/dev/ttyUSB0"
  unsigned baud = 115200;

  // uart: "native" | "xbus"; can and candump replay: "native" (node) or "mapping"
  std::string protocol = "native";

  // replay
  std::string file;    // offline CSV or candump -L log; resolved
  std::string format;  // "csv" | "candump" (default from the extension: .log, .candump)
  double speed = 1.0;  // pacing: 1 = real time, 2 = twice as fast, 0 = as fast as possible
  std::string gyro_unit = "deg/s";  // csv without calibration: deg/s | rad/s
  std::string accel_unit = "m/s2";  // csv without calibration: m/s2 | g
  // The same as factors (raw per SI unit, for est::CalibrationTable::unit_conversion); g is
  // the estimator's gravity_mps2.
  double gyro_raw_per_radps = 180.0 / 3.14159265358979323846;
  double accel_raw_per_mps2 = 1.0;

  double rate_hz = 200.0;   // nominal sample rate (the estimator's rate_hz for this sensor), Hz
  std::string calibration;  // calibration file (proto/calibration-file.md), resolved; "" = none
  std::optional<est::CalibrationTable> calibration_table;  // its contents, loaded and checked
  // The file's "ranges" (version 2), when it states them; checked against the declared ones.
  std::optional<proto::CalibrationRanges> calibration_ranges;
  // What the unit is declared to be (0 / absent: not declared). A calibration file that states
  // other ranges, or whose points (more than one) do not cover temp_range_c, is refused.
  double gyro_range_dps = 0.0;                             // ± full scale of the gyroscope, °/s
  double accel_range_g = 0.0;                              // ± full scale of the accelerometer, g
  std::optional<std::pair<double, double>> temp_range_c;   // operating temperature [lo, hi], °C
  Eigen::Matrix3d mounting = Eigen::Matrix3d::Identity();  // x_B = mounting · x_unit
  bool record = false;                                     // write a raw recording of it
  SimConfig sim;                                           // transport = "sim"

  std::size_t line = 0;  // line of its [[sensor]] header, for messages
};

struct Config {
  std::string source;  // the file it was read from (the name given to parse_config)
  std::string socket_path = "/run/gaitd/gaitd.sock";
  unsigned socket_mode = 0660;  // permission bits of the socket
  std::string socket_group;     // group of the socket; "" = the daemon's own group
  std::string store_path = "/var/lib/gaitd/gaitd.db";
  std::string record_dir = "/var/lib/gaitd/recordings";
  std::string log_level = "info";  // trace debug info warn error critical off (spdlog's names)
  double stale_after_s = 0.5;      // a sensor without samples for this long is "stale", s
  std::size_t max_clients = 256;   // connected clients at most
  std::size_t client_queue_bytes = 262144;  // output queued for one client at most, bytes
  std::size_t client_drop_limit = 10000;    // messages dropped for a slow client: disconnected
  // A client that does not watch and has sent no request for this long is closed, s; 0: never.
  double client_idle_timeout_s = 60.0;
  double watch_rate_max_hz = 100.0;  // highest ?WATCH rate a client may ask for, Hz
  // SO_RCVBUF of each CAN socket, bytes; 0: the kernel's default (net.core.rmem_default).
  // The kernel caps it at net.core.rmem_max (gaitd has no capability to pass it).
  std::size_t can_receive_buffer_bytes = 0;
  est::EstimatorSettings estimator;   // rate_hz is per sensor (SensorConfig::rate_hz)
  std::vector<SensorConfig> sensors;  // at least one

  // The estimator's settings for one sensor (its rate_hz filled in).
  est::EstimatorSettings estimator_for(const SensorConfig& s) const;
};

// Reads and checks a configuration file. Throws proto::ConfigError (only), whose message is
// "file:line: key: problem" (no line when the problem has none, e.g. an unreadable file).
Config load_config(const std::filesystem::path& path);

// The same on text; source_name names it in messages. Relative paths in it are resolved
// against base_dir, by default the folder of source_name (made absolute). Files it names
// (calibration, mapping, replay) are read and checked.
Config parse_config(std::string_view text, const std::string& source_name);
Config parse_config(std::string_view text, const std::string& source_name,
                    const std::filesystem::path& base_dir);

}  // namespace gaitd::daemon
