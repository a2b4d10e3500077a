#include "gaitctl_format.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <ctime>
#include <exception>
#include <utility>

namespace gaitd::ctl {
namespace {

namespace client = proto::client;

std::optional<double> num(const Json& j, const char* key) {
  if (!j.is_object())
    return std::nullopt;
  const auto it = j.find(key);
  if (it == j.end() || !it->is_number())
    return std::nullopt;
  return it->get<double>();
}

std::string str(const Json& j, const char* key, std::string fallback = "-") {
  if (!j.is_object())
    return fallback;
  const auto it = j.find(key);
  if (it == j.end() || !it->is_string())
    return fallback;
  return it->get<std::string>();
}

std::optional<bool> flag(const Json& j, const char* key) {
  if (!j.is_object())
    return std::nullopt;
  const auto it = j.find(key);
  if (it == j.end() || !it->is_boolean())
    return std::nullopt;
  return it->get<bool>();
}

// x with `decimals` decimals; "-" when absent.
std::string fixed(std::optional<double> x, int decimals, double factor = 1.0) {
  if (!x || !std::isfinite(*x))
    return "-";
  char buf[64];
  double v = *x * factor;
  if (v == 0)
    v = 0;  // no "-0.0"
  std::snprintf(buf, sizeof buf, "%.*f", decimals, v);
  std::string s = buf;
  if (s.find_first_not_of("-0.") == std::string::npos && s.front() == '-')
    s.erase(0, 1);  // -0.00 after rounding
  return s;
}

std::string integer(const Json& j, const char* key) {
  if (!j.is_object())
    return "-";
  const auto it = j.find(key);
  if (it == j.end() || !it->is_number())
    return "-";
  if (it->is_number_unsigned())
    return std::to_string(it->get<std::uint64_t>());
  if (it->is_number_integer())
    return std::to_string(it->get<std::int64_t>());
  return fixed(it->get<double>(), 0);
}

std::uint64_t count(const Json& j, const char* key) {
  if (!j.is_object())
    return 0;
  const auto it = j.find(key);
  return it != j.end() && it->is_number_unsigned() ? it->get<std::uint64_t>() : 0;
}

std::string pad_left(const std::string& s, std::size_t w) {
  return s.size() >= w ? s : std::string(w - s.size(), ' ') + s;
}
std::string pad_right(const std::string& s, std::size_t w) {
  return s.size() >= w ? s : s + std::string(w - s.size(), ' ');
}

// The watch table: fixed widths, as rows are printed one at a time.
struct Column {
  const char* title;
  std::size_t width;
  bool right;
};
// STANCE_S and SWING_S are the gait events' stance_time_s and swing_time_s (protocol 1.5:
// contact, IC to FC and FC to IC), not the foot-flat stance_s and swing_s.
constexpr Column kStrideCols[] = {
    {"TIME", 12, false},    {"DEVICE", 12, false}, {"INDEX", 7, true},   {"LENGTH_M", 8, true},
    {"DUR_S", 6, true},     {"STANCE_S", 8, true}, {"SWING_S", 7, true}, {"SPEED_M/S", 9, true},
    {"DHEAD_DEG", 9, true}, {"CLEAR_CM", 8, true}, {"STATUS", 0, false}};

std::string fixed_row(const std::vector<std::string>& cells, std::size_t time_width) {
  std::string out;
  for (std::size_t i = 0; i < cells.size(); ++i) {
    const Column& c = kStrideCols[i];
    const std::size_t w = i == 0 ? time_width : c.width;
    if (i > 0)
      out += "  ";
    if (i + 1 == cells.size())
      out += cells[i];
    else
      out += c.right ? pad_left(cells[i], w) : pad_right(cells[i], w);
  }
  out += '\n';
  return out;
}

std::size_t time_width(const FormatOptions& opt) {
  return opt.date ? 23 : 12;
}

bool is_class(const Json& j, std::string_view name) {
  return j.is_object() && j.contains("class") && j["class"].is_string() &&
         j["class"].get_ref<const std::string&>() == name;
}

// The object of one line; nullopt (and a message) when it is not JSON.
std::optional<Json> parse_line(std::string_view line, std::string& err) {
  try {
    Json j = Json::parse(line.begin(), line.end());
    if (j.is_object())
      return j;
    err = "gaitctl: unexpected line from gaitd (not a JSON object)\n";
  } catch (const std::exception& e) {
    err = std::string("gaitctl: unreadable line from gaitd: ") + e.what() + "\n";
  }
  return std::nullopt;
}

// A VERSION whose major number this gaitctl cannot read: the error step.
std::optional<Step> check_version(const Json& v) {
  const auto major = num(v, "proto_major");
  if (major && *major == client::kProtoMajor)
    return std::nullopt;
  Step s;
  s.err = "gaitctl: gaitd speaks protocol " + integer(v, "proto_major") + "." +
          integer(v, "proto_minor") + ", this gaitctl speaks " +
          std::to_string(client::kProtoMajor) + "." + std::to_string(client::kProtoMinor) + "\n";
  s.exit_code = 1;
  return s;
}

std::string raw(std::string_view line) {
  std::string s(line);
  s += '\n';
  return s;
}

std::string cal_range(const Json& d) {
  return fixed(num(d, "cal_min_c"), 1) + ".." + fixed(num(d, "cal_max_c"), 1);
}

// "calibration /etc/gaitd/imu42.json (15.0..35.0 C, 3 points, +-2000 dps, +-16 g)" etc. from
// "cal_source" (protocol 1.2); "" from an older gaitd.
std::string cal_text(const Json& d) {
  const std::string source = str(d, "cal_source", "");
  if (source.empty())
    return "";
  std::string range = cal_range(d) + " C";
  if (const auto n = num(d, "cal_points"))
    range += ", " + integer(d, "cal_points") + (*n == 1 ? " point" : " points");
  const auto g_text = [](double x) {
    char buf[32];
    std::snprintf(buf, sizeof buf, "%g", x);
    return std::string(buf);
  };
  if (const auto r = num(d, "cal_gyro_range_dps"))
    range += ", +-" + g_text(*r) + " dps";
  if (const auto r = num(d, "cal_accel_range_g"))
    range += ", +-" + g_text(*r) + " g";
  if (source == "file")
    return "calibration " + str(d, "calibration", "?") + " (" + range + ")";
  if (source == "simulated")
    return "calibration: the simulated unit's table (" + range + ")";
  if (source == "unit_conversion")
    return "calibration: unit conversion only (no file)";
  if (source == "identity")
    return "calibration: none (the unit sends SI values)";
  return "calibration: " + source;
}

std::string temp_cell(const Json& d, const char* out_of_range_key) {
  std::string t = fixed(num(d, "temp_c"), 1);
  if (flag(d, out_of_range_key).value_or(false))
    t += "!";
  return t;
}

}  // namespace

std::string clock_time(const Json& obj, const FormatOptions& opt) {
  const std::string text = str(obj, "time", "");
  const auto t = client::parse_iso_time(text);
  if (!t)
    return "-";
  const auto total_ms = static_cast<long long>(std::llround(*t * 1000.0));
  const long long secs = total_ms / 1000;  // times are after 1970: no negative division
  const int ms = static_cast<int>(total_ms % 1000);
  const auto tt = static_cast<std::time_t>(secs);
  std::tm tm{};
  if ((opt.utc ? gmtime_r(&tt, &tm) : localtime_r(&tt, &tm)) == nullptr)
    return "-";
  char buf[64];
  if (opt.date)
    std::snprintf(buf, sizeof buf, "%04d-%02d-%02d %02d:%02d:%02d.%03d", tm.tm_year + 1900,
                  tm.tm_mon + 1, tm.tm_mday, tm.tm_hour, tm.tm_min, tm.tm_sec, ms);
  else
    std::snprintf(buf, sizeof buf, "%02d:%02d:%02d.%03d", tm.tm_hour, tm.tm_min, tm.tm_sec, ms);
  return buf;
}

std::string table(const std::vector<std::string>& header,
                  const std::vector<std::vector<std::string>>& rows,
                  const std::vector<bool>& right) {
  std::vector<std::size_t> w(header.size(), 0);
  for (std::size_t i = 0; i < header.size(); ++i)
    w[i] = header[i].size();
  for (const auto& r : rows)
    for (std::size_t i = 0; i < r.size() && i < w.size(); ++i)
      w[i] = std::max(w[i], r[i].size());
  auto emit = [&](const std::vector<std::string>& cells) {
    std::string line;
    for (std::size_t i = 0; i < cells.size() && i < w.size(); ++i) {
      if (i > 0)
        line += "  ";
      const bool r = i < right.size() && right[i];
      const bool last = i + 1 == w.size();
      line += r ? pad_left(cells[i], w[i]) : (last ? cells[i] : pad_right(cells[i], w[i]));
    }
    while (!line.empty() && line.back() == ' ')
      line.pop_back();
    return line + "\n";
  };
  std::string out = emit(header);
  for (const auto& r : rows)
    out += emit(r);
  return out;
}

std::string stride_header(const FormatOptions& opt) {
  std::vector<std::string> cells;
  for (const Column& c : kStrideCols)
    cells.emplace_back(c.title);
  return fixed_row(cells, time_width(opt));
}

namespace {

// " [gap, 3 samples lost]": a STRIDE's or EARLY's notes and samples_lost (protocol 1.5); ""
// when it has neither.
std::string notes_text(const Json& s) {
  const std::string notes = str(s, "notes", "");
  const std::uint64_t lost = count(s, "samples_lost");
  if (notes.empty() && lost == 0)
    return "";
  std::string out = " [" + notes;
  if (lost > 0)
    out += (notes.empty() ? "" : ", ") + std::to_string(lost) +
           (lost == 1 ? " sample lost" : " samples lost");
  return out + "]";
}

// A row of the stride table for a STRIDE or an EARLY object (which has no clearance: "-").
// Stance and swing are "-" where the gait events were not found (or from a gaitd before 1.5);
// the status ends in the notes, e.g. " [gap, 3 samples lost]".
std::string stride_table_row(const Json& s, const FormatOptions& opt, const std::string& status) {
  return fixed_row({clock_time(s, opt), str(s, "device"), integer(s, "index"),
                    fixed(num(s, "length_m"), 3), fixed(num(s, "duration_s"), 3),
                    fixed(num(s, "stance_time_s"), 3), fixed(num(s, "swing_time_s"), 3),
                    fixed(num(s, "speed_mps"), 3), fixed(num(s, "heading_change_deg"), 1),
                    fixed(num(s, "max_clearance_m"), 1, 100.0), status + notes_text(s)},
                   time_width(opt));
}

}  // namespace

std::string stride_row(const Json& s, const FormatOptions& opt) {
  const auto valid = flag(s, "valid");
  const std::string status = !valid   ? std::string("-")
                             : *valid ? std::string("valid")
                                      : "invalid: " + str(s, "reason", "unknown");
  return stride_table_row(s, opt, status);
}

// An EARLY object in the stride table: status "early".
std::string early_row(const Json& e, const FormatOptions& opt) {
  return stride_table_row(e, opt,
                          flag(e, "valid").value_or(true)
                              ? std::string("early")
                              : "early, invalid: " + str(e, "reason", "unknown"));
}

std::string att_row(const Json& a, const FormatOptions& opt) {
  std::string out = pad_right(clock_time(a, opt), time_width(opt)) + "  " +
                    pad_right(str(a, "device"), 12) + "  ATT  roll " +
                    pad_left(fixed(num(a, "roll"), 1), 6) + "  pitch " +
                    pad_left(fixed(num(a, "pitch"), 1), 6) + "  yaw " +
                    pad_left(fixed(num(a, "yaw"), 1), 6) + " deg";
  if (a.contains("q") && a["q"].is_array() && a["q"].size() == 4) {
    out += "  q";
    for (const auto& c : a["q"])
      out += " " + fixed(c.is_number() ? std::optional<double>(c.get<double>()) : std::nullopt, 4);
  }
  out += flag(a, "moving").value_or(false) ? "  moving" : "  still";
  if (!flag(a, "aligned").value_or(false))
    out += "  not aligned";
  return out + "\n";
}

std::string device_line(const Json& d) {
  std::string out = "DEVICE " + str(d, "device") + ": " + str(d, "state");
  std::vector<std::string> parts;
  if (d.contains("transport") || d.contains("path"))
    parts.push_back(str(d, "transport", "?") + " " + str(d, "path", "?"));
  if (d.contains("driver"))
    parts.push_back(str(d, "driver"));
  if (num(d, "rate"))
    parts.push_back(fixed(num(d, "rate"), 1) + " Hz");
  if (num(d, "temp_c")) {
    std::string t = fixed(num(d, "temp_c"), 1) + " C";
    if (flag(d, "temp_out_of_range").value_or(false))
      t += " (outside the calibration, " + cal_range(d) + " C)";
    parts.push_back(t);
  }
  if (const std::string cal = cal_text(d); !cal.empty())
    parts.push_back(cal);
  if (!parts.empty()) {
    out += " (";
    for (std::size_t i = 0; i < parts.size(); ++i)
      out += (i ? ", " : "") + parts[i];
    out += ")";
  }
  if (d.contains("detail"))
    out += " - " + str(d, "detail");
  if (d.contains("cal_warning"))
    out += " - WARNING: " + str(d, "cal_warning");
  if (d.contains("notice"))
    out += " - NOTICE: " + str(d, "notice");
  return out + "\n";
}

std::string version_text(const Json& v) {
  return "gaitd " + str(v, "release") + ", protocol " + integer(v, "proto_major") + "." +
         integer(v, "proto_minor") + "\n";
}

std::string watch_text(const Json& w) {
  std::vector<std::string> what;
  if (flag(w, "strides").value_or(false))
    what.emplace_back("strides");
  if (flag(w, "early").value_or(false))
    what.emplace_back("early estimates");
  if (flag(w, "attitude").value_or(false))
    what.push_back("attitude at " + fixed(num(w, "rate"), 1) + " Hz");
  std::string list;
  for (std::size_t i = 0; i < what.size(); ++i)
    list += (i ? " and " : "") + what[i];
  if (!flag(w, "enable").value_or(false))
    return "# watch off\n";
  if (list.empty())
    list = "nothing";
  const std::string on = w.contains("device") ? "device " + str(w, "device") : "all devices";
  return "# watching " + list + " on " + on + "\n";
}

std::string dropped_text(const Json& d) {
  // "att" since protocol 1.1: ATT objects are dropped first, so most often all of them.
  const bool att_known = d.contains("att") && d["att"].is_number_unsigned();
  const std::string which = !att_known ? "" : ", " + integer(d, "att") + " of them ATT";
  return "gaitctl: gaitd dropped " + integer(d, "lines") + " lines for this client (" +
         integer(d, "total") + " in all" + which + "): it reads too slowly\n";
}

std::string devices_table(const Json& reply) {
  std::vector<std::vector<std::string>> rows;
  std::string notices;  // each sensor's notice (protocol 1.5), below the table
  if (reply.contains("devices") && reply["devices"].is_array())
    for (const Json& d : reply["devices"]) {
      if (d.contains("notice"))
        notices += str(d, "device") + ": NOTICE: " + str(d, "notice") + "\n";
      rows.push_back({str(d, "device"), str(d, "state"),
                      str(d, "transport", "-") + ":" + str(d, "path", "-"),
                      fixed(num(d, "rate"), 1), temp_cell(d, "temp_out_of_range"), cal_range(d),
                      flag(d, "aligned").value_or(false) ? "yes" : "no", integer(d, "samples"),
                      integer(d, "strides"), integer(d, "invalid_strides"),
                      std::to_string(count(d, "decode_errors") + count(d, "drops") +
                                     count(d, "bus_errors") + count(d, "counter_gaps")),
                      str(d, "driver") + (d.contains("detail") ? " - " + str(d, "detail") : "")});
    }
  if (rows.empty())
    return "no devices configured\n";
  return table({"DEVICE", "STATE", "LINK", "RATE_HZ", "TEMP_C", "CAL_C", "ALIGNED", "SAMPLES",
                "STRIDES", "INVALID", "ERRORS", "DRIVER"},
               rows,
               {false, false, false, true, true, true, false, true, true, true, true, false}) +
         (notices.empty() ? "" : "\n" + notices);
}

std::string status_text(const Json& s, const FormatOptions& opt) {
  FormatOptions dated = opt;
  dated.date = true;
  std::string out = "gaitd " + str(s, "release") + "  up " +
                    duration_text(num(s, "uptime_s").value_or(0)) + "  clients " +
                    integer(s, "clients") + "  session " + integer(s, "session") + "\n";
  out += "time  " + clock_time(s, dated) + (opt.utc ? " UTC" : " local") + "\n";
  out += "store " + str(s, "store", "(none)") + "  " + integer(s, "strides_stored") +
         " strides stored\n\n";
  static constexpr const char* kIssues[] = {
      "decode_errors",     "drops",        "bus_errors",      "counter_gaps",   "reopens",
      "saturated",         "non_finite",   "implausible",     "time_backwards", "time_jumps",
      "temp_out_of_range", "temp_unknown", "missing_channel", "too_long",       "ignored_motions"};
  std::vector<std::vector<std::string>> rows;
  // Each sensor's calibration, its warning (protocol 1.2) and its notice (1.5).
  std::string cal_lines;
  if (s.contains("devices") && s["devices"].is_array())
    for (const Json& d : s["devices"]) {
      if (const std::string cal = cal_text(d); !cal.empty())
        cal_lines += str(d, "device") + ": " + cal + "\n";
      if (d.contains("cal_warning")) {
        cal_lines += str(d, "device") + ": WARNING: " + str(d, "cal_warning") + " (" +
                     integer(d, "temp_out_of_range") + " samples out of range, " +
                     integer(d, "temp_unknown") + " without temperature)\n";
      }
      if (d.contains("notice"))
        cal_lines += str(d, "device") + ": NOTICE: " + str(d, "notice") + "\n";
      std::string issues;
      for (const char* k : kIssues)
        if (const std::uint64_t n = count(d, k); n > 0)
          issues += (issues.empty() ? "" : " ") + std::string(k) + "=" + std::to_string(n);
      if (issues.empty())
        issues = "-";
      rows.push_back({str(d, "device"), str(d, "state"), temp_cell(d, "temp_out_of_range_now"),
                      cal_range(d), integer(d, "frames"), integer(d, "samples"),
                      integer(d, "strides"), integer(d, "invalid_strides"), issues});
    }
  if (rows.empty())
    return out + "no devices configured\n";
  return out +
         table({"DEVICE", "STATE", "TEMP_C", "CAL_C", "FRAMES", "SAMPLES", "STRIDES", "INVALID",
                "COUNTERS"},
               rows, {false, false, true, true, true, true, true, true, false}) +
         (cal_lines.empty() ? "" : "\n" + cal_lines);
}

std::string strides_text(const Json& reply, const FormatOptions& opt) {
  FormatOptions dated = opt;
  dated.date = true;
  std::string out;
  std::optional<std::uint64_t> last;
  std::size_t n = 0;
  if (reply.contains("strides") && reply["strides"].is_array())
    for (const Json& s : reply["strides"]) {
      if (n++ == 0)
        out += stride_header(dated);
      out += stride_row(s, dated);
      if (s.contains("index") && s["index"].is_number_unsigned())
        last = std::max(last.value_or(0), s["index"].get<std::uint64_t>());
    }
  if (n == 0)
    out += "no strides from index " + integer(reply, "since") +
           (reply.contains("device") ? " on " + str(reply, "device") : "") + "\n";
  if (flag(reply, "more").value_or(false) && last)
    out += "(more strides: gaitctl strides --since " + std::to_string(*last + 1) +
           (reply.contains("device") ? " --device " + str(reply, "device") : "") + ")\n";
  return out;
}

std::string poll_text(const Json& p, const FormatOptions& opt) {
  std::string out =
      "time " + clock_time(p, opt) + "  " + integer(p, "active") + " device(s) streaming\n";
  if (p.contains("strides") && p["strides"].is_array() && !p["strides"].empty()) {
    out += stride_header(opt);
    for (const Json& s : p["strides"])
      out += stride_row(s, opt);
  } else {
    out += "no strides yet\n";
  }
  if (p.contains("att") && p["att"].is_array())
    for (const Json& a : p["att"])
      out += att_row(a, opt);
  return out;
}

std::string duration_text(double seconds) {
  if (!std::isfinite(seconds) || seconds < 0)
    return "-";
  if (seconds < 60)
    return fixed(seconds, 1) + " s";
  const auto total = static_cast<long long>(seconds);
  char buf[64];
  const long long d = total / 86400, h = total / 3600 % 24, m = total / 60 % 60, s = total % 60;
  if (d > 0)
    std::snprintf(buf, sizeof buf, "%lldd %02lldh %02lldm", d, h, m);
  else if (h > 0)
    std::snprintf(buf, sizeof buf, "%lldh %02lldm %02llds", h, m, s);
  else
    std::snprintf(buf, sizeof buf, "%lldm %02llds", m, s);
  return buf;
}

Step WatchPrinter::feed(std::string_view line) {
  Step step;
  const auto j = parse_line(line, step.err);
  if (!j) {
    if (json_)
      step.out = raw(line);  // gpspipe -w prints what it gets
    return step;
  }
  if (json_)
    step.out = raw(line);
  if (is_class(*j, "VERSION")) {
    if (auto bad = check_version(*j))
      return *bad;
    if (!json_)
      step.out = "# " + version_text(*j);
  } else if (is_class(*j, "DEVICES")) {
    if (!json_ && j->contains("devices") && (*j)["devices"].is_array())
      for (const Json& d : (*j)["devices"])
        step.out += device_line(d);
  } else if (is_class(*j, "DEVICE")) {
    if (!json_)
      step.out = device_line(*j);
  } else if (is_class(*j, "WATCH")) {
    if (!json_) {
      step.out = watch_text(*j);
      if (!header_done_ && flag(*j, "strides").value_or(false)) {
        step.out += stride_header(opt_);
        header_done_ = true;
      }
    }
  } else if (is_class(*j, "STRIDE") || is_class(*j, "ATT")) {
    if (!json_)
      step.out = is_class(*j, "STRIDE") ? stride_row(*j, opt_) : att_row(*j, opt_);
    ++data_;
    if (max_data_ > 0 && data_ >= max_data_)
      step.exit_code = 0;
  } else if (is_class(*j, "EARLY")) {
    if (!json_)
      step.out = early_row(*j, opt_);  // not counted by -n: its STRIDE follows
  } else if (is_class(*j, "DROPPED")) {
    step.err = dropped_text(*j);
  } else if (is_class(*j, "ERROR")) {
    step.err = "gaitctl: gaitd: " + str(*j, "message") + "\n";
    step.exit_code = 1;
  } else if (is_class(*j, "SHUTDOWN")) {
    if (!json_)
      step.out = "# gaitd: " + str(*j, "message") + "\n";
    step.exit_code = 0;
  }
  // Other classes (POLL, newer ones): nothing in text mode, as they are in JSON mode.
  return step;
}

Step ReplyPrinter::feed(std::string_view line) {
  Step step;
  const auto j = parse_line(line, step.err);
  if (!j)
    return step;
  if (is_class(*j, "VERSION"))
    if (auto bad = check_version(*j))
      return *bad;
  if (is_class(*j, reply_class_)) {
    if (json_)
      step.out = raw(line);
    else if (reply_class_ == "VERSION")
      step.out = version_text(*j);
    else if (reply_class_ == "STATUS")
      step.out = status_text(*j, opt_);
    else if (reply_class_ == "DEVICES")
      step.out = devices_table(*j);
    else if (reply_class_ == "STRIDES")
      step.out = strides_text(*j, opt_);
    else if (reply_class_ == "POLL")
      step.out = poll_text(*j, opt_);
    else
      step.out = raw(line);
    step.exit_code = 0;
  } else if (is_class(*j, "ERROR")) {
    if (json_)
      step.out = raw(line);
    step.err = "gaitctl: gaitd: " + str(*j, "message") + "\n";
    step.exit_code = 1;
  } else if (is_class(*j, "SHUTDOWN")) {
    step.err = "gaitctl: gaitd is stopping: " + str(*j, "message") + "\n";
    step.exit_code = 1;
  }
  return step;
}

}  // namespace gaitd::ctl
