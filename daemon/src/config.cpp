#include "config.hpp"

#include <sys/un.h>

#include <toml++/toml.h>
#include <Eigen/Geometry>
#include <algorithm>
#include <array>
#include <cerrno>
#include <cmath>
#include <cstring>
#include <exception>
#include <fstream>
#include <initializer_list>
#include <limits>
#include <map>
#include <span>
#include <sstream>
#include <utility>

#include "gaitd/drivers/socketcan.hpp"
#include "gaitd/estimator/quaternion.hpp"
#include "gaitd/proto/calibration_file.hpp"
#include "gaitd/proto/can_signal_decoder.hpp"
#include "gaitd/proto/native_can.hpp"

namespace gaitd::daemon {
namespace fs = std::filesystem;
using proto::ConfigError;

std::string_view to_string(Transport t) {
  switch (t) {
    case Transport::kCan:
      return "can";
    case Transport::kUart:
      return "uart";
    case Transport::kReplay:
      return "replay";
    case Transport::kSim:
      return "sim";
  }
  return "?";
}

est::EstimatorSettings Config::estimator_for(const SensorConfig& s) const {
  est::EstimatorSettings e = estimator;
  e.rate_hz = s.rate_hz;
  return e;
}

namespace {

constexpr double kPi = 3.14159265358979323846;
constexpr double kDeg = kPi / 180.0;

using Keys = std::span<const std::string_view>;
using Words = std::initializer_list<std::string_view>;

constexpr auto kTopKeys = std::to_array<std::string_view>({"daemon", "estimator", "sensor"});
constexpr auto kDaemonKeys = std::to_array<std::string_view>(
    {"socket", "socket_mode", "socket_group", "store", "record_dir", "log_level", "stale_after_s",
     "max_clients", "client_queue_bytes", "client_drop_limit", "client_idle_timeout_s",
     "watch_rate_max_hz", "can_receive_buffer_bytes"});
constexpr auto kEstimatorKeys = std::to_array<std::string_view>({"detector",
                                                                 "cycles_per_update",
                                                                 "slerp",
                                                                 "end_reference",
                                                                 "gravity_mps2",
                                                                 "min_still_s",
                                                                 "settle_s",
                                                                 "end_still_s",
                                                                 "early_still_s",
                                                                 "preroll_s",
                                                                 "min_motion_s",
                                                                 "min_swing_s",
                                                                 "min_stride_m",
                                                                 "shuffle_max_lift_m",
                                                                 "max_swing_s",
                                                                 "max_sample_gap_s",
                                                                 "gap_fill",
                                                                 "midpoint_rate",
                                                                 "gyro_bias_sd_dps",
                                                                 "end_tilt_sd_deg",
                                                                 "stance_alignment",
                                                                 "stance_gravity_tau_s",
                                                                 "stance_bias",
                                                                 "stance_bias_min_s",
                                                                 "stance_bias_max_sd_dps",
                                                                 "stance_bias_gain",
                                                                 "stance_accel_gain",
                                                                 "rest_bias",
                                                                 "rest_bias_window_s",
                                                                 "rest_bias_max_sd_dps",
                                                                 "rest_bias_max_dps",
                                                                 "rest_bias_max_tilt_deg",
                                                                 "gyro_detector",
                                                                 "shoe"});
constexpr auto kGyroDetectorKeys =
    std::to_array<std::string_view>({"axis", "still_threshold_dps", "motion_threshold_dps"});
constexpr auto kShoeKeys = std::to_array<std::string_view>(
    {"window_s", "sigma_accel_mps2", "sigma_gyro_dps", "gamma", "gravity_mps2", "adaptive",
     "adaptive_horizon_s", "adaptive_factor"});
constexpr auto kSimKeys = std::to_array<std::string_view>(
    {"temp_c", "quality", "seed", "stride_length_m", "stride_time_s", "heading_change_deg",
     "phase_offset_s", "duration_s", "calibration_temps_c"});

// Every key a [[sensor]] may have, and the transports that use it (bits of 1 << Transport;
// 0: all of them).
struct SensorKey {
  std::string_view key;
  unsigned transports;
};
constexpr unsigned bit(Transport t) {
  return 1U << static_cast<unsigned>(t);
}
constexpr std::array<SensorKey, 23> kSensorKeys = {{
    {"name", 0},
    {"transport", 0},
    {"rate_hz", 0},
    {"calibration", 0},
    {"gyro_range_dps", 0},
    {"accel_range_g", 0},
    {"temp_range_c", 0},
    {"mounting_rpy_deg", 0},
    {"mounting", 0},
    {"record", 0},
    {"interface", bit(Transport::kCan)},
    {"node", bit(Transport::kCan) | bit(Transport::kReplay)},
    {"mapping", bit(Transport::kCan) | bit(Transport::kReplay)},
    {"fd", bit(Transport::kCan)},
    {"protocol", bit(Transport::kCan) | bit(Transport::kUart)},
    {"device", bit(Transport::kUart)},
    {"baud", bit(Transport::kUart)},
    {"file", bit(Transport::kReplay)},
    {"format", bit(Transport::kReplay)},
    {"speed", bit(Transport::kReplay) | bit(Transport::kSim)},
    {"gyro_unit", bit(Transport::kReplay)},
    {"accel_unit", bit(Transport::kReplay)},
    {"sim", bit(Transport::kSim)},
}};

// The rates asio::serial_port accepts on Linux (termios B* constants).
constexpr std::array<unsigned, 21> kBaudRates = {
    1200,   2400,   4800,    9600,    19200,   38400,   57600,   115200,  230400,  460800, 500000,
    576000, 921600, 1000000, 1152000, 1500000, 2000000, 2500000, 3000000, 3500000, 4000000};

constexpr auto kLogLevels =
    std::to_array<std::string_view>({"trace", "debug", "info", "warn", "error", "critical", "off"});

std::size_t line_of(const toml::source_region& r) {
  return r.begin.line;
}
std::size_t line_of(const toml::node& n) {
  return line_of(n.source());
}

std::string in_quotes(std::string_view s) {
  return "\"" + std::string(s) + "\"";
}

std::string join(Keys words, std::string_view sep = " | ") {
  std::string out;
  for (std::string_view w : words) {
    if (!out.empty())
      out += sep;
    out += in_quotes(w);
  }
  return out;
}

std::string child(const std::string& path, std::string_view key) {
  return path.empty() ? std::string(key) : path + "." + std::string(key);
}

std::string type_words(toml::node_type t) {
  switch (t) {
    case toml::node_type::string:
      return "a string";
    case toml::node_type::integer:
      return "an integer";
    case toml::node_type::floating_point:
      return "a floating-point number";
    case toml::node_type::boolean:
      return "a boolean";
    case toml::node_type::table:
      return "a table";
    case toml::node_type::array:
      return "an array";
    case toml::node_type::date:
      return "a date";
    case toml::node_type::time:
      return "a time";
    case toml::node_type::date_time:
      return "a date-time";
    case toml::node_type::none:
      break;
  }
  return "nothing";
}

std::size_t edit_distance(std::string_view a, std::string_view b) {
  std::vector<std::size_t> row(b.size() + 1);
  for (std::size_t j = 0; j <= b.size(); ++j)
    row[j] = j;
  for (std::size_t i = 1; i <= a.size(); ++i) {
    std::size_t diag = row[0];
    row[0] = i;
    for (std::size_t j = 1; j <= b.size(); ++j) {
      const std::size_t up = row[j];
      row[j] = std::min({row[j] + 1, row[j - 1] + 1, diag + (a[i - 1] == b[j - 1] ? 0 : 1)});
      diag = up;
    }
  }
  return row[b.size()];
}

// The closest known key, when it is close enough to be a typo; else "".
std::string suggestion(std::string_view key, const std::vector<std::string_view>& known) {
  std::string_view best;
  std::size_t best_d = std::numeric_limits<std::size_t>::max();
  for (std::string_view k : known) {
    const std::size_t d = edit_distance(key, k);
    if (d < best_d) {
      best_d = d;
      best = k;
    }
  }
  const std::size_t limit = std::max<std::size_t>(1, std::min<std::size_t>(3, key.size() / 3));
  return best_d <= limit ? std::string(best) : std::string();
}

bool valid_name(std::string_view s) {
  if (s.empty() || s.size() > 32)
    return false;
  return std::all_of(s.begin(), s.end(), [](char c) {
    return (c >= 'A' && c <= 'Z') || (c >= 'a' && c <= 'z') || (c >= '0' && c <= '9') || c == '_' ||
           c == '-';
  });
}

std::string one_line(std::string text) {
  std::string out;
  std::istringstream in(text);
  for (std::string line; std::getline(in, line);) {
    if (line.empty())
      continue;
    if (!out.empty())
      out += "; ";
    out += line;
  }
  return out;
}

// Reads the document into a Config, naming the line and the key of every problem.
class Reader {
 public:
  Reader(std::string source, fs::path base_dir)
      : source_(std::move(source)), base_(std::move(base_dir)) {}

