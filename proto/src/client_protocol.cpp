#include "gaitd/proto/client_protocol.hpp"

#include <array>
#include <cctype>
#include <cmath>
#include <cstdio>
#include <exception>
#include <utility>

#include "gaitd/estimator/quaternion.hpp"
#include "gaitd/proto/json_writer.hpp"

namespace gaitd::proto::client {
namespace {

using InJson = nlohmann::json;  // requests: key order does not matter

constexpr double kRadToDeg = 180.0 / est::kPi;

// Output resolution (shared with gaitd-offline): 1 us, 1 um, 1e-4 degree, 1e-9 for
// quaternion components.
constexpr int kTimeDecimals = 6;
constexpr int kLengthDecimals = 6;
constexpr int kAngleDecimals = 4;
constexpr int kUnitDecimals = 9;
constexpr int kTempDecimals = 2;    // 0.01 deg C
constexpr int kRangeDecimals = 3;   // full-scale ranges, deg/s and g
constexpr int kRateDecimals = 3;    // 1 mHz
constexpr int kUptimeDecimals = 3;  // 1 ms

constexpr std::size_t kMaxNameInMessage = 32;

// ---- small encoder helpers ----

// A number field, left out when it has no (finite) value.
void put_number(Json& j, const char* key, double x, int decimals) {
  if (std::isfinite(x))
    j[key] = rounded(x, decimals);
}

void put_string(Json& j, const char* key, const std::string& s) {
  if (!s.empty())
    j[key] = s;
}

// A full-scale range, left out when not stated (0).
void put_range(Json& j, const char* key, double x) {
  if (x > 0.0)
    put_number(j, key, x, kRangeDecimals);
}

// "15.0" / "-5.5" / "37.25": a table end, as few decimals as it needs (at most 2).
std::string temp_words(double c) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.2f", rounded(c, kTempDecimals));
  std::string s = buf;
  while (s.size() > 1 && s.back() == '0' && s[s.size() - 2] != '.')
    s.pop_back();
  return s;
}

void put_counters(Json& j, const DeviceCounters& c, bool all) {
  j["frames"] = c.frames;
  j["samples"] = c.samples;
  j["decode_errors"] = c.decode_errors;
  j["drops"] = c.drops;
  j["bus_errors"] = c.bus_errors;
  j["counter_gaps"] = c.counter_gaps;
  j["reopens"] = c.reopens;
  j["strides"] = c.strides;
  j["invalid_strides"] = c.invalid_strides;
  if (!all)
    return;
  j["saturated"] = c.saturated;
  j["non_finite"] = c.non_finite;
  j["implausible"] = c.implausible;
  j["time_backwards"] = c.time_backwards;
  j["time_jumps"] = c.time_jumps;
  j["temp_out_of_range"] = c.temp_out_of_range;
  j["temp_unknown"] = c.temp_unknown;
  j["missing_channel"] = c.missing_channel;
  j["too_long"] = c.too_long;
  j["ignored_motions"] = c.ignored_motions;
}

// ---- request parsing helpers ----

bool is_space(char c) {
  return c == ' ' || c == '\t' || c == '\r' || c == '\n' || c == '\v' || c == '\f';
}

bool is_name_char(char c) {
  return std::isalnum(static_cast<unsigned char>(c)) != 0 || c == '_';
}

// A character for a message: 'x' when printable ASCII, else its byte value.
std::string describe(char c) {
  const auto u = static_cast<unsigned char>(c);
  if (u >= 0x20 && u < 0x7f)
    return std::string("'") + c + "'";
  std::array<char, 16> buf{};
  std::snprintf(buf.data(), buf.size(), "byte 0x%02X", static_cast<unsigned>(u));
  return buf.data();
}

std::string shown_name(std::string_view name) {
  if (name.size() <= kMaxNameInMessage)
    return std::string(name);
  return std::string(name.substr(0, kMaxNameInMessage)) + "...";
}

enum class Cmd { kVersion, kWatch, kPoll, kDevices, kDevice, kStatus, kStrides, kUnknown };

Cmd command_of(std::string_view name) {
  if (name == "VERSION")
    return Cmd::kVersion;
  if (name == "WATCH")
    return Cmd::kWatch;
  if (name == "POLL")
    return Cmd::kPoll;
  if (name == "DEVICES")
    return Cmd::kDevices;
  if (name == "DEVICE")
    return Cmd::kDevice;
  if (name == "STATUS")
    return Cmd::kStatus;
  if (name == "STRIDES")
    return Cmd::kStrides;
  return Cmd::kUnknown;
}

std::string unknown_command_message(std::string_view name) {
  std::string msg = "unknown command ?" + shown_name(name);
  std::string upper(name);
  for (char& c : upper)
    c = static_cast<char>(std::toupper(static_cast<unsigned char>(c)));
  if (upper != name && command_of(upper) != Cmd::kUnknown)
    msg += " (commands are upper case: ?" + upper + ")";
  return msg;
}

// The end (one past the closing '}') of the JSON object starting at line[pos] == '{',
// matching brackets outside strings; npos when the line ends first.
std::size_t json_object_end(std::string_view line, std::size_t pos) {
  int depth = 0;
  bool in_string = false;
  for (std::size_t i = pos; i < line.size(); ++i) {
    const char c = line[i];
    if (in_string) {
      if (c == '\\')
        ++i;
      else if (c == '"')
        in_string = false;
      continue;
    }
    if (c == '"') {
      in_string = true;
    } else if (c == '{' || c == '[') {
      ++depth;
    } else if (c == '}' || c == ']') {
      if (--depth == 0)
        return i + 1;
    }
  }
  return std::string_view::npos;
}

// nlohmann's message without its "[json.exception.parse_error.101] " prefix.
std::string json_message(const std::exception& e) {
  std::string_view m = e.what();
  if (!m.empty() && m.front() == '[') {
    const auto close = m.find("] ");
    if (close != std::string_view::npos)
      m.remove_prefix(close + 2);
  }
  return std::string(m);
}

// Parses `text` as a JSON object: the object, or an error message (without the prefix).
std::variant<InJson, std::string> parse_object(std::string_view text) {
  try {
    InJson j = InJson::parse(text.begin(), text.end());
    if (!j.is_object())
      return std::string("the JSON must be an object");
    return j;
  } catch (const std::exception& e) {
    return "invalid JSON: " + json_message(e);
  }
}

// Key checks: each returns an error message, or nothing.
using Problem = std::optional<std::string>;

std::string key_prefix(std::string_view cmd, std::string_view key) {
  return "?" + std::string(cmd) + ": \"" + std::string(key) + "\" ";
}

Problem get_bool(const InJson& v, std::string_view cmd, std::string_view key,
                 std::optional<bool>& out) {
  if (!v.is_boolean())
    return key_prefix(cmd, key) + "must be true or false";
  out = v.get<bool>();
  return {};
}

Problem get_name(const InJson& v, std::string_view cmd, std::string_view key, bool allow_empty,
                 std::optional<std::string>& out) {
  if (!v.is_string())
    return key_prefix(cmd, key) + "must be a string";
  std::string s = v.get<std::string>();
  if (s.empty() && !allow_empty)
    return key_prefix(cmd, key) + "must not be empty";
  out = std::move(s);
  return {};
}

// A non-negative integer (an integral float such as 5.0 too, up to 2^53).
Problem get_count(const InJson& v, std::string_view cmd, std::string_view key, std::uint64_t& out) {
  const std::string msg = key_prefix(cmd, key) + "must be an integer >= 0";
  if (v.is_number_unsigned()) {
    out = v.get<std::uint64_t>();
    return {};
  }
  if (v.is_number_integer())  // signed: negative (non-negative ones parse as unsigned)
    return msg;
  if (v.is_number_float()) {
    const double d = v.get<double>();
    if (!std::isfinite(d) || d < 0 || d != std::floor(d) || d > 9007199254740992.0)
      return msg;
    out = static_cast<std::uint64_t>(d);
    return {};
  }
  return msg;
}

Problem unknown_key(std::string_view cmd, std::string_view key) {
  return "?" + std::string(cmd) + ": unknown key \"" + shown_name(key) + "\"";
}

Problem check_no_keys(const InJson& j, std::string_view cmd) {
  for (const auto& item : j.items())
    return unknown_key(cmd, item.key());
  return {};
}

std::variant<Request, RequestError> build_watch(const InJson& j) {
  WatchReq r;
  for (const auto& item : j.items()) {
    const std::string& k = item.key();
    const InJson& v = item.value();
    Problem p;
    if (k == "enable") {
      p = get_bool(v, "WATCH", k, r.enable);
    } else if (k == "strides") {
      p = get_bool(v, "WATCH", k, r.strides);
    } else if (k == "early") {
      p = get_bool(v, "WATCH", k, r.early);
    } else if (k == "attitude") {
      p = get_bool(v, "WATCH", k, r.attitude);
    } else if (k == "rate") {
      if (!v.is_number()) {
        p = key_prefix("WATCH", k) + "must be a number";
      } else {
        const double d = v.get<double>();
        if (!std::isfinite(d) || d <= 0)
          p = key_prefix("WATCH", k) + "must be a number > 0 (Hz)";
        else
          r.rate_hz = d;
      }
    } else if (k == "device") {
      p = get_name(v, "WATCH", k, true, r.device);
    } else {
      p = unknown_key("WATCH", k);
    }
    if (p)
      return RequestError{*p};
  }
  return Request{r};
}

std::variant<Request, RequestError> build_strides(const InJson& j) {
  StridesReq r;
  for (const auto& item : j.items()) {
    const std::string& k = item.key();
    const InJson& v = item.value();
    Problem p;
    if (k == "device") {
      p = get_name(v, "STRIDES", k, false, r.device);
    } else if (k == "since") {
      p = get_count(v, "STRIDES", k, r.since);
    } else if (k == "limit") {
      p = get_count(v, "STRIDES", k, r.limit);
      if (!p && (r.limit < 1 || r.limit > kMaxStridesLimit))
        p = key_prefix("STRIDES", k) + "must be an integer from 1 to " +
            std::to_string(kMaxStridesLimit);
    } else {
      p = unknown_key("STRIDES", k);
    }
    if (p)
      return RequestError{*p};
  }
  return Request{r};
}

std::variant<Request, RequestError> build_device(const InJson& j) {
  DeviceReq r;
  for (const auto& item : j.items()) {
    const std::string& k = item.key();
    const Problem p = k == "device" ? get_name(item.value(), "DEVICE", k, false, r.device)
                                    : unknown_key("DEVICE", k);
    if (p)
      return RequestError{*p};
  }
  return Request{r};
}

// The request for a known command; j is an empty object when the command had no JSON.
std::variant<Request, RequestError> build(Cmd cmd, std::string_view name, const InJson& j) {
  switch (cmd) {
    case Cmd::kWatch:
      return build_watch(j);
    case Cmd::kStrides:
      return build_strides(j);
    case Cmd::kDevice:
      return build_device(j);
    default:
      break;
  }
  if (const Problem p = check_no_keys(j, name))
    return RequestError{*p};
  switch (cmd) {
    case Cmd::kVersion:
      return Request{VersionReq{}};
    case Cmd::kPoll:
      return Request{PollReq{}};
    case Cmd::kDevices:
      return Request{DevicesReq{}};
    case Cmd::kStatus:
      return Request{StatusReq{}};
    default:
      return RequestError{unknown_command_message(name)};
  }
}

ParsedCommand to_parsed(std::variant<Request, RequestError> v) {
  if (auto* r = std::get_if<Request>(&v))
    return ParsedCommand{std::move(*r)};
  return ParsedCommand{std::get<RequestError>(std::move(v))};
}

std::vector<ParsedCommand> parse_line_impl(std::string_view line) {
  std::vector<ParsedCommand> out;
  if (line.size() > kMaxRequestBytes) {
    out.emplace_back(
        RequestError{"request too long (limit " + std::to_string(kMaxRequestBytes) + " bytes)"});
    return out;
  }
  while (!line.empty() && is_space(line.back()))
    line.remove_suffix(1);

  auto fail = [&out](std::string msg) { out.emplace_back(RequestError{std::move(msg)}); };
  std::size_t pos = 0;
  while (true) {
    while (pos < line.size() && is_space(line[pos]))
      ++pos;
    if (pos == line.size())
      break;
    if (line[pos] != '?') {
      fail("expected '?' to start a command, got " + describe(line[pos]));
      break;
    }
    ++pos;
    const std::size_t name_start = pos;
    while (pos < line.size() && is_name_char(line[pos]))
      ++pos;
    const std::string_view name = line.substr(name_start, pos - name_start);
    if (name.empty()) {
      if (pos < line.size() && line[pos] == ';') {
        fail("empty command \"?;\"");
        ++pos;
        continue;
      }
      fail(pos < line.size() ? "expected a command name after '?', got " + describe(line[pos])
                             : std::string("expected a command name after '?'"));
      break;
    }
    const Cmd cmd = command_of(name);
    const std::string prefix = "?" + shown_name(name) + ": ";

    // Where the command ends, and its JSON text if any.
    std::string_view json_text;
    bool structure_ok = true;
    std::string structure_error;
    if (pos == line.size()) {
      structure_ok = false;
      structure_error = prefix + "missing ';' at the end of the command";
    } else if (line[pos] == ';') {
      ++pos;
    } else if (line[pos] == '=') {
      ++pos;
      if (pos == line.size() || line[pos] != '{') {
        structure_ok = false;
        structure_error = prefix + "expected a JSON object after '='";
      } else {
        const std::size_t end = json_object_end(line, pos);
        if (end == std::string_view::npos) {
          structure_ok = false;
          const auto parsed = parse_object(line.substr(pos));
          structure_error = prefix + (std::holds_alternative<std::string>(parsed)
                                          ? std::get<std::string>(parsed)
                                          : std::string("unterminated JSON object"));
        } else {
          json_text = line.substr(pos, end - pos);
          pos = end;
          if (pos == line.size() || line[pos] != ';') {
            structure_ok = false;
            structure_error = prefix + "missing ';' after the JSON";
          } else {
            ++pos;
          }
        }
      }
    } else {
      structure_ok = false;
      structure_error =
          prefix + "expected ';' or '=' after the command name, got " + describe(line[pos]);
    }

    if (cmd == Cmd::kUnknown) {
      fail(unknown_command_message(name));
      if (!structure_ok)
        break;
      continue;
    }
    if (!structure_ok) {
      fail(structure_error);
      break;
    }
    InJson j = InJson::object();
    if (!json_text.empty()) {
      auto parsed = parse_object(json_text);
      if (auto* msg = std::get_if<std::string>(&parsed)) {
        fail(prefix + *msg);
        continue;
      }
      j = std::move(std::get<InJson>(parsed));
    }
    out.push_back(to_parsed(build(cmd, name, j)));
  }
  return out;
}

// ---- calendar (proleptic Gregorian, after H. Hinnant's days_from_civil) ----

std::int64_t days_from_civil(std::int64_t y, unsigned m, unsigned d) {
  y -= m <= 2 ? 1 : 0;
  const std::int64_t era = (y >= 0 ? y : y - 399) / 400;
  const auto yoe = static_cast<unsigned>(y - era * 400);
  const unsigned doy = (153 * (m + (m > 2 ? -3 : 9)) + 2) / 5 + d - 1;
  const unsigned doe = yoe * 365 + yoe / 4 - yoe / 100 + doy;
  return era * 146097 + static_cast<std::int64_t>(doe) - 719468;
}

void civil_from_days(std::int64_t z, std::int64_t& y, unsigned& m, unsigned& d) {
  z += 719468;
  const std::int64_t era = (z >= 0 ? z : z - 146096) / 146097;
  const auto doe = static_cast<unsigned>(z - era * 146097);
  const unsigned yoe = (doe - doe / 1460 + doe / 36524 - doe / 146096) / 365;
  const unsigned doy = doe - (365 * yoe + yoe / 4 - yoe / 100);
  const unsigned mp = (5 * doy + 2) / 153;
  d = doy - (153 * mp + 2) / 5 + 1;
  m = mp < 10 ? mp + 3 : mp - 9;
  y = static_cast<std::int64_t>(yoe) + era * 400 + (m <= 2 ? 1 : 0);
}

constexpr double kMaxUnixS = 253402300799.999;  // 9999-12-31T23:59:59.999Z

}  // namespace

