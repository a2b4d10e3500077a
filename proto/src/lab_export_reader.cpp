#include "gaitd/proto/lab_export_reader.hpp"

#include <algorithm>
#include <array>
#include <charconv>
#include <cmath>
#include <utility>

#include "gaitd/proto/fast_decimal.hpp"
#include "lab_export_layout.hpp"
#include "text_fields.hpp"

namespace gaitd::proto {
namespace {

using Layout = LabExportReader::Layout;

// A number filling text (blanks around it allowed, a leading '+' too), as the gaitd CSV reader
// reads it. decimal_comma: a ',' stands for the decimal point (a ';' or tab separated export
// written in a locale that uses it).
enum class Parsed { kOk, kEmpty, kBad, kRange };
Parsed parse_number(std::string_view text, bool decimal_comma, double& out) {
  text = text::trim(text);
  if (!text.empty() && text.front() == '+')
    text.remove_prefix(1);
  if (text.empty())
    return Parsed::kEmpty;
  std::array<char, 64> copy{};
  if (decimal_comma && text.find(',') != std::string_view::npos) {
    if (text.size() > copy.size())
      return Parsed::kBad;
    std::replace_copy(text.begin(), text.end(), copy.begin(), ',', '.');
    text = std::string_view(copy.data(), text.size());
  }
  const char* const end = text.data() + text.size();
  if (parse_simple_decimal(text.data(), end, out))
    return Parsed::kOk;
  const auto r = std::from_chars(text.data(), end, out);
  if (r.ec == std::errc::result_out_of_range)
    return Parsed::kRange;
  return r.ec == std::errc() && r.ptr == end ? Parsed::kOk : Parsed::kBad;
}

bool looks_numeric(std::string_view field) {
  double x = 0.0;
  return parse_number(field, false, x) == Parsed::kOk;
}

std::string quoted(std::string_view s) {
  constexpr std::size_t kMax = 40;
  s = text::trim(s);
  if (s.size() > kMax)
    return "'" + std::string(s.substr(0, kMax)) + "...'";
  return "'" + std::string(s) + "'";
}

bool blank(std::string_view field) {
  return field.find_first_not_of(text::kBlanks) == std::string_view::npos;
}

// The rate a preamble line states ("Acquisition frequency: 100 Hz", "// Update Rate: 100.0Hz",
// "// Sample rate: 100"), 0 when the line is about something else, -1 when it names a rate
// but gives no usable number.
double preamble_rate(std::string_view line) {
  line = text::trim(line);
  if (line.substr(0, 2) == "//")
    line = text::trim(line.substr(2));
  const std::size_t colon = line.find(':');
  if (colon == std::string_view::npos)
    return 0.0;
  const std::string key = text::lower(text::trim(line.substr(0, colon)));
  if (key != "acquisition frequency" && key != "update rate" && key != "sample rate" &&
      key != "sampling rate" && key != "output rate")
    return 0.0;
  std::string_view value = text::trim(line.substr(colon + 1));
  if (value.size() >= 2 && text::lower(value.substr(value.size() - 2)) == "hz")
    value = text::trim(value.substr(0, value.size() - 2));
  double rate = 0.0;
  if (parse_number(value, true, rate) != Parsed::kOk || !std::isfinite(rate) || rate <= 0.0 ||
      rate > 1e6)
    return -1.0;
  return rate;
}

}  // namespace

LabExportReader::LabExportReader(std::istream& in, std::string source_name,
                                 const LabExportSettings& s)
    : source_(std::move(source_name)), settings_(s), lines_(in, source_) {
  if (!(settings_.rate_hz >= 0.0) || !std::isfinite(settings_.rate_hz)) {
    throw ConfigError(source_, 0, "the sample rate must be a positive number of Hz");
  }
  const RecordingFormat f = settings_.format;
  if (f != RecordingFormat::kXsens && f != RecordingFormat::kXio &&
      f != RecordingFormat::kGaitmap && f != RecordingFormat::kColumns) {
    throw ConfigError(source_, 0,
                      "the lab export reader reads the xsens, xio, gaitmap and columns formats");
  }
  read_header();
}

LabExportReader::~LabExportReader() = default;

GyroUnit LabExportReader::gyro_unit() const {
  return layout_->gyro_unit;
}
AccelUnit LabExportReader::accel_unit() const {
  return layout_->accel_unit;
}
double LabExportReader::nominal_rate_hz() const {
  return layout_->nominal_rate_hz;
}
const std::string& LabExportReader::rate_source() const {
  return layout_->rate_source;
}
const std::string& LabExportReader::time_source() const {
  return layout_->time_source;
}
bool LabExportReader::has_temp() const {
  return layout_->temp != kNoColumn;
}

void LabExportReader::fail(const std::string& message) const {
  throw InputError(source_, lines_.line_number(), message);
}

bool LabExportReader::read_content_line() {
  std::string_view raw;
  while (lines_.next(raw)) {
    line_ = text::clean_line(raw, lines_.line_number() == 1);
    const std::size_t first = line_.find_first_not_of(text::kBlanks);
    if (first == std::string_view::npos || line_[first] == '#' || line_.substr(first, 2) == "//")
      continue;
    return true;
  }
  return false;
}

void LabExportReader::read_header() {
  double rate = 0.0;
  std::size_t rate_line = 0;
  std::string_view raw;
  for (;;) {
    if (!lines_.next(raw)) {
      if (lines_.line_number() == 0)
        throw InputError(source_, 0, "empty file: no header line");
      fail("no header line: the file has only comments, blank lines and a preamble");
    }
    line_ = text::clean_line(raw, lines_.line_number() == 1);
    const text::LineKind kind = text::kind_of(line_);
    if (kind == text::LineKind::kContent)
      break;
    if (kind != text::LineKind::kXsensComment && kind != text::LineKind::kRate)
      continue;
    const double r = preamble_rate(line_);
    if (r < 0.0)
      fail("the preamble line " + quoted(line_) + " gives no rate in Hz");
    if (r > 0.0 && rate_line == 0) {
      rate = r;
      rate_line = lines_.line_number();
    }
  }
  const char delimiter = text::delimiter_of(line_);
  auto names_of = [this, delimiter](std::vector<std::string>& out) {
    text::split(line_, delimiter, fields_);
    out.clear();
    for (const std::string_view f : fields_)
      out.emplace_back(text::header_name(f));
    while (out.size() > 1 && out.back().empty())  // a delimiter at the end of the line
      out.pop_back();
  };
  names_of(names_);
  if (std::all_of(fields_.begin(), fields_.end(), looks_numeric))
    fail("no header line: the first line must name the columns");
  Layout layout;
  switch (settings_.format) {
    case RecordingFormat::kGaitmap: {
      std::vector<std::string> sensors = names_;
      if (!read_content_line())
        fail("the second header row (the axes: axis,acc_x,...) is missing");
      std::vector<std::string> axes;
      names_of(axes);
      layout = gaitmap_layout(sensors, axes, HeaderContext{source_, line_number(), settings_});
      names_.assign(sensors.size(), std::string());
      names_[0] = "index";
      for (std::size_t i = 1; i < sensors.size(); ++i)
        names_[i] = sensors[i] + "/" + (i < axes.size() ? axes[i] : std::string());
      break;
    }
    case RecordingFormat::kXsens:
      layout =
          xsens_layout(names_, HeaderContext{source_, line_number(), settings_, rate, rate_line});
      break;
    case RecordingFormat::kXio:
      layout = xio_layout(names_, HeaderContext{source_, line_number(), settings_});
      break;
    default:
      layout = columns_layout(names_, HeaderContext{source_, line_number(), settings_});
      break;
  }
  layout.delimiter = delimiter;
  layout.fields = names_.size();
  layout_ = std::make_unique<Layout>(std::move(layout));
}

double LabExportReader::number(std::size_t column, bool finite_only) const {
  double x = 0.0;
  const std::string_view field = fields_[column];
  switch (parse_number(field, layout_->delimiter != ',', x)) {
    case Parsed::kOk:
      break;
    case Parsed::kEmpty:
      fail("column " + names_[column] + ": empty field");
    case Parsed::kRange:
      fail("column " + names_[column] + ": " + quoted(field) + " is out of range");
    case Parsed::kBad:
      fail("column " + names_[column] + ": " + quoted(field) + " is not a number");
  }
  if (finite_only && !std::isfinite(x))
    fail("column " + names_[column] + ": " + quoted(field) + " is not a finite number");
  return x;
}

// The time of a counter column: the counter unwrapped (a step of at most half its range
// forwards, or less back) over the rate it counts at.
double LabExportReader::time_of(std::size_t column) {
  const Layout& l = *layout_;
  const double v = number(column, true);
  const double limit = l.counter_bits == 0 ? 9007199254740992.0  // 2^53
                                           : std::ldexp(1.0, static_cast<int>(l.counter_bits));
  if (v < 0.0 || v != std::floor(v) || (l.counter_bits == 0 ? v > limit : v >= limit)) {
    fail("column " + names_[column] + ": " + quoted(fields_[column]) +
         (l.counter_bits == 16   ? " is not a 16-bit counter (a whole number from 0 to 65535)"
          : l.counter_bits == 32 ? " is not a 32-bit counter (a whole number from 0 to 4294967295)"
                                 : " is not a sample count (a whole number >= 0)"));
  }
  const auto raw = static_cast<std::uint64_t>(v);
  if (!have_counter_ || l.counter_bits == 0) {
    unwrapped_ = static_cast<std::int64_t>(raw);
  } else {
    const std::uint64_t range = std::uint64_t{1} << l.counter_bits;
    const std::uint64_t step = (raw - prev_counter_) & (range - 1);
    if (step < range / 2)
      unwrapped_ += static_cast<std::int64_t>(step);
    else
      unwrapped_ -= static_cast<std::int64_t>(range - step);
  }
  have_counter_ = true;
  prev_counter_ = raw;
  return static_cast<double>(unwrapped_) / l.per_second;
}

bool LabExportReader::next(est::RawSample& out) {
  const Layout& l = *layout_;
  for (;;) {
    if (!read_content_line())
      return false;
    text::split(line_, l.delimiter, fields_);
    if (fields_.size() != l.fields &&
        (fields_.size() < l.fields ||
         !std::all_of(fields_.begin() + static_cast<std::ptrdiff_t>(l.fields), fields_.end(),
                      blank))) {
      fail("expected " + std::to_string(l.fields) + " fields as in the header, found " +
           std::to_string(fields_.size()));
    }
    out = est::RawSample{};
    switch (l.time) {
      case Layout::Time::kSeconds:
        out.t_s = number(l.time_column, true) / l.per_second;
        break;
      case Layout::Time::kCounter:
        out.t_s = time_of(l.time_column);
        break;
      case Layout::Time::kRow:
        out.t_s = static_cast<double>(samples_) / l.per_second;
        break;
    }
    if (l.skip_empty_rows && std::all_of(l.sensor.begin(), l.sensor.end(),
                                         [this](std::size_t c) { return blank(fields_[c]); })) {
      ++skipped_;
      continue;
    }
    out.gyro = {number(l.sensor[0], false), number(l.sensor[1], false), number(l.sensor[2], false)};
    out.accel = {number(l.sensor[3], false), number(l.sensor[4], false),
                 number(l.sensor[5], false)};
    if (l.temp != kNoColumn) {
      out.temp_c = number(l.temp, false);
      out.has_temp = true;
    }
    ++samples_;
    return true;
  }
}

}  // namespace gaitd::proto
