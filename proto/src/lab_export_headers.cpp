// The header of each lab export format, read into a LabExportReader::Layout
// (docs/offline-csv.md describes each format).
#include <algorithm>
#include <cstdio>

#include "lab_export_layout.hpp"
#include "text_fields.hpp"

namespace gaitd::proto {
namespace {

using Layout = LabExportReader::Layout;

constexpr std::array<std::string_view, 6> kXsensNames = {"Gyr_X", "Gyr_Y", "Gyr_Z",
                                                         "Acc_X", "Acc_Y", "Acc_Z"};
constexpr std::array<std::string_view, 6> kGaitmapAxes = {"gyr_x", "gyr_y", "gyr_z",
                                                          "acc_x", "acc_y", "acc_z"};
constexpr std::array<std::string_view, 6> kXioLabels = {"gyroscope x",     "gyroscope y",
                                                        "gyroscope z",     "accelerometer x",
                                                        "accelerometer y", "accelerometer z"};
constexpr std::array<std::string_view, 6> kXioNames = {"Gyroscope X",     "Gyroscope Y",
                                                       "Gyroscope Z",     "Accelerometer X",
                                                       "Accelerometer Y", "Accelerometer Z"};

std::string hz(double rate) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.6g Hz", rate);
  return buf;
}

// "a, b, c" (at most 12 names, then "...").
std::string list(const std::vector<std::string>& names) {
  std::string out;
  for (std::size_t i = 0; i < names.size(); ++i) {
    if (i == 12)
      return out + ", ...";
    out += (i == 0 ? "" : ", ") + names[i];
  }
  return out;
}

// The index of the column named `wanted` (case-insensitive), or kNoColumn; a name that
// appears twice is an error.
std::size_t find_column(const std::vector<std::string>& names, std::string_view wanted,
                        const HeaderContext& c) {
  const std::string key = text::lower(wanted);
  std::size_t found = kNoColumn;
  for (std::size_t i = 0; i < names.size(); ++i) {
    if (text::lower(names[i]) != key)
      continue;
    if (found != kNoColumn)
      c.fail("column " + names[i] + " appears twice in the header");
    found = i;
  }
  return found;
}

void set_once(std::size_t& slot, std::size_t column, const std::vector<std::string>& names,
              const HeaderContext& c) {
  if (slot != kNoColumn)
    c.fail("column " + names[column] + " appears twice in the header");
  slot = column;
}

std::string missing_of(const Layout& l, const std::array<std::string_view, 6>& names) {
  std::string missing;
  for (std::size_t k = 0; k < 6; ++k) {
    if (l.sensor[k] == kNoColumn)
      missing += (missing.empty() ? "" : ", ") + std::string(names[k]);
  }
  return missing;
}

std::string missing_message(const std::string& missing) {
  return std::string("missing column") + (missing.find(',') == std::string::npos ? "" : "s") +
         " in the header: " + missing;
}

// x-io's "Gyroscope X (deg/s)": the label and the unit in the parentheses at the end.
void split_unit(std::string_view name, std::string_view& label, std::string_view& unit) {
  name = text::trim(name);
  const std::size_t open = name.rfind('(');
  if (open == std::string_view::npos || name.back() != ')') {
    label = name;
    unit = {};
    return;
  }
  label = text::trim(name.substr(0, open));
  unit = text::trim(name.substr(open + 1, name.size() - open - 2));
}

void rate_from_flag(Layout& l, const HeaderContext& c) {
  l.nominal_rate_hz = c.settings.rate_hz;
  l.rate_source = "--rate";
}

}  // namespace

void HeaderContext::fail(const std::string& message) const {
  throw InputError(source, line, message);
}