// ---- requests ----

std::vector<ParsedCommand> parse_request_line(std::string_view line) {
  try {
    return parse_line_impl(line);
  } catch (const std::exception& e) {  // bad_alloc and the like: still no exception out
    std::vector<ParsedCommand> out;
    out.emplace_back(RequestError{std::string("internal error parsing the request: ") + e.what()});
    return out;
  }
}

std::string_view command_name(const Request& request) {
  struct Names {
    std::string_view operator()(const VersionReq&) const { return "VERSION"; }
    std::string_view operator()(const WatchReq&) const { return "WATCH"; }
    std::string_view operator()(const PollReq&) const { return "POLL"; }
    std::string_view operator()(const DevicesReq&) const { return "DEVICES"; }
    std::string_view operator()(const DeviceReq&) const { return "DEVICE"; }
    std::string_view operator()(const StatusReq&) const { return "STATUS"; }
    std::string_view operator()(const StridesReq&) const { return "STRIDES"; }
  };
  return std::visit(Names{}, request);
}

std::string request_text(const Request& request) {
  Json j = Json::object();
  if (const auto* w = std::get_if<WatchReq>(&request)) {
    if (w->enable)
      j["enable"] = *w->enable;
    if (w->strides)
      j["strides"] = *w->strides;
    if (w->early)
      j["early"] = *w->early;
    if (w->attitude)
      j["attitude"] = *w->attitude;
    if (w->rate_hz)
      j["rate"] = *w->rate_hz;
    if (w->device)
      j["device"] = *w->device;
  } else if (const auto* s = std::get_if<StridesReq>(&request)) {
    if (s->device)
      j["device"] = *s->device;
    j["since"] = s->since;
    j["limit"] = s->limit;
  } else if (const auto* d = std::get_if<DeviceReq>(&request)) {
    if (d->device)
      j["device"] = *d->device;
  }
  std::string out = "?" + std::string(command_name(request));
  if (!j.empty())
    out += "=" + j.dump(-1, ' ', false, Json::error_handler_t::replace);
  out += ";";
  return out;
}

