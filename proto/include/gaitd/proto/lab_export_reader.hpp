// The readers of the recordings labs have, as their software writes them (docs/offline-csv.md):
// Xsens MT Manager text exports, x-io CSV files, gaitmap's two-header-row CSV, and any other
// CSV whose columns --columns names (column_spec.hpp). gaitd's own CSV is read by
// drivers::CsvSampleReader.
//
// One raw sample per data row, read incrementally from a stream (a recording of any length is
// never held in memory). The values are passed on unchanged; the reader says which units they
// are in (the file's, or gaitmap's and Xsens' conventions) and the calibration stage turns them
// into SI. Lost samples stay lost: a sample counter that skips values gives a gap in the time
// stamps, never a filled-in sample. Every problem with the file throws InputError with
// "file:line: message"; bad settings throw ConfigError.
#pragma once

#include <cstddef>
#include <cstdint>
#include <istream>
#include <memory>
#include <string>
#include <string_view>
#include <vector>

#include "gaitd/estimator/types.hpp"
#include "gaitd/proto/column_spec.hpp"
#include "gaitd/proto/errors.hpp"
#include "gaitd/proto/line_reader.hpp"
#include "gaitd/proto/recording_format.hpp"

namespace gaitd::proto {

struct LabExportSettings {
  RecordingFormat format = RecordingFormat::kXsens;  // kXsens, kXio, kGaitmap or kColumns
  // > 0 (--rate): the sample rate, Hz. What it does depends on the format (docs/offline-csv.md):
  // the rate of a sample counter (Xsens PacketCounter, gaitmap's index, --columns count), else
  // sample k at k / rate_hz with the time column not read. Xsens SampleTimeFine keeps its time.
  double rate_hz = 0.0;
  std::string sensor;  // kGaitmap: the sensor to read (needed when the file holds several)
  ColumnSpec columns;  // kColumns
};

class LabExportReader {
 public:
  // Reads the preamble and the header. Throws ConfigError for bad settings and InputError for
  // a file that cannot be read as settings.format.
  LabExportReader(std::istream& in, std::string source_name, const LabExportSettings& s);
  ~LabExportReader();
  LabExportReader(const LabExportReader&) = delete;
  LabExportReader& operator=(const LabExportReader&) = delete;

  // Reads the next sample into out; false at the end of the input. Throws InputError for a row
  // that cannot be used: wrong field count, a field that is not a number, a time that is not
  // finite, a counter out of its range. NaN and infinity in a sensor or temperature column
  // are passed on (the calibration flags them). Xsens rows whose Acc_* and Gyr_* fields are
  // all empty (a lost packet that the export kept as a row) are skipped and counted.
  bool next(est::RawSample& out);

  RecordingFormat format() const { return settings_.format; }
  GyroUnit gyro_unit() const;
  AccelUnit accel_unit() const;
  // The sample rate the file or --rate states, Hz; 0 when neither does (estimate it from the
  // time stamps). rate_source() says where it came from ("--rate", "the file's preamble").
  double nominal_rate_hz() const;
  const std::string& rate_source() const;
  // Where the time stamps come from, for messages: "the PacketCounter column / 100 Hz".
  const std::string& time_source() const;
  bool has_temp() const;
  const std::vector<std::string>& columns() const { return names_; }  // the header's names
  const std::string& source_name() const { return source_; }
  std::size_t line_number() const { return lines_.line_number(); }  // of the last line read
  std::uint64_t samples_read() const { return samples_; }
  std::uint64_t rows_skipped() const { return skipped_; }  // Xsens rows without data

  struct Layout;  // how the header's columns map onto a sample (lab_export_layout.hpp)

 private:
  bool read_content_line();  // next line that is neither blank nor a comment
  void read_header();
  [[noreturn]] void fail(const std::string& message) const;
  double number(std::size_t column, bool finite_only) const;
  double time_of(std::size_t column);

  std::string source_;
  LabExportSettings settings_;
  LineReader lines_;
  std::string_view line_;
  std::vector<std::string> names_;
  std::vector<std::string_view> fields_;
  std::unique_ptr<Layout> layout_;
  std::uint64_t samples_ = 0;
  std::uint64_t skipped_ = 0;
  bool have_counter_ = false;
  std::uint64_t prev_counter_ = 0;
  std::int64_t unwrapped_ = 0;
};

}  // namespace gaitd::proto
