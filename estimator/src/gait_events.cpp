#include "gaitd/estimator/gait_events.hpp"

#include <Eigen/Eigenvalues>
#include <algorithm>
#include <cmath>

namespace gaitd::est {
namespace {

// Fractions of the swing lobe's area: below them a lobe before the swing is not the push-off,
// and one after it is vibration, not the foot coming flat.
constexpr double kPushOffLobe = 0.1;
constexpr double kLandingLobe = 0.01;

}  // namespace

bool GaitEventFinder::principal_axis(const Eigen::Matrix<double, 6, 1>& c6, Eigen::Vector3d& u) {
  Eigen::Matrix3d c;
  c << c6[0], c6[1], c6[2], c6[1], c6[3], c6[4], c6[2], c6[4], c6[5];
  if (!c.allFinite() || c.trace() <= 0.0)
    return false;
  Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> eig;
  eig.computeDirect(c);
  u = eig.eigenvectors().col(2);  // eigenvalues in increasing order
  return u.allFinite();
}

// Where ω_ml crosses zero between samples k and k + 1 (of opposite signs), by linear
// interpolation.
double GaitEventFinder::crossing_after(std::size_t k) const {
  const double a = wm_[k], b = wm_[k + 1];
  const double f = a != b ? a / (a - b) : 0.5;
  return t_[k] + f * (t_[k + 1] - t_[k]);
}

GaitEventTimes GaitEventFinder::events(double not_before, double not_after) {
  GaitEventTimes ev;
  const std::size_t n = t_.size();
  std::size_t swing = 0;
  for (std::size_t i = 1; i < lobes_.size(); ++i) {
    if (lobes_[i].travel > lobes_[swing].travel)
      swing = i;
  }
  const double swing_area = lobes_[swing].area;
  if (!(swing_area > 0.0) || !std::isfinite(swing_area))
    return ev;

  // FC: in the last lobe of the other sign before the swing with a tenth of its area.
  for (std::size_t i = swing; i-- > 0;) {
    if ((swing - i) % 2 == 0 || lobes_[i].area < kPushOffLobe * swing_area)
      continue;
    const Lobe& p = lobes_[i];
    std::size_t k = p.lo;
    for (std::size_t j = p.lo; j <= p.hi; ++j) {
      if (std::abs(wm_[j]) > std::abs(wm_[k]))
        k = j;
    }
    // A peak at the first sample may lie before the samples: not found.
    if (k == 0)
      break;
    double t = t_[k];
    if (k + 1 < n) {
      // The vertex of the parabola through the three samples (uniform steps assumed; the
      // offset is clamped to half a step either way).
      const double a = std::abs(wm_[k - 1]), b = std::abs(wm_[k]), c2 = std::abs(wm_[k + 1]);
      const double den = a - 2.0 * b + c2;
      if (den < 0.0) {
        const double off = std::clamp(0.5 * (a - c2) / den, -0.5, 0.5);
        t += off * (off >= 0.0 ? t_[k + 1] - t_[k] : t_[k] - t_[k - 1]);
      }
    }
    // Toe-off comes as the push-off rate falls: halfway from its peak to the lobe's end (the
    // zero crossing after p.hi), where the swing's rotation begins.
    if (p.hi + 1 < n)
      t = 0.5 * (t + crossing_after(p.hi));
    ev.t_fc_s = t;
    break;
  }
  // IC: where the first lobe of the other sign after the swing that is not vibration begins;
  // the crossing before its first sample.
  for (std::size_t i = swing + 1; i < lobes_.size(); ++i) {
    if ((i - swing) % 2 == 0 || lobes_[i].area < kLandingLobe * swing_area)
      continue;
    ev.t_ic_s = crossing_after(lobes_[i].lo - 1);  // the lobe before it ends there
    break;
  }
  if (!(ev.t_fc_s >= not_before && ev.t_fc_s <= not_after))
    ev.t_fc_s = kNaN;
  if (!(ev.t_ic_s >= not_before && ev.t_ic_s <= not_after))
    ev.t_ic_s = kNaN;
  if (ev.t_ic_s <= ev.t_fc_s)  // both known and in the wrong order: neither is trusted
    ev = {};
  return ev;
}

}  // namespace gaitd::est
