// The lab export readers (proto/src/lab_export_*.cpp, docs/offline-csv.md), the --columns
// parser and the format detection on arbitrary text. The first byte picks the settings:
// bits 0-1 the format (xsens, xio, gaitmap, columns), bit 2 a rate (--rate 100), bit 3 a
// --sensor name, bit 4 the format from detect_format instead (when it finds one). For
// columns, the first line of the rest is the --columns text and the file follows.
//
// Asserts: detect_format never throws; RecordingHead gives the whole input back, its head a
// prefix of it; the readers throw only InputError (parse_column_spec only ConfigError), with
// one line naming fuzz.txt; time stamps are finite; counts and line numbers add up; rows are
// skipped only in the xsens format; NaN and infinity passed on are flagged by the calibration.
#include <cmath>
#include <cstdint>
#include <sstream>
#include <string>
#include <string_view>

#include "fuzz_support.hpp"
#include "gaitd/proto/column_spec.hpp"
#include "gaitd/proto/errors.hpp"
#include "gaitd/proto/lab_export_reader.hpp"
#include "gaitd/proto/recording_format.hpp"

using namespace gaitd;

namespace {

void check_one_line(const proto::FileError& e, std::string_view file) {
  const std::string_view what = e.what();
  FUZZ_CHECK(what.substr(0, file.size()) == file);
  FUZZ_CHECK(what.find('\n') == std::string_view::npos);
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  if (size == 0)
    return 0;
  const std::uint8_t pick = data[0];
  std::string text(reinterpret_cast<const char*>(data + 1), size - 1);

  const std::optional<proto::RecordingFormat> found = proto::detect_format(text);
  FUZZ_CHECK(found != proto::RecordingFormat::kAuto && found != proto::RecordingFormat::kColumns);
  {
    std::istringstream in(text);
    proto::RecordingHead head(in, "fuzz.txt");
    FUZZ_CHECK(text.compare(0, head.text().size(), head.text()) == 0);
    FUZZ_CHECK(proto::detect_format(head.text()) == found);
    std::ostringstream all;
    all << head.stream().rdbuf();
    FUZZ_CHECK(all.str() == text);
  }

  constexpr proto::RecordingFormat kFormats[] = {
      proto::RecordingFormat::kXsens, proto::RecordingFormat::kXio,
      proto::RecordingFormat::kGaitmap, proto::RecordingFormat::kColumns};
  proto::LabExportSettings s;
  s.format = kFormats[pick & 3];
  if ((pick & 16) != 0 && found && *found != proto::RecordingFormat::kGaitd)
    s.format = *found;
  s.rate_hz = (pick & 4) != 0 ? 100.0 : 0.0;
  if ((pick & 8) != 0)
    s.sensor = "left_sensor";
  if (s.format == proto::RecordingFormat::kColumns) {
    const std::size_t nl = text.find('\n');
    try {
      s.columns = proto::parse_column_spec(std::string_view(text).substr(0, nl));
    } catch (const proto::ConfigError& e) {
      check_one_line(e, "--columns");
      return 0;
    }
    text.erase(0, nl == std::string::npos ? text.size() : nl + 1);
  }

  std::istringstream in(text);
  try {
    proto::LabExportReader reader(in, "fuzz.txt", s);
    FUZZ_CHECK(reader.nominal_rate_hz() >= 0.0 && std::isfinite(reader.nominal_rate_hz()));
    FUZZ_CHECK(s.rate_hz == 0.0 || reader.nominal_rate_hz() == s.rate_hz);
    est::RawSample x;
    std::uint64_t k = 0;
    std::size_t prev_line = reader.line_number();
    while (reader.next(x)) {
      FUZZ_CHECK(std::isfinite(x.t_s));
      fuzz::check_sample(x);
      FUZZ_CHECK(x.has_temp == reader.has_temp());
      FUZZ_CHECK(!x.has_counter && x.flags == est::kSampleOk);
      FUZZ_CHECK(reader.line_number() > prev_line);
      prev_line = reader.line_number();
      ++k;
      FUZZ_CHECK(reader.samples_read() == k);
    }
    FUZZ_CHECK(reader.rows_skipped() == 0 || s.format == proto::RecordingFormat::kXsens);
  } catch (const proto::InputError& e) {
    check_one_line(e, "fuzz.txt");
  }
  return 0;
}