WatchState apply_watch(const WatchState& current, const WatchReq& request) {
  WatchState s = current;
  if (request.enable) {
    s.enable = *request.enable;
    if (*request.enable && !request.strides)
      s.strides = true;
  }
  if (request.strides)
    s.strides = *request.strides;
  if (request.early)
    s.early = *request.early;
  if (request.attitude)
    s.attitude = *request.attitude;
  if (request.rate_hz)
    s.rate_hz = *request.rate_hz;
  if (request.device) {
    if (request.device->empty())
      s.device.reset();
    else
      s.device = *request.device;
  }
  return s;
}

std::string_view to_string(DeviceState state) {
  switch (state) {
    case DeviceState::kStreaming:
      return "streaming";
    case DeviceState::kStale:
      return "stale";
    case DeviceState::kReconnecting:
      return "reconnecting";
    case DeviceState::kEnded:
      return "ended";
  }
  return "unknown";
}

// ---- encoders ----

double rounded(double x, int decimals) {
  if (!std::isfinite(x))
    return x;
  const double scale = pow10_exact(decimals);
  const double r = std::round(x * scale) / scale;
  return r + 0.0;  // -0 -> +0
}

namespace {

void write_vec(JsonWriter& w, const Eigen::Vector3d& v, int decimals, double factor = 1.0) {
  w.begin_array()
      .number(factor * v.x(), decimals)
      .number(factor * v.y(), decimals)
      .number(factor * v.z(), decimals)
      .end_array();
}

void write_quat(JsonWriter& w, const est::Quaternion& q) {
  w.begin_array()
      .number(q.q0, kUnitDecimals)
      .number(q.e.x(), kUnitDecimals)
      .number(q.e.y(), kUnitDecimals)
      .number(q.e.z(), kUnitDecimals)
      .end_array();
}

// The fields a StrideResult and an EarlyStride share, t_start_s .. heading_change_deg, in
// the order both objects have them.
template <class S>
void write_stride_times_and_path(JsonWriter& w, const S& s) {
  w.key("t_start_s").number(s.t_start_s, kTimeDecimals);
  w.key("t_heel_off_s").number(s.t_heel_off_s, kTimeDecimals);
  w.key("t_end_s").number(s.t_end_s, kTimeDecimals);
  w.key("duration_s").number(s.duration_s, kTimeDecimals);
  w.key("stance_s").number(s.stance_s, kTimeDecimals);
  w.key("swing_s").number(s.swing_s, kTimeDecimals);
  w.key("length_m").number(s.length_m, kLengthDecimals);
  w.key("displacement_m");
  write_vec(w, s.displacement_r, kLengthDecimals);
  w.key("heading_change_deg").number(s.heading_change_rad * kRadToDeg, kAngleDecimals);
}

// A time or duration, left out when not known (NaN: a gait event not found), never null.
void write_optional_time(JsonWriter& w, const char* key, double x) {
  if (std::isfinite(x * pow10_exact(kTimeDecimals)))
    w.key(key).number(x, kTimeDecimals);
}

// samples_lost and the gait events (1.5), which a StrideResult and an EarlyStride share, in
// the order both objects have them: before "valid".
template <class S>
void write_gaps_and_events(JsonWriter& w, const S& s) {
  w.key("samples_lost").integer(std::uint64_t{s.samples_lost});
  write_optional_time(w, "t_pre_ic_s", s.t_pre_ic_s);
  write_optional_time(w, "t_fc_s", s.t_fc_s);
  write_optional_time(w, "t_ic_s", s.t_ic_s);
  write_optional_time(w, "stride_time_s", s.stride_time_s);
  write_optional_time(w, "stance_time_s", s.stance_time_s);
  write_optional_time(w, "swing_time_s", s.swing_time_s);
}

// "valid", then "reason" (only when invalid) and "notes" (1.5, only when there is one).
template <class S>
void write_validity(JsonWriter& w, const S& s) {
  w.key("valid").boolean(s.valid());
  if (!s.valid())
    w.key("reason").string(est::stride_reason_string(s.reasons));
  if (s.notes != est::kNoteNone) {
    if (const std::string notes = est::stride_note_string(s.notes); !notes.empty())
      w.key("notes").string(notes);
  }
}

}  // namespace