  Config read(const toml::table& doc) {
    Config c;
    c.source = source_;
    check_keys(doc, "", kTopKeys);
    if (const toml::table* t = opt_table(doc, "", "daemon"))
      read_daemon(*t, c);
    if (const toml::table* t = opt_table(doc, "", "estimator"))
      read_estimator(*t, c.estimator);
    read_sensors(doc, c);
    check_estimator(c);
    return c;
  }

 private:
  [[noreturn]] void fail(std::size_t line, const std::string& key, const std::string& what) const {
    throw ConfigError(source_, line, key.empty() ? what : key + ": " + what);
  }

  void check_keys(const toml::table& t, const std::string& path, Keys allowed) const {
    const std::vector<std::string_view> known(allowed.begin(), allowed.end());
    for (auto&& [key, value] : t) {
      if (std::find(known.begin(), known.end(), key.str()) != known.end())
        continue;
      unknown_key(key, path, known);
    }
  }

  [[noreturn]] void unknown_key(const toml::key& key, const std::string& path,
                                const std::vector<std::string_view>& known) const {
    std::string what = "unknown key";
    if (const std::string s = suggestion(key.str(), known); !s.empty())
      what += " (did you mean " + in_quotes(s) + "?)";
    fail(line_of(key.source()), child(path, key.str()), what);
  }

  [[noreturn]] void wrong_type(const toml::node& n, const std::string& key,
                               const std::string& expected) const {
    fail(line_of(n), key, "expected " + expected + ", got " + type_words(n.type()));
  }

  // ── Typed getters: they leave *out unchanged when the key is absent and return the node
  // (for its line), or nullptr.

  const toml::table* opt_table(const toml::table& t, const std::string& path,
                               std::string_view key) const {
    const toml::node* n = t.get(key);
    if (!n)
      return nullptr;
    const toml::table* sub = n->as_table();
    if (!sub)
      wrong_type(*n, child(path, key), "a table");
    return sub;
  }

  const toml::node* opt_string(const toml::table& t, const std::string& path, std::string_view key,
                               std::string* out) const {
    const toml::node* n = t.get(key);
    if (!n)
      return nullptr;
    const auto* v = n->as_string();
    if (!v)
      wrong_type(*n, child(path, key), "a string");
    *out = v->get();
    return n;
  }

  // A string from a fixed set of words.
  const toml::node* opt_word(const toml::table& t, const std::string& path, std::string_view key,
                             Words words, std::string* out) const {
    return opt_word(t, path, key, Keys(words.begin(), words.size()), out);
  }
  const toml::node* opt_word(const toml::table& t, const std::string& path, std::string_view key,
                             Keys words, std::string* out) const {
    std::string w;
    const toml::node* n = opt_string(t, path, key, &w);
    if (!n)
      return nullptr;
    if (std::find(words.begin(), words.end(), w) == words.end())
      fail(line_of(*n), child(path, key), "expected " + join(words) + ", got " + in_quotes(w));
    *out = w;
    return n;
  }

  const toml::node* opt_bool(const toml::table& t, const std::string& path, std::string_view key,
                             bool* out) const {
    const toml::node* n = t.get(key);
    if (!n)
      return nullptr;
    const auto* v = n->as_boolean();
    if (!v)
      wrong_type(*n, child(path, key), "a boolean (true or false)");
    *out = v->get();
    return n;
  }

