#include "gaitd/proto/candump_log.hpp"

#include <array>
#include <charconv>
#include <cmath>
#include <cstdint>
#include <cstdio>

#include "gaitd/proto/errors.hpp"
#include "gaitd/proto/fast_decimal.hpp"

namespace gaitd::proto {
namespace {

// The value of each hex digit, -1 for any other character.
constexpr std::array<std::int8_t, 256> kHexValue = [] {
  std::array<std::int8_t, 256> t{};
  for (int c = 0; c < 256; ++c) {
    t[static_cast<std::size_t>(c)] = static_cast<std::int8_t>(c >= '0' && c <= '9'   ? c - '0'
                                                              : c >= 'a' && c <= 'f' ? c - 'a' + 10
                                                              : c >= 'A' && c <= 'F' ? c - 'A' + 10
                                                                                     : -1);
  }
  return t;
}();

int hex_digit(char c) {
  return kHexValue[static_cast<unsigned char>(c)];
}

bool valid_fd_length(std::size_t n) {
  return n <= 8 || n == 12 || n == 16 || n == 20 || n == 24 || n == 32 || n == 48 || n == 64;
}

// The first blank (space or tab) of s, or npos: find_first_of(" \t") without a memchr per
// character.
std::size_t find_blank(std::string_view s) {
  for (std::size_t i = 0; i < s.size(); ++i) {
    if (s[i] == ' ' || s[i] == '\t')
      return i;
  }
  return std::string_view::npos;
}

std::string_view trim(std::string_view s) {
  while (!s.empty() && (s.front() == ' ' || s.front() == '\t'))
    s.remove_prefix(1);
  while (!s.empty() && (s.back() == ' ' || s.back() == '\t' || s.back() == '\r')) {
    s.remove_suffix(1);
  }
  return s;
}

}  // namespace

std::optional<CandumpRecord> parse_candump_line(std::string_view line, const std::string& file,
                                                std::size_t line_no) {
  CandumpRecord r;
  if (!parse_candump_line(line, file, line_no, r))
    return std::nullopt;
  return r;
}

bool parse_candump_line(std::string_view line, const std::string& file, std::size_t line_no,
                        CandumpRecord& r) {
  auto fail = [&](const std::string& what) -> bool { throw InputError(file, line_no, what); };
  line = trim(line);
  if (line.empty() || line.front() == '#')
    return false;
  r.frame = CanFrame{};
  r.error_frame = false;
  r.remote = false;
  // (SECONDS.FRACTION)
  if (line.front() != '(')
    return fail("expected \"(time stamp)\" at the start of the line");
  const std::size_t close = line.find(')');
  if (close == std::string_view::npos)
    return fail("no closing \")\" after the time stamp");
  const std::string_view ts = line.substr(1, close - 1);
  double t = 0.0;
  if (!parse_simple_decimal(ts.data(), ts.data() + ts.size(), t)) {
    const auto tr = std::from_chars(ts.data(), ts.data() + ts.size(), t);
    // from_chars also reads "nan" and "inf": not a time (found by tests/fuzz/fuzz_candump).
    if (tr.ec != std::errc() || tr.ptr != ts.data() + ts.size() || !std::isfinite(t)) {
      return fail("bad time stamp \"" + std::string(ts) + "\"");
    }
  }
  r.frame.t_s = t;
  line = trim(line.substr(close + 1));
  // Interface.
  const std::size_t sp = find_blank(line);
  if (sp == std::string_view::npos)
    return fail("expected \"interface id#data\" after the time");
  r.iface.assign(line.substr(0, sp));  // keeps its storage from the last record
  line = trim(line.substr(sp + 1));
  const std::size_t end = find_blank(line);
  const std::string_view frame = line.substr(0, end);  // trailing fields are ignored
  // Id.
  const std::size_t hash = frame.find('#');
  if (hash == std::string_view::npos)
    return fail("no '#' between CAN id and data");
  const std::string_view id = frame.substr(0, hash);
  if (id.size() != 3 && id.size() != 8) {
    return fail("bad CAN id \"" + std::string(id) + "\" (3 or 8 hex digits)");
  }
  std::uint32_t idv = 0;
  for (char c : id) {
    const int d = hex_digit(c);
    if (d < 0)
      return fail("bad CAN id \"" + std::string(id) + "\"");
    idv = idv * 16 + static_cast<std::uint32_t>(d);
  }
  r.frame.extended = id.size() == 8;
  if (r.frame.extended) {
    r.error_frame = (idv & kCanErrFlag) != 0;
    idv &= 0x1FFFFFFFu;
  } else if (idv > 0x7FF) {
    return fail("standard CAN id \"" + std::string(id) + "\" above 7FF");
  }
  r.frame.id = idv;
  // Data.
  std::string_view data = frame.substr(hash + 1);
  if (!data.empty() && data.front() == '#') {
    r.frame.fd = true;
    data.remove_prefix(1);
    if (data.empty() || hex_digit(data.front()) < 0)
      return fail("CAN FD frame without its flags digit");
    data.remove_prefix(1);
  } else if (!data.empty() && (data.front() == 'R' || data.front() == 'r')) {
    r.remote = true;
    return true;
  }
  if (data.size() % 2 != 0)
    return fail("odd number of hex digits in the data");
  const std::size_t n = data.size() / 2;
  if (n > (r.frame.fd ? 64u : 8u) || (r.frame.fd && !valid_fd_length(n))) {
    return fail(std::to_string(n) + " data bytes: not a valid " +
                (r.frame.fd ? std::string("CAN FD") : std::string("classic CAN")) + " length");
  }
  for (std::size_t i = 0; i < n; ++i) {
    const int hi = hex_digit(data[2 * i]), lo = hex_digit(data[2 * i + 1]);
    if (hi < 0 || lo < 0)
      return fail("bad hex digit in the data");
    r.frame.data[i] = static_cast<std::uint8_t>(hi * 16 + lo);
  }
  r.frame.len = static_cast<std::uint8_t>(n);
  return true;
}

std::string format_candump_line(const CanFrame& f, std::string_view iface) {
  // Room for any double in %.6f (DBL_MAX has 309 integer digits): a shorter buffer cut off
  // large time stamps, and the line no longer parsed (found by tests/fuzz/fuzz_candump).
  char head[400];
  std::snprintf(head, sizeof head, "(%.6f) ", f.t_s);
  std::string out = head;
  out += iface;
  char id[16];
  if (f.extended) {
    std::snprintf(id, sizeof id, " %08X#", static_cast<unsigned>(f.id & 0x1FFFFFFFu));
  } else {
    std::snprintf(id, sizeof id, " %03X#", static_cast<unsigned>(f.id & 0x7FFu));
  }
  out += id;
  if (f.fd)
    out += "#0";
  static constexpr char kHex[] = "0123456789ABCDEF";
  for (std::size_t i = 0; i < f.len; ++i) {
    out += kHex[f.data[i] >> 4];
    out += kHex[f.data[i] & 0xF];
  }
  return out;
}

bool CandumpReader::next(CandumpRecord& out) {
  std::string_view line;
  while (lines_.next(line)) {
    if (parse_candump_line(line, lines_.name(), lines_.line_number(), out))
      return true;
  }
  return false;
}

}  // namespace gaitd::proto