void write_stride_fields(JsonWriter& w, const est::StrideResult& s) {
  const est::Quaternion& q = s.attitude_end.q;
  write_stride_times_and_path(w, s);
  w.key("max_clearance_m").number(s.max_clearance_m, kLengthDecimals);
  w.key("speed_mps").number(s.speed_mps, kLengthDecimals);
  w.key("q_end");
  write_quat(w, q);
  w.key("euler_end_deg");
  write_vec(w, est::to_euler(q), kAngleDecimals, kRadToDeg);
  w.key("position_end_m");
  write_vec(w, s.position_end_r, kLengthDecimals);
  w.key("slerp_correction_deg").number(s.slerp_correction_rad * kRadToDeg, kAngleDecimals);
  w.key("n_samples").integer(std::uint64_t{s.n_samples});
  write_gaps_and_events(w, s);
  write_validity(w, s);
}

std::string calibration_warning(const DeviceInfo& info) {
  const std::string table = "the calibration table (" + temp_words(info.cal_min_c) + " to " +
                            temp_words(info.cal_max_c) + " °C)";
  if (info.temp_out_of_range_now) {
    const bool below = info.temp_c && *info.temp_c < info.cal_min_c;
    return std::string("temperature ") + (below ? "below " : "above ") + table +
           ": calibrated at its " + (below ? "low" : "high") + " end, strides invalid";
  }
  if (info.temp_unknown_now)
    return "no temperature from the sensor: " + table + " used at 25 °C, strides invalid";
  return {};
}