  double number_of(const toml::node& n, const std::string& key) const {
    double x = 0.0;
    if (const auto* f = n.as_floating_point()) {
      x = f->get();
    } else if (const auto* i = n.as_integer()) {
      x = static_cast<double>(i->get());
    } else {
      wrong_type(n, key, "a number");
    }
    if (!std::isfinite(x))
      fail(line_of(n), key, "expected a finite number");
    return x;
  }

  enum class Bound { kNone, kPositive, kNonNegative };

  // A number (an integer is taken as one), checked against a lower bound and an optional
  // closed range [lo, hi].
  const toml::node* opt_number(const toml::table& t, const std::string& path, std::string_view key,
                               double* out, Bound bound = Bound::kNone,
                               std::optional<std::pair<double, double>> range = {}) const {
    const toml::node* n = t.get(key);
    if (!n)
      return nullptr;
    const std::string k = child(path, key);
    const double x = number_of(*n, k);
    if (bound == Bound::kPositive && !(x > 0.0))
      fail(line_of(*n), k, "must be > 0, got " + format(x));
    if (bound == Bound::kNonNegative && !(x >= 0.0))
      fail(line_of(*n), k, "must be >= 0, got " + format(x));
    if (range && !(x >= range->first && x <= range->second)) {
      fail(line_of(*n), k,
           "must be in [" + format(range->first) + ", " + format(range->second) + "], got " +
               format(x));
    }
    *out = x;
    return n;
  }

  const toml::node* opt_integer(const toml::table& t, const std::string& path, std::string_view key,
                                std::int64_t lo, std::int64_t hi, std::int64_t* out) const {
    const toml::node* n = t.get(key);
    if (!n)
      return nullptr;
    const auto* v = n->as_integer();
    if (!v)
      wrong_type(*n, child(path, key), "an integer");
    const std::int64_t x = v->get();
    if (x < lo || x > hi) {
      fail(line_of(*n), child(path, key),
           "must be in [" + std::to_string(lo) + ", " + std::to_string(hi) + "], got " +
               std::to_string(x));
    }
    *out = x;
    return n;
  }

  template <class T>
  const toml::node* opt_count(const toml::table& t, const std::string& path, std::string_view key,
                              std::int64_t lo, std::int64_t hi, T* out) const {
    std::int64_t x = 0;
    const toml::node* n = opt_integer(t, path, key, lo, hi, &x);
    if (n)
      *out = static_cast<T>(x);
    return n;
  }

  static std::string format(double x) {
    std::ostringstream o;
    o.precision(12);
    o << x;
    return o.str();
  }

  // A path, relative ones against the configuration file's folder.
  std::string resolve(const std::string& p) const {
    if (p.empty())
      return p;
    const fs::path path(p);
    if (path.is_absolute() || base_.empty())
      return path.lexically_normal().string();
    return (base_ / path).lexically_normal().string();
  }

  const toml::node* opt_path(const toml::table& t, const std::string& path, std::string_view key,
                             std::string* out, bool allow_empty) const {
    std::string s;
    const toml::node* n = opt_string(t, path, key, &s);
    if (!n)
      return nullptr;
    if (s.empty() && !allow_empty)
      fail(line_of(*n), child(path, key), "must not be empty");
    *out = resolve(s);
    return n;
  }

  // ── [daemon]

  void read_daemon(const toml::table& t, Config& c) const {
    const std::string p = "daemon";
    check_keys(t, p, kDaemonKeys);
    if (const toml::node* n = opt_path(t, p, "socket", &c.socket_path, false)) {
      if (c.socket_path.size() >= sizeof(sockaddr_un::sun_path)) {
        fail(line_of(*n), "daemon.socket",
             in_quotes(c.socket_path) + " is longer than a Unix socket path may be (" +
                 std::to_string(sizeof(sockaddr_un::sun_path) - 1) + " bytes)");
      }
    }
    read_socket_mode(t, c);
    opt_string(t, p, "socket_group", &c.socket_group);
    opt_path(t, p, "store", &c.store_path, false);
    opt_path(t, p, "record_dir", &c.record_dir, false);
    opt_word(t, p, "log_level", kLogLevels, &c.log_level);
    opt_number(t, p, "stale_after_s", &c.stale_after_s, Bound::kPositive);
    opt_count(t, p, "max_clients", 1, 65536, &c.max_clients);
    opt_count(t, p, "client_queue_bytes", 4096, std::int64_t{1} << 32, &c.client_queue_bytes);
    opt_count(t, p, "client_drop_limit", 1, std::numeric_limits<std::int64_t>::max(),
              &c.client_drop_limit);
    opt_number(t, p, "client_idle_timeout_s", &c.client_idle_timeout_s, Bound::kNonNegative);
    opt_number(t, p, "watch_rate_max_hz", &c.watch_rate_max_hz, Bound::kPositive);
    opt_count(t, p, "can_receive_buffer_bytes", 0, std::int64_t{1} << 30,
              &c.can_receive_buffer_bytes);
  }

  // socket_mode: a string of octal digits ("0660"), or a TOML octal integer (0o660). A
  // decimal integer is refused: 660 would silently be 0o1224.
  void read_socket_mode(const toml::table& t, Config& c) const {
    const toml::node* n = t.get("socket_mode");
    if (!n)
      return;
    const std::string k = "daemon.socket_mode";
    std::int64_t mode = -1;
    if (const auto* s = n->as_string()) {
      const std::string& text = s->get();
      if (text.empty() || text.size() > 4 ||
          text.find_first_not_of("01234567") != std::string::npos)
        fail(line_of(*n), k, "expected octal digits such as \"0660\", got " + in_quotes(text));
      mode = std::stoll(text, nullptr, 8);
    } else if (const auto* i = n->as_integer()) {
      if ((i->flags() & toml::value_flags::format_as_octal) == toml::value_flags::none)
        fail(line_of(*n), k, "write the mode in octal, as \"0660\" or 0o660");
      mode = i->get();
    } else {
      wrong_type(*n, k, "a string of octal digits (\"0660\")");
    }
    if (mode < 0 || mode > 0777)
      fail(line_of(*n), k, "permission bits must be at most 0777");
    c.socket_mode = static_cast<unsigned>(mode);
  }

