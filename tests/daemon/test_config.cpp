// gaitd's configuration file: the shipped example, the defaults, every class of error (with
// its key and line), relative paths, mounting.
#include "config.hpp"

#include <gtest/gtest.h>
#include <unistd.h>

#include <cmath>
#include <fstream>
#include <optional>
#include <sstream>
#include <string>
#include <vector>

#include "gaitd/estimator/quaternion.hpp"
#include "gaitd/proto/calibration_file.hpp"

namespace gaitd::daemon {
namespace {

namespace fs = std::filesystem;
using proto::ConfigError;

constexpr double kPi = 3.14159265358979323846;

std::string read_text(const fs::path& p) {
  std::ifstream in(p);
  std::ostringstream s;
  s << in.rdbuf();
  return s.str();
}

void write_text(const fs::path& p, const std::string& text) {
  fs::create_directories(p.parent_path());
  std::ofstream(p) << text;
}

// "key = value" (a key of lower-case letters, digits and '_'). (No std::regex: GCC 12
// warns inside it under the sanitizers.)
bool is_key_value(std::string_view s) {
  const std::size_t end = s.find_first_not_of("abcdefghijklmnopqrstuvwxyz0123456789_");
  return end > 0 && end != std::string_view::npos && s.substr(end, 3) == " = ";
}

const fs::path kExample = fs::path(GAITD_SOURCE_DIR) / "systemd" / "gaitd.toml";

// The smallest valid sensor, to append to a [daemon] or [estimator] under test.
constexpr const char* kSimSensor = "[[sensor]]\nname = \"a\"\ntransport = \"sim\"\n";

class ConfigTest : public ::testing::Test {
 protected:
  void SetUp() override {
    const auto* info = ::testing::UnitTest::GetInstance()->current_test_info();
    dir_ = fs::temp_directory_path() /
           ("gaitd-config-" + std::to_string(::getpid()) + "-" + info->name());
    fs::remove_all(dir_);
    fs::create_directories(dir_);
  }
  void TearDown() override { fs::remove_all(dir_); }

  std::string source() const { return (dir_ / "gaitd.toml").string(); }

  Config parse(const std::string& text) const { return parse_config(text, source()); }

  // Parsing text fails with a message at `line` whose detail contains every part.
  void expect_error(const std::string& text, std::size_t line,
                    std::initializer_list<std::string> parts) const {
    SCOPED_TRACE(text);
    try {
      parse(text);
      ADD_FAILURE() << "no error";
    } catch (const ConfigError& e) {
      EXPECT_EQ(e.file(), source());
      EXPECT_EQ(e.line(), line) << e.what();
      for (const std::string& p : parts)
        EXPECT_NE(e.detail().find(p), std::string::npos) << "'" << p << "' not in: " << e.what();
      const std::string prefix = source() + (line ? ":" + std::to_string(line) : "") + ": ";
      EXPECT_EQ(std::string(e.what()).rfind(prefix, 0), 0U) << e.what();
    }
  }

