#include "number_format.hpp"

#include <array>
#include <charconv>
#include <cmath>

namespace gaitd::offline {

void append_number(std::string& out, double x) {
  std::array<char, 32> buf{};
  const auto r = std::to_chars(buf.data(), buf.data() + buf.size(), x);
  out.append(buf.data(), r.ptr);
}

double rounded(double x, int decimals) {
  if (!std::isfinite(x))
    return x;
  const double scale = std::pow(10.0, decimals);
  const double r = std::round(x * scale) / scale;
  return r + 0.0;  // -0 → +0
}

}  // namespace gaitd::offline
