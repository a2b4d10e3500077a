// A decimal number read exactly, fast, where the simple case allows: the readers of
// recordings try it on every field before std::from_chars.
#pragma once

#include <array>
#include <cstdint>

namespace gaitd::proto {

// 10^k, k = 0 ... 22: every one exact in a double.
inline constexpr std::array<double, 23> kExactPow10 = {
    1e0,  1e1,  1e2,  1e3,  1e4,  1e5,  1e6,  1e7,  1e8,  1e9,  1e10, 1e11,
    1e12, 1e13, 1e14, 1e15, 1e16, 1e17, 1e18, 1e19, 1e20, 1e21, 1e22};

// A decimal number [-]digits[.digits][(e|E)[+|-]digits] filling [p, end), whose digits, as an
// integer m, are at most 2^53 and whose power of ten e is within ±22: m and 10^|e| are exact
// doubles, so the one product or quotient m·10^e is the correctly rounded value, as
// std::from_chars gives it (Clinger 1990). Anything else returns false and leaves out alone:
// std::from_chars decides (every text this accepts, it accepts with the same value).
inline bool parse_simple_decimal(const char* p, const char* end, double& out) {
  const bool negative = p != end && *p == '-';
  if (negative)
    ++p;
  std::uint64_t m = 0;
  int exp10 = 0;
  bool digits = false;
  for (; p != end && static_cast<unsigned char>(*p - '0') < 10; ++p) {
    if (m >= 100000000000000000ULL)  // 10^17: m stays far from overflowing
      return false;
    m = m * 10 + static_cast<unsigned>(*p - '0');
    digits = true;
  }
  if (p != end && *p == '.') {
    for (++p; p != end && static_cast<unsigned char>(*p - '0') < 10; ++p) {
      if (m >= 100000000000000000ULL)
        return false;
      m = m * 10 + static_cast<unsigned>(*p - '0');
      --exp10;
      digits = true;
    }
  }
  if (!digits)
    return false;
  if (p != end && (*p == 'e' || *p == 'E')) {
    ++p;
    const bool negative_exp = p != end && *p == '-';
    if (p != end && (*p == '-' || *p == '+'))
      ++p;
    int e = 0;
    bool exp_digits = false;
    for (; p != end && static_cast<unsigned char>(*p - '0') < 10; ++p) {
      if (e > 1000)
        return false;
      e = e * 10 + (*p - '0');
      exp_digits = true;
    }
    if (!exp_digits)
      return false;
    exp10 += negative_exp ? -e : e;
  }
  if (p != end || m > (std::uint64_t{1} << 53) || exp10 < -22 || exp10 > 22)
    return false;
  const double x = static_cast<double>(m);
  const double v = exp10 < 0 ? x / kExactPow10[static_cast<std::size_t>(-exp10)]
                             : x * kExactPow10[static_cast<std::size_t>(exp10)];
  out = negative ? -v : v;
  return true;
}

}  // namespace gaitd::proto