  // ── [estimator]

  void read_estimator(const toml::table& t, est::EstimatorSettings& s) {
    const std::string p = "estimator";
    estimator_line_ = line_of(t);
    check_keys(t, p, kEstimatorKeys);
    for (auto&& [key, value] : t)
      estimator_key_lines_[std::string(key.str())] = line_of(key.source());
    std::string w;
    if (opt_word(t, p, "detector", {"shoe", "gyro"}, &w))
      s.detector = w == "gyro" ? est::DetectorKind::kGyro : est::DetectorKind::kShoe;
    opt_count(t, p, "cycles_per_update", 1, 2, &s.cycles_per_update);
    opt_bool(t, p, "slerp", &s.slerp);
    if (opt_word(t, p, "end_reference", {"tilt", "start"}, &w)) {
      s.end_reference =
          w == "start" ? est::EndReference::kStartAttitude : est::EndReference::kMeasuredTilt;
    }
    if (opt_number(t, p, "gravity_mps2", &s.gravity_mps2, Bound::kPositive))
      s.shoe_detector.gravity_mps2 = s.gravity_mps2;  // unless [estimator.shoe] says otherwise
    opt_number(t, p, "min_still_s", &s.min_still_s, Bound::kPositive);
    opt_number(t, p, "settle_s", &s.settle_s, Bound::kNonNegative);
    opt_number(t, p, "end_still_s", &s.end_still_s, Bound::kNonNegative);
    opt_number(t, p, "early_still_s", &s.early_still_s, Bound::kNonNegative);
    opt_number(t, p, "preroll_s", &s.preroll_s, Bound::kNonNegative);
    opt_number(t, p, "min_motion_s", &s.min_motion_s, Bound::kPositive);
    opt_number(t, p, "min_swing_s", &s.min_swing_s, Bound::kNonNegative);
    opt_number(t, p, "min_stride_m", &s.min_stride_m, Bound::kNonNegative);
    opt_number(t, p, "shuffle_max_lift_m", &s.shuffle_max_lift_m, Bound::kNonNegative);
    opt_number(t, p, "max_swing_s", &s.max_swing_s, Bound::kPositive);
    opt_number(t, p, "max_sample_gap_s", &s.max_sample_gap_s, Bound::kPositive);
    if (opt_word(t, p, "gap_fill", {"cycle", "line"}, &w))
      s.gap_fill = w == "line" ? est::GapFill::kLine : est::GapFill::kCycle;
    opt_bool(t, p, "midpoint_rate", &s.midpoint_rate);
    double sd = 0.0;
    if (opt_number(t, p, "gyro_bias_sd_dps", &sd, Bound::kNonNegative))
      s.gyro_bias_sd_radps = sd * kDeg;
    if (opt_number(t, p, "end_tilt_sd_deg", &sd, Bound::kNonNegative))
      s.end_tilt_sd_rad = sd * kDeg;
    if (opt_word(t, p, "stance_alignment", {"tracked", "mean"}, &w)) {
      s.stance_alignment =
          w == "mean" ? est::StanceAlignment::kMean : est::StanceAlignment::kTracked;
    }
    opt_number(t, p, "stance_gravity_tau_s", &s.stance_gravity_tau_s, Bound::kPositive);
    opt_bool(t, p, "stance_bias", &s.stance_bias);
    opt_number(t, p, "stance_bias_min_s", &s.stance_bias_min_s, Bound::kNonNegative);
    double sd_dps = 0.0;
    if (opt_number(t, p, "stance_bias_max_sd_dps", &sd_dps, Bound::kPositive))
      s.stance_bias_max_sd_radps = sd_dps * kDeg;
    opt_number(t, p, "stance_bias_gain", &s.stance_bias_gain, Bound::kPositive);
    opt_bool(t, p, "stance_accel_gain", &s.stance_accel_gain);
    opt_bool(t, p, "rest_bias", &s.rest_bias);
    opt_number(t, p, "rest_bias_window_s", &s.rest_bias_window_s, Bound::kPositive);
    if (opt_number(t, p, "rest_bias_max_sd_dps", &sd_dps, Bound::kPositive))
      s.rest_bias_max_sd_radps = sd_dps * kDeg;
    if (opt_number(t, p, "rest_bias_max_dps", &sd_dps, Bound::kPositive))
      s.rest_bias_max_radps = sd_dps * kDeg;
    if (opt_number(t, p, "rest_bias_max_tilt_deg", &sd_dps, Bound::kPositive))
      s.rest_bias_max_tilt_rad = sd_dps * kDeg;

    if (const toml::table* g = opt_table(t, p, "gyro_detector")) {
      const std::string gp = "estimator.gyro_detector";
      check_keys(*g, gp, kGyroDetectorKeys);
      if (opt_word(*g, gp, "axis", {"x", "y", "z"}, &w))
        s.gyro_detector.axis = w == "x" ? 0 : w == "y" ? 1 : 2;
      estimator_key_lines_["gyro detector"] = line_of(*g);  // validate()'s words for it
      double x = 0.0;
      if (opt_number(*g, gp, "still_threshold_dps", &x, Bound::kPositive))
        s.gyro_detector.still_threshold_radps = x * kDeg;
      if (opt_number(*g, gp, "motion_threshold_dps", &x, Bound::kPositive))
        s.gyro_detector.motion_threshold_radps = x * kDeg;
    }
    if (const toml::table* h = opt_table(t, p, "shoe")) {
      const std::string hp = "estimator.shoe";
      check_keys(*h, hp, kShoeKeys);
      estimator_key_lines_["SHOE"] = line_of(*h);
      opt_number(*h, hp, "window_s", &s.shoe_detector.window_s, Bound::kPositive);
      opt_number(*h, hp, "sigma_accel_mps2", &s.shoe_detector.sigma_accel_mps2, Bound::kPositive);
      double x = 0.0;
      if (opt_number(*h, hp, "sigma_gyro_dps", &x, Bound::kPositive))
        s.shoe_detector.sigma_gyro_radps = x * kDeg;
      opt_number(*h, hp, "gamma", &s.shoe_detector.gamma, Bound::kPositive);
      opt_number(*h, hp, "gravity_mps2", &s.shoe_detector.gravity_mps2, Bound::kPositive);
      opt_bool(*h, hp, "adaptive", &s.shoe_detector.adaptive);
      opt_number(*h, hp, "adaptive_horizon_s", &s.shoe_detector.adaptive_horizon_s,
                 Bound::kPositive);
      opt_number(*h, hp, "adaptive_factor", &s.shoe_detector.adaptive_factor, Bound::kPositive);
    }
  }

