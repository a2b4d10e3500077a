#include "gaitd/proto/json_writer.hpp"

#include <array>
#include <charconv>
#include <cmath>
#include <cstring>

#include <nlohmann/json.hpp>

namespace gaitd::proto {
namespace {

constexpr std::array<double, 16> kPow10 = {1e0, 1e1, 1e2,  1e3,  1e4,  1e5,  1e6,  1e7,
                                           1e8, 1e9, 1e10, 1e11, 1e12, 1e13, 1e14, 1e15};

// Below this |round(x 10^d)| the digits of the integer are the shortest text of the rounded
// double (see append_json_number); above it nlohmann writes the number.
constexpr double kFastLimit = 1e15;

// nlohmann's text of a value, for what the fast paths leave to it.
void append_dumped(std::string& out, const nlohmann::json& j) {
  out += j.dump(-1, ' ', false, nlohmann::json::error_handler_t::replace);
}

}  // namespace

double pow10_exact(int d) {
  return kPow10.at(static_cast<std::size_t>(d));
}

// rounded(x, d) is r = N / 10^d with N = round(x 10^d), the double nearest to the decimal
// N 10^-d, so that decimal (its trailing zeros dropped) reads back as r. It is also the
// shortest such text: another one with fewer digits differs from it by at least 10^-d, more
// than the width of r's rounding interval (2^-52 |r|) while |N| < 10^15. (nlohmann's Grisu2
// searches a slightly narrower interval and now and then misses it.) The layout is that of
// nlohmann's format_buffer: k digits, the decimal point after n of them; fixed notation for
// -4 < n <= 15.
void append_json_number(std::string& out, double x, int decimals) {
  const double scale = pow10_exact(decimals);
  const double n_scaled = std::round(x * scale);
  if (!std::isfinite(n_scaled)) {
    out += "null";  // x not finite, or x 10^d beyond the doubles (rounded() gives ±inf)
    return;
  }
  if (!(std::abs(n_scaled) < kFastLimit)) {
    append_dumped(out, nlohmann::json(n_scaled / scale + 0.0));
    return;
  }
  auto u = static_cast<std::uint64_t>(std::abs(n_scaled));
  if (u == 0) {
    out += "0.0";  // rounded() turns -0 into 0
    return;
  }
  int exp10 = -decimals;
  while (u % 10 == 0) {
    u /= 10;
    ++exp10;
  }
  char digits[24];
  const int k = static_cast<int>(std::to_chars(digits, digits + sizeof digits, u).ptr - digits);
  const int n = k + exp10;  // the decimal point's place among the digits
  char buf[48];
  char* p = buf;
  if (n_scaled < 0)
    *p++ = '-';
  if (k <= n && n <= 15) {  // digits[000].0
    std::memcpy(p, digits, static_cast<std::size_t>(k));
    p += k;
    std::memset(p, '0', static_cast<std::size_t>(n - k));
    p += n - k;
    *p++ = '.';
    *p++ = '0';
  } else if (0 < n && n <= 15) {  // dig.its
    std::memcpy(p, digits, static_cast<std::size_t>(n));
    p += n;
    *p++ = '.';
    std::memcpy(p, digits + n, static_cast<std::size_t>(k - n));
    p += k - n;
  } else if (-4 < n && n <= 0) {  // 0.[000]digits
    *p++ = '0';
    *p++ = '.';
    std::memset(p, '0', static_cast<std::size_t>(-n));
    p += -n;
    std::memcpy(p, digits, static_cast<std::size_t>(k));
    p += k;
  } else {  // d[.igits]e-XX: at least two exponent digits
    *p++ = digits[0];
    if (k > 1) {
      *p++ = '.';
      std::memcpy(p, digits + 1, static_cast<std::size_t>(k - 1));
      p += k - 1;
    }
    int e = n - 1;
    *p++ = 'e';
    *p++ = e < 0 ? '-' : '+';
    e = std::abs(e);
    if (e >= 100)
      *p++ = static_cast<char>('0' + e / 100);
    *p++ = static_cast<char>('0' + e / 10 % 10);
    *p++ = static_cast<char>('0' + e % 10);
  }
  out.append(buf, static_cast<std::size_t>(p - buf));
}

JsonWriter& JsonWriter::open(char bracket) {
  separate();
  out_ += bracket;
  comma_ = false;
  return *this;
}

JsonWriter& JsonWriter::close(char bracket) {
  out_ += bracket;
  comma_ = true;
  return *this;
}

JsonWriter& JsonWriter::begin_object() {
  return open('{');
}
JsonWriter& JsonWriter::end_object() {
  return close('}');
}
JsonWriter& JsonWriter::begin_array() {
  return open('[');
}
JsonWriter& JsonWriter::end_array() {
  return close(']');
}

JsonWriter& JsonWriter::key(std::string_view k) {
  separate();
  out_ += '"';
  out_ += k;
  out_ += "\":";
  comma_ = false;
  return *this;
}

JsonWriter& JsonWriter::number(double x, int decimals) {
  separate();
  append_json_number(out_, x, decimals);
  comma_ = true;
  return *this;
}

template <class I>
JsonWriter& JsonWriter::write_integer(I x) {
  separate();
  char buf[24];
  out_.append(buf, static_cast<std::size_t>(std::to_chars(buf, buf + sizeof buf, x).ptr - buf));
  comma_ = true;
  return *this;
}

JsonWriter& JsonWriter::integer(std::uint64_t x) {
  return write_integer(x);
}
JsonWriter& JsonWriter::integer(std::int64_t x) {
  return write_integer(x);
}

JsonWriter& JsonWriter::boolean(bool b) {
  separate();
  out_ += b ? "true" : "false";
  comma_ = true;
  return *this;
}

// Printable ASCII other than '"' and '\\' is written as it is; anything else (escapes,
// UTF-8, invalid bytes) as nlohmann writes it.
JsonWriter& JsonWriter::string(std::string_view s) {
  separate();
  bool plain = true;
  for (const char c : s) {
    const auto u = static_cast<unsigned char>(c);
    if (u < 0x20 || u >= 0x7f || c == '"' || c == '\\') {
      plain = false;
      break;
    }
  }
  if (plain) {
    out_ += '"';
    out_ += s;
    out_ += '"';
  } else {
    append_dumped(out_, nlohmann::json(std::string(s)));
  }
  comma_ = true;
  return *this;
}

}  // namespace gaitd::proto
