// The samples lost in a bridged gap (EstimatorSettings::max_sample_gap_s), reconstructed.
//
// What a gap costs is the signal it lost, not the way it is integrated across: on gaitmap
// with 8 % of the samples dropped in bursts of 1–10, writing the straight line between the
// two samples around each gap in their place costs 3.2 cm of stride-length MAE, a cubic
// through four samples 3.1 cm, and keeping the true rate (the specific force alone lost)
// still 1.5 cm (docs/accuracy.md, "What a gap costs"). The swing is not smooth on the scale
// of a gap; it is periodic. So a gap inside a motion is filled from the same foot's signal
// one cycle earlier, c(t), shifted by τ so that it fits the samples around the gap, and bent
// by the straight line that makes it meet the two samples that bound it:
//   y(t_j) = c(t_j − τ) + r_a + s_j (r_b − r_a),   s_j = (t_j − t_a) / (t_b − t_a),
//   r_a = y(t_a) − c(t_a − τ),   r_b = y(t_b) − c(t_b − τ),
// y = (ω, f) in B, t_a and t_b the samples before and after the gap. τ is the shift within
// ±15 % of the period P (the foot's last stride) that minimises, over the fit samples i (the
// latest samples before the gap and the one after it),
//   Σ_i |d_ω,i − d̄_ω|² / σ_ω² + |d_f,i − d̄_f|² / σ_f²,   d_i = y_i − c(t_i − τ),
// (an offset between the cycles, d̄, does not count: the fill takes it out too), σ² the
// spread of each over the fit samples (unit-free, from the recording itself), tried in
// steps of one nominal period and refined by a parabola through the best three. c is read
// between the cycle's samples by linear interpolation. Where the cycle does not reach back
// far enough (no period yet, a gap in a foot-flat, the first stride), or too few samples fit,
// the gap is filled with the straight line, which is what the trapezoidal rule of eqs. (3, 6)
// integrates across a long step anyway.
#pragma once

#include <Eigen/Core>
#include <cmath>
#include <cstddef>
#include <span>

