#include "gaitd/estimator/gap_fill.hpp"

namespace gaitd::est {

void fill_linear(const GapPoint& a, const GapPoint& b, std::span<GapPoint> out) {
  const double h = b.t_s - a.t_s;
  for (GapPoint& p : out) {
    const double s = h > 0.0 ? (p.t_s - a.t_s) / h : 0.0;
    p.omega_b = a.omega_b + s * (b.omega_b - a.omega_b);
    p.f_b = a.f_b + s * (b.f_b - a.f_b);
  }
}

namespace detail {

double inverse_spread(std::span<const GapPoint> fit, const GapPoint& b, bool rate) {
  auto value = [&](std::size_t i) -> const Eigen::Vector3d& {
    const GapPoint& p = i < fit.size() ? fit[i] : b;
    return rate ? p.omega_b : p.f_b;
  };
  const std::size_t n = fit.size() + 1;
  Eigen::Vector3d mean = Eigen::Vector3d::Zero();
  for (std::size_t i = 0; i < n; ++i)
    mean += value(i);
  mean /= static_cast<double>(n);
  double var = 0.0;
  for (std::size_t i = 0; i < n; ++i)
    var += (value(i) - mean).squaredNorm();
  var /= static_cast<double>(n);
  return var > 0.0 && std::isfinite(var) ? 1.0 / var : 1.0;
}

}  // namespace detail
}  // namespace gaitd::est
