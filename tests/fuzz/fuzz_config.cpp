// gaitd's TOML configuration (docs/configuration.md) on arbitrary text. Relative paths are
// resolved in a sandbox folder made at start-up holding a calibration file, the shipped
// mapping files with their DBCs, and a CSV and a candump recording, so that the file
// checks are exercised too.
//
// Asserts: parse_config throws ConfigError only, one line naming the source, and no
// standard-library exception text turned into one by its catch-all (that would be a bug
// reaching it); a parsed Config holds at least one sensor, unique names, a calibration table
// exactly when a calibration file is named, and estimator settings that validate for every
// sensor.
#include <unistd.h>

#include <cmath>
#include <cstdint>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <set>
#include <string>
#include <string_view>

#include "config.hpp"
#include "fuzz_support.hpp"
#include "gaitd/proto/errors.hpp"

namespace fs = std::filesystem;
using namespace gaitd;

namespace {

const char* const kCalibration = R"({"format": "gaitd-calibration", "version": 1,
 "points": [{"temp_c": 25.0,
   "gyro": {"scale": [229.18, 229.18, 229.18], "bias": [1.5, 1.5, 1.5]},
   "accel": {"scale": [0.0102, 0.0102, 0.0102], "bias": [1.5, 1.5, 1.5]}}]}
)";

fs::path& sandbox() {
  static fs::path dir;
  return dir;
}

void remove_sandbox() {
  std::error_code ec;
  fs::remove_all(sandbox(), ec);
}

void make_sandbox() {
  sandbox() = fs::temp_directory_path() / ("gaitd-fuzz-config-" + std::to_string(::getpid()));
  fs::create_directories(sandbox() / "calibration");
  std::ofstream(sandbox() / "calibration" / "left_foot.json") << kCalibration;
  std::ofstream(sandbox() / "cal.json") << kCalibration;
  for (const char* f : {"xsens-mti600.toml", "xsens-mti600.dbc", "native-v1-node0.toml",
                        "gaitd-native-v1.dbc", "j1939-ari-accs.toml", "j1939-ari-accs.dbc"}) {
    fs::copy_file(fuzz::source_path(std::string("proto/can/") + f), sandbox() / f,
                  fs::copy_options::overwrite_existing);
  }
  fs::create_directories(sandbox() / "recordings");
  std::ofstream(sandbox() / "recordings" / "walk.csv")
      << "time_s,gyro_x,gyro_y,gyro_z,acc_x,acc_y,acc_z\n0,0,0,0,0,0,9.81\n";
  std::ofstream(sandbox() / "recordings" / "walk.log") << "(0.000000) can0 100#0000000000000000\n";
  std::atexit(remove_sandbox);
}

// Inputs that could name a device or a kernel file as a calibration or mapping file: the
// loaders read any path that exists, and /dev/zero never ends. TOML escapes (\u, and a
// backslash before a line break in multi-line strings) could spell such a path too.
bool may_name_special_file(std::string_view t) {
  for (std::string_view bad :
       {"/dev/", "/proc/", "/sys/", "/run/", "\\u", "\\U", "\\\n", "\\\r", "\\ ", "\\\t"}) {
    if (t.find(bad) != std::string_view::npos)
      return true;
  }
  return false;
}

// Texts of libstdc++ / nlohmann exceptions: parse_config's catch-all turns an escaping
// std::exception into a ConfigError with its what() as the detail and no line.
bool looks_like_std_exception(const gaitd::proto::FileError& e) {
  if (e.line() != 0)
    return false;
  const std::string& d = e.detail();
  for (std::string_view s : {"stoi", "stol", "stoul", "stoll", "stod", "std::bad_alloc",
                             "std::bad_cast", "map::at", "bad optional access"}) {
    if (d == s)
      return true;
  }
  for (std::string_view s :
       {"basic_string", "vector::", "_M_", "bad_variant_access", "[json.exception"}) {
    if (d.find(s) != std::string::npos)
      return true;
  }
  return false;
}

}  // namespace

extern "C" int LLVMFuzzerInitialize(int*, char***) {
  make_sandbox();
  return 0;
}

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string_view text(reinterpret_cast<const char*>(data), size);
  if (may_name_special_file(text))
    return 0;
  daemon::Config c;
  try {
    c = daemon::parse_config(text, "fuzz.toml", sandbox());
  } catch (const proto::ConfigError& e) {
    const std::string_view what = e.what();
    FUZZ_CHECK(what.substr(0, 9) == "fuzz.toml");
    FUZZ_CHECK(what.find('\n') == std::string_view::npos);
    if (looks_like_std_exception(e)) {
      std::fprintf(stderr, "a standard exception reached parse_config's catch-all: %s\n", e.what());
      FUZZ_CHECK(false);
    }
    return 0;
  }
  FUZZ_CHECK(c.source == "fuzz.toml");
  FUZZ_CHECK(!c.sensors.empty());
  std::set<std::string> names;
  for (const daemon::SensorConfig& s : c.sensors) {
    FUZZ_CHECK(!s.name.empty() && s.name.size() <= 32);
    FUZZ_CHECK(names.insert(s.name).second);
    FUZZ_CHECK(std::isfinite(s.rate_hz) && s.rate_hz > 0);
    FUZZ_CHECK(s.calibration.empty() != s.calibration_table.has_value());
    FUZZ_CHECK(s.mounting.allFinite());
    FUZZ_CHECK(std::abs(s.mounting.determinant() - 1.0) < 1e-3);
    FUZZ_CHECK(c.estimator_for(s).validate().empty());
    if (s.transport == daemon::Transport::kCan) {
      FUZZ_CHECK(!s.interface.empty());
      FUZZ_CHECK((s.node >= 0 && s.node <= 15) != !s.mapping.empty());
    }
  }
  FUZZ_CHECK(c.max_clients >= 1);
  FUZZ_CHECK(c.client_queue_bytes >= 4096);
  FUZZ_CHECK(std::isfinite(c.watch_rate_max_hz) && c.watch_rate_max_hz > 0);
  return 0;
}
