// The client protocol v1 (proto/client-protocol.md): newline-delimited JSON on the daemon's
// Unix socket, in the habits of gpsd. Requests `?NAME;` / `?NAME={...};` are parsed here,
// and every server object is encoded here, so the daemon, gaitctl and the offline tool share
// one set of field names, units and rounding.
//
// Encoders leave out fields that have no value (never null). Parsing never throws, whatever
// the input: every problem is a RequestError whose message names the command and the key.
#pragma once

#include <cstddef>
#include <cstdint>
#include <optional>
#include <string>
#include <string_view>
#include <variant>
#include <vector>

#include <nlohmann/json.hpp>

#include "gaitd/estimator/types.hpp"
#include "gaitd/proto/json_writer.hpp"

namespace gaitd::proto::client {

using Json = nlohmann::ordered_json;

// minor: compatible additions (new objects, new fields, new optional keys); major: breaking.
inline constexpr int kProtoMajor = 1;
// 1.1: DROPPED "att"; idle clients closed. 1.2: DEVICE and STATUS "cal_source", "cal_warning"
// (and DEVICE "cal_points", the calibration file's ranges; STATUS "calibration"). 1.3: EARLY,
// WATCH "early". 1.4: STATUS "implausible". 1.5: STRIDE and EARLY "samples_lost", "notes" and
// the gait events (t_pre_ic_s, t_fc_s, t_ic_s, stride_time_s, stance_time_s, swing_time_s);
// DEVICE and STATUS "notice".
inline constexpr int kProtoMinor = 5;
inline constexpr std::size_t kMaxRequestBytes = 4096;  // one request line, without "\n"
inline constexpr std::uint64_t kDefaultStridesLimit = 100;
inline constexpr std::uint64_t kMaxStridesLimit = 1000;
inline constexpr double kDefaultAttitudeRateHz = 10.0;

// ---- Requests -------------------------------------------------------------------------

struct VersionReq {};
struct PollReq {};
struct DevicesReq {};
struct StatusReq {};
struct DeviceReq {
  std::optional<std::string> device;  // absent: every configured sensor
};
// Each key present only when the client sent it. device "" = back to all devices.
struct WatchReq {
  std::optional<bool> enable, strides, early, attitude;
  std::optional<double> rate_hz;  // > 0, finite
  std::optional<std::string> device;
};
struct StridesReq {
  std::optional<std::string> device;           // absent: all sensors
  std::uint64_t since = 0;                     // first stride index wanted (inclusive)
  std::uint64_t limit = kDefaultStridesLimit;  // 1..kMaxStridesLimit
};
using Request =
    std::variant<VersionReq, WatchReq, PollReq, DevicesReq, DeviceReq, StatusReq, StridesReq>;

struct RequestError {
  std::string message;  // for an ERROR object, e.g. `?WATCH: "rate" must be a number`
};
using ParsedCommand = std::variant<Request, RequestError>;

// One request line (without the "\n"; a trailing "\r" and whitespace are ignored) -> its
// commands in order, each a Request or an error. A blank line gives no commands. After an
// error inside a command that still ends in ';' parsing goes on with the next command;
// after a structural error (no '?', no ';', unterminated JSON) the rest of the line is
// dropped. A line over kMaxRequestBytes gives the single error "request too long ...".
std::vector<ParsedCommand> parse_request_line(std::string_view line);

// The request as a client sends it: "?WATCH={"enable":true,"rate":5.0};" (no "\n"). Keys
// in a fixed order; StridesReq always carries since and limit. parse_request_line inverts it.
std::string request_text(const Request& request);

// The name of a request: "WATCH" etc.
std::string_view command_name(const Request& request);

// ---- Watch state ----------------------------------------------------------------------

struct WatchState {
  bool enable = false;
  bool strides = true;
  bool early = true;  // EARLY objects (1.3)
  bool attitude = false;
  double rate_hz = kDefaultAttitudeRateHz;  // ATT rate asked for, Hz (the server caps it)
  std::optional<std::string> device;        // absent: all devices
};

// The state after a ?WATCH: keys present replace the current values, others stay; enabling
// without a "strides" key turns strides on; "device":"" clears the device filter.
WatchState apply_watch(const WatchState& current, const WatchReq& request);

// ---- What the server reports ------------------------------------------------------------

struct StrideRecord {
  std::string device;
  std::uint64_t index = 0;   // per-sensor stride index, monotonic across restarts
  std::int64_t session = 0;  // daemon run that computed it
  double time_unix_s = 0;    // wall clock when computed, s since 1970 UTC
  est::StrideResult result;  // result.index is not sent (index above replaces it)
};

// The early estimate of a stride (1.3): sent before the stride's STRIDE, not stored.
struct EarlyRecord {
  std::string device;
  std::uint64_t index = 0;   // the index its STRIDE will have
  std::int64_t session = 0;  // daemon run that computed it
  double time_unix_s = 0;    // wall clock when computed, s since 1970 UTC
  est::EarlyStride early;    // early.index is not sent (index above replaces it)
};

struct AttRecord {
  std::string device;
  double time_unix_s = 0;  // wall clock, s since 1970 UTC
  double t_s = 0;          // sensor time of the sample, s
  est::Attitude att;       // q from R onto B; the Euler angles sent are derived from q
  bool aligned = false;    // the estimator has found its first foot-flat
  bool moving = false;     // inside a stride's motion (not at foot-flat)
};

enum class DeviceState { kStreaming, kStale, kReconnecting, kEnded };
std::string_view to_string(DeviceState state);  // "streaming", "stale", ...

struct DeviceCounters {
  std::uint64_t frames = 0, samples = 0, decode_errors = 0, drops = 0, bus_errors = 0,
                counter_gaps = 0, reopens = 0, strides = 0, invalid_strides = 0, saturated = 0,
                non_finite = 0, implausible = 0, time_backwards = 0, time_jumps = 0,
                temp_out_of_range = 0, temp_unknown = 0, missing_channel = 0, too_long = 0,
                ignored_motions = 0;
};

struct DeviceInfo {
  std::string name;       // configured sensor name, e.g. "left_foot"
  std::string transport;  // "can", "uart", "replay", "sim"
  std::string path;       // "can0", "/dev/ttyUSB0", a file
  std::string driver;     // "native CAN v1 node 0" etc.
  DeviceState state = DeviceState::kReconnecting;
  std::string detail;       // last link message; "" = left out
  double rate_hz = 0;       // nominal sample rate, Hz
  std::string calibration;  // calibration file; "" = left out
  // Where the table comes from (1.2): "file", "unit_conversion" (a replayed CSV's units),
  // "simulated" (the simulated unit's true table), "identity" (the unit sends SI values);
  // "" = left out.
  std::string cal_source;
  double cal_min_c = 25, cal_max_c = 25;  // temperature range of the calibration table, deg C
  std::size_t cal_points = 1;             // temperature points in the table (1.2)
  // The ranges the calibration file says it was made for (1.2), ± full scale; 0 = left out.
  double cal_gyro_range_dps = 0, cal_accel_range_g = 0;
  std::optional<double> temp_c;        // last sensor temperature, deg C
  bool temp_out_of_range_now = false;  // the last temperature is outside the table
  bool temp_unknown_now = false;       // the last sample had no temperature (table of > 1 point)
  // While the calibration flags the samples (1.2): calibration_warning(*this); "" = none.
  std::string cal_warning;
  bool aligned = false;
  // (1.5) What keeps the sensor's strides from being measured, in words (today: no foot-flat
  // found for a long time while the unit moves); "" = none, left out.
  std::string notice;
  DeviceCounters counters;
};

struct StatusInfo {
  std::string release;
  double time_unix_s = 0;
  double uptime_s = 0;
  std::size_t clients = 0;
  std::int64_t session = 0;
  std::string store;  // database path; "" = left out (no store)
  std::uint64_t strides_stored = 0;
  std::vector<DeviceInfo> devices;
};

// The warning for a sensor whose last sample the calibration flagged: its temperature outside
// the table (temp_out_of_range_now; "below" or "above" from temp_c) or unknown
// (temp_unknown_now); "" when neither. The words depend only on the state and the table, not
// on the temperature, so that a change of the words is a change of the state.
std::string calibration_warning(const DeviceInfo& info);

// ---- Encoders (every object has "class" first) -------------------------------------------

// The StrideResult fields, t_start_s .. valid[, reason][, notes], written to w (inside an
// object): the field names, rounding (1 us, 1 um, 1e-4 deg, 1e-9 for quaternion components)
// and order shared by the STRIDE object and gaitd-offline --strides. A gait event (or a time
// formed from one) that is NaN is left out, never null; "notes" only when there is one.
void write_stride_fields(JsonWriter& w, const est::StrideResult& s);
// The EarlyStride fields, t_s .. valid[, reason][, notes], likewise: shared by the EARLY
// object and gaitd-offline --early.
void write_early_fields(JsonWriter& w, const est::EarlyStride& e);

// The objects sent per stride and per sample, as their lines (with the "\n"), written
// directly (JsonWriter); stride(), early() and att() are the same objects parsed.
std::string stride_line(const StrideRecord& record);
std::string early_line(const EarlyRecord& record);
std::string att_line(const AttRecord& record);

// x rounded to `decimals` decimal places, -0 turned into 0 (non-finite values unchanged).
double rounded(double x, int decimals);

Json version(std::string_view release);
Json watch(const WatchState& state);
Json stride(const StrideRecord& record);
Json early(const EarlyRecord& record);
Json att(const AttRecord& record);
Json device(const DeviceInfo& info);
Json devices(const std::vector<DeviceInfo>& infos);
Json status(const StatusInfo& info);
// strides: STRIDE objects (latest per sensor); atts: ATT objects (per sensor).
Json poll(double now_unix_s, std::size_t active, std::vector<Json> strides, std::vector<Json> atts);
Json strides_reply(const StridesReq& request, std::vector<Json> strides, bool more);
Json error(std::string_view message);
// lines: missed since the last DROPPED; att: of them, ATT objects; total: since connecting.
Json dropped(std::uint64_t lines, std::uint64_t att, std::uint64_t total);
Json shutdown(std::string_view message);

// Compact dump + "\n". Invalid UTF-8 is replaced by U+FFFD; never throws.
std::string line(const Json& j);

// "2026-12-13T16:50:14.123Z": UTC, rounded to the millisecond; clamped to years 1970..9999
// (a non-finite time gives the epoch).
std::string iso_time(double unix_s);

// The inverse of iso_time for "YYYY-MM-DDTHH:MM:SS[.fff...]Z"; nullopt when malformed.
std::optional<double> parse_iso_time(std::string_view text);

}  // namespace gaitd::proto::client
