#include "rate_estimate.hpp"

#include <algorithm>
#include <cmath>
#include <vector>

namespace gaitd::offline {

double estimate_rate_hz(std::span<const double> times_s) {
  if (times_s.size() < 2)
    return 0.0;
  std::vector<double> steps;
  steps.reserve(times_s.size() - 1);
  for (std::size_t i = 1; i < times_s.size(); ++i)
    steps.push_back(times_s[i] - times_s[i - 1]);
  const auto mid = steps.begin() + static_cast<std::ptrdiff_t>(steps.size() / 2);
  std::nth_element(steps.begin(), mid, steps.end());
  double step = *mid;
  if (!(step > 0.0)) {
    step = (times_s.back() - times_s.front()) / static_cast<double>(times_s.size() - 1);
  }
  if (!(step > 0.0) || !std::isfinite(step))
    return 0.0;
  return std::round(1000.0 / step) / 1000.0;
}

}  // namespace gaitd::offline
