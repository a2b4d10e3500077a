#include "gaitd/estimator/interval_integrator.hpp"

namespace gaitd::est {

IntervalIntegrator::IntervalIntegrator(const EstimatorSettings& s)
    : slerp_(s.slerp),
      gravity_mps2_(s.gravity_mps2),
      max_step_s_(s.max_swing_s),
      gyro_bias_sd_radps_(s.gyro_bias_sd_radps),
      end_tilt_sd_rad_(s.end_tilt_sd_rad) {}

void IntervalIntegrator::reserve(std::size_t n) {
  xr_.reserve(n);
  pv_.reserve(n);
  ar_.reserve(n);
  rho_.reserve(n);
  rr_.reserve(n);
}

void IntervalIntegrator::fill_xr(const IntervalSample* seg, std::size_t n, double gain) {
  for (std::size_t k = xr_.size(); k < n; ++k)
    xr_.push_back(rotate_to_ref(seg[k].q, gain * seg[k].s.f_b));
}

Quaternion IntervalIntegrator::error(const Quaternion& q_ref, const Quaternion& q_m, double span_s,
                                     double& angle) const {
  Quaternion qe = q_ref * conjugate(q_m);
  if (qe.q0 < 0.0)
    qe = -qe;
  angle = rotation_angle(qe);
  const double sigma_d = gyro_bias_sd_radps_ * span_s;
  const double var_m = end_tilt_sd_rad_ * end_tilt_sd_rad_;
  const double weight = var_m > 0.0 ? sigma_d * sigma_d / (sigma_d * sigma_d + var_m) : 1.0;
  if (weight < 1.0)
    qe = normalized(slerp_from_identity(qe, weight));
  return qe;
}

void IntervalIntegrator::integrate(const IntervalSample* seg, std::size_t m, const Quaternion& qe,
                                   bool clamp_rho) {
  const double t0 = seg[0].s.t_s;
  const double span = seg[m].s.t_s - t0;
  const Rho rho_of{seg,      t0, span, span > 0.0 ? 1.0 / span : 0.0, 1.0 / static_cast<double>(m),
                   clamp_rho};
  const SlerpFromIdentity slerp_path(qe);  // eq. (8), from [1, 0, 0, 0]

  // Eqs. (8, 9): q^u_k = q^i_k ⊗ q_k, q^i_k = SLERP from [1,0,0,0] to q^e at ρ_k. The paper's
  // ρ_k = k/M assumes a uniform rate; ρ_k = (t_k - t_0)/(t_M - t_0) is the same then and
  // stays right when samples are unevenly spaced.
  // Eq. (5): gravity-compensated acceleration in R; eq. (6) by the trapezoidal rule, with
  // null velocity imposed at both ends by removing the linear drift of the velocity,
  // v_k = v'_k - ρ_k v'_M (v' before the drift is removed, v'_0 = 0). Its position is
  //   p_k = Σ_{j≤k} ½ T_j (v_{j-1} + v_j) = P'_k - R_k v'_M,
  //   P'_k = Σ_{j≤k} ½ T_j (v'_{j-1} + v'_j),   R_k = Σ_{j≤k} ½ T_j (ρ_{j-1} + ρ_j),
  // the same trapezoidal sums regrouped, so that one pass computes a_k, v'_k, P'_k and R_k,
  // and p_k (like q^u_k) is formed only where it is read.
  const Eigen::Vector3d g_r(0.0, 0.0, gravity_mps2_);
  pv_.resize(m + 1);
  rr_.resize(m + 1);
  // When the correction is a small angle, as it nearly always is, a_k (eq. 5) is formed for
  // every k first, in a loop of its own that the compiler takes two samples at a time
  // (SlerpFromIdentity::rotate_to_ref_many), which small() allows for every ρ_k = rho_of(k)
  // in [0, 1].
  const bool slerp = slerp_;
  const bool slerp_small = slerp && slerp_path.small();
  if (slerp_small) {
    ar_.resize(m + 1);
    rho_.resize(m + 1);
    for (std::size_t k = 0; k <= m; ++k)
      rho_[k] = rho_of(k);
    slerp_path.rotate_to_ref_many(rho_.data(), xr_.data(), g_r, ar_.data(), m + 1);
  }
  Eigen::Vector3d v_end = Eigen::Vector3d::Zero();  // v'_M
  {
    // The arrays through pointers of their own: the compiler cannot tell that the stores to
    // pv_ and rr_ leave the vectors' own pointers alone, and would reload them every step.
    const Eigen::Vector3d* const xr = xr_.data();
    const Eigen::Vector3d* const ar = ar_.data();
    const double* const rho_k = rho_.data();
    Eigen::Vector3d* const pv_k = pv_.data();
    double* const rr_k = rr_.data();
    const double max_step = max_step_s_;
    Eigen::Vector3d a_prev = Eigen::Vector3d::Zero(), v = Eigen::Vector3d::Zero();
    Eigen::Vector3d pv = Eigen::Vector3d::Zero();
    double rho_prev = 0.0, r = 0.0;
    for (std::size_t k = 0; k <= m; ++k) {
      const double rho = slerp_small ? rho_k[k] : rho_of(k);
      // A(q^u_k)ᵀ = A(q_k)ᵀ A(q^i_k)ᵀ: x_k = A(q_k)ᵀ f_k was formed by fill_xr, and two
      // rotations cost less than forming q^u_k, which is formed only where it is read (qu).
      const Eigen::Vector3d& fk_r = xr[k];
      const Eigen::Vector3d a =
          slerp_small
              ? ar[k]
              : Eigen::Vector3d((slerp ? rotate_to_ref(slerp_path.at(rho), fk_r) : fk_r) - g_r);
      if (k > 0) {
        const double half_t = 0.5 * std::clamp(seg[k].s.t_s - seg[k - 1].s.t_s, 0.0, max_step);
        const Eigen::Vector3d v_next = v + half_t * (a_prev + a);
        pv += half_t * (v + v_next);
        v = v_next;
        r += half_t * (rho_prev + rho);
      }
      pv_k[k] = pv;
      rr_k[k] = r;
      a_prev = a;
      rho_prev = rho;
    }
    v_end = v;
  }
  v_end_ = v_end;
  rho_of_ = rho_of;
  slerp_path_ = slerp_path;
}

}  // namespace gaitd::est
