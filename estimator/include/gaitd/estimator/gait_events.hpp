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
  // The samples of one stride, in order, from before its heel-off to its foot-flat.
  void clear() {
    t_.clear();
    w_.clear();
    p_.clear();
  }
  void reserve(std::size_t n) {
    t_.reserve(n);
    w_.reserve(n);
    p_.reserve(n);
    wm_.reserve(n);
  }
  // A sample: its time, rate in B and the foot's horizontal position (in R, any origin).
  void add(double t_s, const Eigen::Vector3d& omega_b, const Eigen::Vector2d& p_xy) {
    t_.push_back(t_s);
    w_.push_back(omega_b);
    p_.push_back(p_xy);
  }
  std::size_t size() const { return t_.size(); }
  // The events among the samples added; `not_before` and `not_after` bound where they may
  // lie (an event found outside is NaN).
  GaitEventTimes find(double not_before, double not_after);

 private:
  struct Lobe {
    std::size_t lo, hi;  // first and last sample of the lobe
    double area;         // ∫ |ω_ml| dt over it, rad
    double travel;       // horizontal displacement of the foot over it, m
  };
  std::vector<double> t_;
  std::vector<Eigen::Vector3d> w_;
  std::vector<Eigen::Vector2d> p_;
  std::vector<double> wm_;
  std::vector<Lobe> lobes_;
};

}  // namespace gaitd::est
