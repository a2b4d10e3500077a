#include "gaitd/estimator/stance_tracker.hpp"

namespace gaitd::est {

StanceTracker::StanceTracker(const EstimatorSettings& s)
    : tracked_(s.stance_alignment == StanceAlignment::kTracked),
      zero_heading_setting_(s.zero_heading),
      tau_s_(s.stance_gravity_tau_s),
      max_step_s_(s.max_swing_s) {}

Quaternion StanceTracker::tilt_with_yaw(const Eigen::Vector3d& f, double yaw) const {
  const double roll = std::atan2(f.y(), f.z());
  const double pitch = std::atan2(-f.x(), std::hypot(f.y(), f.z()));
  return from_euler(roll, pitch, zero_heading_ || zero_heading_setting_ ? 0.0 : yaw);
}

Quaternion StanceTracker::attitude_of(const Inputs& in) {
  const Eigen::Vector3d& f = in.f;
  const double roll = std::atan2(f.y(), f.z());
  const double pitch = std::atan2(-f.x(), std::hypot(f.y(), f.z()));
  return from_euler(roll, pitch, in.zero ? 0.0 : yaw_of(in.heading));
}

// The step from the previous sample rotates the sensor frame by exp(½ ω T): the gravity
// average is carried into the new frame, v_new = q_step^-1 ⊗ v ⊗ q_step (eq. 16), then
// forgotten and the new sample added; the attitude is propagated for the samples after the
// end of the last interval (those before it were corrected there).
void StanceTracker::track_sample(const ImuSample& s, bool use_accel,
                                 const Eigen::Vector3d& bias_b) {
  if (track_have_) {
    const double dt = step_s(s.t_s, track_t_);
    const Eigen::Vector3d w = 0.5 * (track_w_ + s.omega_b) - bias_b;
    const Quaternion step = exp_rotation(w * dt);  // propagate(identity, w, dt)
    g_b_ = forget_factor(dt) * rotate_to_body(step, g_b_);
    if (s.t_s > track_q_t_) {
      const double dq = step_s(s.t_s, std::max(track_t_, track_q_t_));
      // dq is dt once the samples are past the end of the last interval: the same step.
      track_q_ = dq == dt && dt > 0.0 ? track_q_ * step : propagate(track_q_, w, dq);
      if (++track_steps_ % kRenormalizeEvery == 0)
        track_q_ = renormalized(track_q_);  // as the interval's attitudes are
    }
  }
  if (use_accel)
    g_b_ += s.f_b;
  track_w_ = s.omega_b;
  track_t_ = s.t_s;
  track_have_ = true;
}

}  // namespace gaitd::est
