// The correction and integration of one integration interval, k = 0..M (Sabatini 2005,
// §2.2): from the attitudes q_k propagated through it (eq. 3) and the specific force f_b,k,
//  - x_k = A(q_k)ᵀ f_b,k (gain applied), the specific force in R before the correction;
//  - the error quaternion q^e = q_ref ⊗ q_M^-1 (eq. 7) of an end reference, weighted
//    against the gyro;
//  - its SLERP (eq. 8) q^i_k from [1, 0, 0, 0] to q^e at ρ_k, the corrected attitudes
//    q^u_k = q^i_k ⊗ q_k (eq. 9), the gravity-compensated acceleration a_k = A(q^u_k)ᵀ f_b,k
//    - g_r (eq. 5), and the velocity and position by the trapezoidal rule with null velocity
//    imposed at both ends (eq. 6).
// It keeps its work arrays from one interval to the next (no allocation per stride).
#pragma once

#include <Eigen/Core>
#include <algorithm>
#include <cstddef>
#include <cstdint>
#include <vector>

#include "gaitd/estimator/estimator_settings.hpp"
#include "gaitd/estimator/quaternion.hpp"
#include "gaitd/estimator/types.hpp"

namespace gaitd::est {

// A sample as the estimator keeps it: the sample, its index since the estimator started, and
// in an integration interval the attitude q_k propagated to it (eq. 3).
struct IntervalSample {
  IntervalSample() = default;
  // For emplace_back (clang 14 has no C++20 parenthesised aggregate initialisation).
  IntervalSample(const ImuSample& sample, std::uint64_t i, const Quaternion& attitude)
      : s(sample), index(i), q(attitude) {}
  ImuSample s;
  std::uint64_t index = 0;
  Quaternion q;  // propagated attitude q_k (eq. 3)
};

class IntervalIntegrator {
 public:
  explicit IntervalIntegrator(const EstimatorSettings& s);
  void reserve(std::size_t n);

  // x_k = A(q_k)ᵀ (gain f_b,k) for the samples seg[k], k < n, that came since the last call
  // (since clear_xr(): from k = 0): formed where the interval's samples are read, in a loop of
  // independent steps, rather than at the end of each propagation step.
  void clear_xr() { xr_.clear(); }
  void fill_xr(const IntervalSample* seg, std::size_t n, double gain);
  const Eigen::Vector3d* xr() const { return xr_.data(); }

  // Eq. (7): q^e = q_ref ⊗ q_M^-1, the short way round, for an interval of span_s (t_M - t_0,
  // s); `angle` is its rotation angle. It is then weighted against the gyro, a Kalman gain
  // for this one measurement: w = σ_d² / (σ_d² + σ_m²), with σ_d = gyro_bias_sd_radps ×
  // span_s the drift the gyro's remaining bias may have built up over the interval and
  // σ_m = end_tilt_sd_rad the error of the reference. σ_m = 0 (an exact end condition, the
  // paper's assumption) gives w = 1, eqs. (7–9) as written; w < 1 returns that fraction of
  // the error rotation.
  Quaternion error(const Quaternion& q_ref, const Quaternion& q_m, double span_s,
                   double& angle) const;

  // Eqs. (8, 9, 5, 6) over seg[0..m], whose x_k are formed, with the error quaternion qe.
  // clamp_rho: ρ_k is clamped to [0, 1] (across a time discontinuity, where it may leave it).
  // seg must stay where it is while p() and qu() are read.
  void integrate(const IntervalSample* seg, std::size_t m, const Quaternion& qe, bool clamp_rho);
  // After integrate: p_k, the position in R relative to k = 0 (eq. 6), m; q^u_k, the
  // corrected attitude (eq. 9).
  Eigen::Vector3d p(std::size_t k) const { return Eigen::Vector3d(pv_[k] - rr_[k] * v_end_); }
  Quaternion qu(std::size_t k) const {
    return renormalized(slerp_ ? slerp_path_.at(rho_of_(k)) * rho_of_.seg[k].q : rho_of_.seg[k].q);
  }

 private:
  // ρ_k = (t_k - t_0) / (t_M - t_0) (eq. 8; the paper's k / M assumes a uniform rate, and is
  // what is left when t_M = t_0).
  struct Rho {
    const IntervalSample* seg = nullptr;
    double t0 = 0.0, span = 0.0, inv_span = 0.0, inv_m = 0.0;
    bool clamp = false;
    double operator()(std::size_t k) const {
      const double rho =
          span > 0.0 ? (seg[k].s.t_s - t0) * inv_span : static_cast<double>(k) * inv_m;
      return clamp ? std::clamp(rho, 0.0, 1.0) : rho;
    }
  };
  // A time step t1 - t0 within [0, max_swing_s] (as StrideEstimator's step_s).
  double step_s(double t1, double t0) const { return std::clamp(t1 - t0, 0.0, max_step_s_); }

  // Settings (EstimatorSettings).
  bool slerp_;                 // slerp
  double gravity_mps2_;        // |g_r|
  double max_step_s_;          // max_swing_s
  double gyro_bias_sd_radps_;  // σ_b
  double end_tilt_sd_rad_;     // σ_m

  // The specific force of seg[k] in R along its propagated attitude, x_k = A(q_k)ᵀ (gain
  // f_b,k), before the SLERP correction (fill_xr): for eq. (5) and for the early estimate.
  std::vector<Eigen::Vector3d> xr_;
  std::vector<Eigen::Vector3d> pv_;  // P'_k: the position before the velocity's drift is removed
  std::vector<double> rr_;           // R_k: the integral of ρ (p_k = P'_k - R_k v'_M)
  std::vector<Eigen::Vector3d> ar_;  // a_k of eq. (5), when the SLERP is a small angle
  std::vector<double> rho_;          // ρ_k, for ar_
  // The interval integrate() was given.
  Rho rho_of_;
  SlerpFromIdentity slerp_path_{Quaternion::identity()};  // eq. (8), from [1, 0, 0, 0] to q^e
  Eigen::Vector3d v_end_{0, 0, 0};                        // v'_M
};

}  // namespace gaitd::est