Json version(std::string_view release) {
  Json j;
  j["class"] = "VERSION";
  j["release"] = std::string(release);
  j["proto_major"] = kProtoMajor;
  j["proto_minor"] = kProtoMinor;
  return j;
}

Json watch(const WatchState& state) {
  Json j;
  j["class"] = "WATCH";
  j["enable"] = state.enable;
  j["strides"] = state.strides;
  j["early"] = state.early;
  j["attitude"] = state.attitude;
  put_number(j, "rate", state.rate_hz, kRateDecimals);
  if (state.device)
    j["device"] = *state.device;
  return j;
}

namespace {

// "class", "device", "index", "session", "time": how STRIDE and EARLY begin.
void write_stride_head(JsonWriter& w, const char* cls, const std::string& device,
                       std::uint64_t index, std::int64_t session, double time_unix_s) {
  w.key("class").string(cls);
  w.key("device").string(device);
  w.key("index").integer(index);
  w.key("session").integer(session);
  w.key("time").string(iso_time(time_unix_s));
}

// The line of a STRIDE or EARLY object: its head, then what write_fields writes.
template <class Record, class WriteFields>
std::string stride_head_line(const char* cls, const Record& record, WriteFields write_fields) {
  std::string out;
  out.reserve(896);  // a STRIDE line with every field is about 800 bytes
  JsonWriter w(out);
  w.begin_object();
  write_stride_head(w, cls, record.device, record.index, record.session, record.time_unix_s);
  write_fields(w);
  w.end_object();
  out += '\n';
  return out;
}

}  // namespace