namespace gaitd::est {

// A sample's time and signals, as the fill reads and writes them.
struct GapPoint {
  double t_s = 0.0;                  // s
  Eigen::Vector3d omega_b{0, 0, 0};  // rad/s, in B
  Eigen::Vector3d f_b{0, 0, 0};      // m/s², in B
};

// The straight line between a and b at the times out[j].t_s (set by the caller).
void fill_linear(const GapPoint& a, const GapPoint& b, std::span<GapPoint> out);

struct CycleFit {
  double period_s = 0.0;  // P: the last stride's duration, s (0: not known)
  double step_s = 0.0;    // the nominal sample period, s: the shifts' step
};

// From the previous cycle, as above: cycle(x, p) sets p to c(x) and returns true where the
// cycle is known at time x. fit holds the samples fitted (before the gap, oldest first; the
// last is a), b is the sample after the gap; out[j].t_s are set by the caller, and out is
// written. Returns false, with out filled by the straight line, where the cycle cannot be
// used (fewer than 4 samples to fit in all, no period or one of over 30,000 sample periods,
// fewer than 3 of the shifts in the cycle, a value not finite).
template <class Cycle>
bool fill_from_cycle(Cycle&& cycle, std::span<const GapPoint> fit, const GapPoint& b,
                     const CycleFit& c, std::span<GapPoint> out);

namespace detail {
// The cost of shift τ (above), or a negative value where the cycle is not known. The cycle
// and the samples may differ by an offset (a bias that moved, a slower stride): the fill
// takes it out (r_a, r_b), and so does the cost, from each group's differences.
template <class Cycle>
double shift_cost(Cycle& cycle, std::span<const GapPoint> fit, const GapPoint& b, double tau,
                  double inv_var_w, double inv_var_f) {
  Eigen::Vector3d sum_w = Eigen::Vector3d::Zero(), sum_f = Eigen::Vector3d::Zero();
  double sq_w = 0.0, sq_f = 0.0;
  GapPoint p;
  for (std::size_t i = 0; i <= fit.size(); ++i) {
    const GapPoint& y = i < fit.size() ? fit[i] : b;
    if (!cycle(y.t_s - tau, p))
      return -1.0;
    const Eigen::Vector3d dw = y.omega_b - p.omega_b, df = y.f_b - p.f_b;
    sum_w += dw;
    sum_f += df;
    sq_w += dw.squaredNorm();
    sq_f += df.squaredNorm();
  }
  const double n = static_cast<double>(fit.size() + 1);
  return (sq_w - sum_w.squaredNorm() / n) * inv_var_w +
         (sq_f - sum_f.squaredNorm() / n) * inv_var_f;
}
// 1/σ² of the samples' spread about their mean (the fit samples and b), or 1 where they do
// not spread.
double inverse_spread(std::span<const GapPoint> fit, const GapPoint& b, bool rate);
}  // namespace detail

template <class Cycle>
bool fill_from_cycle(Cycle&& cycle, std::span<const GapPoint> fit, const GapPoint& b,
                     const CycleFit& c, std::span<GapPoint> out) {
  if (fit.empty())
    return false;  // no sample before the gap: nothing to fill between
  const GapPoint& a = fit.back();
  fill_linear(a, b, out);
  // A period of more than 30,000 samples (a first stride that began with a long rest) would
  // be 10,000 shifts to try: not a cycle.
  if (fit.size() + 1 < 4 || !(c.period_s > 0.0) || !(c.step_s > 0.0) ||
      !(c.period_s < 30000.0 * c.step_s))
    return false;
  const double inv_w = detail::inverse_spread(fit, b, true);
  const double inv_f = detail::inverse_spread(fit, b, false);
  // Shifts the cycle does not cover (its start, a foot-flat it did not keep) are passed over.
  // On whole sample periods (where a cycle's samples are read without interpolation when
  // the period is a whole number of them).
  const double lo = std::ceil(0.85 * c.period_s / c.step_s) * c.step_s;
  const auto shifts = static_cast<std::size_t>(0.30 * c.period_s / c.step_s) + 1;
  double best = -1.0, prev = -1.0, best_prev = -1.0, best_next = -1.0;
  std::size_t best_i = 0, tried = 0;
  for (std::size_t i = 0; i < shifts; ++i) {
    const double cost =
        detail::shift_cost(cycle, fit, b, lo + static_cast<double>(i) * c.step_s, inv_w, inv_f);
    if (!(cost >= 0.0)) {  // not covered, or not finite
      prev = -1.0;
      continue;
    }
    ++tried;
    if (best < 0.0 || cost < best) {
      best = cost;
      best_i = i;
      best_prev = prev;
      best_next = -1.0;
    } else if (i == best_i + 1) {
      best_next = cost;
    }
    prev = cost;
  }
  if (tried < 3)
    return false;
  double best_tau = lo + static_cast<double>(best_i) * c.step_s;
  // A parabola through the best shift and its two neighbours, where both were tried.
  if (best_prev >= 0.0 && best_next >= 0.0) {
    const double den = best_prev - 2.0 * best + best_next;
    if (den > 0.0)
      best_tau += 0.5 * c.step_s * (best_prev - best_next) / den;
  }
  GapPoint ca, cb, cj;
  if (!cycle(a.t_s - best_tau, ca) || !cycle(b.t_s - best_tau, cb))
    return false;
  const Eigen::Vector3d rw_a = a.omega_b - ca.omega_b, rw_b = b.omega_b - cb.omega_b;
  const Eigen::Vector3d rf_a = a.f_b - ca.f_b, rf_b = b.f_b - cb.f_b;
  const double h = b.t_s - a.t_s;
  for (GapPoint& p : out) {
    if (!cycle(p.t_s - best_tau, cj)) {
      fill_linear(a, b, out);
      return false;
    }
    const double s = h > 0.0 ? (p.t_s - a.t_s) / h : 0.0;
    p.omega_b = cj.omega_b + rw_a + s * (rw_b - rw_a);
    p.f_b = cj.f_b + rf_a + s * (rf_b - rf_a);
    if (!p.omega_b.allFinite() || !p.f_b.allFinite()) {
      fill_linear(a, b, out);
      return false;
    }
  }
  return true;
}

}  // namespace gaitd::est