Layout xsens_layout(const std::vector<std::string>& names, const HeaderContext& c) {
  Layout l;
  l.gyro_unit = GyroUnit::kRadPerS;
  l.accel_unit = AccelUnit::kMps2;
  l.skip_empty_rows = true;
  for (std::size_t k = 0; k < 6; ++k)
    l.sensor[k] = find_column(names, kXsensNames[k], c);
  if (const std::string missing = missing_of(l, kXsensNames); !missing.empty()) {
    c.fail(missing_message(missing) +
           " (an Xsens export needs Acc_X, Acc_Y, Acc_Z, Gyr_X, Gyr_Y, Gyr_Z)");
  }
  l.temp = find_column(names, "Temperature", c);
  const std::size_t fine = find_column(names, "SampleTimeFine", c);
  const std::size_t counter = find_column(names, "PacketCounter", c);
  double rate = 0.0;
  if (c.settings.rate_hz > 0.0) {
    rate = c.settings.rate_hz;
    l.rate_source = "--rate";
  } else if (c.preamble_rate_hz > 0.0) {
    rate = c.preamble_rate_hz;
    l.rate_source = "the file's preamble, line " + std::to_string(c.preamble_rate_line);
  }
  l.nominal_rate_hz = rate;
  if (fine != kNoColumn) {
    l.time = Layout::Time::kCounter;
    l.time_column = fine;
    l.per_second = 1e4;
    l.counter_bits = 32;
    l.time_source = "the SampleTimeFine column (10 kHz ticks)";
  } else if (counter != kNoColumn) {
    if (rate <= 0.0) {
      c.fail(
          "no sample rate for the PacketCounter column: the file has no SampleTimeFine column "
          "and no preamble line that states the rate (\"Acquisition frequency: 100 Hz\" or "
          "\"// Update Rate: 100.0Hz\"); give --rate HZ");
    }
    l.time = Layout::Time::kCounter;
    l.time_column = counter;
    l.per_second = rate;
    l.counter_bits = 16;
    l.time_source = "the PacketCounter column / " + hz(rate);
  } else {
    if (c.settings.rate_hz <= 0.0) {
      c.fail(
          "no time: the header has neither SampleTimeFine nor PacketCounter; give --rate HZ to "
          "take the rows as samples at a fixed rate (lost packets would then go unseen)");
    }
    l.time = Layout::Time::kRow;
    l.per_second = rate;
    l.time_source = "the row number / " + hz(rate) + " (--rate)";
  }
  return l;
}

Layout xio_layout(const std::vector<std::string>& names, const HeaderContext& c) {
  Layout l;
  bool have_gyro_unit = false, have_accel_unit = false;
  std::size_t time = kNoColumn;
  double per_second = 1.0;
  for (std::size_t i = 0; i < names.size(); ++i) {
    std::string_view label, unit;
    split_unit(names[i], label, unit);
    const std::string key = text::lower(label);
    const auto k = std::find(kXioLabels.begin(), kXioLabels.end(), key);
    if (key == "time" || key == "timestamp") {
      const auto t = parse_time_unit(unit);
      if (!t || t->kind != TimeUnit::Kind::kSeconds)
        c.fail("column " + names[i] + ": not a time unit in parentheses (s, ms, us, ns)");
      set_once(time, i, names, c);
      per_second = t->per_second;
    } else if (k != kXioLabels.end()) {
      const std::size_t axis = static_cast<std::size_t>(k - kXioLabels.begin());
      set_once(l.sensor[axis], i, names, c);
      if (axis < 3) {
        const auto g = parse_gyro_unit(unit);
        if (!g)
          c.fail("column " + names[i] + ": not a gyroscope unit in parentheses (deg/s, rad/s)");
        if (have_gyro_unit && *g != l.gyro_unit)
          c.fail("column " + names[i] + ": the gyroscope axes are in different units");
        l.gyro_unit = *g;
        have_gyro_unit = true;
      } else {
        const auto a = parse_accel_unit(unit);
        if (!a)
          c.fail("column " + names[i] + ": not an accelerometer unit in parentheses (g, m/s2)");
        if (have_accel_unit && *a != l.accel_unit)
          c.fail("column " + names[i] + ": the accelerometer axes are in different units");
        l.accel_unit = *a;
        have_accel_unit = true;
      }
    } else if (key == "temperature" && text::is_celsius(unit)) {
      set_once(l.temp, i, names, c);
    }
  }
  if (const std::string missing = missing_of(l, kXioNames); !missing.empty()) {
    c.fail(missing_message(missing) +
           " (an x-io file needs Gyroscope X/Y/Z and Accelerometer X/Y/Z, each with its unit "
           "in parentheses)");
  }
  if (c.settings.rate_hz > 0.0) {
    l.time = Layout::Time::kRow;
    l.per_second = c.settings.rate_hz;
    l.time_source = "the row number / " + hz(c.settings.rate_hz) + " (--rate)";
    rate_from_flag(l, c);
  } else if (time != kNoColumn) {
    l.time = Layout::Time::kSeconds;
    l.time_column = time;
    l.per_second = per_second;
    l.time_source = "the " + names[time] + " column";
  } else {
    c.fail("missing column in the header: Time (s) (or give --rate HZ)");
  }
  return l;
}