  fs::path dir_;
};

void expect_default_estimator(const est::EstimatorSettings& a, double tol = 0.0) {
  const est::EstimatorSettings d;
  EXPECT_EQ(a.detector, d.detector);
  EXPECT_EQ(a.cycles_per_update, d.cycles_per_update);
  EXPECT_EQ(a.slerp, d.slerp);
  EXPECT_EQ(a.end_reference, d.end_reference);
  EXPECT_EQ(a.gravity_mps2, d.gravity_mps2);
  EXPECT_EQ(a.min_still_s, d.min_still_s);
  EXPECT_EQ(a.settle_s, d.settle_s);
  EXPECT_EQ(a.end_still_s, d.end_still_s);
  EXPECT_EQ(a.early_still_s, d.early_still_s);
  EXPECT_EQ(a.preroll_s, d.preroll_s);
  EXPECT_EQ(a.min_motion_s, d.min_motion_s);
  EXPECT_EQ(a.min_swing_s, d.min_swing_s);
  EXPECT_EQ(a.max_swing_s, d.max_swing_s);
  EXPECT_EQ(a.max_sample_gap_s, d.max_sample_gap_s);
  EXPECT_EQ(a.gap_fill, d.gap_fill);
  EXPECT_EQ(a.min_stride_m, d.min_stride_m);
  EXPECT_EQ(a.shuffle_max_lift_m, d.shuffle_max_lift_m);
  EXPECT_EQ(a.midpoint_rate, d.midpoint_rate);
  EXPECT_EQ(a.emit_trajectory, d.emit_trajectory);
  EXPECT_NEAR(a.gyro_bias_sd_radps, d.gyro_bias_sd_radps, tol);
  EXPECT_NEAR(a.end_tilt_sd_rad, d.end_tilt_sd_rad, tol);
  EXPECT_EQ(a.stance_alignment, d.stance_alignment);
  EXPECT_EQ(a.stance_gravity_tau_s, d.stance_gravity_tau_s);
  EXPECT_EQ(a.stance_bias, d.stance_bias);
  EXPECT_EQ(a.stance_bias_min_s, d.stance_bias_min_s);
  EXPECT_NEAR(a.stance_bias_max_sd_radps, d.stance_bias_max_sd_radps, tol);
  EXPECT_EQ(a.stance_bias_gain, d.stance_bias_gain);
  EXPECT_EQ(a.stance_accel_gain, d.stance_accel_gain);
  EXPECT_EQ(a.rest_bias, d.rest_bias);
  EXPECT_EQ(a.rest_bias_window_s, d.rest_bias_window_s);
  EXPECT_NEAR(a.rest_bias_max_sd_radps, d.rest_bias_max_sd_radps, tol);
  EXPECT_NEAR(a.rest_bias_max_radps, d.rest_bias_max_radps, tol);
  EXPECT_NEAR(a.rest_bias_max_tilt_rad, d.rest_bias_max_tilt_rad, tol);
  EXPECT_EQ(a.zero_heading, d.zero_heading);
  EXPECT_EQ(a.gyro_detector.axis, d.gyro_detector.axis);
  EXPECT_NEAR(a.gyro_detector.still_threshold_radps, d.gyro_detector.still_threshold_radps, tol);
  EXPECT_NEAR(a.gyro_detector.motion_threshold_radps, d.gyro_detector.motion_threshold_radps, tol);
  EXPECT_EQ(a.shoe_detector.window_s, d.shoe_detector.window_s);
  EXPECT_EQ(a.shoe_detector.sigma_accel_mps2, d.shoe_detector.sigma_accel_mps2);
  EXPECT_NEAR(a.shoe_detector.sigma_gyro_radps, d.shoe_detector.sigma_gyro_radps, tol);
  EXPECT_EQ(a.shoe_detector.gamma, d.shoe_detector.gamma);
  EXPECT_EQ(a.shoe_detector.gravity_mps2, d.shoe_detector.gravity_mps2);
  EXPECT_EQ(a.shoe_detector.adaptive, d.shoe_detector.adaptive);
  EXPECT_EQ(a.shoe_detector.adaptive_horizon_s, d.shoe_detector.adaptive_horizon_s);
  EXPECT_EQ(a.shoe_detector.adaptive_factor, d.shoe_detector.adaptive_factor);
}

void expect_default_daemon(const Config& c) {
  const Config d;
  EXPECT_EQ(c.socket_path, d.socket_path);
  EXPECT_EQ(c.socket_mode, 0660U);
  EXPECT_EQ(c.socket_group, d.socket_group);
  EXPECT_EQ(c.store_path, d.store_path);
  EXPECT_EQ(c.record_dir, d.record_dir);
  EXPECT_EQ(c.log_level, d.log_level);
  EXPECT_EQ(c.stale_after_s, d.stale_after_s);
  EXPECT_EQ(c.max_clients, d.max_clients);
  EXPECT_EQ(c.client_queue_bytes, d.client_queue_bytes);
  EXPECT_EQ(c.client_drop_limit, d.client_drop_limit);
  EXPECT_EQ(c.client_idle_timeout_s, d.client_idle_timeout_s);
  EXPECT_EQ(c.watch_rate_max_hz, d.watch_rate_max_hz);
  EXPECT_EQ(c.can_receive_buffer_bytes, d.can_receive_buffer_bytes);
}

void expect_feet(const Config& c) {
  ASSERT_EQ(c.sensors.size(), 2U);
  const SensorConfig d;
  for (int i = 0; i < 2; ++i) {
    const SensorConfig& s = c.sensors[static_cast<std::size_t>(i)];
    EXPECT_EQ(s.name, i == 0 ? "left_foot" : "right_foot");
    EXPECT_EQ(s.transport, Transport::kCan);
    EXPECT_EQ(s.interface, "can0");
    EXPECT_EQ(s.node, i);
    EXPECT_EQ(s.mapping, "");
    EXPECT_FALSE(s.fd);
    EXPECT_EQ(s.protocol, "native");
    EXPECT_EQ(s.rate_hz, d.rate_hz);
    EXPECT_EQ(s.calibration, "");
    EXPECT_FALSE(s.calibration_table.has_value());
    EXPECT_FALSE(s.calibration_ranges.has_value());
    EXPECT_EQ(s.gyro_range_dps, 0.0);
    EXPECT_EQ(s.accel_range_g, 0.0);
    EXPECT_FALSE(s.temp_range_c.has_value());
    EXPECT_TRUE(s.mounting.isApprox(Eigen::Matrix3d::Identity(), 1e-12));
    EXPECT_FALSE(s.record);
  }
}

// ── The shipped example ─────────────────────────────────────────────────────────────────

TEST(ConfigExample, ParsesWithTheDocumentedDefaults) {
  const Config c = load_config(kExample);
  EXPECT_EQ(c.source, kExample.string());
  expect_default_daemon(c);
  expect_default_estimator(c.estimator);
  expect_feet(c);
  EXPECT_EQ(c.sensors[0].line, 152U);  // its [[sensor]] header
}

// Every "#key = value" line of the example, uncommented, gives the same configuration: the
// defaults the example quotes are the real ones and every key it names is known.
TEST_F(ConfigTest, ExampleDefaultsUncommentedAreTheDefaults) {
  const std::string text = read_text(kExample);
  std::string uncommented;
  std::istringstream in(text);
  int n = 0;
  for (std::string line; std::getline(in, line);) {
    if (line.starts_with("#") && is_key_value(std::string_view(line).substr(1))) {
      line.erase(0, 1);
      ++n;
    }
    uncommented += line + "\n";
  }
  EXPECT_EQ(n, 13 + 32 + 3 + 8 + 9);  // [daemon], [estimator], its two tables, left_foot
  const Config c = parse(uncommented);
  expect_default_daemon(c);
  expect_default_estimator(c.estimator, 1e-5);  // deg/s written with 6 digits
  expect_feet(c);
}

// The commented example sensors (uart, replay, sim), uncommented, parse too.
TEST_F(ConfigTest, ExampleCommentedSensorsParse) {
  const std::string text = read_text(kExample);
  std::string out;
  std::istringstream in(text);
  for (std::string line; std::getline(in, line);) {
    const std::string_view rest =
        std::string_view(line).substr(std::min<std::size_t>(2, line.size()));
    const bool code =
        line.starts_with("# ") &&
        (rest.starts_with("[[sensor]]") || rest.starts_with("[sensor.") || is_key_value(rest));
    if (code)
      out += std::string(rest) + "\n";
    else if (line.empty() || line[0] != '#')
      out += line + "\n";
  }
  write_text(dir_ / "recordings" / "walk.csv", "time_s,gyro_x,gyro_y,gyro_z,acc_x,acc_y,acc_z\n");
  write_text(dir_ / "recordings" / "walk.log", "");
  fs::create_directories(dir_ / "calibration");
  proto::save_calibration_file(dir_ / "calibration" / "left_foot.json", est::CalibrationTable{});
  write_text(dir_ / "gaitd.toml", out);

  const Config c = load_config(dir_ / "gaitd.toml");
  ASSERT_EQ(c.sensors.size(), 7U) << out;
  const SensorConfig& uart = c.sensors[2];
  EXPECT_EQ(uart.transport, Transport::kUart);
  EXPECT_EQ(uart.device, "/dev/ttyUSB0");
  EXPECT_EQ(uart.baud, 115200U);
  EXPECT_EQ(uart.protocol, "native");
  const SensorConfig& xsens = c.sensors[3];
  EXPECT_EQ(xsens.protocol, "xbus");
  EXPECT_EQ(xsens.baud, 921600U);
  EXPECT_EQ(xsens.rate_hz, 100.0);
  const SensorConfig& csv = c.sensors[4];
  EXPECT_EQ(csv.transport, Transport::kReplay);
  EXPECT_EQ(csv.format, "csv");
  EXPECT_EQ(csv.file, (dir_ / "recordings" / "walk.csv").string());
  EXPECT_EQ(csv.speed, 1.0);
  EXPECT_NEAR(csv.gyro_raw_per_radps, 180.0 / kPi, 1e-12);
  EXPECT_EQ(csv.accel_raw_per_mps2, 1.0);
  const SensorConfig& dump = c.sensors[5];
  EXPECT_EQ(dump.format, "candump");
  EXPECT_EQ(dump.node, 0);
  EXPECT_EQ(dump.calibration, (dir_ / "calibration" / "left_foot.json").string());
  EXPECT_TRUE(dump.calibration_table.has_value());
  const SensorConfig& sim = c.sensors[6];
  EXPECT_EQ(sim.transport, Transport::kSim);
  const SimConfig d;
  EXPECT_EQ(sim.sim.temp_c, d.temp_c);
  EXPECT_EQ(sim.sim.quality, d.quality);
  EXPECT_EQ(sim.sim.quality_name, d.quality_name);
  EXPECT_EQ(sim.sim.seed, d.seed);
  EXPECT_EQ(sim.sim.stride_length_m, d.stride_length_m);
  EXPECT_EQ(sim.sim.stride_time_s, d.stride_time_s);
  EXPECT_EQ(sim.sim.heading_change_deg, d.heading_change_deg);
  EXPECT_EQ(sim.sim.phase_offset_s, d.phase_offset_s);
  EXPECT_EQ(sim.sim.duration_s, d.duration_s);
  EXPECT_EQ(sim.sim.calibration_temps_c, d.calibration_temps_c);
}

// ── Values ──────────────────────────────────────────────────────────────────────────────

TEST_F(ConfigTest, ReadsEveryDaemonAndEstimatorKey) {
  const Config c = parse(std::string(R"(
[daemon]
socket = "/tmp/g.sock"
socket_mode = 0o640
socket_group = "gait"
store = "/tmp/g.db"
record_dir = "rec"
log_level = "debug"
stale_after_s = 2
max_clients = 3
client_queue_bytes = 8192
client_drop_limit = 5
client_idle_timeout_s = 0
watch_rate_max_hz = 50.0
can_receive_buffer_bytes = 1048576
[estimator]
detector = "gyro"
cycles_per_update = 2
slerp = false
end_reference = "start"
gravity_mps2 = 9.8
min_still_s = 0.1
settle_s = 0.02
early_still_s = 0.12
preroll_s = 0.0
min_motion_s = 0.2
min_swing_s = 0.3
max_swing_s = 3.0
max_sample_gap_s = 0.1
gap_fill = "line"
midpoint_rate = false
[estimator.gyro_detector]
axis = "z"
still_threshold_dps = 30
motion_threshold_dps = 45.0
[estimator.shoe]
window_s = 0.08
sigma_accel_mps2 = 0.5
sigma_gyro_dps = 18.0
gamma = 2.0
)") + kSimSensor);
  EXPECT_EQ(c.socket_path, "/tmp/g.sock");
  EXPECT_EQ(c.socket_mode, 0640U);
  EXPECT_EQ(c.socket_group, "gait");
  EXPECT_EQ(c.store_path, "/tmp/g.db");
  EXPECT_EQ(c.record_dir, (dir_ / "rec").string());
  EXPECT_EQ(c.log_level, "debug");
  EXPECT_EQ(c.stale_after_s, 2.0);
  EXPECT_EQ(c.max_clients, 3U);
  EXPECT_EQ(c.client_queue_bytes, 8192U);
  EXPECT_EQ(c.client_drop_limit, 5U);
  EXPECT_EQ(c.client_idle_timeout_s, 0.0);
  EXPECT_EQ(c.watch_rate_max_hz, 50.0);
  EXPECT_EQ(c.can_receive_buffer_bytes, 1048576U);
  const est::EstimatorSettings& e = c.estimator;
  EXPECT_EQ(e.detector, est::DetectorKind::kGyro);
  EXPECT_EQ(e.cycles_per_update, 2);
  EXPECT_FALSE(e.slerp);
  EXPECT_EQ(e.end_reference, est::EndReference::kStartAttitude);
  EXPECT_EQ(e.gravity_mps2, 9.8);
  EXPECT_EQ(e.shoe_detector.gravity_mps2, 9.8);  // follows [estimator] gravity_mps2
  EXPECT_EQ(e.min_still_s, 0.1);
  EXPECT_EQ(e.gap_fill, est::GapFill::kLine);
  EXPECT_EQ(e.settle_s, 0.02);
  EXPECT_EQ(e.early_still_s, 0.12);
  EXPECT_EQ(e.preroll_s, 0.0);
  EXPECT_EQ(e.min_motion_s, 0.2);
  EXPECT_EQ(e.min_swing_s, 0.3);
  EXPECT_EQ(e.max_swing_s, 3.0);
  EXPECT_EQ(e.max_sample_gap_s, 0.1);
  EXPECT_FALSE(e.midpoint_rate);
  EXPECT_EQ(e.gyro_detector.axis, 2);
  EXPECT_NEAR(e.gyro_detector.still_threshold_radps, 30.0 * kPi / 180.0, 1e-15);
  EXPECT_NEAR(e.gyro_detector.motion_threshold_radps, 45.0 * kPi / 180.0, 1e-15);
  EXPECT_EQ(e.shoe_detector.window_s, 0.08);
  EXPECT_EQ(e.shoe_detector.sigma_accel_mps2, 0.5);
  EXPECT_NEAR(e.shoe_detector.sigma_gyro_radps, 18.0 * kPi / 180.0, 1e-15);
  EXPECT_EQ(e.shoe_detector.gamma, 2.0);
  EXPECT_EQ(c.estimator_for(c.sensors[0]).rate_hz, 200.0);
  EXPECT_EQ(c.sensors[0].line, 41U);
}

TEST_F(ConfigTest, SimKeysAndShoeGravityOfItsOwn) {
  const Config c = parse(R"(
[estimator]
gravity_mps2 = 9.8
[estimator.shoe]
gravity_mps2 = 9.7
[[sensor]]
name = "sim-1"
transport = "sim"
rate_hz = 100
[sensor.sim]
temp_c = 35
quality = "fair"
seed = 42
stride_length_m = 1.2
stride_time_s = 1.1
heading_change_deg = 10
phase_offset_s = 0.66
duration_s = 60
calibration_temps_c = [15, 25.0, 35]
)");
  EXPECT_EQ(c.estimator.shoe_detector.gravity_mps2, 9.7);
  const SensorConfig& s = c.sensors[0];
  EXPECT_EQ(s.rate_hz, 100.0);
  EXPECT_EQ(s.sim.temp_c, 35.0);
  EXPECT_EQ(s.sim.quality, est::sim::ImuQuality::kFair);
  EXPECT_EQ(s.sim.quality_name, "fair");
  EXPECT_EQ(s.sim.seed, 42U);
  EXPECT_EQ(s.sim.stride_length_m, 1.2);
  EXPECT_EQ(s.sim.stride_time_s, 1.1);
  EXPECT_EQ(s.sim.heading_change_deg, 10.0);
  EXPECT_EQ(s.sim.phase_offset_s, 0.66);
  EXPECT_EQ(s.sim.duration_s, 60.0);
  EXPECT_EQ(s.sim.calibration_temps_c, (std::vector<double>{15.0, 25.0, 35.0}));
}

TEST_F(ConfigTest, CsvUnitsGiveConversionFactors) {
  write_text(dir_ / "w.csv", "");
  const Config c = parse(R"(
[estimator]
gravity_mps2 = 9.8
[[sensor]]
name = "w"
transport = "replay"
file = "w.csv"
gyro_unit = "rad/s"
accel_unit = "g"
speed = 0
)");
  EXPECT_EQ(c.sensors[0].gyro_raw_per_radps, 1.0);
  EXPECT_NEAR(c.sensors[0].accel_raw_per_mps2, 1.0 / 9.8, 1e-15);
  EXPECT_EQ(c.sensors[0].speed, 0.0);
  EXPECT_EQ(c.sensors[0].format, "csv");
}

TEST_F(ConfigTest, CanMappingIsLoadedAndRelative) {
  const fs::path shipped = fs::path(GAITD_SOURCE_DIR) / "proto" / "can";
  fs::copy_file(shipped / "xsens-mti600.toml", dir_ / "xsens-mti600.toml");
  fs::copy_file(shipped / "xsens-mti600.dbc", dir_ / "xsens-mti600.dbc");
  const Config c = parse(R"(
[[sensor]]
name = "x"
transport = "can"
interface = "vcan0"
fd = true
mapping = "xsens-mti600.toml"
)");
  EXPECT_EQ(c.sensors[0].mapping, (dir_ / "xsens-mti600.toml").string());
  EXPECT_EQ(c.sensors[0].node, -1);
  EXPECT_EQ(c.sensors[0].protocol, "mapping");
  EXPECT_TRUE(c.sensors[0].fd);
}

// ── Relative paths ──────────────────────────────────────────────────────────────────────

TEST_F(ConfigTest, RelativePathsAreAgainstTheFilesFolder) {
  fs::create_directories(dir_ / "etc" / "cal");
  proto::save_calibration_file(dir_ / "etc" / "cal" / "left.json", est::CalibrationTable{});
  write_text(dir_ / "etc" / "rec" / "walk.log", "");
  const std::string text = R"(
[daemon]
store = "../db/gaitd.db"
[[sensor]]
name = "left"
transport = "replay"
file = "rec/walk.log"
node = 3
calibration = "cal/left.json"
[[sensor]]
name = "abs"
transport = "sim"
calibration = ")" + (dir_ / "etc" / "cal" / "left.json").string() +
                           "\"\n";
  write_text(dir_ / "etc" / "gaitd.toml", text);
  // load_config: against the file's folder, whatever the working directory.
  const Config c = load_config(dir_ / "etc" / "gaitd.toml");
  EXPECT_EQ(c.store_path, (dir_ / "db" / "gaitd.db").string());
  EXPECT_EQ(c.sensors[0].file, (dir_ / "etc" / "rec" / "walk.log").string());
  EXPECT_EQ(c.sensors[0].format, "candump");  // from the extension
  EXPECT_EQ(c.sensors[0].calibration, (dir_ / "etc" / "cal" / "left.json").string());
  ASSERT_TRUE(c.sensors[0].calibration_table.has_value());
  EXPECT_EQ(c.sensors[0].calibration_table->points().size(), 1U);
  EXPECT_EQ(c.sensors[1].calibration, (dir_ / "etc" / "cal" / "left.json").string());
  // parse_config with an explicit folder.
  const Config d = parse_config(text, "inline", dir_ / "etc");
  EXPECT_EQ(d.sensors[0].calibration, (dir_ / "etc" / "cal" / "left.json").string());
  // A relative source name: against the working directory, made absolute (the daemon may
  // change directory later).
  const Config r =
      parse_config(std::string(kSimSensor) + "[daemon]\nstore = \"x.db\"\n", "rel.toml");
  EXPECT_EQ(r.store_path, (fs::current_path() / "x.db").string());
  // ... and from another folder the relative files are not found.
  try {
    parse_config(text, "inline", dir_);
    ADD_FAILURE() << "no error";
  } catch (const ConfigError& e) {
    EXPECT_EQ(e.line(), 7U);
    EXPECT_NE(e.detail().find("sensor[0].file: no such file"), std::string::npos) << e.what();
  }
}

// ── Mounting ────────────────────────────────────────────────────────────────────────────

TEST_F(ConfigTest, MountingFromRollPitchYaw) {
  const Config c = parse(std::string(kSimSensor) + "mounting_rpy_deg = [0, 0, 90]\n" + R"(
[[sensor]]
name = "b"
transport = "sim"
mounting_rpy_deg = [90.0, 0, 0]
[[sensor]]
name = "c"
transport = "sim"
mounting_rpy_deg = [10, 20, 30]
)");
  // Yaw 90°: the unit's x axis is the foot's y axis.
  const Eigen::Vector3d x_b = c.sensors[0].mounting * Eigen::Vector3d::UnitX();
  EXPECT_TRUE(x_b.isApprox(Eigen::Vector3d::UnitY(), 1e-12)) << x_b.transpose();
  // Roll 90°: the unit's y axis is the foot's z axis.
  const Eigen::Vector3d y_b = c.sensors[1].mounting * Eigen::Vector3d::UnitY();
  EXPECT_TRUE(y_b.isApprox(Eigen::Vector3d::UnitZ(), 1e-12)) << y_b.transpose();
  // Z-Y-X order, the estimator's from_euler convention.
  const double d = kPi / 180.0;
  // x_r = Rz Ry Rx x_b for q = from_euler, and x_b = A(q) x_r.
  const Eigen::Matrix3d expected =
      est::attitude_matrix(est::from_euler(10 * d, 20 * d, 30 * d)).transpose();
  EXPECT_TRUE(c.sensors[2].mounting.isApprox(expected, 1e-12)) << c.sensors[2].mounting;
}

TEST_F(ConfigTest, MountingFromMatrixRows) {
  const Config c =
      parse(std::string(kSimSensor) + "mounting = [[0, -1, 0], [1, 0, 0], [0, 0, 1.0]]\n");
  Eigen::Matrix3d m;
  m << 0, -1, 0, 1, 0, 0, 0, 0, 1;
  EXPECT_EQ(c.sensors[0].mounting, m);
}

TEST_F(ConfigTest, MountingErrors) {
  const std::string s = kSimSensor;  // lines 1-3
  expect_error(s + "mounting = [[1, 0, 0], [0, 1, 0], [0, 0, 1.01]]\n", 4,
               {"sensor[0].mounting:", "orthonormal"});
  expect_error(s + "mounting = [[1, 0, 0], [0, 1, 0], [0, 0, -1]]\n", 4,
               {"sensor[0].mounting:", "determinant"});
  expect_error(s + "mounting = [[1, 0, 0], [0, 1, 0]]\n", 4, {"sensor[0].mounting:", "3×3"});
  expect_error(s + "mounting_rpy_deg = [1, 2]\n", 4, {"sensor[0].mounting_rpy_deg:", "3 numbers"});
  expect_error(s + "mounting_rpy_deg = [0, 0, \"x\"]\n", 4,
               {"sensor[0].mounting_rpy_deg[2]: expected a number, got a string"});
  expect_error(s + "mounting_rpy_deg = [0, 0, 0]\nmounting = [[1,0,0],[0,1,0],[0,0,1]]\n", 5,
               {"sensor[0].mounting:", "not both"});
}

// ── Errors, one class at a time ─────────────────────────────────────────────────────────

TEST_F(ConfigTest, SyntaxErrorHasTheLine) {
  expect_error("[daemon]\nlog_level = \"info\"\nsocket = \n", 3, {"TOML syntax error"});
  expect_error(std::string(kSimSensor) + "name = \"b\"\n", 4, {"TOML syntax error"});
}

TEST_F(ConfigTest, UnknownKeysAnywhere) {
  const std::string two = std::string(kSimSensor) +
                          "[[sensor]]\nname = \"b\"\ntransport = \"can\"\n"
                          "interface = \"can0\"\nnod = 1\n";
  expect_error(two, 8, {"sensor[1].nod: unknown key (did you mean \"node\"?)"});
  expect_error("[deamon]\n" + std::string(kSimSensor), 1,
               {"deamon: unknown key (did you mean \"daemon\"?)"});
  expect_error("[daemon]\nmax_client = 3\n" + std::string(kSimSensor), 2,
               {"daemon.max_client: unknown key (did you mean \"max_clients\"?)"});
  expect_error("[estimator.shoe]\nwindow = 0.1\n" + std::string(kSimSensor), 2,
               {"estimator.shoe.window: unknown key (did you mean \"window_s\"?)"});
  expect_error("[estimator]\nzzz = 1\n" + std::string(kSimSensor), 2,
               {"estimator.zzz: unknown key"});
  expect_error(std::string(kSimSensor) + "[sensor.sim]\nseeds = 2\n", 5,
               {"sensor[0].sim.seeds: unknown key (did you mean \"seed\"?)"});
}

TEST_F(ConfigTest, WrongTypes) {
  const std::string s = kSimSensor;
  expect_error("[daemon]\nmax_clients = \"many\"\n" + s, 2,
               {"daemon.max_clients: expected an integer, got a string"});
  expect_error("[daemon]\nstale_after_s = true\n" + s, 2,
               {"daemon.stale_after_s: expected a number, got a boolean"});
  expect_error("[estimator]\nslerp = 1\n" + s, 2,
               {"estimator.slerp: expected a boolean (true or false), got an integer"});
  expect_error("daemon = 3\n" + s, 1, {"daemon: expected a table, got an integer"});
  expect_error("[daemon]\nmax_clients = 2.5\n" + s, 2,
               {"daemon.max_clients: expected an integer, got a floating-point number"});
  expect_error(s + "rate_hz = \"200\"\n", 4, {"sensor[0].rate_hz: expected a number"});
  expect_error("sensor = 1\n", 1, {"sensor: expected an array of tables"});
}

TEST_F(ConfigTest, ValuesOutOfRange) {
  const std::string s = kSimSensor;
  expect_error("[daemon]\nmax_clients = 0\n" + s, 2, {"daemon.max_clients: must be in [1, "});
  expect_error("[daemon]\nstale_after_s = -1\n" + s, 2, {"daemon.stale_after_s: must be > 0"});
  expect_error("[daemon]\nclient_idle_timeout_s = -5\n" + s, 2,
               {"daemon.client_idle_timeout_s: must be >= 0"});
  expect_error("[daemon]\nstale_after_s = nan\n" + s, 2,
               {"daemon.stale_after_s: expected a finite"});
  expect_error("[daemon]\nlog_level = \"verbose\"\n" + s, 2,
               {"daemon.log_level: expected \"trace\" | ", "got \"verbose\""});
  expect_error("[daemon]\nsocket_mode = \"0968\"\n" + s, 2, {"daemon.socket_mode: expected octal"});
  expect_error("[daemon]\nsocket_mode = 660\n" + s, 2,
               {"daemon.socket_mode: write the mode in octal"});
  expect_error("[daemon]\nsocket_mode = \"1777\"\n" + s, 2, {"daemon.socket_mode: ", "0777"});
  expect_error("[daemon]\nsocket = \"/" + std::string(120, 's') + "\"\n" + s, 2,
               {"daemon.socket: ", "longer than a Unix socket path"});
  expect_error("[estimator]\ndetector = \"zupt\"\n" + s, 2,
               {"estimator.detector: expected \"shoe\" | \"gyro\", got \"zupt\""});
  expect_error("[estimator]\ngap_fill = \"spline\"\n" + s, 2,
               {"estimator.gap_fill: expected \"cycle\" | \"line\", got \"spline\""});
  expect_error("[estimator]\ncycles_per_update = 3\n" + s, 2,
               {"estimator.cycles_per_update: must be in [1, 2]"});
  expect_error("[estimator.gyro_detector]\naxis = 1\n" + s, 2,
               {"estimator.gyro_detector.axis: expected a string"});
  expect_error(s + "rate_hz = 0\n", 4, {"sensor[0].rate_hz: must be > 0"});
  expect_error("[[sensor]]\nname = \"has space\"\ntransport = \"sim\"\n", 2,
               {"sensor[0].name: expected 1 to 32 letters"});
  expect_error("[[sensor]]\nname = \"a\"\ntransport = \"usb\"\n", 3,
               {"sensor[0].transport: expected \"can\" | \"uart\" | \"replay\" | \"sim\""});
  expect_error(
      "[[sensor]]\nname = \"a\"\ntransport = \"uart\"\ndevice = \"/dev/x\"\nbaud = 100000\n", 5,
      {"sensor[0].baud: not a standard rate"});
  expect_error(
      "[[sensor]]\nname = \"a\"\ntransport = \"uart\"\ndevice = \"/dev/x\"\n"
      "protocol = \"mavlink\"\n",
      5, {"sensor[0].protocol: expected \"native\" | \"xbus\""});
  expect_error("[[sensor]]\nname = \"a\"\ntransport = \"can\"\ninterface = \"can0\"\nnode = 16\n",
               5, {"sensor[0].node: must be in [0, 15], got 16"});
  expect_error(
      "[[sensor]]\nname = \"a\"\ntransport = \"can\"\n"
      "interface = \"a-very-long-interface\"\nnode = 1\n",
      4, {"sensor[0].interface: ", "longer than 15"});
  expect_error(s + "[sensor.sim]\nquality = \"perfect\"\n", 5,
               {"sensor[0].sim.quality: expected \"noiseless\" | \"high\" | \"fair\""});
  expect_error(s + "[sensor.sim]\nseed = -1\n", 5, {"sensor[0].sim.seed: must be in [0, "});
  expect_error(s + "[sensor.sim]\ncalibration_temps_c = [25, 25]\n", 5,
               {"sensor[0].sim.calibration_temps_c[1]: temperature 25 given twice"});
  expect_error(s + "[sensor.sim]\nstride_time_s = -1\n", 5, {"sensor[0].sim: "});
}

TEST_F(ConfigTest, MissingOrMisplacedKeysPerTransport) {
  // can: interface, and node or mapping (not both)
  expect_error("\n[[sensor]]\nname = \"a\"\ntransport = \"can\"\nnode = 0\n", 2,
               {"sensor[0].interface: missing (required)"});
  expect_error("[[sensor]]\nname = \"a\"\ntransport = \"can\"\ninterface = \"can0\"\n", 1,
               {"sensor[0]: transport = \"can\" needs node", "or mapping"});
  write_text(dir_ / "m.toml", "");
  expect_error(
      "[[sensor]]\nname = \"a\"\ntransport = \"can\"\ninterface = \"can0\"\nnode = 0\n"
      "mapping = \"m.toml\"\n",
      6, {"sensor[0].mapping: give node (native protocol) or mapping, not both"});
  // uart: device; replay: file
  expect_error("[[sensor]]\nname = \"a\"\ntransport = \"uart\"\n", 1,
               {"sensor[0].device: missing (required)"});
  expect_error("[[sensor]]\nname = \"a\"\ntransport = \"replay\"\n", 1,
               {"sensor[0].file: missing (required)"});
  // name and transport everywhere
  expect_error("[[sensor]]\ntransport = \"sim\"\n", 1, {"sensor[0].name: missing (required)"});
  expect_error("[[sensor]]\nname = \"a\"\n", 1, {"sensor[0].transport: missing (required)"});
  // sim needs nothing
  EXPECT_EQ(parse(kSimSensor).sensors.size(), 1U);
  // keys of another transport
  expect_error("[[sensor]]\nname = \"a\"\ntransport = \"uart\"\ndevice = \"/dev/x\"\nnode = 1\n", 5,
               {"sensor[0].node: not used with transport = \"uart\""});
  expect_error(std::string(kSimSensor) + "device = \"/dev/x\"\n", 4,
               {"sensor[0].device: not used with transport = \"sim\""});
  expect_error(
      "[[sensor]]\nname = \"a\"\ntransport = \"can\"\ninterface = \"can0\"\nnode = 1\n"
      "[sensor.sim]\nseed = 2\n",
      6, {"sensor[0].sim: not used with transport = \"can\""});
  write_text(dir_ / "w.csv", "");
  write_text(dir_ / "w.log", "");
  expect_error("[[sensor]]\nname = \"a\"\ntransport = \"replay\"\nfile = \"w.csv\"\nnode = 1\n", 5,
               {"sensor[0].node: not used with format = \"csv\""});
  expect_error("[[sensor]]\nname = \"a\"\ntransport = \"replay\"\nfile = \"w.log\"\n", 1,
               {"sensor[0]: a candump replay needs node"});
  expect_error(
      "[[sensor]]\nname = \"a\"\ntransport = \"replay\"\nfile = \"w.csv\"\n"
      "format = \"candump\"\nnode = 0\ngyro_unit = \"deg/s\"\n",
      7, {"sensor[0].gyro_unit: not used with format = \"candump\""});
  expect_error("[[sensor]]\nname = \"a\"\ntransport = \"replay\"\nfile = \"nope.csv\"\n", 4,
               {"sensor[0].file: no such file: \"" + (dir_ / "nope.csv").string() + "\""});
}

TEST_F(ConfigTest, NoSensors) {
  expect_error("", 0, {"no [[sensor]] configured"});
  expect_error("[daemon]\nlog_level = \"warn\"\n", 0, {"no [[sensor]] configured"});
}

TEST_F(ConfigTest, ClashesBetweenSensors) {
  const std::string can =
      "[[sensor]]\nname = \"a\"\ntransport = \"can\"\ninterface = \"can0\"\n"
      "node = 0\n";  // lines 1-5
  expect_error(can + "[[sensor]]\nname = \"a\"\ntransport = \"sim\"\n", 6,
               {"sensor[1].name: name \"a\" is already used by sensor[0] (\"a\")"});
  expect_error(can +
                   "[[sensor]]\nname = \"b\"\ntransport = \"can\"\ninterface = \"can0\"\n"
                   "node = 0\n",
               6, {"sensor[1].node: node 0 on can0 is already used by sensor[0] (\"a\")"});
  // The same node on another bus is another sensor.
  EXPECT_EQ(parse(can + "[[sensor]]\nname = \"b\"\ntransport = \"can\"\ninterface = \"can1\"\n"
                        "node = 0\n")
                .sensors.size(),
            2U);
  expect_error(can +
                   "[[sensor]]\nname = \"b\"\ntransport = \"can\"\ninterface = \"can0\"\n"
                   "node = 1\nfd = true\n",
               6, {"sensor[1].fd: every sensor on can0 must agree on fd"});
  expect_error(
      "[[sensor]]\nname = \"a\"\ntransport = \"uart\"\ndevice = \"/dev/ttyS0\"\n"
      "[[sensor]]\nname = \"b\"\ntransport = \"uart\"\ndevice = \"/dev/ttyS0\"\n",
      5, {"sensor[1].device: device /dev/ttyS0 is already used by sensor[0] (\"a\")"});
  write_text(dir_ / "w.log", "");
  expect_error(
      "[[sensor]]\nname = \"a\"\ntransport = \"replay\"\nfile = \"w.log\"\nnode = 2\n"
      "[[sensor]]\nname = \"b\"\ntransport = \"replay\"\nfile = \"w.log\"\nnode = 2\n",
      6, {"sensor[1].node: node 2 in ", "w.log is already used by sensor[0]"});
}

TEST_F(ConfigTest, CalibrationFileMissingOrBad) {
  const std::string s = kSimSensor;
  expect_error(s + "calibration = \"cal/none.json\"\n", 4,
               {"sensor[0].calibration: sensor \"a\": no such calibration file: \"" +
                (dir_ / "cal" / "none.json").string() + "\""});
  write_text(dir_ / "bad.json", "{\"format\": \"gaitd-calibration\", \"version\": 7}\n");
  expect_error(s + "calibration = \"bad.json\"\n", 4,
               {"sensor[0].calibration: sensor \"a\": cannot use the calibration file: ",
                (dir_ / "bad.json").string()});
  write_text(dir_ / "w.csv", "");
  proto::save_calibration_file(dir_ / "good.json", est::CalibrationTable{});
  expect_error(
      "[[sensor]]\nname = \"a\"\ntransport = \"replay\"\nfile = \"w.csv\"\n"
      "calibration = \"good.json\"\ngyro_unit = \"rad/s\"\n",
      6, {"sensor[0].gyro_unit: not used with calibration"});
  expect_error(s + "calibration = \"good.json\"\n[sensor.sim]\ncalibration_temps_c = [20, 30]\n", 6,
               {"sensor[0].sim.calibration_temps_c: not used with calibration"});
}

// A calibration file with points at `temps` (identity scales), and ranges when given.
void write_calibration(const fs::path& path, std::initializer_list<double> temps,
                       std::optional<proto::CalibrationRanges> ranges = {}) {
  std::vector<est::CalibrationPoint> points;
  for (double t : temps) {
    est::CalibrationPoint pt;
    pt.temp_c = t;
    points.push_back(pt);
  }
  est::CalibrationTable table;
  ASSERT_EQ(table.set_points(points), "");
  proto::CalibrationMeta meta;
  meta.ranges = ranges;
  fs::create_directories(path.parent_path());
  proto::save_calibration_file(path, table, meta);
}

TEST_F(ConfigTest, DeclaredRangesAndTemperatures) {
  write_calibration(dir_ / "cal.json", {5.0, 25.0, 45.0}, proto::CalibrationRanges{2000.0, 16.0});
  const Config c = parse(std::string(kSimSensor) +
                         "gyro_range_dps = 2000\naccel_range_g = 16.0\n"
                         "temp_range_c = [10, 40.5]\ncalibration = \"cal.json\"\n");
  const SensorConfig& s = c.sensors[0];
  EXPECT_EQ(s.gyro_range_dps, 2000.0);
  EXPECT_EQ(s.accel_range_g, 16.0);
  ASSERT_TRUE(s.temp_range_c.has_value());
  EXPECT_EQ(s.temp_range_c->first, 10.0);
  EXPECT_EQ(s.temp_range_c->second, 40.5);
  ASSERT_TRUE(s.calibration_ranges.has_value());
  EXPECT_EQ(s.calibration_ranges->gyro_dps, 2000.0);
  EXPECT_EQ(s.calibration_ranges->accel_g, 16.0);

  // 0 and [] are "not declared" (the example's commented defaults); any transport has them.
  const Config d =
      parse(std::string(kSimSensor) + "gyro_range_dps = 0\naccel_range_g = 0\ntemp_range_c = []\n");
  EXPECT_EQ(d.sensors[0].gyro_range_dps, 0.0);
  EXPECT_FALSE(d.sensors[0].temp_range_c.has_value());
  EXPECT_EQ(parse("[[sensor]]\nname = \"u\"\ntransport = \"uart\"\ndevice = \"/dev/ttyS0\"\n"
                  "protocol = \"xbus\"\ngyro_range_dps = 450\ntemp_range_c = [-40, 85]\n")
                .sensors[0]
                .gyro_range_dps,
            450.0);
}

TEST_F(ConfigTest, DeclaredRangesWrongValues) {
  const std::string s = kSimSensor;  // lines 1-3
  expect_error(s + "gyro_range_dps = -250\n", 4,
               {"sensor[0].gyro_range_dps: must be >= 0, got -250"});
  expect_error(s + "accel_range_g = \"16g\"\n", 4,
               {"sensor[0].accel_range_g: expected a number, got a string"});
  expect_error(s + "temp_range_c = 25\n", 4,
               {"sensor[0].temp_range_c: expected an array [lo, hi] in °C, got an integer"});
  expect_error(s + "temp_range_c = [10]\n", 4,
               {"sensor[0].temp_range_c: expected 2 numbers [lo, hi] in °C, got 1"});
  expect_error(s + "temp_range_c = [10, 200]\n", 4,
               {"sensor[0].temp_range_c[1]: must be in [-60, 150] °C, got 200"});
  expect_error(s + "temp_range_c = [10, \"hot\"]\n", 4,
               {"sensor[0].temp_range_c[1]: expected a number, got a string"});
  expect_error(s + "temp_range_c = [35, 10]\n", 4,
               {"sensor[0].temp_range_c: the low end must be below the high end, got [35, 10]"});
  expect_error(s + "temp_range_cc = [10, 35]\n", 4,
               {"sensor[0].temp_range_cc: unknown key (did you mean \"temp_range_c\"?)"});
}

// gaitd refuses a calibration file that does not fit the sensor's declared ranges, naming the
// calibration key's line, the file and the declared key.
TEST_F(ConfigTest, CalibrationFileThatDoesNotMatchTheSensor) {
  const std::string s = kSimSensor;  // lines 1-3
  const std::string file = (dir_ / "cal.json").string();
  write_calibration(dir_ / "cal.json", {15.0, 25.0, 35.0}, proto::CalibrationRanges{2000.0, 16.0});
  expect_error(s + "gyro_range_dps = 500\ncalibration = \"cal.json\"\n", 5,
               {"sensor[0].calibration: sensor \"a\": the calibration file \"" + file +
                "\" was made for a gyroscope range of ±2000 °/s, the sensor is declared with "
                "gyro_range_dps = 500 (line 4)"});
  expect_error(s + "calibration = \"cal.json\"\naccel_range_g = 8\n", 4,
               {"sensor[0].calibration: sensor \"a\": the calibration file \"" + file +
                "\" was made for an accelerometer range of ±16 g, the sensor is declared with "
                "accel_range_g = 8 (line 5)"});
  expect_error(s + "temp_range_c = [10, 35]\ncalibration = \"cal.json\"\n", 5,
               {"sensor[0].calibration: sensor \"a\": the calibration file \"" + file +
                "\" does not cover the sensor's temperatures: the table covers 15–35 °C, the "
                "sensor is declared for 10–35 °C (temp_range_c, line 4): the low end, 10–15 °C, "
                "is missing (add points there, or narrow temp_range_c)"});
  expect_error(s + "temp_range_c = [15, 40]\ncalibration = \"cal.json\"\n", 5,
               {"the table covers 15–35 °C, the sensor is declared for 15–40 °C",
                ": the high end, 35–40 °C, is missing"});
  expect_error(
      s + "temp_range_c = [-20, 60]\ncalibration = \"cal.json\"\n", 5,
      {"the sensor is declared for -20–60 °C", ": both ends, -20–15 °C and 35–60 °C, are missing"});
  // gaitd --check reads the file through load_config: the same refusal.
  write_text(dir_ / "gaitd.toml", s + "temp_range_c = [10, 35]\ncalibration = \"cal.json\"\n");
  EXPECT_THROW(load_config(dir_ / "gaitd.toml"), ConfigError);
}

// Where only one side states something, there is nothing to compare: accepted.
TEST_F(ConfigTest, CalibrationChecksNeedBothSides) {
  const std::string s = kSimSensor;
  // The file states ranges, the sensor declares none: accepted, the file's ranges kept.
  write_calibration(dir_ / "ranges.json", {15.0, 35.0}, proto::CalibrationRanges{2000.0, 0.0});
  const Config a = parse(s + "calibration = \"ranges.json\"\n");
  ASSERT_TRUE(a.sensors[0].calibration_ranges.has_value());
  EXPECT_EQ(a.sensors[0].calibration_ranges->gyro_dps, 2000.0);
  // The file states a gyro range only: any declared accelerometer range is accepted.
  EXPECT_NO_THROW(
      parse(s + "gyro_range_dps = 2000.0\naccel_range_g = 4\ncalibration = \"ranges.json\"\n"));
  // A version-1 file (no ranges): any declared range is accepted.
  write_calibration(dir_ / "v1.json", {15.0, 35.0});
  EXPECT_NE(read_text(dir_ / "v1.json").find("\"version\": 1,"), std::string::npos);
  const Config b = parse(s + "gyro_range_dps = 250\ncalibration = \"v1.json\"\n");
  EXPECT_FALSE(b.sensors[0].calibration_ranges.has_value());
  // A single point is used at every temperature: it covers any temp_range_c.
  write_calibration(dir_ / "one.json", {25.0});
  EXPECT_NO_THROW(parse(s + "temp_range_c = [-40, 85]\ncalibration = \"one.json\"\n"));
  // No calibration file: nothing to check.
  EXPECT_NO_THROW(parse(s + "gyro_range_dps = 250\ntemp_range_c = [-40, 85]\n"));
  // The table's ends exactly: covered.
  EXPECT_NO_THROW(parse(s + "temp_range_c = [15, 35]\ncalibration = \"ranges.json\"\n"));
}

TEST_F(ConfigTest, MappingFileThatDoesNotLoad) {
  write_text(dir_ / "m.toml", "format = \"gaitd-can-mapping\"\nversion = 1\n");
  expect_error(
      "[[sensor]]\nname = \"a\"\ntransport = \"can\"\ninterface = \"can0\"\n"
      "mapping = \"m.toml\"\n",
      5,
      {"sensor[0].mapping: sensor \"a\": cannot use the mapping file: ",
       (dir_ / "m.toml").string()});
}

TEST_F(ConfigTest, EstimatorSettingsRejectedByValidate) {
  const std::string s = kSimSensor;
  // A rule between two keys: reported under "estimator", at the key the message names.
  expect_error("[estimator]\nmin_still_s = 0.04\nsettle_s = 0.05\n" + s, 3,
               {"estimator: settle_s must be >= 0 and shorter than min_still_s"});
  expect_error("[estimator]\nmin_swing_s = 3.0\n" + s, 2,
               {"estimator: max_swing_s must be a number greater than min_swing_s"});
  expect_error("[estimator.gyro_detector]\nstill_threshold_dps = 50\n" + s, 1,
               {"estimator: gyro detector motion threshold must be >= the still threshold"});
  // A rule on the sensor's rate: reported under the sensor's rate_hz.
  expect_error("[estimator]\nmax_sample_gap_s = 0.004\n" + s + "rate_hz = 200\n", 6,
               {"sensor[0].rate_hz: the estimator settings do not fit this rate: "
                "max_sample_gap_s is shorter than one sample period"});
  EXPECT_NO_THROW(parse("[estimator]\nmax_sample_gap_s = 0.004\n" + s + "rate_hz = 1000\n"));
}

TEST_F(ConfigTest, LoadConfigOfAMissingFile) {
  try {
    load_config(dir_ / "absent.toml");
    ADD_FAILURE() << "no error";
  } catch (const ConfigError& e) {
    EXPECT_EQ(e.file(), (dir_ / "absent.toml").string());
    EXPECT_EQ(e.line(), 0U);
    EXPECT_NE(e.detail().find("cannot open the configuration file"), std::string::npos);
  }
}

// Whatever the text, the only exception is ConfigError.
TEST_F(ConfigTest, OnlyConfigErrorIsThrown) {
  const std::string base = read_text(kExample);
  int errors = 0;
  for (std::size_t cut = 0; cut < base.size(); cut += 97) {
    std::string text = base.substr(0, cut) + "\x01=[\"" + base.substr(cut);
    try {
      parse(text);
    } catch (const ConfigError&) {
      ++errors;
    }
  }
  EXPECT_GT(errors, 0);
  for (const char* text : {"\xff\xfe", "[[sensor]]\nname = \"\xc3\x28\"\n", "a = 1979-05-27\n",
                           "[[sensor]]\nname = 1\n", "[[sensor]]\n[[sensor]]\n"}) {
    EXPECT_THROW(parse(text), ConfigError) << text;
  }
}

TEST(ConfigTransport, Names) {
  EXPECT_EQ(to_string(Transport::kCan), "can");
  EXPECT_EQ(to_string(Transport::kUart), "uart");
  EXPECT_EQ(to_string(Transport::kReplay), "replay");
  EXPECT_EQ(to_string(Transport::kSim), "sim");
}

}  // namespace
}  // namespace gaitd::daemon