  // The estimator's own checks, with each sensor's rate. Problems that do not depend on the
  // rate are reported under "estimator" (at the first key the message names, if any); those
  // that do, under the sensor's rate_hz.
  void check_estimator(const Config& c) const {
    // A rate so high that no rule on the rate fails: what fails here is the settings' own.
    est::EstimatorSettings e = c.estimator;
    e.rate_hz = 1e12;
    if (const std::string problems = e.validate(); !problems.empty()) {
      std::size_t line = estimator_line_;
      std::size_t first_at = std::string::npos;
      for (const auto& [key, key_line] : estimator_key_lines_) {
        const std::size_t at = problems.find(key);
        if (at < first_at) {
          first_at = at;
          line = key_line;
        }
      }
      fail(line, "estimator", one_line(problems));
    }
    for (std::size_t i = 0; i < c.sensors.size(); ++i) {
      const SensorConfig& s = c.sensors[i];
      if (const std::string problems = c.estimator_for(s).validate(); !problems.empty()) {
        fail(rate_lines_[i], "sensor[" + std::to_string(i) + "].rate_hz",
             "the estimator settings do not fit this rate: " + one_line(problems));
      }
    }
  }

  // ── [[sensor]]

  void read_sensors(const toml::table& doc, Config& c) {
    const toml::node* n = doc.get("sensor");
    if (!n)
      fail(0, "", "no [[sensor]] configured");
    const toml::array* arr = n->as_array();
    if (!arr || !arr->is_array_of_tables())
      wrong_type(*n, "sensor", "an array of tables ([[sensor]])");
    if (arr->empty())
      fail(line_of(*n), "", "no [[sensor]] configured");
    for (std::size_t i = 0; i < arr->size(); ++i)
      c.sensors.push_back(read_sensor(*(*arr)[i].as_table(), i, c.estimator));
    check_sensor_set(c.sensors);
  }

  SensorConfig read_sensor(const toml::table& t, std::size_t index,
                           const est::EstimatorSettings& estimator) {
    const std::string p = "sensor[" + std::to_string(index) + "]";
    SensorConfig s;
    s.line = line_of(t);

    std::vector<std::string_view> known;
    for (const SensorKey& k : kSensorKeys)
      known.push_back(k.key);
    for (auto&& [key, value] : t) {
      if (std::find(known.begin(), known.end(), key.str()) == known.end())
        unknown_key(key, p, known);
    }

    const toml::node* name = required(t, p, "name");
    opt_string(t, p, "name", &s.name);
    if (!valid_name(s.name)) {
      fail(line_of(*name), p + ".name",
           "expected 1 to 32 letters, digits, '_' or '-', got " + in_quotes(s.name));
    }
    required(t, p, "transport");
    std::string w;
    opt_word(t, p, "transport", {"can", "uart", "replay", "sim"}, &w);
    s.transport = w == "can"      ? Transport::kCan
                  : w == "uart"   ? Transport::kUart
                  : w == "replay" ? Transport::kReplay
                                  : Transport::kSim;

    // Keys that exist but not for this transport.
    for (auto&& [key, value] : t) {
      for (const SensorKey& k : kSensorKeys) {
        if (k.key != key.str() || k.transports == 0)
          continue;
        if ((k.transports & bit(s.transport)) == 0) {
          fail(line_of(key.source()), child(p, key.str()),
               "not used with transport = " + in_quotes(to_string(s.transport)));
        }
      }
    }

    const toml::node* rate = opt_number(t, p, "rate_hz", &s.rate_hz, Bound::kPositive);
    if (rate && s.rate_hz > 100000.0)
      fail(line_of(*rate), p + ".rate_hz", "must be at most 100000 Hz");
    rate_lines_.push_back(rate ? line_of(*rate) : s.line);
    opt_bool(t, p, "record", &s.record);
    read_mounting(t, p, s);

    switch (s.transport) {
      case Transport::kCan:
        read_can(t, p, s);
        break;
      case Transport::kUart:
        read_uart(t, p, s);
        break;
      case Transport::kReplay:
        read_replay(t, p, s, estimator);
        break;
      case Transport::kSim:
        read_sim(t, p, s);
        break;
    }
    read_declared_ranges(t, p, s);
    read_calibration(t, p, s);
    return s;
  }

  const toml::node* required(const toml::table& t, const std::string& path,
                             std::string_view key) const {
    const toml::node* n = t.get(key);
    if (!n)
      fail(line_of(t), child(path, key), "missing (required)");
    return n;
  }

  // node xor mapping: the native protocol or a DBC mapping.
  void read_node_or_mapping(const toml::table& t, const std::string& p, SensorConfig& s,
                            const std::string& what) const {
    const toml::node* node = opt_count(t, p, "node", 0, proto::kNativeCanNodes - 1, &s.node);
    const toml::node* mapping = opt_path(t, p, "mapping", &s.mapping, false);
    if (node && mapping)
      fail(line_of(*mapping), p + ".mapping", "give node (native protocol) or mapping, not both");
    if (!node && !mapping)
      fail(s.line, p, what + " needs node (native protocol, 0..15) or mapping (a DBC mapping)");
    if (mapping) {
      s.protocol = "mapping";
      try {
        (void)proto::load_can_mapping(s.mapping);
      } catch (const std::exception& e) {
        fail(line_of(*mapping), p + ".mapping",
             "sensor " + in_quotes(s.name) + ": cannot use the mapping file: " + e.what());
      }
    }
  }

