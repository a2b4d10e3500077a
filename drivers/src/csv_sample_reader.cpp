#include "gaitd/drivers/csv_sample_reader.hpp"

#include <algorithm>
#include <array>
#include <charconv>
#include <cmath>
#include <limits>
#include <utility>

#include "gaitd/proto/fast_decimal.hpp"

namespace gaitd::drivers {
namespace {

struct ColumnName {
  std::string_view name;
  bool required;  // when the time comes from the time_s column
};

// In the order of CsvSampleReader::Role, from kTime on.
constexpr std::array<ColumnName, 9> kColumns = {{{"time_s", true},
                                                 {"gyro_x", true},
                                                 {"gyro_y", true},
                                                 {"gyro_z", true},
                                                 {"acc_x", true},
                                                 {"acc_y", true},
                                                 {"acc_z", true},
                                                 {"temp_c", false},
                                                 {"counter", false}}};

constexpr std::string_view kBlanks = " \t";

std::string_view trim(std::string_view s) {
  const std::size_t b = s.find_first_not_of(kBlanks);
  if (b == std::string_view::npos)
    return {};
  const std::size_t e = s.find_last_not_of(kBlanks);
  return s.substr(b, e - b + 1);
}

std::string lower(std::string_view s) {
  std::string out(s);
  std::transform(out.begin(), out.end(), out.begin(), [](unsigned char c) {
    return static_cast<char>(c >= 'A' && c <= 'Z' ? c - 'A' + 'a' : c);
  });
  return out;
}

// A header name: trimmed, surrounding double quotes removed.
std::string_view header_name(std::string_view field) {
  field = trim(field);
  if (field.size() >= 2 && field.front() == '"' && field.back() == '"') {
    field = trim(field.substr(1, field.size() - 2));
  }
  return field;
}

std::vector<std::string_view> split(std::string_view line) {
  std::vector<std::string_view> out;
  for (;;) {
    const std::size_t comma = line.find(',');
    out.push_back(line.substr(0, comma));
    if (comma == std::string_view::npos)
      return out;
    line.remove_prefix(comma + 1);
  }
}

bool looks_numeric(std::string_view field) {
  field = trim(field);
  if (!field.empty() && field.front() == '+')
    field.remove_prefix(1);
  double x = 0.0;
  const auto r = std::from_chars(field.data(), field.data() + field.size(), x);
  return !field.empty() && r.ptr == field.data() + field.size();
}

std::string quoted(std::string_view s) {
  constexpr std::size_t kMax = 40;
  if (s.size() > kMax)
    return "'" + std::string(s.substr(0, kMax)) + "...'";
  return "'" + std::string(s) + "'";
}

}  // namespace

CsvSampleReader::CsvSampleReader(std::istream& in, std::string source_name,
                                 const CsvReaderSettings& s)
    : source_(std::move(source_name)), settings_(s), lines_(in, source_) {
  if (!(settings_.fixed_rate_hz >= 0.0) || !std::isfinite(settings_.fixed_rate_hz)) {
    throw proto::ConfigError(source_, 0, "the fixed sample rate must be a positive number of Hz");
  }
  read_header();
}

void CsvSampleReader::fail(const std::string& message) const {
  throw proto::InputError(source_, lines_.line_number(), message);
}

bool CsvSampleReader::read_content_line() {
  while (lines_.next(line_)) {
    if (!line_.empty() && line_.back() == '\r')
      line_.remove_suffix(1);
    if (lines_.line_number() == 1 && line_.substr(0, 3) == "\xEF\xBB\xBF")
      line_.remove_prefix(3);  // UTF-8 BOM
    const std::size_t first = line_.find_first_not_of(kBlanks);
    if (first == std::string::npos || line_[first] == '#')
      continue;
    return true;
  }
  return false;
}

void CsvSampleReader::read_header() {
  if (!read_content_line()) {
    if (lines_.line_number() == 0)
      throw proto::InputError(source_, 0, "empty file: no header line");
    fail("no header line: the file has only comments and blank lines");
  }
  const std::vector<std::string_view> fields = split(line_);
  if (std::all_of(fields.begin(), fields.end(), looks_numeric)) {
    fail(
        "no header line: the first line must name the columns, e.g. "
        "time_s,gyro_x,gyro_y,gyro_z,acc_x,acc_y,acc_z");
  }
  roles_.assign(fields.size(), Role::kIgnore);
  for (std::size_t i = 0; i < fields.size(); ++i) {
    names_.emplace_back(header_name(fields[i]));
    assign_role(i, names_.back());
  }
  std::string missing;
  for (std::size_t k = 0; k < kColumns.size(); ++k) {
    const Role role = static_cast<Role>(k + 1);
    const bool needed = kColumns[k].required && !(role == Role::kTime && !uses_time_column());
    if (needed && std::find(roles_.begin(), roles_.end(), role) == roles_.end()) {
      missing += (missing.empty() ? "" : ", ") + std::string(kColumns[k].name);
    }
  }
  if (!missing.empty()) {
    fail("missing column" + std::string(missing.find(',') == std::string::npos ? "" : "s") +
         " in the header: " + missing);
  }
}

void CsvSampleReader::assign_role(std::size_t column, std::string_view name) {
  const std::string key = lower(name);
  for (std::size_t k = 0; k < kColumns.size(); ++k) {
    if (key != kColumns[k].name)
      continue;
    const Role role = static_cast<Role>(k + 1);
    if (std::find(roles_.begin(), roles_.end(), role) != roles_.end()) {
      fail("column " + std::string(kColumns[k].name) + " appears twice in the header");
    }
    // With a fixed rate the time column is not read (it may hold anything).
    if (role == Role::kTime && !uses_time_column())
      return;
    roles_[column] = role;
    if (role == Role::kTemp)
      col_temp_ = column;
    if (role == Role::kCounter)
      col_counter_ = column;
    return;
  }
}

double CsvSampleReader::parse_number(std::string_view field, std::size_t column,
                                     bool finite_only) const {
  const std::string_view text = trim(field);
  std::string_view digits = text;
  if (!digits.empty() && digits.front() == '+')
    digits.remove_prefix(1);
  double x = 0.0;
  const auto r = std::from_chars(digits.data(), digits.data() + digits.size(), x);
  if (text.empty())
    fail("column " + names_[column] + ": empty field");
  if (r.ec == std::errc::result_out_of_range) {
    fail("column " + names_[column] + ": " + quoted(text) + " is out of range");
  }
  if (r.ec != std::errc() || r.ptr != digits.data() + digits.size()) {
    fail("column " + names_[column] + ": " + quoted(text) + " is not a number");
  }
  if (finite_only && !std::isfinite(x)) {
    fail("column " + names_[column] + ": " + quoted(text) + " is not a finite number");
  }
  return x;
}

std::uint32_t CsvSampleReader::parse_counter(std::string_view field, std::size_t column) const {
  const std::string_view text = trim(field);
  std::uint64_t n = 0;
  const auto r = std::from_chars(text.data(), text.data() + text.size(), n);
  if (text.empty())
    fail("column " + names_[column] + ": empty field");
  if (r.ec != std::errc() || r.ptr != text.data() + text.size() ||
      n > std::numeric_limits<std::uint32_t>::max()) {
    fail("column " + names_[column] + ": " + quoted(text) +
         " is not a sample counter (an integer from 0 to 4294967295)");
  }
  return static_cast<std::uint32_t>(n);
}

namespace {

bool is_blank(char c) {
  return c == ' ' || c == '\t';
}

// [p, end) without the blanks around it: trim() on a range, without find_first_not_of.
void trim_blanks(const char*& p, const char*& end) {
  while (p != end && is_blank(*p))
    ++p;
  while (end != p && is_blank(end[-1]))
    --end;
}

// A field's number as parse_number() reads it, or false where parse_number() would fail.
bool fast_number(const char* p, const char* end, double& out) {
  trim_blanks(p, end);
  if (p != end && *p == '+')
    ++p;
  if (p == end)
    return false;
  if (proto::parse_simple_decimal(p, end, out))
    return true;
  const auto r = std::from_chars(p, end, out);
  return r.ec == std::errc() && r.ptr == end;
}

}  // namespace

double* CsvSampleReader::value_of(est::RawSample& out, Role role) {
  switch (role) {
    case Role::kTime:
      return &out.t_s;
    case Role::kGx:
      return &out.gyro.x();
    case Role::kGy:
      return &out.gyro.y();
    case Role::kGz:
      return &out.gyro.z();
    case Role::kAx:
      return &out.accel.x();
    case Role::kAy:
      return &out.accel.y();
    case Role::kAz:
      return &out.accel.z();
    case Role::kTemp:
      return &out.temp_c;
    case Role::kIgnore:
    case Role::kCounter:
      break;
  }
  return nullptr;
}

bool CsvSampleReader::parse_fields_fast(est::RawSample& out) const {
  const char* p = line_.data();
  const char* const end = p + line_.size();
  const std::size_t n = roles_.size();
  for (std::size_t i = 0; i < n; ++i) {
    const char* q = p;
    while (q != end && *q != ',')
      ++q;
    if ((q == end) != (i + 1 == n))
      return false;  // too few fields, or more than the header's
    const Role role = roles_[i];
    if (role == Role::kCounter) {
      const char* a = p;
      const char* b = q;
      trim_blanks(a, b);
      std::uint64_t c = 0;
      const auto r = std::from_chars(a, b, c);
      if (a == b || r.ec != std::errc() || r.ptr != b ||
          c > std::numeric_limits<std::uint32_t>::max())
        return false;
      out.counter = static_cast<std::uint32_t>(c);
    } else if (role != Role::kIgnore) {
      double x = 0.0;
      if (!fast_number(p, q, x) || (role == Role::kTime && !std::isfinite(x)))
        return false;
      *value_of(out, role) = x;
    }
    p = q == end ? q : q + 1;
  }
  return true;
}

void CsvSampleReader::parse_fields(est::RawSample& out) {
  std::string_view rest(line_);
  for (std::size_t i = 0; i < roles_.size(); ++i) {
    const std::size_t comma = rest.find(',');
    const std::string_view field = rest.substr(0, comma);
    rest.remove_prefix(comma == std::string_view::npos ? rest.size() : comma + 1);
    const Role role = roles_[i];
    if (role == Role::kCounter)
      out.counter = parse_counter(field, i);
    else if (role != Role::kIgnore)
      *value_of(out, role) = parse_number(field, i, role == Role::kTime);
  }
}

bool CsvSampleReader::next(est::RawSample& out) {
  if (!read_content_line())
    return false;
  out = est::RawSample{};
  if (!parse_fields_fast(out)) {
    const std::size_t n_fields =
        1 + static_cast<std::size_t>(std::count(line_.begin(), line_.end(), ','));
    if (n_fields != roles_.size()) {
      fail("expected " + std::to_string(roles_.size()) + " fields as in the header, found " +
           std::to_string(n_fields));
    }
    out = est::RawSample{};
    parse_fields(out);
  }
  if (!uses_time_column())
    out.t_s = static_cast<double>(samples_) / settings_.fixed_rate_hz;
  out.has_temp = has_temp();
  out.has_counter = has_counter();
  if (out.has_counter && have_prev_ && out.counter != prev_counter_ + 1u) {
    out.flags |= est::kCounterGap;
  }
  have_prev_ = true;
  prev_counter_ = out.counter;
  ++samples_;
  return true;
}

}  // namespace gaitd::drivers
