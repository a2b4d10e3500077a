// The early estimate of a stride (EstimatorSettings::early_still_s, EarlyStride): the
// position at k = M, the newest sample, of the interval seg[0..M] as if it ended there, from
// three sums over its x_k (no rotation per sample; the interval goes on).
//  - SLERP (8, 9) turns x_k by ρ_k φ about u (q^e's rotation vector r = φ u): R(ρφ) x = x +
//    sin(ρφ) u×x + (1 - cos ρφ) u×(u×x) ≈ x + ρ r×x + ½ ρ² r×(r×x), with ρ_k = τ_k / T
//    (τ_k = t_k - t_0, T = t_M - t_0). The terms left out are of the order (ρφ)³/6: 2e-5 of
//    |x| at φ = 3°.
//  - Eq. (5), a_k = R(ρ_k φ) x_k - g_r, the trapezoidal velocity v'_M = Σ c_k a_k (c_k the
//    trapezoid's weights, (t_{k+1} - t_{k-1}) / 2 with t_{-1} = t_0, t_{M+1} = t_M), and the
//    position (6) with the velocity's drift removed, p_M = P'_M - (T/2) v'_M. The trapezoid
//    of the trapezoid is P'_M = Σ c_k (T - τ_k) a_k + ¼ Σ_k T_k² (a_k - a_{k-1})
//    (T_k = t_k - t_{k-1}); the last sum, some micrometres, is left out, so that
//      p_M = Σ w_k a_k,  w_k = c_k (T/2 - τ_k),
//    where g_r drops out (Σ w_k = T²/2 - T²/2 = 0), and with b = r / T
//      p_M = P_0 + b×P_1 + ½ b×(b×P_2),  P_n = Σ_k w_k τ_k^n x_k.
#pragma once

#include <Eigen/Core>
#include <cstddef>

#include "gaitd/estimator/interval_integrator.hpp"
#include "gaitd/estimator/quaternion.hpp"

namespace gaitd::est {

// p_M in R relative to k = 0, m (as IntervalIntegrator::p(M) to second order in the SLERP's
// angle), of the samples seg[0..M] with x[k] = x_k (IntervalIntegrator::xr), for the error
// quaternion qe of eq. (7); slerp false: no correction (qe is not read).
Eigen::Vector3d early_position(const IntervalSample* seg, const Eigen::Vector3d* x, std::size_t m,
                               const Quaternion& qe, bool slerp);

}  // namespace gaitd::est