  void read_can(const toml::table& t, const std::string& p, SensorConfig& s) const {
    const toml::node* itf = required(t, p, "interface");
    opt_string(t, p, "interface", &s.interface);
    drivers::SocketCanSettings can;
    can.interface = s.interface;
    if (const std::string problems = can.validate(); !problems.empty())
      fail(line_of(*itf), p + ".interface", one_line(problems));
    opt_bool(t, p, "fd", &s.fd);
    read_node_or_mapping(t, p, s, "transport = \"can\"");
    std::string protocol;
    if (const toml::node* n = opt_word(t, p, "protocol", {"native"}, &protocol)) {
      if (!s.mapping.empty())
        fail(line_of(*n), p + ".protocol", "not used with mapping (the mapping is the protocol)");
    }
  }

  void read_uart(const toml::table& t, const std::string& p, SensorConfig& s) const {
    required(t, p, "device");
    opt_path(t, p, "device", &s.device, false);
    if (const toml::node* n = opt_count(t, p, "baud", 1, 4000000, &s.baud)) {
      if (std::find(kBaudRates.begin(), kBaudRates.end(), s.baud) == kBaudRates.end())
        fail(line_of(*n), p + ".baud", "not a standard rate (9600, 115200, 921600, ...)");
    }
    opt_word(t, p, "protocol", {"native", "xbus"}, &s.protocol);
  }

  void read_replay(const toml::table& t, const std::string& p, SensorConfig& s,
                   const est::EstimatorSettings& estimator) const {
    const toml::node* file = required(t, p, "file");
    opt_path(t, p, "file", &s.file, false);
    std::error_code ec;
    if (!fs::is_regular_file(s.file, ec))
      fail(line_of(*file), p + ".file", "no such file: " + in_quotes(s.file));
    if (!opt_word(t, p, "format", {"csv", "candump"}, &s.format)) {
      const std::string ext = fs::path(s.file).extension().string();
      s.format = ext == ".log" || ext == ".candump" ? "candump" : "csv";
    }
    opt_number(t, p, "speed", &s.speed, Bound::kNonNegative);
    if (s.format == "candump") {
      for (std::string_view k : {"gyro_unit", "accel_unit"}) {
        if (const toml::node* n = t.get(k))
          fail(line_of(*n), child(p, k), "not used with format = \"candump\"");
      }
      read_node_or_mapping(t, p, s, "a candump replay");
      return;
    }
    for (std::string_view k : {"node", "mapping"}) {
      if (const toml::node* n = t.get(k))
        fail(line_of(*n), child(p, k), "not used with format = \"csv\"");
    }
    for (std::string_view k : {"gyro_unit", "accel_unit"}) {
      if (const toml::node* n = t.get(k); n && t.get("calibration")) {
        fail(line_of(*n), child(p, k),
             "not used with calibration: the calibration file converts the raw values");
      }
    }
    opt_word(t, p, "gyro_unit", {"deg/s", "rad/s"}, &s.gyro_unit);
    opt_word(t, p, "accel_unit", {"m/s2", "g"}, &s.accel_unit);
    s.gyro_raw_per_radps = s.gyro_unit == "deg/s" ? 180.0 / kPi : 1.0;
    s.accel_raw_per_mps2 = s.accel_unit == "g" ? 1.0 / estimator.gravity_mps2 : 1.0;
  }

  void read_sim(const toml::table& t, const std::string& p, SensorConfig& s) const {
    // The walk's pacing (endless, so never "as fast as possible").
    opt_number(t, p, "speed", &s.speed, Bound::kPositive);
    SimConfig& m = s.sim;
    const toml::table* st = opt_table(t, p, "sim");
    if (!st)
      return;
    const std::string sp = p + ".sim";
    check_keys(*st, sp, kSimKeys);
    opt_number(*st, sp, "temp_c", &m.temp_c, Bound::kNone, std::pair{-60.0, 150.0});
    if (opt_word(*st, sp, "quality", {"noiseless", "high", "fair"}, &m.quality_name)) {
      m.quality = *est::sim::parse_quality(m.quality_name);  // one of the words above
    }
    opt_count(*st, sp, "seed", 0, std::numeric_limits<std::int64_t>::max(), &m.seed);
    const toml::node* len = opt_number(*st, sp, "stride_length_m", &m.stride_length_m);
    const toml::node* time = opt_number(*st, sp, "stride_time_s", &m.stride_time_s);
    const toml::node* turn = opt_number(*st, sp, "heading_change_deg", &m.heading_change_deg);
    const toml::node* phase = opt_number(*st, sp, "phase_offset_s", &m.phase_offset_s);
    opt_number(*st, sp, "duration_s", &m.duration_s, Bound::kNonNegative);
    if (const toml::node* n = st->get("calibration_temps_c")) {
      const std::string k = sp + ".calibration_temps_c";
      if (t.get("calibration"))
        fail(line_of(*n), k, "not used with calibration (the file is the table)");
      const toml::array* a = n->as_array();
      if (!a)
        wrong_type(*n, k, "an array of temperatures");
      if (a->empty())
        fail(line_of(*n), k, "expected at least one temperature");
      m.calibration_temps_c.clear();
      for (std::size_t i = 0; i < a->size(); ++i) {
        const std::string ki = k + "[" + std::to_string(i) + "]";
        const double x = number_of((*a)[i], ki);
        if (x < -60.0 || x > 150.0)
          fail(line_of((*a)[i]), ki, "must be in [-60, 150] °C, got " + format(x));
        if (std::find(m.calibration_temps_c.begin(), m.calibration_temps_c.end(), x) !=
            m.calibration_temps_c.end()) {
          fail(line_of((*a)[i]), ki, "temperature " + format(x) + " given twice");
        }
        m.calibration_temps_c.push_back(x);
      }
    }
    // The trajectory's own checks, at the first key that takes part.
    est::sim::TrajectorySettings traj;
    traj.rate_hz = s.rate_hz;
    traj.stride_length_m = m.stride_length_m;
    traj.stride_time_s = m.stride_time_s;
    traj.heading_change_rad = m.heading_change_deg * kDeg;
    traj.phase_offset_s = m.phase_offset_s;
    traj.duration_s = m.duration_s > 0.0 ? m.duration_s : 2.0 * m.stride_time_s;
    if (const std::string problems = traj.validate(); !problems.empty()) {
      std::size_t line = line_of(*st);
      for (const toml::node* n : {len, time, turn, phase}) {
        if (n) {
          line = line_of(*n);
          break;
        }
      }
      fail(line, sp, one_line(problems));
    }
  }

