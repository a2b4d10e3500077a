#include "gaitd/proto/column_spec.hpp"

#include <algorithm>
#include <vector>

#include "gaitd/proto/errors.hpp"
#include "text_fields.hpp"

namespace gaitd::proto {
namespace {

using text::lower;
using text::trim;

[[noreturn]] void fail(const std::string& message) {
  throw ConfigError("--columns", 0, message);
}

}  // namespace

std::string_view unit_name(GyroUnit u) {
  return u == GyroUnit::kDegPerS ? "deg/s" : "rad/s";
}

std::string_view unit_name(AccelUnit u) {
  return u == AccelUnit::kG ? "g" : "m/s2";
}

std::optional<GyroUnit> parse_gyro_unit(std::string_view text) {
  const std::string u = lower(trim(text));
  if (u == "deg/s" || u == "dps" || u == "°/s")
    return GyroUnit::kDegPerS;
  if (u == "rad/s")
    return GyroUnit::kRadPerS;
  return std::nullopt;
}

std::optional<AccelUnit> parse_accel_unit(std::string_view text) {
  const std::string u = lower(trim(text));
  if (u == "m/s2" || u == "m/s^2" || u == "m/s\xC2\xB2")  // m/s²
    return AccelUnit::kMps2;
  if (u == "g")
    return AccelUnit::kG;
  return std::nullopt;
}

std::optional<TimeUnit> parse_time_unit(std::string_view text) {
  const std::string u = lower(trim(text));
  TimeUnit t;
  if (u == "s")
    return t;
  if (u == "ms" || u == "us" || u == "\xC2\xB5s" || u == "ns") {  // µs
    t.per_second = u == "ms" ? 1e3 : u == "ns" ? 1e9 : 1e6;
    return t;
  }
  t.kind = TimeUnit::Kind::kCounter;
  if (u == "count")
    return t;
  if (u == "count16" || u == "count32") {
    t.counter_bits = u == "count16" ? 16 : 32;
    return t;
  }
  return std::nullopt;
}

ColumnSpec parse_column_spec(std::string_view text) {
  ColumnSpec spec;
  if (trim(text).empty())
    fail("empty: give KEY=NAME[:UNIT] entries separated by commas, e.g. gyro_x=GyrX:deg/s");
  std::vector<std::string_view> entries;
  for (std::size_t start = 0;;) {
    const std::size_t comma = text.find(',', start);
    entries.push_back(text.substr(start, comma == std::string_view::npos ? comma : comma - start));
    if (comma == std::string_view::npos)
      break;
    start = comma + 1;
  }
  for (const std::string_view raw : entries) {
    const std::string_view entry = trim(raw);
    const std::size_t eq = entry.find('=');
    if (entry.empty())
      fail("an empty entry (two commas in a row, or one at the end)");
    if (eq == std::string_view::npos)
      fail("'" + std::string(entry) + "' is not KEY=NAME[:UNIT]");
    const std::string key = lower(trim(entry.substr(0, eq)));
    std::string_view name = trim(entry.substr(eq + 1));
    const auto k = std::find(kColumnKeys.begin(), kColumnKeys.end(), key);
    if (k == kColumnKeys.end()) {
      fail("unknown key '" + key +
           "' (keys: time, gyro_x, gyro_y, gyro_z, acc_x, acc_y, acc_z, temp_c)");
    }
    const auto key_id = static_cast<ColumnKey>(k - kColumnKeys.begin());
    std::string& slot = spec.names[static_cast<std::size_t>(key_id)];
    if (!slot.empty())
      fail(key + " is given twice");
    std::string_view unit;
    const std::size_t colon = name.rfind(':');
    if (colon != std::string_view::npos) {
      unit = trim(name.substr(colon + 1));
      name = trim(name.substr(0, colon));
    }
    if (name.size() >= 2 && name.front() == '"' && name.back() == '"')
      name = trim(name.substr(1, name.size() - 2));
    if (name.empty())
      fail(key + ": no column name");
    slot = std::string(name);
    if (colon == std::string_view::npos)
      continue;
    if (key_id == ColumnKey::kTime) {
      const auto t = parse_time_unit(unit);
      if (!t)
        fail("time: unknown unit '" + std::string(unit) +
             "' (s, ms, us, ns, count, count16, count32)");
      spec.time_unit = *t;
    } else if (key_id == ColumnKey::kTemp) {
      if (!text::is_celsius(unit))
        fail("temp_c: unknown unit '" + std::string(unit) + "' (degC)");
    } else if (key.substr(0, 4) == "gyro") {
      const auto g = parse_gyro_unit(unit);
      if (!g)
        fail(key + ": unknown unit '" + std::string(unit) + "' (deg/s, rad/s)");
      if (spec.gyro_unit && *spec.gyro_unit != *g)
        fail("the gyro axes are given in different units: give all three the same");
      spec.gyro_unit = g;
    } else {
      const auto a = parse_accel_unit(unit);
      if (!a)
        fail(key + ": unknown unit '" + std::string(unit) + "' (m/s2, g)");
      if (spec.accel_unit && *spec.accel_unit != *a)
        fail("the accelerometer axes are given in different units: give all three the same");
      spec.accel_unit = a;
    }
  }
  std::string missing;
  for (std::size_t k = 1; k <= 6; ++k) {
    if (spec.names[k].empty())
      missing += (missing.empty() ? "" : ", ") + std::string(kColumnKeys[k]);
  }
  if (!missing.empty())
    fail("missing " + missing + " (gyro_x ... acc_z are needed)");
  return spec;
}

}  // namespace gaitd::proto
