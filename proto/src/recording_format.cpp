#include "gaitd/proto/recording_format.hpp"

#include <algorithm>
#include <array>
#include <cstring>
#include <exception>
#include <vector>

#include "gaitd/proto/errors.hpp"
#include "text_fields.hpp"

namespace gaitd::proto {
namespace {

constexpr std::array<std::string_view, 6> kNames = {"auto", "gaitd",   "xsens",
                                                    "xio",  "gaitmap", "columns"};

// Lines of the head that detect_format and RecordingHead look at: the content lines (at
// most two) and whether an Xsens preamble line came before them.
struct HeadLines {
  std::vector<std::string_view> content;
  bool xsens_preamble = false;
};

HeadLines scan(std::string_view head) {
  HeadLines h;
  bool first = true;
  while (!head.empty() && h.content.size() < 2) {
    const std::size_t nl = head.find('\n');
    const std::string_view line = text::clean_line(head.substr(0, nl), first);
    first = false;
    head.remove_prefix(nl == std::string_view::npos ? head.size() : nl + 1);
    switch (text::kind_of(line)) {
      case text::LineKind::kBlank:
      case text::LineKind::kComment:
        break;
      case text::LineKind::kXsensComment:
      case text::LineKind::kRate:
        if (h.content.empty())
          h.xsens_preamble = true;
        break;
      case text::LineKind::kContent:
        h.content.push_back(line);
        break;
    }
  }
  return h;
}

bool starts_with(std::string_view s, std::string_view prefix) {
  return s.substr(0, prefix.size()) == prefix;
}

}  // namespace

std::string_view format_name(RecordingFormat f) {
  return kNames[static_cast<std::size_t>(f)];
}

std::optional<RecordingFormat> parse_format_name(std::string_view name) {
  const auto it = std::find(kNames.begin(), kNames.end(), name);
  if (it == kNames.end())
    return std::nullopt;
  return static_cast<RecordingFormat>(it - kNames.begin());
}

std::optional<RecordingFormat> detect_format(std::string_view head) {
  const HeadLines h = scan(head);
  if (h.content.empty())
    return h.xsens_preamble ? std::optional(RecordingFormat::kXsens) : std::nullopt;
  const char delimiter = text::delimiter_of(h.content[0]);
  std::vector<std::string_view> fields;
  text::split(h.content[0], delimiter, fields);
  std::vector<std::string> names;
  for (const std::string_view f : fields)
    names.push_back(text::lower(text::header_name(f)));
  auto has = [&names](std::string_view n) {
    return std::find(names.begin(), names.end(), n) != names.end();
  };
  if (names[0] == "sensor" && h.content.size() == 2) {
    text::split(h.content[1], delimiter, fields);
    if (text::lower(text::header_name(fields[0])) == "axis")
      return RecordingFormat::kGaitmap;
  }
  if (h.xsens_preamble)
    return RecordingFormat::kXsens;
  if (delimiter == ',' && (has("gyro_x") || has("time_s")))
    return RecordingFormat::kGaitd;
  if (has("packetcounter") || has("sampletimefine") || has("gyr_x"))
    return RecordingFormat::kXsens;
  for (const std::string& n : names) {
    if (n == "time (s)" || starts_with(n, "gyroscope x (") || starts_with(n, "accelerometer x ("))
      return RecordingFormat::kXio;
  }
  return std::nullopt;
}

namespace {

// Reads the head (see RecordingHead) a character at a time from sb.
std::string read_head(std::istream& in, const std::string& name) {
  std::string head;
  std::streambuf* const sb = in.rdbuf();
  if (sb == nullptr)
    return head;
  std::size_t line_start = 0, lines = 0, content = 0;
  try {
    while (head.size() < RecordingHead::kMaxHeadBytes && content < 2) {
      const int c = sb->sbumpc();
      if (std::char_traits<char>::eq_int_type(c, std::char_traits<char>::eof()))
        break;
      head.push_back(std::char_traits<char>::to_char_type(c));
      if (head.back() != '\n')
        continue;
      const std::string_view line = text::clean_line(
          std::string_view(head).substr(line_start, head.size() - 1 - line_start), lines == 0);
      ++lines;
      line_start = head.size();
      if (text::kind_of(line) == text::LineKind::kContent)
        ++content;
    }
  } catch (const std::exception&) {  // the stream buffer's read failed
    throw InputError(name, lines + 1, "read error");
  }
  return head;
}

}  // namespace

RecordingHead::RecordingHead(std::istream& in, const std::string& name)
    : head_(read_head(in, name)), buf_(head_, in.rdbuf()), stream_(&buf_) {}

RecordingHead::ChainBuf::ChainBuf(std::string& head, std::streambuf* rest) : rest_(rest) {
  setg(head.data(), head.data(), head.data() + head.size());
}

std::streamsize RecordingHead::ChainBuf::showmanyc() {
  return rest_ == nullptr ? -1 : rest_->in_avail();
}

RecordingHead::ChainBuf::int_type RecordingHead::ChainBuf::underflow() {
  return rest_ == nullptr ? traits_type::eof() : rest_->sgetc();
}

RecordingHead::ChainBuf::int_type RecordingHead::ChainBuf::uflow() {
  return rest_ == nullptr ? traits_type::eof() : rest_->sbumpc();
}

std::streamsize RecordingHead::ChainBuf::xsgetn(char* s, std::streamsize n) {
  const std::streamsize here = std::min<std::streamsize>(n, egptr() - gptr());
  if (here > 0) {
    std::memcpy(s, gptr(), static_cast<std::size_t>(here));
    gbump(static_cast<int>(here));  // here <= kMaxHeadBytes
  }
  if (here == n || rest_ == nullptr)
    return here;
  return here + rest_->sgetn(s + here, n - here);
}

}  // namespace gaitd::proto
