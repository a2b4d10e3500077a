// Gait events of one stride from the gyroscope: final contact (FC, foot off) and initial
// contact (IC, foot strike), the events clinicians mean by stance and swing.
//
// The foot turns mostly about its medio-lateral axis through a stride. Its rate about that
// axis, ω_ml, has three lobes of alternating sign between heel-off and the next foot-flat
// (Rampp et al. 2015; Salarian et al. 2004, for the shank): push-off (the heel rises, the
// toe points down), swing (the foot turns the other way, toe up, until the heel lands) and
// the foot coming flat after the heel strike. The swing lobe is the one through which the
// foot travels furthest (the strap-down trajectory's horizontal displacement over the lobe):
// neither the lobes' areas nor their order tell it apart in every stride (a strong push-off
// can turn the foot more than the swing; a gentle landing leaves almost no third lobe; the
// interval may begin inside the push-off).
//   FC = halfway from the peak of the push-off lobe (the last lobe of the other sign before
//        the swing whose area is at least a tenth of the swing's; the peak refined by a
//        parabola through three samples) to its end, the zero crossing where the swing's
//        rotation begins;
//   IC = the zero crossing that ends the swing lobe: the start of the first lobe of the other
//        sign after it whose area is at least 1 % of the swing's (the unit's vibration on the
//        shoe makes lobes of a few samples and a fraction of a degree, which are looked past;
//        some ipol-gait units show ±700 °/s from one sample to the next at heel strike).
// The axis is the principal axis of ω over the stride (the eigenvector of Σ ω ωᵀ with the
// largest eigenvalue), so that the unit may be mounted in any orientation; its sign does not
// matter. Validation and sources: docs/estimator.md, "Gait events".
#pragma once

#include <Eigen/Core>
#include <cstddef>
#include <vector>

#include "gaitd/estimator/types.hpp"

namespace gaitd::est {

struct GaitEventTimes {
  double t_fc_s = kNaN;  // final contact (foot off), s; NaN when not found
  double t_ic_s = kNaN;  // initial contact (foot strike), s; NaN when not found
};

class GaitEventFinder {
 public:
  void reserve(std::size_t n) {
    wm_.reserve(n);
    t_.reserve(n);
  }
  // The events of one stride of n samples, in order, from before its heel-off to its
  // foot-flat: t_at(k) is the k-th sample's time, w_at(k) its rate in B, p_xy(k) the foot's
  // horizontal position there (in R, any origin; read at the lobes' ends only). The samples
  // are read where the caller keeps them (twice: Σ ω ωᵀ, then ω_ml). `not_before` and
  // `not_after` bound where the events may lie (an event found outside is NaN).
  template <class TimeAt, class RateAt, class PositionAt>
  GaitEventTimes find(std::size_t n, TimeAt&& t_at, RateAt&& w_at, PositionAt&& p_xy,
                      double not_before, double not_after) {
    if (n < 5)
      return {};
    // Six sums of their own (a 6-vector built per sample went through the stack, and its
    // loads waited for the stores).
    double cxx = 0.0, cyx = 0.0, czx = 0.0, cyy = 0.0, czy = 0.0, czz = 0.0;
    for (std::size_t k = 0; k < n; ++k) {
      const Eigen::Vector3d w = w_at(k);
      cxx += w.x() * w.x();
      cyx += w.y() * w.x();
      czx += w.z() * w.x();
      cyy += w.y() * w.y();
      czy += w.z() * w.y();
      czz += w.z() * w.z();
    }
    Eigen::Matrix<double, 6, 1> c;
    c << cxx, cyx, czx, cyy, czy, czz;
    Eigen::Vector3d u;
    if (!principal_axis(c, u))
      return {};
    // ω_ml and its lobes, runs of one sign with their areas ∫ |ω_ml| dt, in one pass.
    wm_.resize(n);
    t_.resize(n);
    lobes_.clear();
    std::size_t lo = 0;
    double area = 0.0, t_prev = t_at(0), t_cur = t_prev;
    bool positive = true;
    for (std::size_t k = 0; k < n; ++k) {
      const double x = u.dot(w_at(k));
      const double t_next = k + 1 < n ? t_at(k + 1) : t_cur;
      wm_[k] = x;
      t_[k] = t_cur;
      if (k == 0) {
        positive = x >= 0.0;
      } else if ((x >= 0.0) != positive) {
        lobes_.push_back({lo, k - 1, area, 0.0});
        lo = k;
        area = 0.0;
        positive = !positive;
      }
      area += std::abs(x) * (0.5 * (t_next - t_prev));
      t_prev = t_cur;
      t_cur = t_next;
    }
    lobes_.push_back({lo, n - 1, area, 0.0});
    for (Lobe& l : lobes_) {
      const Eigen::Vector2d d = p_xy(std::min(l.hi + 1, n - 1)) - p_xy(l.lo);
      l.travel = d.norm();
    }
    return events(not_before, not_after);
  }

 private:
  struct Lobe {
    std::size_t lo, hi;  // first and last sample of the lobe
    double area;         // ∫ |ω_ml| dt over it, rad
    double travel;       // horizontal displacement of the foot over it, m
  };
  // u: the eigenvector of Σ ω ωᵀ (lower triangle in c) with the largest eigenvalue; false
  // when there is no motion.
  static bool principal_axis(const Eigen::Matrix<double, 6, 1>& c, Eigen::Vector3d& u);
  GaitEventTimes events(double not_before, double not_after);
  double crossing_after(std::size_t k) const;
  std::vector<double> wm_;  // ω_ml, rad/s
  std::vector<double> t_;   // the samples' times, s
  std::vector<Lobe> lobes_;
};

}  // namespace gaitd::est
