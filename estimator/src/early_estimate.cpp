#include "gaitd/estimator/early_estimate.hpp"

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>

namespace gaitd::est {

Eigen::Vector3d early_position(const IntervalSample* seg, const Eigen::Vector3d* x, std::size_t m,
                               const Quaternion& qe, bool slerp) {
  const double t0 = seg[0].s.t_s;
  const double span = seg[m].s.t_s - t0;
  // P_n = Σ_k w_k τ_k^n x_k, w_k = c_k (T/2 - τ_k).
  Eigen::Vector3d p0 = Eigen::Vector3d::Zero(), p1 = p0, p2 = p0;
  {
    const double half_span = 0.5 * span;
    double t_prev = t0;
    for (std::size_t k = 0; k <= m; ++k) {
      const double t_cur = seg[k].s.t_s, t_next = seg[std::min(k + 1, m)].s.t_s;
      const double tau = t_cur - t0;
      const double w0 = 0.5 * (t_next - t_prev) * (half_span - tau), w1 = w0 * tau, w2 = w1 * tau;
      const Eigen::Vector3d& xk = x[k];
      p0 += w0 * xk;
      p1 += w1 * xk;
      p2 += w2 * xk;
      t_prev = t_cur;
    }
  }
  Eigen::Vector3d b = Eigen::Vector3d::Zero();  // r / T
  if (slerp && span > 0.0) {
    const double sn = qe.e.norm();
    const double half_angle = std::atan2(sn, qe.q0);
    b = (sn > 0.0 ? Eigen::Vector3d(qe.e * (2.0 * half_angle / sn)) : Eigen::Vector3d(2.0 * qe.e)) /
        span;
  }
  return p0 + b.cross(p1) + 0.5 * b.cross(b.cross(p2));
}

}  // namespace gaitd::est
