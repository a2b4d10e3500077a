// How a lab export's header maps onto a raw sample (LabExportReader::Layout), and the
// functions that work it out from the header of each format (lab_export_headers.cpp).
#pragma once

#include <array>
#include <cstddef>
#include <cstdint>
#include <string>
#include <string_view>
#include <vector>

#include "gaitd/proto/column_spec.hpp"
#include "gaitd/proto/lab_export_reader.hpp"

namespace gaitd::proto {

inline constexpr std::size_t kNoColumn = static_cast<std::size_t>(-1);

struct LabExportReader::Layout {
  enum class Time : std::uint8_t {
    kRow,      // sample k at k / rate (no time column read)
    kSeconds,  // time column / per_second
    kCounter,  // unwrapped counter column / per_second
  };
  char delimiter = ',';
  std::array<std::size_t, 6> sensor{kNoColumn, kNoColumn, kNoColumn,
                                    kNoColumn, kNoColumn, kNoColumn};  // gyro x y z, acc x y z
  std::size_t temp = kNoColumn;
  Time time = Time::kRow;
  std::size_t time_column = kNoColumn;
  double per_second = 1.0;    // kSeconds: units per second; kCounter, kRow: samples per second
  unsigned counter_bits = 0;  // kCounter: wraps at 2^counter_bits (0: never)
  GyroUnit gyro_unit = GyroUnit::kDegPerS;
  AccelUnit accel_unit = AccelUnit::kMps2;
  double nominal_rate_hz = 0.0;  // 0: unknown
  std::string rate_source;
  std::string time_source;
  bool skip_empty_rows = false;  // Xsens: a row with no Acc_* / Gyr_* data is a lost packet
  std::size_t fields = 0;        // the rows' field count (the header's)
};

// What the header interpreters are given.
struct HeaderContext {
  const std::string& source;
  std::size_t line;  // of the header (the last header row)
  const LabExportSettings& settings;
  double preamble_rate_hz = 0.0;  // Xsens: the rate the preamble states, or 0
  std::size_t preamble_rate_line = 0;
  [[noreturn]] void fail(const std::string& message) const;
};

// names: the header's column names (trimmed, unquoted). Each throws InputError naming the
// column when the header is not one of its format.
LabExportReader::Layout xsens_layout(const std::vector<std::string>& names, const HeaderContext& c);
LabExportReader::Layout xio_layout(const std::vector<std::string>& names, const HeaderContext& c);
// sensors: row 1 (sensor names), axes: row 2 (axis names).
LabExportReader::Layout gaitmap_layout(const std::vector<std::string>& sensors,
                                       const std::vector<std::string>& axes,
                                       const HeaderContext& c);
LabExportReader::Layout columns_layout(const std::vector<std::string>& names,
                                       const HeaderContext& c);

}  // namespace gaitd::proto
