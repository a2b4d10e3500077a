// The units a recording's columns are in, and gaitd-offline's --columns mapping of a CSV's
// columns onto time, gyroscope, accelerometer and temperature (docs/offline-csv.md,
// "Any other CSV: --columns").
//
//   time=t_ms:ms,gyro_x=GyrX:deg/s,gyro_y=GyrY:deg/s,gyro_z=GyrZ:deg/s,
//   acc_x=AccX:g,acc_y=AccY:g,acc_z=AccZ:g,temp_c=Temp
#pragma once

#include <array>
#include <cstddef>
#include <cstdint>
#include <optional>
#include <string>
#include <string_view>

namespace gaitd::proto {

// The units the readers of recordings report; the values themselves are passed on unchanged
// and the calibration stage turns them into SI (the same words as --gyro-unit, --accel-unit).
enum class GyroUnit : std::uint8_t { kDegPerS, kRadPerS };
enum class AccelUnit : std::uint8_t { kMps2, kG };
std::string_view unit_name(GyroUnit u);   // "deg/s", "rad/s"
std::string_view unit_name(AccelUnit u);  // "m/s2", "g"
// The unit a recording's header or a --columns entry names, or nothing. Accepts deg/s, dps,
// rad/s; m/s2, m/s^2, m/s², g (case-insensitive).
std::optional<GyroUnit> parse_gyro_unit(std::string_view text);
std::optional<AccelUnit> parse_accel_unit(std::string_view text);

// A time column's unit: seconds and their fractions, or a sample counter (time = n / rate)
// that wraps at 2^counter_bits (0: never wraps).
struct TimeUnit {
  enum class Kind : std::uint8_t { kSeconds, kCounter };
  Kind kind = Kind::kSeconds;
  double per_second = 1.0;  // kSeconds: the unit's count in a second (1, 1e3, 1e6, 1e9)
  unsigned counter_bits = 0;
};
// s, ms, us (µs), ns; count (never wraps), count16, count32. Nothing for other text.
std::optional<TimeUnit> parse_time_unit(std::string_view text);

// What --columns says. Keys in this order; an empty name = not given.
enum class ColumnKey : std::uint8_t { kTime, kGx, kGy, kGz, kAx, kAy, kAz, kTemp };
inline constexpr std::array<std::string_view, 8> kColumnKeys = {
    "time", "gyro_x", "gyro_y", "gyro_z", "acc_x", "acc_y", "acc_z", "temp_c"};

struct ColumnSpec {
  std::array<std::string, 8> names;     // header names, by ColumnKey
  TimeUnit time_unit;                   // when names[kTime] is given
  std::optional<GyroUnit> gyro_unit;    // nothing: none of gyro_* named one
  std::optional<AccelUnit> accel_unit;  // nothing: none of acc_* named one
  const std::string& name(ColumnKey k) const { return names[static_cast<std::size_t>(k)]; }
};

// Parses the text of --columns: comma-separated KEY=NAME[:UNIT] entries, KEY one of
// kColumnKeys, NAME a header name (matched without regard to case and surrounding blanks or
// double quotes), UNIT after the last ':' (so a NAME holding ':' needs its UNIT). gyro_* and
// acc_* are required, time and temp_c optional; the units of the three gyro (accelerometer)
// axes must agree. Throws ConfigError("--columns", 0, what is wrong).
ColumnSpec parse_column_spec(std::string_view text);

}  // namespace gaitd::proto
