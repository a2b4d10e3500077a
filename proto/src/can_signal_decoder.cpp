#include "gaitd/proto/can_signal_decoder.hpp"

#include <toml++/toml.h>
#include <algorithm>
#include <cmath>
#include <span>
#include <stdexcept>
#include <utility>

namespace gaitd::proto {
namespace {

constexpr double kPi = 3.14159265358979323846;
constexpr double kStandardGravity = 9.80665;  // m/s² per g

using Keys = std::span<const std::string_view>;

constexpr std::array<std::string_view, 10> kTopKeys = {
    "format", "version",     "dbc",     "description", "gyro",
    "accel",  "temperature", "counter", "time",        "j1939"};
constexpr std::array<std::string_view, 4> kAxisKeys = {"x", "y", "z", "unit"};
constexpr std::array<std::string_view, 2> kTemperatureKeys = {"signal", "unit"};
constexpr std::array<std::string_view, 2> kCounterKeys = {"signal", "signals"};
constexpr std::array<std::string_view, 3> kTimeKeys = {"signal", "unit", "rate_hz"};
constexpr std::array<std::string_view, 1> kJ1939Keys = {"source_address"};

std::string join(Keys words) {
  std::string out;
  for (std::string_view w : words) {
    if (!out.empty())
      out += ", ";
    out += w;
  }
  return out;
}

std::string child(const std::string& path, std::string_view key) {
  return path.empty() ? std::string(key) : path + "." + std::string(key);
}

std::size_t line_of(const toml::source_region& r) {
  return r.begin.line;
}

bool is_ident(std::string_view s) {
  if (s.empty())
    return false;
  for (std::size_t i = 0; i < s.size(); ++i) {
    const char c = s[i];
    const bool alpha = (c >= 'A' && c <= 'Z') || (c >= 'a' && c <= 'z') || c == '_';
    const bool digit = c >= '0' && c <= '9';
    if (!alpha && !(digit && i > 0))
      return false;
  }
  return true;
}

// Reads a mapping document, naming the line and key of every problem.
class MappingReader {
 public:
  MappingReader(std::string source, std::filesystem::path base_dir)
      : source_(std::move(source)), base_dir_(std::move(base_dir)) {}

  CanMapping read(const toml::table& doc) const {
    CanMapping m;
    m.source = source_;
    check_keys(doc, "", kTopKeys);
    check_format(doc);
    const toml::node& dbc = required(doc, "", "dbc", 1);
    std::filesystem::path dbc_path(string(dbc, "dbc"));
    m.dbc_line = line_of(dbc.source());
    if (dbc_path.empty())
      fail(m.dbc_line, "dbc", "empty path");
    m.dbc = dbc_path.is_relative() && !base_dir_.empty() ? base_dir_ / dbc_path : dbc_path;
    if (const toml::node* d = doc.get("description"))
      m.description = string(*d, "description");

    const toml::table& gyro = table(doc, "gyro");
    read_axes(gyro, "gyro", m.gyro, m.gyro_unit, m.gyro_unit_line);
    const toml::table& accel = table(doc, "accel");
    read_axes(accel, "accel", m.accel, m.accel_unit, m.accel_unit_line);

    if (const toml::table* t = optional_table(doc, "temperature")) {
      check_keys(*t, "temperature", kTemperatureKeys);
      m.temperature =
          ref(required(*t, "temperature", "signal", line_of(t->source())), "temperature.signal");
      read_unit(*t, "temperature", m.temperature_unit, m.temperature_unit_line);
    }
    if (const toml::table* t = optional_table(doc, "counter"))
      read_counter(*t, m);
    if (const toml::table* t = optional_table(doc, "time"))
      read_time(*t, m);
    if (const toml::table* t = optional_table(doc, "j1939")) {
      check_keys(*t, "j1939", kJ1939Keys);
      m.j1939 = true;
      m.j1939_line = line_of(t->source());
      if (const toml::node* sa = t->get("source_address")) {
        m.source_address_line = line_of(sa->source());
        const std::optional<std::int64_t> v =
            sa->is_integer() ? sa->value<std::int64_t>() : std::nullopt;
        if (!v || *v < 0 || *v > 253) {
          fail(m.source_address_line, "j1939.source_address",
               "expected an integer 0..253 (0xFE is the null address, 0xFF global)");
        }
        m.source_address = static_cast<std::uint8_t>(*v);
      }
    }
    return m;
  }

