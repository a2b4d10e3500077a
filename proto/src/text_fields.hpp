// Small text helpers shared by the readers of lab exports and the format detection
// (recording_format.cpp, lab_export_*.cpp): not part of proto's interface.
#pragma once

#include <optional>
#include <string>
#include <string_view>
#include <vector>

namespace gaitd::proto::text {

inline constexpr std::string_view kBlanks = " \t";

inline std::string_view trim(std::string_view s) {
  const std::size_t b = s.find_first_not_of(kBlanks);
  if (b == std::string_view::npos)
    return {};
  return s.substr(b, s.find_last_not_of(kBlanks) - b + 1);
}

inline std::string lower(std::string_view s) {
  std::string out(s);
  for (char& c : out) {
    if (c >= 'A' && c <= 'Z')
      c = static_cast<char>(c - 'A' + 'a');
  }
  return out;
}

// A header name: trimmed, surrounding double quotes removed (as the gaitd CSV reader does).
inline std::string_view header_name(std::string_view field) {
  field = trim(field);
  if (field.size() >= 2 && field.front() == '"' && field.back() == '"')
    field = trim(field.substr(1, field.size() - 2));
  return field;
}

// The fields of line between the delimiters, into out (its storage reused).
inline void split(std::string_view line, char delimiter, std::vector<std::string_view>& out) {
  out.clear();
  for (;;) {
    const std::size_t at = line.find(delimiter);
    out.push_back(line.substr(0, at));
    if (at == std::string_view::npos)
      return;
    line.remove_prefix(at + 1);
  }
}

// The delimiter of a header line: a tab if it has one, else ';' if it has one, else ','.
inline char delimiter_of(std::string_view header) {
  if (header.find('\t') != std::string_view::npos)
    return '\t';
  return header.find(';') != std::string_view::npos ? ';' : ',';
}

// A line as the readers see it: without its '\r' (Windows line ends) and, on line 1, without
// a UTF-8 byte-order mark.
inline std::string_view clean_line(std::string_view line, bool first) {
  if (!line.empty() && line.back() == '\r')
    line.remove_suffix(1);
  if (first && line.substr(0, 3) == "\xEF\xBB\xBF")
    line.remove_prefix(3);
  return line;
}

// A unit word for degrees Celsius: degC, C or °C (case-insensitive).
inline bool is_celsius(std::string_view unit) {
  const std::string u = lower(trim(unit));
  return u == "degc" || u == "c" ||
         u == "\xC2\xB0"
              "c";
}

enum class LineKind { kBlank, kComment, kXsensComment, kRate, kContent };

// kBlank: only blanks; kComment: first non-blank '#'; kXsensComment: first non-blanks "//";
// kRate: "Acquisition frequency: ..." (an Xsens preamble line, case-insensitive); else content.
inline LineKind kind_of(std::string_view line) {
  const std::string_view t = trim(line);
  if (t.empty())
    return LineKind::kBlank;
  if (t.front() == '#')
    return LineKind::kComment;
  if (t.substr(0, 2) == "//")
    return LineKind::kXsensComment;
  const std::size_t colon = t.find(':');
  if (colon != std::string_view::npos && lower(trim(t.substr(0, colon))) == "acquisition frequency")
    return LineKind::kRate;
  return LineKind::kContent;
}

}  // namespace gaitd::proto::text