  void read_mounting(const toml::table& t, const std::string& p, SensorConfig& s) const {
    const toml::node* rpy = t.get("mounting_rpy_deg");
    const toml::node* mat = t.get("mounting");
    if (rpy && mat)
      fail(line_of(*mat), p + ".mounting", "give mounting or mounting_rpy_deg, not both");
    if (rpy) {
      const std::string k = p + ".mounting_rpy_deg";
      const toml::array* a = rpy->as_array();
      if (!a)
        wrong_type(*rpy, k, "an array [roll, pitch, yaw] in degrees");
      if (a->size() != 3)
        fail(line_of(*rpy), k,
             "expected 3 numbers [roll, pitch, yaw], got " + std::to_string(a->size()));
      std::array<double, 3> v{};
      for (std::size_t i = 0; i < 3; ++i)
        v[i] = number_of((*a)[i], k + "[" + std::to_string(i) + "]") * kDeg;
      // x_B = Rz(yaw) Ry(pitch) Rx(roll) x_unit, the convention of est::from_euler.
      s.mounting = (Eigen::AngleAxisd(v[2], Eigen::Vector3d::UnitZ()) *
                    Eigen::AngleAxisd(v[1], Eigen::Vector3d::UnitY()) *
                    Eigen::AngleAxisd(v[0], Eigen::Vector3d::UnitX()))
                       .toRotationMatrix();
    }
    if (mat) {
      const std::string k = p + ".mounting";
      const toml::array* rows = mat->as_array();
      if (!rows || rows->size() != 3)
        fail(line_of(*mat), k, "expected a 3×3 array of rows [[..], [..], [..]]");
      Eigen::Matrix3d m;
      for (std::size_t r = 0; r < 3; ++r) {
        const toml::array* row = (*rows)[r].as_array();
        if (!row || row->size() != 3)
          fail(line_of((*rows)[r]), k, "expected a 3×3 array of rows [[..], [..], [..]]");
        for (std::size_t col = 0; col < 3; ++col) {
          m(static_cast<Eigen::Index>(r), static_cast<Eigen::Index>(col)) = number_of(
              (*row)[col], k + "[" + std::to_string(r) + "][" + std::to_string(col) + "]");
        }
      }
      const double ortho = (m * m.transpose() - Eigen::Matrix3d::Identity()).cwiseAbs().maxCoeff();
      if (ortho > 1e-6)
        fail(line_of(*mat), k, "not a rotation: the rows are not orthonormal (within 1e-6)");
      if (std::abs(m.determinant() - 1.0) > 1e-6)
        fail(line_of(*mat), k, "not a rotation: its determinant is not +1 (a reflection)");
      s.mounting = m;
    }
  }

  // gyro_range_dps, accel_range_g (0 = not declared) and temp_range_c ([] = not declared).
  void read_declared_ranges(const toml::table& t, const std::string& p, SensorConfig& s) const {
    opt_number(t, p, "gyro_range_dps", &s.gyro_range_dps, Bound::kNonNegative);
    opt_number(t, p, "accel_range_g", &s.accel_range_g, Bound::kNonNegative);
    const toml::node* n = t.get("temp_range_c");
    if (!n)
      return;
    const std::string k = p + ".temp_range_c";
    const toml::array* a = n->as_array();
    if (!a)
      wrong_type(*n, k, "an array [lo, hi] in °C");
    if (a->empty())
      return;
    if (a->size() != 2)
      fail(line_of(*n), k, "expected 2 numbers [lo, hi] in °C, got " + std::to_string(a->size()));
    std::array<double, 2> v{};
    for (std::size_t i = 0; i < 2; ++i) {
      const std::string ki = k + "[" + std::to_string(i) + "]";
      v[i] = number_of((*a)[i], ki);
      if (v[i] < -60.0 || v[i] > 150.0)
        fail(line_of((*a)[i]), ki, "must be in [-60, 150] °C, got " + format(v[i]));
    }
    if (!(v[0] < v[1])) {
      fail(line_of(*n), k,
           "the low end must be below the high end, got [" + format(v[0]) + ", " + format(v[1]) +
               "]");
    }
    s.temp_range_c = std::pair{v[0], v[1]};
  }

  void read_calibration(const toml::table& t, const std::string& p, SensorConfig& s) const {
    const toml::node* n = opt_path(t, p, "calibration", &s.calibration, true);
    if (!n || s.calibration.empty())
      return;
    std::error_code ec;
    if (!fs::exists(s.calibration, ec)) {
      fail(line_of(*n), p + ".calibration",
           "sensor " + in_quotes(s.name) +
               ": no such calibration file: " + in_quotes(s.calibration));
    }
    proto::CalibrationMeta meta;
    try {
      s.calibration_table = proto::load_calibration_file(s.calibration, &meta);
    } catch (const std::exception& e) {
      fail(line_of(*n), p + ".calibration",
           "sensor " + in_quotes(s.name) + ": cannot use the calibration file: " + e.what());
    }
    s.calibration_ranges = meta.ranges;
    check_calibration_matches(t, line_of(*n), p, s);
  }

