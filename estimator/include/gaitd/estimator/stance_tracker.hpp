// The foot-flat's attitude: the alignment that gives q_0 at heel-off (StanceAlignment), and,
// with kTracked, the tracking of attitude and gravity through the foot-flat that it rests on.
//  - Tilt: roll and pitch from a specific force at rest, f_b = A(q) [0, 0, g] (eqs. 4, 5):
//    φ = atan2(f_y, f_z), θ = atan2(-f_x, sqrt(f_y² + f_z²)).
//  - Heading: kMean carries over the heading of the attitude the last interval ended with
//    (keep_heading_of); kTracked takes the heading of the attitude the gyro carried from
//    there through the foot-flat. It is zero at the first alignment, and with zero_heading.
//  - kTracked: each foot-flat sample turns the sensor frame by the step of eq. (3) from the
//    one before it (the mean rate less the gyro bias estimate); the gravity average g_b is
//    carried into the new frame (eq. 16), forgotten by exp(-T / stance_gravity_tau_s), and
//    the new sample's specific force is added. The tilt of g_b is the tilt at heel-off.
#pragma once

#include <Eigen/Core>
#include <algorithm>
#include <cmath>
#include <cstdint>
#include <limits>

#include "gaitd/estimator/estimator_settings.hpp"
#include "gaitd/estimator/quaternion.hpp"
#include "gaitd/estimator/types.hpp"

namespace gaitd::est {

class StanceTracker {
 public:
  explicit StanceTracker(const EstimatorSettings& s);

  // Where attitude() takes its tilt and heading from (kept by a caller that forms the
  // attitude only when it is read).
  struct Inputs {
    Eigen::Vector3d f{0, 0, 1};  // specific force whose tilt is taken, in B
    Quaternion heading;          // the attitude whose heading is kept
    bool zero = false;           // heading zero instead
  };
  // The foot-flat's attitude now: kMean, the tilt of mean_f() (the foot-flat's mean specific
  // force, in B) with the heading carried over; kTracked, the tilt of the tracked gravity
  // with the heading of the tracked attitude (mean_f() while no gravity is tracked yet).
  template <class MeanF>
  Inputs inputs(MeanF&& mean_f) const {
    const bool zero = zero_heading_ || zero_heading_setting_;
    if (!tracked_ || g_b_.squaredNorm() == 0.0)
      return {mean_f(), heading_src_, zero};
    return {g_b_, track_q_, zero};
  }
  template <class MeanF>
  Quaternion attitude(MeanF&& mean_f) const {
    return attitude_of(inputs(mean_f));
  }
  // tilt_with_yaw(in.f, yaw of in.heading), the same arithmetic; the yaw only where it is used.
  static Quaternion attitude_of(const Inputs& in);

  // The tilt of f_b (in B) with the heading `yaw` (rad), or with the heading carried over.
  Quaternion tilt_with_yaw(const Eigen::Vector3d& f_b, double yaw) const;
  Quaternion tilt_with_heading(const Eigen::Vector3d& f_b) const {
    return tilt_with_yaw(f_b, yaw_of(heading_src_));
  }
  // The attitude whose heading the next alignment keeps (the end of an interval).
  void keep_heading_of(const Quaternion& q) { heading_src_ = q; }
  // The first alignment is done: headings are carried over from now on.
  void heading_known() { zero_heading_ = false; }

  // A foot-flat begins with the attitude q, known (corrected) up to the time known_t (s):
  // the tracking starts there, with no gravity yet.
  void start(const Quaternion& q, double known_t) {
    track_q_ = q;
    track_q_t_ = known_t;
    g_b_.setZero();
    track_have_ = false;
    onset_yaw_ = yaw_of(q);
  }
  // The heading at the foot-flat's onset (of the attitude start() was given), rad.
  double onset_yaw() const { return onset_yaw_; }
  // One foot-flat sample, in order (kTracked; nothing otherwise): its specific force enters
  // the gravity average when use_accel. bias_b is the gyro bias estimate, in B, rad/s.
  void track(const ImuSample& s, bool use_accel, const Eigen::Vector3d& bias_b) {
    if (tracked_)
      track_sample(s, use_accel, bias_b);
  }
  // The gravity average g_b (in the frame of the sample `last`) as the caller built it over
  // the foot-flat's samples up to `last`, which the tracking goes on from.
  void resume(const Eigen::Vector3d& g_b, const ImuSample& last) {
    g_b_ = g_b;
    track_w_ = last.omega_b;
    track_t_ = last.t_s;
    track_have_ = true;
  }
  // exp(-dt / τ), the forgetting of the tracked gravity over a step dt. The same step as the
  // last one (a steady rate; timestamps differ in their last bits) costs no exp: exp(-dt/τ)
  // changes by less than 1e-9 dt/τ relative.
  double forget_factor(double dt) {
    if (!(std::abs(dt - forget_dt_) <= 1e-9 * dt)) {
      forget_dt_ = dt;
      forget_ = std::exp(-dt / tau_s_);
    }
    return forget_;
  }

 private:
  void track_sample(const ImuSample& s, bool use_accel, const Eigen::Vector3d& bias_b);
  // A time step t1 - t0 within [0, max_swing_s] (as StrideEstimator's step_s).
  double step_s(double t1, double t0) const { return std::clamp(t1 - t0, 0.0, max_step_s_); }

  // Settings (EstimatorSettings).
  bool tracked_;               // stance_alignment == kTracked
  bool zero_heading_setting_;  // zero_heading
  double tau_s_;               // stance_gravity_tau_s
  double max_step_s_;          // max_swing_s

  Quaternion heading_src_;    // the attitude whose heading the next alignment keeps
  bool zero_heading_ = true;  // the first alignment: heading zero
  // kTracked: the attitude carried by the gyro through the foot-flat (from the end of the
  // last interval, known up to track_q_t_), and the specific force averaged in the current
  // sensor frame (g_b_: rotated into each new sample's frame, with forgetting).
  Quaternion track_q_;
  double track_q_t_ = 0.0;
  Eigen::Vector3d g_b_{0, 0, 0};
  Eigen::Vector3d track_w_{0, 0, 0};  // rate of the last tracked sample, rad/s
  double track_t_ = 0.0;              // its time, s
  std::uint64_t track_steps_ = 0;     // propagations of track_q_ (renormalised every 8th)
  bool track_have_ = false;
  double forget_dt_ = std::numeric_limits<double>::quiet_NaN();  // step of forget_, s
  double forget_ = 1.0;     // exp(-forget_dt_ / stance_gravity_tau_s)
  double onset_yaw_ = 0.0;  // heading at the foot-flat's onset, rad
};

}  // namespace gaitd::est