 private:
  [[noreturn]] void fail(std::size_t line, const std::string& key, const std::string& what) const {
    throw ConfigError(source_, line, key.empty() ? what : key + ": " + what);
  }

  void check_keys(const toml::table& t, const std::string& path, Keys allowed) const {
    for (const auto& [key, value] : t) {
      if (std::find(allowed.begin(), allowed.end(), key.str()) == allowed.end()) {
        fail(line_of(key.source()), child(path, key.str()),
             "unknown key (expected " + join(allowed) + ")");
      }
    }
  }

  const toml::node& required(const toml::table& t, const std::string& path, std::string_view key,
                             std::size_t line) const {
    const toml::node* n = t.get(key);
    if (n == nullptr)
      fail(line, child(path, key), "missing");
    return *n;
  }

  const toml::table& table(const toml::table& doc, std::string_view key) const {
    const toml::node& n = required(doc, "", key, 0);
    const toml::table* t = n.as_table();
    if (t == nullptr)
      fail(line_of(n.source()), std::string(key), "expected a table ([" + std::string(key) + "])");
    return *t;
  }

  const toml::table* optional_table(const toml::table& doc, std::string_view key) const {
    const toml::node* n = doc.get(key);
    if (n == nullptr)
      return nullptr;
    const toml::table* t = n->as_table();
    if (t == nullptr)
      fail(line_of(n->source()), std::string(key), "expected a table ([" + std::string(key) + "])");
    return t;
  }

  std::string string(const toml::node& n, const std::string& key) const {
    const std::optional<std::string> s = n.is_string() ? n.value<std::string>() : std::nullopt;
    if (!s)
      fail(line_of(n.source()), key, "expected a string");
    return *s;
  }

  void check_format(const toml::table& doc) const {
    const toml::node* format = doc.get("format");
    if (format == nullptr)
      fail(0, "format", "missing (a gaitd mapping file has format = \"gaitd-can-mapping\")");
    if (!format->is_string() || format->value<std::string>() != std::string(kCanMappingFormat))
      fail(line_of(format->source()), "format", "expected \"gaitd-can-mapping\"");
    const toml::node* version = doc.get("version");
    if (version == nullptr)
      fail(0, "version", "missing (expected 1)");
    if (!version->is_integer())
      fail(line_of(version->source()), "version", "expected an integer");
    if (version->value<std::int64_t>() != kCanMappingVersion) {
      fail(line_of(version->source()), "version",
           "version " + std::to_string(*version->value<std::int64_t>()) +
               " is not supported (this gaitd reads version 1)");
    }
  }

  CanSignalRef ref(const toml::node& n, const std::string& key) const {
    const std::string text = string(n, key);
    CanSignalRef r;
    r.key = key;
    r.line = line_of(n.source());
    std::string_view v = text;
    if (!v.empty() && v.front() == '-') {
      r.negate = true;
      v.remove_prefix(1);
    }
    const std::size_t dot = v.find('.');
    if (dot == std::string_view::npos || !is_ident(v.substr(0, dot)) ||
        !is_ident(v.substr(dot + 1))) {
      fail(r.line, key,
           "expected \"Message.Signal\" (or \"-Message.Signal\"), found \"" + text + "\"");
    }
    r.message = std::string(v.substr(0, dot));
    r.signal = std::string(v.substr(dot + 1));
    return r;
  }

  void read_unit(const toml::table& t, const std::string& path, std::string& unit,
                 std::size_t& line) const {
    if (const toml::node* u = t.get("unit")) {
      unit = string(*u, child(path, "unit"));
      line = line_of(u->source());
      if (unit.empty())
        fail(line, child(path, "unit"), "empty unit");
    }
  }

  void read_axes(const toml::table& t, const std::string& path, std::array<CanSignalRef, 3>& axes,
                 std::string& unit, std::size_t& unit_line) const {
    check_keys(t, path, kAxisKeys);
    static constexpr std::array<std::string_view, 3> kNames = {"x", "y", "z"};
    for (std::size_t i = 0; i < 3; ++i) {
      axes[i] = ref(required(t, path, kNames[i], line_of(t.source())), child(path, kNames[i]));
    }
    read_unit(t, path, unit, unit_line);
  }