std::string stride_line(const StrideRecord& record) {
  return stride_head_line("STRIDE", record,
                          [&](JsonWriter& w) { write_stride_fields(w, record.result); });
}

Json stride(const StrideRecord& record) {
  return Json::parse(stride_line(record));
}

void write_early_fields(JsonWriter& w, const est::EarlyStride& e) {
  w.key("t_s").number(e.t_s, kTimeDecimals);
  write_stride_times_and_path(w, e);
  w.key("speed_mps").number(e.speed_mps, kLengthDecimals);
  w.key("slerp_correction_deg").number(e.slerp_correction_rad * kRadToDeg, kAngleDecimals);
  write_gaps_and_events(w, e);
  write_validity(w, e);
}

std::string early_line(const EarlyRecord& record) {
  return stride_head_line("EARLY", record,
                          [&](JsonWriter& w) { write_early_fields(w, record.early); });
}

Json early(const EarlyRecord& record) {
  return Json::parse(early_line(record));
}

std::string att_line(const AttRecord& record) {
  const est::Quaternion& q = record.att.q;
  const Eigen::Vector3d e = est::to_euler(q);
  std::string out;
  out.reserve(256);
  JsonWriter w(out);
  w.begin_object();
  w.key("class").string("ATT");
  w.key("device").string(record.device);
  w.key("time").string(iso_time(record.time_unix_s));
  if (std::isfinite(record.t_s))
    w.key("t_s").number(record.t_s, kTimeDecimals);
  w.key("q");
  write_quat(w, q);
  w.key("roll").number(e.x() * kRadToDeg, kAngleDecimals);
  w.key("pitch").number(e.y() * kRadToDeg, kAngleDecimals);
  w.key("yaw").number(e.z() * kRadToDeg, kAngleDecimals);
  w.key("aligned").boolean(record.aligned);
  w.key("moving").boolean(record.moving);
  w.end_object();
  out += '\n';
  return out;
}

