#include "gaitd/estimator/stride_estimator.hpp"

#include <algorithm>
#include <cmath>
#include <sstream>
#include <stdexcept>

namespace gaitd::est {
namespace {

std::size_t samples_for(double seconds, double rate_hz) {
  return static_cast<std::size_t>(std::max(1.0, std::round(seconds * rate_hz)));
}

// Stride reasons implied by sample flags.
std::uint32_t reasons_of(std::uint32_t flags) {
  std::uint32_t r = 0;
  if ((flags & kSaturated) != 0) r |= kSensorSaturated;
  if ((flags & kCounterGap) != 0) r |= kSampleCounterGap;
  if ((flags & kTempOutOfRange) != 0) r |= kTemperatureOutOfRange;
  if ((flags & kTempUnknown) != 0) r |= kTemperatureUnknown;
  if ((flags & (kNonFinite | kMissingChannel)) != 0) r |= kBadSample;
  if ((flags & (kTimeBackwards | kTimeJump)) != 0) r |= kTimeDiscontinuity;
  return r;
}

Attitude make_attitude(const Quaternion& q) { return {q, to_euler(q)}; }

}  // namespace

std::string EstimatorSettings::validate() const {
  std::ostringstream o;
  if (!(rate_hz > 0.0) || !std::isfinite(rate_hz)) o << "rate_hz must be a positive number\n";
  if (cycles_per_update != 1 && cycles_per_update != 2) {
    o << "cycles_per_update must be 1 (single-cycle) or 2 (double-cycle)\n";
  }
  if (!(gravity_mps2 > 0.0)) o << "gravity_mps2 must be > 0\n";
  if (!(min_still_s > 0.0)) o << "min_still_s must be > 0\n";
  if (!(min_motion_s > 0.0)) o << "min_motion_s must be > 0\n";
  if (!(min_swing_s >= 0.0)) o << "min_swing_s must be >= 0\n";
  if (!(max_swing_s > min_swing_s)) o << "max_swing_s must be greater than min_swing_s\n";
  if (!(max_sample_gap_s > 0.0)) o << "max_sample_gap_s must be > 0\n";
  if (rate_hz > 0.0 && max_sample_gap_s * rate_hz < 1.0) {
    o << "max_sample_gap_s is shorter than one sample period at rate_hz\n";
  }
  const std::string g = gyro_detector.validate();
  if (!g.empty()) o << g << '\n';
  const std::string h = shoe_detector.validate();
  if (!h.empty()) o << h << '\n';
  std::string msg = o.str();
  if (!msg.empty()) msg.pop_back();
  return msg;
}

StrideEstimator::StrideEstimator(const EstimatorSettings& settings)
    : s_(settings), detector_(GyroPhaseDetector(settings.gyro_detector)) {
  const std::string err = s_.validate();
  if (!err.empty()) throw std::invalid_argument("estimator settings: " + err);
  if (s_.detector == DetectorKind::kShoe) {
    detector_ = ShoeDetector(s_.shoe_detector, s_.rate_hz);
  }
  min_still_n_ = samples_for(s_.min_still_s, s_.rate_hz);
  min_motion_n_ = samples_for(s_.min_motion_s, s_.rate_hz);
  max_seg_n_ = samples_for(s_.max_swing_s, s_.rate_hz) * static_cast<std::size_t>(s_.cycles_per_update) +
               1;
  seg_.reserve(max_seg_n_ + min_still_n_ + 1);
  qu_.reserve(max_seg_n_ + 1);
  v_.reserve(max_seg_n_ + 1);
  p_.reserve(max_seg_n_ + 1);
  attitude_ = make_attitude(Quaternion::identity());
}

StrideEstimator::Output StrideEstimator::feed(const ImuSample& sample) {
  out_strides_.clear();
  out_traj_.clear();
  const ImuSample checked = check_sample(sample);
  std::optional<LabelledSample> ls =
      std::visit([&](auto& d) { return d.push(checked); }, detector_);
  if (ls) process(*ls);
  return {out_strides_, out_traj_};
}

StrideEstimator::Output StrideEstimator::finish() {
  out_strides_.clear();
  out_traj_.clear();
  std::vector<LabelledSample> rest = std::visit([](auto& d) { return d.flush(); }, detector_);
  for (const LabelledSample& ls : rest) process(ls);
  return {out_strides_, out_traj_};
}

// Counts the sample's conditions and makes it safe to integrate: a non-finite channel is
// replaced by the last good value, and the time checks add kTimeBackwards / kTimeJump.
ImuSample StrideEstimator::check_sample(const ImuSample& in) {
  ImuSample s = in;
  ++counters_.samples;
  if (!std::isfinite(s.t_s) || !s.omega_b.allFinite() || !s.f_b.allFinite()) {
    s.flags |= kNonFinite;
  }
  if (!std::isfinite(s.t_s)) s.t_s = have_prev_ ? prev_t_ : 0.0;
  if (have_prev_) {
    const double dt = s.t_s - prev_t_;
    if (dt < 0.0) {
      s.flags |= kTimeBackwards;
      s.t_s = prev_t_;  // integrate it as a zero-length step
    } else if (dt > s_.max_sample_gap_s) {
      s.flags |= kTimeJump;
    }
  }
  if ((s.flags & (kNonFinite | kMissingChannel)) != 0) {
    if (!s.omega_b.allFinite() || (s.flags & kMissingChannel) != 0) s.omega_b = last_good_omega_;
    if (!s.f_b.allFinite() || (s.flags & kMissingChannel) != 0) s.f_b = last_good_f_;
  } else {
    last_good_omega_ = s.omega_b;
    last_good_f_ = s.f_b;
  }
  have_prev_ = true;
  prev_t_ = s.t_s;

  const std::uint32_t f = s.flags;
  if ((f & kSaturated) != 0) ++counters_.saturated;
  if ((f & kCounterGap) != 0) ++counters_.counter_gaps;
  if ((f & kTempOutOfRange) != 0) ++counters_.temp_out_of_range;
  if ((f & kTempUnknown) != 0) ++counters_.temp_unknown;
  if ((f & kNonFinite) != 0) ++counters_.non_finite;
  if ((f & kTimeBackwards) != 0) ++counters_.time_backwards;
  if ((f & kTimeJump) != 0) ++counters_.time_jumps;
  if ((f & kMissingChannel) != 0) ++counters_.missing_channel;
  return s;
}

void StrideEstimator::process(const LabelledSample& ls) {
  Buffered b{ls.sample, next_index_++, Quaternion::identity()};
  switch (state_) {
    case State::kWaitStill:
      if (!ls.still) {
        candidate_.clear();
        break;
      }
      candidate_.push_back(b);
      if (candidate_.size() >= min_still_n_) {
        stance_seg_origin_index_ = candidate_.front().index;
        stance_p_seg_.setZero();
        begin_stance(candidate_.front());
        for (std::size_t i = 1; i < candidate_.size(); ++i) add_to_stance(candidate_[i]);
        for (const Buffered& c : candidate_) emit_stance_point(c);
        candidate_.clear();
        state_ = State::kStance;
      }
      break;
    case State::kStance:
      if (ls.still) {
        on_still_in_stance(b);
      } else {
        on_moving_in_stance(b);
      }
      break;
    case State::kMotion:
      on_sample_in_motion(b, ls.still);
      break;
  }
}

void StrideEstimator::begin_stance(const Buffered& b) {
  f_sum_.setZero();
  f_count_ = 0;
  stance_onset_t_ = b.s.t_s;
  stance_reasons_ = 0;
  add_to_stance(b);
}

void StrideEstimator::add_to_stance(const Buffered& b) {
  f_sum_ += b.s.f_b;
  ++f_count_;
  stance_reasons_ |= reasons_of(b.s.flags);
  last_still_ = b;
}

void StrideEstimator::on_still_in_stance(const Buffered& b) {
  if (!pending_.empty()) {
    // A motion shorter than min_motion_s: noise or a shuffle, not a heel-off. Its samples
    // stay part of the foot-flat (but not of the accelerometer mean: they were moving).
    ++counters_.ignored_motions;
    for (const Buffered& p : pending_) {
      stance_reasons_ |= reasons_of(p.s.flags);
      emit_stance_point(p);
    }
    pending_.clear();
  }
  add_to_stance(b);
  emit_stance_point(b);
}

void StrideEstimator::on_moving_in_stance(const Buffered& b) {
  pending_.push_back(b);
  if (pending_.size() >= min_motion_n_) start_motion();
}

// Heel-off: align on the foot-flat's mean accelerometer and start the interval at k = 0,
// the last foot-flat sample.
void StrideEstimator::start_motion() {
  const Eigen::Vector3d f_mean = f_sum_ / static_cast<double>(std::max<std::size_t>(1, f_count_));
  seg_.clear();
  inner_ff_.clear();
  inner_heel_off_.clear();
  inner_stance_ = false;
  still_run_ = 0;
  motion_run_ = 0;
  Buffered k0 = last_still_;
  k0.q = tilt_with_heading(f_mean);
  zero_heading_ = false;
  seg_.push_back(k0);
  seg_reasons_ = stance_reasons_;
  state_ = State::kMotion;
  std::vector<Buffered> pend;
  pend.swap(pending_);
  for (const Buffered& p : pend) append_propagated(p);
}

// Eq. (3): q_{k+1} = exp(Ω T) q_k with T = t_{k+1} - t_k and, by default, the mean rate of
// the two samples (the paper holds ω_k over the step).
void StrideEstimator::append_propagated(const Buffered& b) {
  const Buffered& prev = seg_.back();
  const double dt = std::max(0.0, b.s.t_s - prev.s.t_s);
  const Eigen::Vector3d w = s_.midpoint_rate ? Eigen::Vector3d(0.5 * (prev.s.omega_b + b.s.omega_b))
                                             : prev.s.omega_b;
  Buffered nb = b;
  nb.q = normalized(propagate(prev.q, w, dt));
  seg_.push_back(nb);
  seg_reasons_ |= reasons_of(b.s.flags);
}

void StrideEstimator::on_sample_in_motion(const Buffered& b, bool still) {
  append_propagated(b);
  if (seg_.size() > max_seg_n_ + min_still_n_) {
    drop_interval();
    return;
  }
  if (inner_stance_) {
    // D = 2: the intermediate foot-flat is integrated through; wait for its heel-off.
    motion_run_ = still ? 0 : motion_run_ + 1;
    if (motion_run_ >= min_motion_n_) {
      inner_heel_off_.push_back(seg_.size() - 1 - motion_run_);
      inner_stance_ = false;
      motion_run_ = 0;
      still_run_ = 0;
    }
    return;
  }
  still_run_ = still ? still_run_ + 1 : 0;
  if (still_run_ < min_still_n_) return;
  const std::size_t m = seg_.size() - still_run_;  // onset of the foot-flat: k = M
  if (static_cast<int>(inner_ff_.size()) + 1 < s_.cycles_per_update) {
    inner_ff_.push_back(m);
    inner_stance_ = true;
    motion_run_ = 0;
    return;
  }
  end_interval(m);
}

// A motion longer than max_swing_s: report an invalid stride, drop the samples, and wait
// for the next foot-flat to align again.
void StrideEstimator::drop_interval() {
  ++counters_.too_long;
  ++counters_.strides;
  ++counters_.invalid_strides;
  StrideResult r;
  r.index = stride_index_++;
  r.t_start_s = stance_onset_t_;
  r.t_heel_off_s = seg_.front().s.t_s;
  r.t_end_s = seg_.back().s.t_s;
  r.duration_s = r.t_end_s - r.t_start_s;
  r.stance_s = r.t_heel_off_s - r.t_start_s;
  r.swing_s = r.t_end_s - r.t_heel_off_s;
  r.attitude_end = make_attitude(seg_.back().q);
  r.position_end_r = p_origin_r_;
  r.reasons = seg_reasons_ | kTooLong;
  r.n_samples = static_cast<std::uint32_t>(seg_.size());
  out_strides_.push_back(r);
  heading_src_ = seg_.back().q;
  seg_.clear();
  candidate_.clear();
  state_ = State::kWaitStill;
}

void StrideEstimator::end_interval(std::size_t m) {
  const Buffered& b0 = seg_.front();
  const Buffered& bm = seg_[m];
  const double t0 = b0.s.t_s;
  const double tm = bm.s.t_s;
  const double span = tm - t0;

  // The new foot-flat's first min_still samples: the measured tilt at the end.
  Eigen::Vector3d f_end = Eigen::Vector3d::Zero();
  for (std::size_t k = m; k < seg_.size(); ++k) f_end += seg_[k].s.f_b;
  f_end /= static_cast<double>(seg_.size() - m);

  // End reference and error quaternion, eq. (7): q^e = q_ref ⊗ q_M^-1.
  const Quaternion q_m = normalized(bm.q);
  heading_src_ = q_m;
  const Quaternion q_ref = s_.end_reference == EndReference::kStartAttitude
                               ? b0.q
                               : tilt_with_heading(f_end);
  Quaternion qe = q_ref * conjugate(q_m);
  if (qe.q0 < 0.0) qe = -qe;  // the short way round
  const double correction = rotation_angle(qe);

  // Eqs. (8, 9): q^u_k = q^i_k ⊗ q_k, q^i_k = SLERP from [1,0,0,0] to q^e at ρ_k. The paper's
  // ρ_k = k/M assumes a uniform rate; ρ_k = (t_k - t_0)/(t_M - t_0) is the same then and
  // stays right when samples are unevenly spaced.
  qu_.resize(m + 1);
  for (std::size_t k = 0; k <= m; ++k) {
    if (!s_.slerp) {
      qu_[k] = seg_[k].q;
      continue;
    }
    const double rho = span > 0.0 ? (seg_[k].s.t_s - t0) / span
                                  : static_cast<double>(k) / static_cast<double>(m);
    qu_[k] = normalized(slerp_from_identity(qe, rho) * seg_[k].q);
  }

  // Eq. (5): gravity-compensated acceleration in R; eq. (6) by the trapezoidal rule, with
  // null velocity imposed at both ends by removing the linear drift of the velocity.
  const Eigen::Vector3d g_r(0.0, 0.0, s_.gravity_mps2);
  v_.resize(m + 1);
  p_.resize(m + 1);
  v_[0].setZero();
  Eigen::Vector3d a_prev = rotate_to_ref(qu_[0], seg_[0].s.f_b) - g_r;
  for (std::size_t k = 1; k <= m; ++k) {
    const Eigen::Vector3d a_k = rotate_to_ref(qu_[k], seg_[k].s.f_b) - g_r;
    const double dt = seg_[k].s.t_s - seg_[k - 1].s.t_s;
    v_[k] = v_[k - 1] + 0.5 * dt * (a_prev + a_k);
    a_prev = a_k;
  }
  const Eigen::Vector3d v_end = v_[m];
  p_[0].setZero();
  for (std::size_t k = 1; k <= m; ++k) {
    const double frac = span > 0.0 ? (seg_[k].s.t_s - t0) / span
                                   : static_cast<double>(k) / static_cast<double>(m);
    v_[k] -= frac * v_end;
    const double dt = seg_[k].s.t_s - seg_[k - 1].s.t_s;
    p_[k] = p_[k - 1] + 0.5 * dt * (v_[k - 1] + v_[k]);
  }

  // Strides: one per gait cycle in the interval, each from a foot-flat onset to the next.
  std::vector<std::size_t> starts{0}, ends, heel_offs{0};
  for (std::size_t i = 0; i < inner_ff_.size(); ++i) {
    ends.push_back(inner_ff_[i]);
    starts.push_back(inner_ff_[i]);
    heel_offs.push_back(inner_heel_off_[i]);
  }
  ends.push_back(m);
  for (std::size_t i = 0; i < ends.size(); ++i) {
    const std::size_t ks = starts[i], ke = ends[i], kh = heel_offs[i];
    StrideResult r;
    r.index = stride_index_++;
    r.t_start_s = i == 0 ? stance_onset_t_ : seg_[ks].s.t_s;
    r.t_heel_off_s = seg_[kh].s.t_s;
    r.t_end_s = seg_[ke].s.t_s;
    r.duration_s = r.t_end_s - r.t_start_s;
    r.stance_s = r.t_heel_off_s - r.t_start_s;
    r.swing_s = r.t_end_s - r.t_heel_off_s;
    r.displacement_r = p_[ke] - p_[ks];
    r.length_m = r.displacement_r.head<2>().norm();
    r.heading_change_rad = wrap_angle(to_euler(qu_[ke])[2] - to_euler(qu_[ks])[2]);
    double zmax = 0.0;
    for (std::size_t k = ks; k <= ke; ++k) zmax = std::max(zmax, p_[k].z() - p_[ks].z());
    r.max_clearance_m = zmax;
    r.speed_mps = r.duration_s > 0.0 ? r.length_m / r.duration_s : 0.0;
    r.attitude_end = make_attitude(qu_[ke]);
    r.position_end_r = p_origin_r_ + p_[ke];
    r.slerp_correction_rad = correction;
    r.reasons = seg_reasons_;
    if (r.swing_s < s_.min_swing_s) r.reasons |= kTooShort;
    r.n_samples = static_cast<std::uint32_t>(ke - kh + 1);
    ++counters_.strides;
    if (!r.valid()) ++counters_.invalid_strides;
    out_strides_.push_back(r);
  }

  if (s_.emit_trajectory) {
    // k = 0 was reported as a foot-flat sample already.
    for (std::size_t k = 1; k <= m; ++k) {
      TrajectoryPoint tp;
      tp.sample_index = seg_[k].index;
      tp.t_s = seg_[k].s.t_s;
      tp.q = qu_[k];
      tp.p_r = p_origin_r_ + p_[k];
      tp.p_seg_r = p_[k];
      tp.seg_origin_index = b0.index;
      tp.moving = true;
      out_traj_.push_back(tp);
    }
  }
  attitude_ = make_attitude(qu_[m]);

  // The next foot-flat starts at k = M. Its heading comes from the corrected end attitude.
  heading_src_ = qu_[m];
  p_origin_r_ += p_[m];
  const std::uint64_t origin_index = b0.index;
  const Eigen::Vector3d p_seg_end = p_[m];
  std::vector<Buffered> tail(seg_.begin() + static_cast<std::ptrdiff_t>(m), seg_.end());
  seg_.clear();
  state_ = State::kStance;
  // Until the next heel-off the foot-flat's samples belong to this interval (they are at
  // its end position) for the per-interval position error of §2.5.
  stance_seg_origin_index_ = origin_index;
  stance_p_seg_ = p_seg_end;
  begin_stance(tail.front());
  for (std::size_t k = 1; k < tail.size(); ++k) add_to_stance(tail[k]);
  for (std::size_t k = 1; k < tail.size(); ++k) emit_stance_point(tail[k]);
}

// Roll and pitch from the mean specific force at rest, f_b = A(q) [0, 0, g] (eqs. 4, 5):
// φ = atan2(f_y, f_z), θ = atan2(-f_x, sqrt(f_y² + f_z²)); heading ψ from heading_src_
// (zero at the first alignment).
Quaternion StrideEstimator::tilt_with_heading(const Eigen::Vector3d& f) const {
  const double roll = std::atan2(f.y(), f.z());
  const double pitch = std::atan2(-f.x(), std::hypot(f.y(), f.z()));
  const double yaw = zero_heading_ ? 0.0 : to_euler(heading_src_)[2];
  return from_euler(roll, pitch, yaw);
}

Quaternion StrideEstimator::stance_attitude() const {
  return tilt_with_heading(f_sum_ / static_cast<double>(std::max<std::size_t>(1, f_count_)));
}

void StrideEstimator::emit_stance_point(const Buffered& b) {
  const Quaternion q = stance_attitude();
  attitude_ = make_attitude(q);
  if (!s_.emit_trajectory) return;
  TrajectoryPoint tp;
  tp.sample_index = b.index;
  tp.t_s = b.s.t_s;
  tp.q = q;
  tp.p_r = p_origin_r_;
  tp.p_seg_r = stance_p_seg_;
  tp.seg_origin_index = stance_seg_origin_index_;
  out_traj_.push_back(tp);
}

}  // namespace gaitd::est