  void read_counter(const toml::table& t, CanMapping& m) const {
    check_keys(t, "counter", kCounterKeys);
    const toml::node* one = t.get("signal");
    const toml::node* many = t.get("signals");
    if ((one == nullptr) == (many == nullptr)) {
      fail(line_of(t.source()), "counter",
           "give either signal = \"Message.Signal\" or signals = [\"Message.Signal\", ...]");
    }
    if (one != nullptr) {
      m.counters.push_back(ref(*one, "counter.signal"));
      return;
    }
    const toml::array* a = many->as_array();
    if (a == nullptr || a->empty())
      fail(line_of(many->source()), "counter.signals", "expected a non-empty array of strings");
    for (std::size_t i = 0; i < a->size(); ++i)
      m.counters.push_back(ref(*a->get(i), "counter.signals[" + std::to_string(i) + "]"));
  }

  void read_time(const toml::table& t, CanMapping& m) const {
    check_keys(t, "time", kTimeKeys);
    const toml::node* signal = t.get("signal");
    const toml::node* rate = t.get("rate_hz");
    if ((signal == nullptr) == (rate == nullptr)) {
      fail(line_of(t.source()), "time",
           "give either signal = \"Message.Signal\" (the sensor's sample time) or rate_hz = "
           "<nominal rate> (times from the counter)");
    }
    if (signal != nullptr) {
      m.time = ref(*signal, "time.signal");
      read_unit(t, "time", m.time_unit, m.time_unit_line);
      return;
    }
    if (t.get("unit") != nullptr)
      fail(line_of(t.get("unit")->source()), "time.unit", "only with time.signal");
    m.rate_line = line_of(rate->source());
    const std::optional<double> v = rate->is_number() ? rate->value<double>() : std::nullopt;
    if (!v || !(*v > 0.0) || !std::isfinite(*v))
      fail(m.rate_line, "time.rate_hz", "expected a positive number (Hz)");
    m.rate_hz = *v;
  }