Layout gaitmap_layout(const std::vector<std::string>& sensors, const std::vector<std::string>& axes,
                      const HeaderContext& c) {
  if (sensors.size() != axes.size()) {
    c.fail("the two header rows have " + std::to_string(sensors.size()) + " and " +
           std::to_string(axes.size()) + " fields");
  }
  std::vector<std::string> found;  // the sensors, in order, once each
  for (std::size_t i = 1; i < sensors.size(); ++i) {
    if (!sensors[i].empty() && std::find(found.begin(), found.end(), sensors[i]) == found.end())
      found.push_back(sensors[i]);
  }
  if (found.empty())
    c.fail("no sensor names in the first header row");
  std::string sensor;
  if (!c.settings.sensor.empty()) {
    const std::string want = text::lower(c.settings.sensor);
    for (const std::string& s : found) {
      if (text::lower(s) == want)
        sensor = s;
    }
    if (sensor.empty())
      c.fail("--sensor " + c.settings.sensor + ": not in the file (it holds " + list(found) + ")");
  } else if (found.size() == 1) {
    sensor = found[0];
  } else {
    c.fail("the file holds " + std::to_string(found.size()) + " sensors (" + list(found) +
           "): give --sensor NAME");
  }
  Layout l;
  l.gyro_unit = GyroUnit::kDegPerS;
  l.accel_unit = AccelUnit::kMps2;
  for (std::size_t i = 1; i < sensors.size(); ++i) {
    if (sensors[i] != sensor)
      continue;
    const std::string axis = text::lower(axes[i]);
    const auto k = std::find(kGaitmapAxes.begin(), kGaitmapAxes.end(), axis);
    if (k == kGaitmapAxes.end())
      continue;
    std::size_t& slot = l.sensor[static_cast<std::size_t>(k - kGaitmapAxes.begin())];
    if (slot != kNoColumn)
      c.fail("sensor " + sensor + ": axis " + axis + " appears twice in the header");
    slot = i;
  }
  if (const std::string missing = missing_of(l, kGaitmapAxes); !missing.empty()) {
    c.fail("sensor " + sensor + ": missing ax" +
           (missing.find(',') == std::string::npos ? "i" : "e") + "s " + missing +
           " in the header (gaitmap's axes: acc_x, acc_y, acc_z, gyr_x, gyr_y, "
           "gyr_z)");
  }
  if (c.settings.rate_hz <= 0.0) {
    c.fail(
        "a gaitmap file has no time column, only the sample index: give --rate HZ (gaitmap's "
        "example data is sampled at 204.8 Hz)");
  }
  l.time = Layout::Time::kCounter;
  l.time_column = 0;
  l.per_second = c.settings.rate_hz;
  l.time_source = "the sample index / " + hz(c.settings.rate_hz) + " (--rate)";
  rate_from_flag(l, c);
  return l;
}

Layout columns_layout(const std::vector<std::string>& names, const HeaderContext& c) {
  const ColumnSpec& spec = c.settings.columns;
  Layout l;
  std::array<std::size_t, 8> at{};
  for (std::size_t k = 0; k < kColumnKeys.size(); ++k) {
    at[k] = kNoColumn;
    if (spec.names[k].empty())
      continue;
    at[k] = find_column(names, spec.names[k], c);
    if (at[k] == kNoColumn) {
      c.fail("--columns " + std::string(kColumnKeys[k]) + "=" + spec.names[k] +
             ": no such column in the header (it has: " + list(names) + ")");
    }
  }
  for (std::size_t k = 0; k < 6; ++k)
    l.sensor[k] = at[k + 1];
  l.temp = at[static_cast<std::size_t>(ColumnKey::kTemp)];
  l.gyro_unit = spec.gyro_unit.value_or(GyroUnit::kDegPerS);
  l.accel_unit = spec.accel_unit.value_or(AccelUnit::kMps2);
  const std::size_t time = at[static_cast<std::size_t>(ColumnKey::kTime)];
  const double rate = c.settings.rate_hz;
  if (time != kNoColumn && spec.time_unit.kind == TimeUnit::Kind::kCounter) {
    if (rate <= 0.0) {
      c.fail("--columns time=" + spec.name(ColumnKey::kTime) +
             ": a counter needs --rate HZ (the rate it counts at)");
    }
    l.time = Layout::Time::kCounter;
    l.time_column = time;
    l.per_second = rate;
    l.counter_bits = spec.time_unit.counter_bits;
    l.time_source = "the " + names[time] + " column / " + hz(rate) + " (--rate)";
    rate_from_flag(l, c);
  } else if (time != kNoColumn && rate <= 0.0) {
    l.time = Layout::Time::kSeconds;
    l.time_column = time;
    l.per_second = spec.time_unit.per_second;
    l.time_source = "the " + names[time] + " column";
  } else {
    if (rate <= 0.0)
      c.fail("--columns names no time column: give time=NAME[:UNIT] or --rate HZ");
    l.time = Layout::Time::kRow;
    l.per_second = rate;
    l.time_source = "the row number / " + hz(rate) + " (--rate)";
    rate_from_flag(l, c);
  }
  return l;
}

}  // namespace gaitd::proto
