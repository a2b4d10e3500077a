#include "gaitd/proto/candump_log.hpp"

#include <charconv>
#include <cmath>
#include <cstdio>

#include "gaitd/proto/errors.hpp"

namespace gaitd::proto {
namespace {

int hex_digit(char c) {
  if (c >= '0' && c <= '9')
    return c - '0';
  if (c >= 'a' && c <= 'f')
    return c - 'a' + 10;
  if (c >= 'A' && c <= 'F')
    return c - 'A' + 10;
  return -1;
}

bool valid_fd_length(std::size_t n) {
  return n <= 8 || n == 12 || n == 16 || n == 20 || n == 24 || n == 32 || n == 48 || n == 64;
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
  auto fail = [&](const std::string& what) -> std::optional<CandumpRecord> {
    throw InputError(file, line_no, what);
  };
  line = trim(line);
  if (line.empty() || line.front() == '#')
    return std::nullopt;
  CandumpRecord r;
  // (SECONDS.FRACTION)
  if (line.front() != '(')
    return fail("expected \"(time stamp)\" at the start of the line");
  const std::size_t close = line.find(')');
  if (close == std::string_view::npos)
    return fail("no closing \")\" after the time stamp");
  const std::string_view ts = line.substr(1, close - 1);
  double t = 0.0;
  const auto tr = std::from_chars(ts.data(), ts.data() + ts.size(), t);
  // from_chars also reads "nan" and "inf": not a time (found by tests/fuzz/fuzz_candump).
  if (tr.ec != std::errc() || tr.ptr != ts.data() + ts.size() || !std::isfinite(t)) {
    return fail("bad time stamp \"" + std::string(ts) + "\"");
  }
  r.frame.t_s = t;
  line = trim(line.substr(close + 1));
  // Interface.
  const std::size_t sp = line.find_first_of(" \t");
  if (sp == std::string_view::npos)
    return fail("expected \"interface id#data\" after the time");
  r.iface = std::string(line.substr(0, sp));
  line = trim(line.substr(sp + 1));
  const std::size_t end = line.find_first_of(" \t");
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
    return r;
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
  return r;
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
  while (std::getline(in_, buf_)) {
    ++line_;
    if (auto r = parse_candump_line(buf_, name_, line_)) {
      out = std::move(*r);
      return true;
    }
  }
  return false;
}

}  // namespace gaitd::proto