Json att(const AttRecord& record) {
  return Json::parse(att_line(record));
}

Json device(const DeviceInfo& info) {
  Json j;
  j["class"] = "DEVICE";
  j["device"] = info.name;
  put_string(j, "transport", info.transport);
  put_string(j, "path", info.path);
  put_string(j, "driver", info.driver);
  j["state"] = std::string(to_string(info.state));
  put_string(j, "detail", info.detail);
  put_number(j, "rate", info.rate_hz, kRateDecimals);
  put_string(j, "calibration", info.calibration);
  put_string(j, "cal_source", info.cal_source);
  put_number(j, "cal_min_c", info.cal_min_c, kTempDecimals);
  put_number(j, "cal_max_c", info.cal_max_c, kTempDecimals);
  j["cal_points"] = info.cal_points;
  put_range(j, "cal_gyro_range_dps", info.cal_gyro_range_dps);
  put_range(j, "cal_accel_range_g", info.cal_accel_range_g);
  if (info.temp_c)
    put_number(j, "temp_c", *info.temp_c, kTempDecimals);
  j["temp_out_of_range"] = info.temp_out_of_range_now;
  put_string(j, "cal_warning", info.cal_warning);
  j["aligned"] = info.aligned;
  put_string(j, "notice", info.notice);
  put_counters(j, info.counters, false);
  return j;
}

Json devices(const std::vector<DeviceInfo>& infos) {
  Json list = Json::array();
  for (const DeviceInfo& d : infos)
    list.push_back(device(d));
  Json j;
  j["class"] = "DEVICES";
  j["devices"] = std::move(list);
  return j;
}

Json status(const StatusInfo& info) {
  Json list = Json::array();
  for (const DeviceInfo& d : info.devices) {
    Json e;
    e["device"] = d.name;
    e["state"] = std::string(to_string(d.state));
    put_counters(e, d.counters, true);
    if (d.temp_c)
      put_number(e, "temp_c", *d.temp_c, kTempDecimals);
    put_number(e, "cal_min_c", d.cal_min_c, kTempDecimals);
    put_number(e, "cal_max_c", d.cal_max_c, kTempDecimals);
    e["temp_out_of_range_now"] = d.temp_out_of_range_now;
    put_string(e, "calibration", d.calibration);
    put_string(e, "cal_source", d.cal_source);
    e["cal_points"] = d.cal_points;
    put_range(e, "cal_gyro_range_dps", d.cal_gyro_range_dps);
    put_range(e, "cal_accel_range_g", d.cal_accel_range_g);
    put_string(e, "cal_warning", d.cal_warning);
    put_string(e, "notice", d.notice);
    list.push_back(std::move(e));
  }
  Json j;
  j["class"] = "STATUS";
  j["release"] = info.release;
  j["time"] = iso_time(info.time_unix_s);
  put_number(j, "uptime_s", info.uptime_s, kUptimeDecimals);
  j["clients"] = info.clients;
  j["session"] = info.session;
  put_string(j, "store", info.store);
  j["strides_stored"] = info.strides_stored;
  j["devices"] = std::move(list);
  return j;
}

