// The offline CSV reader (format: docs/offline-csv.md): one raw sample per line, read
// incrementally from a stream, so that a recording of any length is never held in memory.
//
//   # comment lines and blank lines are allowed anywhere
//   time_s,gyro_x,gyro_y,gyro_z,acc_x,acc_y,acc_z[,temp_c][,counter]
//   0.000,0.12,-0.40,0.03,0.51,0.02,9.79
//
// Columns are found by name (case-insensitive, any order); other columns are ignored. The
// values are passed on unchanged, in whatever units the file uses: the calibration turns them
// into SI. Every problem throws InputError with "file:line: message".
#pragma once

#include <cstddef>
#include <cstdint>
#include <istream>
#include <string>
#include <string_view>
#include <vector>

#include "gaitd/estimator/types.hpp"
#include "gaitd/proto/errors.hpp"
#include "gaitd/proto/line_reader.hpp"

namespace gaitd::drivers {

struct CsvReaderSettings {
  // > 0: the k-th sample (k = 0, 1, ...) is at t = k / fixed_rate_hz, and the time_s column
  // is optional (ignored when present). 0: time from the time_s column, which is then required.
  double fixed_rate_hz = 0.0;
};

class CsvSampleReader {
 public:
  // Reads up to and including the header line. source_name names the input in messages.
  // Throws proto::ConfigError for bad settings and proto::InputError for a bad header.
  CsvSampleReader(std::istream& in, std::string source_name, const CsvReaderSettings& s = {});

  // Reads the next sample into out; returns false at the end of the input. Throws
  // proto::InputError for a line that cannot be used: wrong field count, a field that is not
  // a number, a time that is not finite. Wrong but well-formed sensor data is passed on for
  // the calibration and the estimator to flag and count: NaN or infinity in a sensor or
  // temperature column, time going backwards or jumping.
  // Sets RawSample::has_temp / has_counter when the columns exist, and kCounterGap when the
  // counter does not follow the previous sample's (modulo 2^32).
  bool next(est::RawSample& out);

  bool has_temp() const { return col_temp_ != kNone; }
  bool has_counter() const { return col_counter_ != kNone; }
  bool uses_time_column() const { return settings_.fixed_rate_hz <= 0.0; }
  const std::vector<std::string>& columns() const { return names_; }
  const std::string& source_name() const { return source_; }
  std::size_t line_number() const { return lines_.line_number(); }  // of the last line read
  std::uint64_t samples_read() const { return samples_; }

 private:
  enum class Role : std::uint8_t { kIgnore, kTime, kGx, kGy, kGz, kAx, kAy, kAz, kTemp, kCounter };
  static constexpr std::size_t kNone = static_cast<std::size_t>(-1);

  bool read_content_line();  // next line that is neither blank nor a comment
  void read_header();
  void assign_role(std::size_t column, std::string_view name);
  [[noreturn]] void fail(const std::string& message) const;
  // finite_only: NaN and infinity are errors (the time column); otherwise they are values.
  double parse_number(std::string_view field, std::size_t column, bool finite_only) const;
  std::uint32_t parse_counter(std::string_view field, std::size_t column) const;
  void parse_fields(est::RawSample& out);
  // The usual line in one pass; false when it needs parse_fields' checks (and messages).
  bool parse_fields_fast(est::RawSample& out) const;
  static double* value_of(est::RawSample& out, Role role);  // null for kIgnore, kCounter

  std::string source_;
  CsvReaderSettings settings_;
  proto::LineReader lines_;
  std::string_view line_;  // the current line, in lines_ (valid until the next read)
  std::uint64_t samples_ = 0;

  std::vector<std::string> names_;
  std::vector<Role> roles_;
  std::size_t col_temp_ = kNone;
  std::size_t col_counter_ = kNone;

  bool have_prev_ = false;
  std::uint32_t prev_counter_ = 0;
};

}  // namespace gaitd::drivers