  // The calibration file against what the sensor is declared to be. A check runs only where
  // both sides state something: a file without "ranges" (or a version-1 file) is accepted for
  // any declared range, and a file's ranges are accepted for a sensor that declares none. A
  // single-point table is used at every temperature (and never flags), so it covers any
  // temp_range_c.
  void check_calibration_matches(const toml::table& t, std::size_t line, const std::string& p,
                                 const SensorConfig& s) const {
    const std::string who =
        "sensor " + in_quotes(s.name) + ": the calibration file " + in_quotes(s.calibration);
    const auto line_text = [&](std::string_view key) {
      const toml::node* k = t.get(key);
      return k ? " (line " + std::to_string(line_of(*k)) + ")" : std::string();
    };
    const auto same = [](double a, double b) {
      return std::abs(a - b) <= 1e-9 * std::max(std::abs(a), std::abs(b));
    };
    if (s.calibration_ranges) {
      const proto::CalibrationRanges& r = *s.calibration_ranges;
      if (r.gyro_dps > 0.0 && s.gyro_range_dps > 0.0 && !same(r.gyro_dps, s.gyro_range_dps)) {
        fail(line, p + ".calibration",
             who + " was made for a gyroscope range of ±" + format(r.gyro_dps) +
                 " °/s, the sensor is declared with gyro_range_dps = " + format(s.gyro_range_dps) +
                 line_text("gyro_range_dps"));
      }
      if (r.accel_g > 0.0 && s.accel_range_g > 0.0 && !same(r.accel_g, s.accel_range_g)) {
        fail(line, p + ".calibration",
             who + " was made for an accelerometer range of ±" + format(r.accel_g) +
                 " g, the sensor is declared with accel_range_g = " + format(s.accel_range_g) +
                 line_text("accel_range_g"));
      }
    }
    const est::CalibrationTable& table = *s.calibration_table;
    if (!s.temp_range_c || table.points().size() < 2)
      return;
    const auto [lo, hi] = *s.temp_range_c;
    const double min = table.min_temp_c(), max = table.max_temp_c();
    const bool low = lo<min, high = hi> max;
    if (!low && !high)
      return;
    const std::string low_part = format(lo) + "–" + format(min) + " °C";
    const std::string high_part = format(max) + "–" + format(hi) + " °C";
    const std::string missing =
        low && high ? "both ends, " + low_part + " and " + high_part + ", are missing"
        : low       ? "the low end, " + low_part + ", is missing"
                    : "the high end, " + high_part + ", is missing";
    fail(line, p + ".calibration",
         who + " does not cover the sensor's temperatures: the table covers " + format(min) + "–" +
             format(max) + " °C, the sensor is declared for " + format(lo) + "–" + format(hi) +
             " °C (temp_range_c, line " + std::to_string(line_of(*t.get("temp_range_c"))) +
             "): " + missing + " (add points there, or narrow temp_range_c)");
  }

  // Clashes between sensors.
  void check_sensor_set(const std::vector<SensorConfig>& sensors) const {
    auto label = [&](std::size_t i) {
      return "sensor[" + std::to_string(i) + "] (" + in_quotes(sensors[i].name) + ")";
    };
    for (std::size_t i = 0; i < sensors.size(); ++i) {
      const SensorConfig& a = sensors[i];
      const std::string p = "sensor[" + std::to_string(i) + "]";
      for (std::size_t j = 0; j < i; ++j) {
        const SensorConfig& b = sensors[j];
        if (a.name == b.name)
          fail(a.line, p + ".name",
               "name " + in_quotes(a.name) + " is already used by " + label(j));
        const bool can_a = a.transport == Transport::kCan;
        const bool can_b = b.transport == Transport::kCan;
        if (can_a && can_b && a.interface == b.interface) {
          if (a.node >= 0 && a.node == b.node) {
            fail(a.line, p + ".node",
                 "node " + std::to_string(a.node) + " on " + a.interface + " is already used by " +
                     label(j));
          }
          if (a.fd != b.fd) {
            fail(a.line, p + ".fd",
                 "every sensor on " + a.interface + " must agree on fd (" + label(j) +
                     " has fd = " + (b.fd ? "true" : "false") + ")");
          }
        }
        const bool dump_a = a.transport == Transport::kReplay && a.format == "candump";
        const bool dump_b = b.transport == Transport::kReplay && b.format == "candump";
        if (dump_a && dump_b && a.file == b.file) {
          if (a.node >= 0 && a.node == b.node) {
            fail(a.line, p + ".node",
                 "node " + std::to_string(a.node) + " in " + a.file + " is already used by " +
                     label(j));
          }
          if (a.speed != b.speed) {
            fail(a.line, p + ".speed",
                 "sensors replaying one candump log must agree on speed (" + label(j) + ")");
          }
        }
        if (a.transport == Transport::kUart && b.transport == Transport::kUart &&
            a.device == b.device) {
          fail(a.line, p + ".device", "device " + a.device + " is already used by " + label(j));
        }
      }
    }
  }

  std::string source_;
  fs::path base_;
  std::size_t estimator_line_ = 0;
  std::map<std::string, std::size_t> estimator_key_lines_;
  std::vector<std::size_t> rate_lines_;  // per sensor: its rate_hz key, else its header
};

}  // namespace

Config parse_config(std::string_view text, const std::string& source_name,
                    const fs::path& base_dir) {
  try {
    toml::table doc;
    try {
      doc = toml::parse(text, source_name);
    } catch (const toml::parse_error& e) {
      throw ConfigError(source_name, line_of(e.source()),
                        "TOML syntax error: " + std::string(e.description()));
    }
    return Reader(source_name, base_dir).read(doc);
  } catch (const ConfigError&) {
    throw;
  } catch (const std::exception& e) {  // e.g. std::bad_alloc: still one kind of error
    throw ConfigError(source_name, 0, e.what());
  }
}

namespace {

// The folder relative paths are resolved against, made absolute now: the daemon may change
// its working directory later.
fs::path folder_of(const fs::path& file) {
  std::error_code ec;
  const fs::path dir = fs::absolute(file, ec).parent_path();
  return ec ? file.parent_path() : dir;
}

}  // namespace

Config parse_config(std::string_view text, const std::string& source_name) {
  return parse_config(text, source_name, folder_of(source_name));
}

Config load_config(const fs::path& path) {
  proto::require_regular_file(path, "configuration");
  std::ifstream in(path, std::ios::binary);
  if (!in) {
    const int err = errno;
    throw ConfigError(path.string(), 0,
                      std::string("cannot open the configuration file: ") + std::strerror(err));
  }
  std::ostringstream buf;
  buf << in.rdbuf();
  if (in.bad())
    throw ConfigError(path.string(), 0, "cannot read the configuration file");
  return parse_config(buf.str(), path.string(), folder_of(path));
}

}  // namespace gaitd::daemon