Json poll(double now_unix_s, std::size_t active, std::vector<Json> strides,
          std::vector<Json> atts) {
  Json j;
  j["class"] = "POLL";
  j["time"] = iso_time(now_unix_s);
  j["active"] = active;
  j["strides"] = Json::array();
  for (Json& s : strides)
    j["strides"].push_back(std::move(s));
  j["att"] = Json::array();
  for (Json& a : atts)
    j["att"].push_back(std::move(a));
  return j;
}

Json strides_reply(const StridesReq& request, std::vector<Json> strides, bool more) {
  Json j;
  j["class"] = "STRIDES";
  if (request.device)
    j["device"] = *request.device;
  j["since"] = request.since;
  j["limit"] = request.limit;
  j["strides"] = Json::array();
  for (Json& s : strides)
    j["strides"].push_back(std::move(s));
  j["more"] = more;
  return j;
}

Json error(std::string_view message) {
  Json j;
  j["class"] = "ERROR";
  j["message"] = std::string(message);
  return j;
}

Json dropped(std::uint64_t lines, std::uint64_t att, std::uint64_t total) {
  Json j;
  j["class"] = "DROPPED";
  j["lines"] = lines;
  j["att"] = att;
  j["total"] = total;
  return j;
}

Json shutdown(std::string_view message) {
  Json j;
  j["class"] = "SHUTDOWN";
  j["message"] = std::string(message);
  return j;
}

std::string line(const Json& j) {
  try {
    std::string s = j.dump(-1, ' ', false, Json::error_handler_t::replace);
    s += '\n';
    return s;
  } catch (const std::exception&) {
    return "{\"class\":\"ERROR\",\"message\":\"internal error: object not encodable\"}\n";
  }
}

// ---- times ----

std::string iso_time(double unix_s) {
  if (!std::isfinite(unix_s) || unix_s < 0)
    unix_s = 0;
  if (unix_s > kMaxUnixS)
    unix_s = kMaxUnixS;
  const auto ms_total = static_cast<std::int64_t>(std::llround(unix_s * 1000.0));
  const std::int64_t secs = ms_total / 1000;
  const auto ms = static_cast<int>(ms_total % 1000);
  const std::int64_t days = secs / 86400;
  const auto sod = static_cast<int>(secs % 86400);
  std::int64_t y = 0;
  unsigned mo = 0, d = 0;
  civil_from_days(days, y, mo, d);
  std::array<char, 128> buf{};  // room for any int widths (-Wformat-truncation)
  std::snprintf(buf.data(), buf.size(), "%04lld-%02u-%02uT%02d:%02d:%02d.%03dZ",
                static_cast<long long>(y), mo, d, sod / 3600, sod / 60 % 60, sod % 60, ms);
  return buf.data();
}

std::optional<double> parse_iso_time(std::string_view text) {
  // YYYY-MM-DDTHH:MM:SS[.f+]Z
  auto digits = [&text](std::size_t pos, std::size_t n, int& out) {
    if (pos + n > text.size())
      return false;
    int v = 0;
    for (std::size_t i = pos; i < pos + n; ++i) {
      if (text[i] < '0' || text[i] > '9')
        return false;
      v = v * 10 + (text[i] - '0');
    }
    out = v;
    return true;
  };
  int y = 0, mo = 0, d = 0, h = 0, mi = 0, s = 0;
  if (text.size() < 20 || !digits(0, 4, y) || text[4] != '-' || !digits(5, 2, mo) ||
      text[7] != '-' || !digits(8, 2, d) || text[10] != 'T' || !digits(11, 2, h) ||
      text[13] != ':' || !digits(14, 2, mi) || text[16] != ':' || !digits(17, 2, s))
    return std::nullopt;
  if (mo < 1 || mo > 12 || d < 1 || d > 31 || h > 23 || mi > 59 || s > 60)
    return std::nullopt;
  std::size_t pos = 19;
  double frac = 0;
  if (text[pos] == '.') {
    ++pos;
    double scale = 0.1;
    const std::size_t start = pos;
    while (pos < text.size() && text[pos] >= '0' && text[pos] <= '9') {
      frac += scale * (text[pos] - '0');
      scale /= 10;
      ++pos;
    }
    if (pos == start)
      return std::nullopt;
  }
  if (pos + 1 != text.size() || text[pos] != 'Z')
    return std::nullopt;
  const std::int64_t days = days_from_civil(y, static_cast<unsigned>(mo), static_cast<unsigned>(d));
  return static_cast<double>(days * 86400 + h * 3600 + mi * 60 + s) + frac;
}

}  // namespace gaitd::proto::client