  std::string source_;
  std::filesystem::path base_dir_;
};

// ── Units ──────────────────────────────────────────────────────────────────────────────

struct Unit {
  bool known = false;
  bool counts = false;
  double scale = 1.0;  // value in the unit → SI
};

Unit gyro_unit(std::string_view u) {
  if (u == "rad/s")
    return {true, false, 1.0};
  if (u == "deg/s" || u == "°/s" || u == "dps")
    return {true, false, kPi / 180.0};
  if (u == "counts")
    return {true, true, 1.0};
  return {};
}

Unit accel_unit(std::string_view u) {
  if (u == "m/s^2" || u == "m/s2" || u == "m/s²" || u == "m/s/s")
    return {true, false, 1.0};
  if (u == "g")
    return {true, false, kStandardGravity};
  if (u == "mg")
    return {true, false, kStandardGravity / 1000.0};
  if (u == "counts")
    return {true, true, 1.0};
  return {};
}

Unit temperature_unit(std::string_view u) {
  if (u == "degC" || u == "°C" || u == "C" || u == "deg C" || u == "celsius")
    return {true, false, 1.0};
  return {};
}

Unit time_unit(std::string_view u) {
  if (u == "s")
    return {true, false, 1.0};
  if (u == "ms")
    return {true, false, 1e-3};
  if (u == "us" || u == "µs")
    return {true, false, 1e-6};
  return {};
}

// The payload, never longer than the frame's buffer (a corrupt len is not trusted).
std::span<const std::uint8_t> payload_of(const CanFrame& f) {
  return {f.data.data(), std::min<std::size_t>(f.len, f.data.size())};
}

std::uint32_t j1939_pgn(std::uint32_t id) {
  const std::uint32_t dp_pf = (id >> 16) & 0x3FFu;  // EDP, DP and PF
  const std::uint32_t pf = dp_pf & 0xFFu;
  const std::uint32_t ps = (id >> 8) & 0xFFu;
  return (dp_pf << 8) | (pf >= 240 ? ps : 0u);  // PDU1 (PF < 240): PS is a destination
}

}  // namespace

// ── Mapping files ──────────────────────────────────────────────────────────────────────

CanMapping parse_can_mapping(std::string_view text, std::string_view source_name,
                             const std::filesystem::path& base_dir) {
  const std::string source(source_name);
  toml::table doc;
  try {
    doc = toml::parse(text, source);
  } catch (const toml::parse_error& e) {
    throw ConfigError(source, line_of(e.source()),
                      "TOML syntax error: " + std::string(e.description()));
  }
  return MappingReader(source, base_dir).read(doc);
}

CanMapping load_can_mapping(const std::filesystem::path& path) {
  const std::string text = read_config_file(path, "mapping");
  return parse_can_mapping(text, path.string(), path.parent_path());
}

// ── Decoder ────────────────────────────────────────────────────────────────────────────

std::string CanSignalDecoderSettings::validate() const {
  std::string out;
  if (!(temperature_timeout_s > 0.0))
    out += "temperature_timeout_s must be positive\n";
  if (const std::string c = clock.validate(); !c.empty())
    out += c + "\n";
  if (!out.empty())
    out.pop_back();
  return out;
}

CanSignalDecoder::CanSignalDecoder(const Dbc& dbc, const CanMapping& mapping,
                                   CanSignalDecoderSettings settings)
    : source_(mapping.source), s_(settings) {
  if (const std::string err = s_.validate(); !err.empty())
    throw std::invalid_argument("CanSignalDecoder: " + err);
  clock_ = SampleClock(s_.clock);
  build(dbc, mapping);
}

CanSignalDecoder CanSignalDecoder::load(const std::filesystem::path& mapping_file,
                                        CanSignalDecoderSettings settings) {
  const CanMapping mapping = load_can_mapping(mapping_file);
  std::error_code ec;
  if (!std::filesystem::is_regular_file(mapping.dbc, ec)) {
    throw ConfigError(mapping.source, mapping.dbc_line,
                      "dbc: cannot open \"" + mapping.dbc.string() + "\"");
  }
  return CanSignalDecoder(load_dbc_file(mapping.dbc), mapping, settings);
}

void CanSignalDecoder::build(const Dbc& dbc, const CanMapping& m) {
  const auto fail = [&](const CanSignalRef& r, const std::string& what) {
    throw ConfigError(m.source, r.line, r.key + ": " + what);
  };
  // The DBC signal a reference names.
  const auto lookup = [&](const CanSignalRef& r) -> const DbcSignal& {
    const DbcMessage* msg = dbc.message(r.message);
    if (msg == nullptr)
      fail(r, "no message " + r.message + " in " + dbc.source);
    const DbcSignal* sig = msg->signal(r.signal);
    if (sig == nullptr) {
      std::string names;
      for (const DbcSignal& s : msg->signals)
        names += (names.empty() ? "" : ", ") + s.name;
      fail(r, "message " + r.message + " has no signal " + r.signal +
                  (names.empty() ? " (it has none)" : " (it has " + names + ")"));
    }
    return *sig;
  };
  // Adds a use of a (looked-up) signal to its message's slot; returns slot and signal index.
  const auto add_use = [&](const CanSignalRef& r, Role role, std::size_t axis,
                           double scale) -> std::pair<std::size_t, std::size_t> {
    const DbcMessage& msg = *dbc.message(r.message);
    std::size_t slot = slots_.size();
    for (std::size_t i = 0; i < slots_.size(); ++i) {
      if (slots_[i].message.name == msg.name)
        slot = i;
    }
    if (slot == slots_.size()) {
      Slot s;
      s.message = msg;
      slots_.push_back(std::move(s));
    }
    const auto sig_index = static_cast<std::size_t>(msg.signal(r.signal) - msg.signals.data());
    for (const Use& u : slots_[slot].uses) {
      if (u.signal == sig_index)
        fail(r, r.message + "." + r.signal + " is mapped twice");
    }
    slots_[slot].uses.push_back(Use{role, axis, sig_index, r.negate ? -scale : scale});
    return {slot, sig_index};
  };
  // The unit of a signal: the mapping's, else the DBC's; unknown units are errors.
  const auto unit_of = [&](const CanSignalRef& r, const DbcSignal& sig, const std::string& unit,
                           std::size_t unit_line, const std::string& unit_key,
                           Unit (*table)(std::string_view), const std::string& expected) {
    const Unit found = table(unit.empty() ? sig.unit : unit);
    if (found.known)
      return found;
    if (unit.empty()) {
      fail(r, "the DBC unit \"" + sig.unit + "\" of " + r.message + "." + r.signal +
                  " is not one gaitd knows here; set " + unit_key + " (" + expected + ")");
    }
    throw ConfigError(m.source, unit_line,
                      unit_key + ": unknown unit \"" + unit + "\" (expected " + expected + ")");
  };

  // Gyro and accel: one unit kind (counts or physical) per sensor.
  const auto axes = [&](const std::array<CanSignalRef, 3>& refs, Role role, const std::string& unit,
                        std::size_t unit_line, const std::string& unit_key,
                        Unit (*table)(std::string_view), const std::string& expected) {
    std::optional<bool> counts;
    for (std::size_t i = 0; i < 3; ++i) {
      const DbcSignal& sig = lookup(refs[i]);
      const Unit found = unit_of(refs[i], sig, unit, unit_line, unit_key, table, expected);
      if (counts && *counts != found.counts)
        fail(refs[i], "mixes counts and physical units across the axes");
      counts = found.counts;
      if (found.counts)
        physical_ = false;
      add_use(refs[i], role, i, found.scale);
    }
  };
  axes(m.gyro, Role::kGyro, m.gyro_unit, m.gyro_unit_line, "gyro.unit", gyro_unit,
       "rad/s, deg/s or counts");
  axes(m.accel, Role::kAccel, m.accel_unit, m.accel_unit_line, "accel.unit", accel_unit,
       "m/s^2, g, mg or counts");

  if (m.temperature) {
    const CanSignalRef& r = *m.temperature;
    const DbcSignal& sig = lookup(r);
    unit_of(r, sig, m.temperature_unit, m.temperature_unit_line, "temperature.unit",
            temperature_unit, "degC");
    if (r.negate)
      fail(r, "a temperature cannot be negated");
    add_use(r, Role::kTemperature, 0, 1.0);
  }

  for (const CanSignalRef& r : m.counters) {
    const DbcSignal& sig = lookup(r);
    if (sig.is_signed || sig.value_type != DbcValueType::kInteger || sig.factor != 1.0 ||
        sig.offset != 0.0 || r.negate) {
      fail(r, r.message + "." + r.signal +
                  " must be an unsigned integer signal with factor 1 and offset 0");
    }
    if (counter_bits_ != 0 && counter_bits_ != sig.length) {
      fail(r, "all counter signals must have the same length (" + std::to_string(counter_bits_) +
                  " bits, " + r.signal + " has " + std::to_string(sig.length) + ")");
    }
    counter_bits_ = sig.length;
    const auto [slot, sig_index] = add_use(r, Role::kCounter, 0, 1.0);
    for (const Use& u : slots_[slot].uses) {
      if (u.role == Role::kCounter && u.signal != sig_index)
        fail(r, "message " + r.message + " already has a counter signal");
    }
  }

  if (m.time) {
    const CanSignalRef& r = *m.time;
    const DbcSignal& sig = lookup(r);
    const Unit found =
        unit_of(r, sig, m.time_unit, m.time_unit_line, "time.unit", time_unit, "s, ms or us");
    if (r.negate)
      fail(r, "a time cannot be negated");
    add_use(r, Role::kTime, 0, found.scale);
    has_time_signal_ = true;
  }
  if (m.rate_hz > 0.0) {
    if (m.counters.empty()) {
      throw ConfigError(m.source, m.rate_line,
                        "time.rate_hz: needs a [counter] (times come from the counter)");
    }
    rate_hz_ = m.rate_hz;
  }

  j1939_ = m.j1939;
  source_address_ = m.source_address;
  for (Slot& s : slots_) {
    for (const Use& u : s.uses) {
      if (u.role == Role::kGyro || u.role == Role::kAccel)
        s.required = true;
    }
  }
  std::size_t required = 0;
  for (Slot& s : slots_) {
    if (s.required) {
      if (required == 32)
        throw ConfigError(m.source, 0, "more than 32 messages carry gyro and accel signals");
      required_mask_ |= 1u << required;
      s.index = required++;
    } else {
      for (const Use& u : s.uses) {
        if (u.role == Role::kCounter || u.role == Role::kTime)
          s.header = true;
      }
    }
  }
  if (j1939_) {
    for (std::size_t i = 0; i < slots_.size(); ++i) {
      const DbcMessage& msg = slots_[i].message;
      if (!msg.extended) {
        throw ConfigError(
            m.source, m.j1939_line,
            "j1939: message " + msg.name + " has an 11-bit id (J1939 uses 29-bit ids)");
      }
      for (std::size_t j = 0; j < i; ++j) {
        if (j1939_pgn(slots_[j].message.id) == j1939_pgn(msg.id)) {
          throw ConfigError(m.source, m.j1939_line,
                            "j1939: messages " + slots_[j].message.name + " and " + msg.name +
                                " have the same PGN");
        }
      }
    }
  }
}

std::uint64_t CanSignalDecoder::counter_mask() const {
  return counter_bits_ >= 64 ? ~std::uint64_t{0} : (std::uint64_t{1} << counter_bits_) - 1;
}

// J1939 parameter ranges: the values above the valid range of an 8/16/32-bit unsigned
// parameter mean "error" (0xFE..) or "not available" (0xFF..).
bool CanSignalDecoder::not_available(const DbcSignal& signal, std::uint64_t bits) const {
  if (!j1939_ || signal.is_signed || signal.value_type != DbcValueType::kInteger)
    return false;
  switch (signal.length) {
    case 8:
      return bits > 0xFAu;
    case 16:
      return bits > 0xFAFFu;
    case 32:
      return bits > 0xFAFFFFFFu;
    default:
      return false;
  }
}

const CanSignalDecoder::Slot* CanSignalDecoder::slot_for(const CanFrame& f) const {
  if (j1939_) {
    if (!f.extended)
      return nullptr;
    if (source_address_ && (f.id & 0xFFu) != *source_address_)
      return nullptr;
    const std::uint32_t pgn = j1939_pgn(f.id);
    for (const Slot& s : slots_) {
      if (j1939_pgn(s.message.id) == pgn)
        return &s;
    }
    return nullptr;
  }
  for (const Slot& s : slots_) {
    if (s.message.id == f.id && s.message.extended == f.extended)
      return &s;
  }
  return nullptr;
}

std::size_t CanSignalDecoder::feed(const CanFrame& frame, std::vector<est::RawSample>& out) {
  ++counters_.frames;
  const Slot* slot = slot_for(frame);
  if (slot == nullptr) {
    ++counters_.unknown_ids;
    return 0;
  }
  ++counters_.matched;
  if (std::min<std::size_t>(frame.len, frame.data.size()) < slot->message.dlc) {
    ++counters_.bad_length;
    return 0;
  }
  std::size_t emitted = 0;
  on_frame(*slot, frame, out, emitted);
  return emitted;
}

std::size_t CanSignalDecoder::flush(std::vector<est::RawSample>& out) {
  std::size_t emitted = 0;
  finish(out, emitted);
  return emitted;
}

void CanSignalDecoder::on_frame(const Slot& slot, const CanFrame& f,
                                std::vector<est::RawSample>& out, std::size_t& emitted) {
  const std::span<const std::uint8_t> data = payload_of(f);
  std::optional<std::uint64_t> counter;
  for (const Use& u : slot.uses) {
    if (u.role == Role::kCounter)
      counter = slot.message.signals[u.signal].extract(data);
  }

  if (slot.header) {
    // A header (counter / time message) starts the next sample: what is being assembled
    // has lost its remaining messages.
    finish(out, emitted);
    if (counter) {
      header_counter_ = *counter;
      header_counter_fresh_ = true;
    }
    latch(slot, f);
    return;
  }
  if (!slot.required) {
    latch(slot, f);  // a temperature message
    return;
  }

  const std::uint32_t bit = 1u << slot.index;
  if (counter && have_last_counter_ && *counter == last_counter_ && !group_.active) {
    ++counters_.duplicates;  // a late copy of the sample just emitted
    return;
  }
  if (group_.active) {
    if (counter && group_.has_counter && *counter != group_.counter) {
      finish(out, emitted);  // a new counter value: the previous sample is incomplete
    } else if ((group_.present & bit) != 0) {
      if (counter && group_.has_counter) {
        ++counters_.duplicates;  // the same message for the same counter value again
        return;
      }
      finish(out, emitted);  // the message repeats: the previous sample is incomplete
    }
  }
  if (!group_.active) {
    group_ = Group{};
    group_.active = true;
    if (counter) {
      group_.has_counter = true;
      group_.counter = *counter;
    } else if (header_counter_fresh_) {
      group_.has_counter = true;
      group_.counter = header_counter_;
      header_counter_fresh_ = false;
    }
  }
  latch(slot, f);
  for (const Use& u : slot.uses) {
    if (u.role != Role::kGyro && u.role != Role::kAccel)
      continue;
    const DbcSignal& sig = slot.message.signals[u.signal];
    const std::uint64_t bits = sig.extract(data);
    if (not_available(sig, bits)) {
      ++counters_.not_available;
      continue;
    }
    const double value = sig.raw_value(bits) * sig.factor + sig.offset;
    if (sig.has_range() && (value <= sig.minimum || value >= sig.maximum))
      group_.saturated = true;
    const auto axis_bit = static_cast<std::uint8_t>(1u << u.axis);
    if (u.role == Role::kGyro) {
      group_.gyro[u.axis] = value * u.scale;
      group_.gyro_axes |= axis_bit;
    } else {
      group_.accel[u.axis] = value * u.scale;
      group_.accel_axes |= axis_bit;
    }
  }
  group_.present |= bit;
  group_.t_rx = f.t_s;
  if (group_.present == required_mask_)
    finish(out, emitted);
}

// Temperature and time values of a message, kept for the next sample.
std::size_t CanSignalDecoder::encode(const est::RawSample& sample,
                                     std::vector<CanFrame>& out) const {
  const std::size_t before = out.size();
  // A sensor saturates at the range its format can carry ([min|max] of the DBC), not at the
  // raw bits' (whose top values may mean "not available").
  const auto physical = [](const DbcSignal& sig, double v) {
    return sig.has_range() && std::isfinite(v) ? std::clamp(v, sig.minimum, sig.maximum) : v;
  };
  const auto encode_slot = [&](const Slot& slot) {
    CanFrame f;
    f.id = slot.message.id;
    f.extended = slot.message.extended;
    f.len = static_cast<std::uint8_t>(slot.message.dlc);
    f.fd = slot.message.dlc > 8;
    f.t_s = sample.t_s;
    const std::span<std::uint8_t> data(f.data.data(), f.len);
    for (const Use& u : slot.uses) {
      const DbcSignal& sig = slot.message.signals[u.signal];
      std::uint64_t bits = 0;
      switch (u.role) {
        case Role::kGyro:
          bits =
              sig.encode(physical(sig, sample.gyro[static_cast<Eigen::Index>(u.axis)] / u.scale));
          break;
        case Role::kAccel:
          bits =
              sig.encode(physical(sig, sample.accel[static_cast<Eigen::Index>(u.axis)] / u.scale));
          break;
        case Role::kTemperature:
          bits = sig.encode(sample.has_temp ? sample.temp_c : std::nan(""));
          break;
        case Role::kCounter:
          bits = sig.length >= 64 ? sample.counter
                                  : (sample.counter & ((std::uint64_t{1} << sig.length) - 1));
          break;
        case Role::kTime:
          bits = sig.encode(sample.t_s / u.scale);
          break;
      }
      sig.insert(data, bits);
    }
    out.push_back(f);
  };
  for (const Slot& slot : slots_) {
    if (slot.header)
      encode_slot(slot);
  }
  for (const Slot& slot : slots_) {
    if (!slot.header && slot.required)
      encode_slot(slot);
  }
  for (const Slot& slot : slots_) {
    if (!slot.header && !slot.required)
      encode_slot(slot);
  }
  return out.size() - before;
}

void CanSignalDecoder::latch(const Slot& slot, const CanFrame& f) {
  const std::span<const std::uint8_t> data = payload_of(f);
  for (const Use& u : slot.uses) {
    const DbcSignal& sig = slot.message.signals[u.signal];
    if (u.role == Role::kTemperature) {
      const std::uint64_t bits = sig.extract(data);
      const double value = sig.raw_value(bits) * sig.factor + sig.offset;
      // "Not available" and values outside the DBC's [min|max] mean: no temperature.
      const bool valid = !not_available(sig, bits) && std::isfinite(value) &&
                         (!sig.has_range() || (value >= sig.minimum && value <= sig.maximum));
      have_temp_ = valid;
      if (valid) {
        temp_c_ = value;
        temp_t_rx_ = f.t_s;
      }
    } else if (u.role == Role::kTime) {
      const std::uint64_t bits = sig.extract(data);
      double raw = sig.raw_value(bits);
      if (sig.value_type == DbcValueType::kInteger && !sig.is_signed && sig.length < 64) {
        // Unwrap an unsigned tick counter (Xsens SampleTimeFine wraps after 2^32 ticks).
        const std::uint64_t mask = (std::uint64_t{1} << sig.length) - 1;
        if (!time_unwrap_started_) {
          time_unwrapped_raw_ = raw;
          time_unwrap_started_ = true;
        } else {
          const std::uint64_t delta = (bits - time_last_bits_) & mask;
          const bool backwards = delta > mask / 2;
          time_unwrapped_raw_ += backwards ? -static_cast<double>(((time_last_bits_ - bits) & mask))
                                           : static_cast<double>(delta);
        }
        time_last_bits_ = bits;
        raw = time_unwrapped_raw_;
      }
      time_s_ = (raw * sig.factor + sig.offset) * u.scale;
      time_fresh_ = true;
    }
  }
}

void CanSignalDecoder::finish(std::vector<est::RawSample>& out, std::size_t& emitted) {
  if (!group_.active)
    return;
  est::RawSample r;
  if (group_.gyro_axes == 0b111) {
    hold_gyro_ = group_.gyro;
  } else {
    r.flags |= est::kMissingChannel;
    ++counters_.missing_gyro;
  }
  if (group_.accel_axes == 0b111) {
    hold_accel_ = group_.accel;
  } else {
    r.flags |= est::kMissingChannel;
    ++counters_.missing_accel;
  }
  r.gyro = {hold_gyro_[0], hold_gyro_[1], hold_gyro_[2]};
  r.accel = {hold_accel_[0], hold_accel_[1], hold_accel_[2]};
  if (group_.saturated) {
    r.flags |= est::kSaturated;
    ++counters_.saturated;
  }

  if (group_.has_counter) {
    const std::uint64_t mask = counter_mask();
    r.counter = static_cast<std::uint32_t>(group_.counter & 0xFFFFFFFFu);
    r.has_counter = true;
    if (have_last_counter_) {
      const std::uint64_t step = (group_.counter - last_counter_) & mask;
      if (step != 1) {
        r.flags |= est::kCounterGap;
        ++counters_.counter_gaps;
        if (step > 1 && step <= mask / 2)
          counters_.skipped += step - 1;
      }
    }
    have_last_counter_ = true;
    last_counter_ = group_.counter;
  } else {
    have_last_counter_ = false;  // continuity unknown: no gap is claimed for the next one
  }

  if (have_temp_ && group_.t_rx - temp_t_rx_ <= s_.temperature_timeout_s) {
    r.has_temp = true;
    r.temp_c = temp_c_;
  }

  if (has_time_signal_) {
    if (time_fresh_) {
      r.t_s = time_s_;
      time_fresh_ = false;
    } else {
      ++counters_.time_missing;
      r.t_s = have_last_time_ ? last_time_ + last_dt_ : group_.t_rx;
    }
  } else if (rate_hz_ > 0.0 && group_.has_counter) {
    if (clock_started_)
      clock_index_ +=
          static_cast<std::int64_t>((group_.counter - clock_last_counter_) & counter_mask());
    else
      clock_index_ = static_cast<std::int64_t>(group_.counter);
    clock_started_ = true;
    clock_last_counter_ = group_.counter;
    r.t_s = clock_.time(clock_index_, group_.t_rx, 1.0 / rate_hz_);
    counters_.time_resyncs = clock_.resyncs();
  } else {
    r.t_s = group_.t_rx;
  }
  if (have_last_time_ && r.t_s > last_time_)
    last_dt_ = r.t_s - last_time_;
  last_time_ = r.t_s;
  have_last_time_ = true;

  group_ = Group{};
  ++counters_.samples;
  out.push_back(r);
  ++emitted;
}

}  // namespace gaitd::proto
