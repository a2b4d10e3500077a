#include "gaitd/estimator/stride_estimator.hpp"

#include <algorithm>
#include <cmath>
#include <initializer_list>
#include <iterator>
#include <stdexcept>

#include "gaitd/estimator/early_estimate.hpp"

namespace gaitd::est {
namespace {

// A gap inside a motion is fitted to the previous cycle over this many samples of the
// interval before it, and the sample before and the one after it (gap_fill.hpp).
constexpr std::size_t kGapFitSamples = 10;

Attitude make_attitude(const Quaternion& q) {
  return {q, to_euler(q)};
}

}  // namespace

StrideEstimator::StrideEstimator(const EstimatorSettings& settings)
    : s_(settings),
      detector_(GyroPhaseDetector(settings.gyro_detector)),
      bias_(settings),
      stance_(settings),
      interval_(settings) {
  const std::string err = s_.validate();
  if (!err.empty())
    throw std::invalid_argument("estimator settings: " + err);
  if (s_.detector == DetectorKind::kShoe) {
    detector_ = ShoeDetector(s_.shoe_detector, s_.rate_hz);
  }
  gap_step_s_ = 1.5 / s_.rate_hz;
  half_period_s_ = 0.5 / s_.rate_hz;
  min_still_n_ = samples_for(s_.min_still_s, s_.rate_hz);
  min_motion_n_ = samples_for(s_.min_motion_s, s_.rate_hz);
  settle_n_ = std::min<std::size_t>(static_cast<std::size_t>(std::round(s_.settle_s * s_.rate_hz)),
                                    min_still_n_ - 1);
  preroll_n_ = static_cast<std::size_t>(std::round(s_.preroll_s * s_.rate_hz));
  max_seg_n_ =
      samples_for(s_.max_swing_s, s_.rate_hz) * static_cast<std::size_t>(s_.cycles_per_update) + 1;
  end_n_ = std::max(min_still_n_, samples_for(s_.end_still_s, s_.rate_hz));
  if (s_.early_still_s > 0.0 && s_.cycles_per_update == 1) {
    early_n_ = std::max(min_still_n_, samples_for(s_.early_still_s, s_.rate_hz));
    if (early_n_ >= end_n_)
      early_n_ = 0;  // the stride itself comes as soon
  }
  early_n_setting_ = early_n_;
  seg_.reserve(max_seg_n_ + end_n_ + 1);
  prev_seg_.reserve(seg_.capacity());
  gap_fit_.reserve(kGapFitSamples + 1);
  gap_out_.reserve(static_cast<std::size_t>(std::ceil(s_.max_sample_gap_s * s_.rate_hz)) + 1);
  interval_.reserve(seg_.capacity());
  bounds_.reserve(static_cast<std::size_t>(s_.cycles_per_update));
  events_.reserve(seg_.capacity());
  recent_.reset(preroll_n_ + 2);  // add_to_stance holds at most preroll_n_ + 2
  attitude_ = make_attitude(Quaternion::identity());
}

// The sample is checked where the detector keeps it (one copy of it, not two).
StrideEstimator::Output StrideEstimator::feed(const ImuSample& sample) {
  return feed_with([&](ImuSample& s) { s = sample; });
}

StrideEstimator::Output StrideEstimator::finish() {
  out_strides_.clear();
  out_traj_.clear();
  out_early_.clear();
  std::vector<LabelledSample> rest = std::visit([](auto& d) { return d.flush(); }, detector_);
  for (const LabelledSample& ls : rest)
    process(ls.sample, ls.still);
  // The recording ends in a foot-flat that had begun (at least min_still_s of it) before
  // its end window was full: the interval ends at its last still sample, as when the foot
  // moves again that early.
  if (state_ == State::kMotion && !inner_stance_ && still_run_ >= min_still_n_ &&
      static_cast<int>(inner_ff_.size()) + 1 >= s_.cycles_per_update) {
    end_interval(seg_.size() - still_run_);
  }
  if (state_ == State::kStance) {
    for (std::size_t i = 0; i < recent_.size(); ++i) {
      if (!recent_[i].emitted)
        emit_stance_point(recent_[i].b);
    }
    recent_.clear();
    for (const Buffered& p : pending_)
      emit_stance_point(p);
    pending_.clear();
  }
  return output();
}

namespace {

// Every component within ±max_abs, and so finite: a NaN fails the comparison.
bool within(const Eigen::Vector3d& x, double max_abs) {
  return std::abs(x.x()) <= max_abs && std::abs(x.y()) <= max_abs && std::abs(x.z()) <= max_abs;
}

}  // namespace

// Counts the sample's conditions and makes it safe to integrate: a channel that is not
// finite, or beyond the plausible range (kImplausible), is replaced by the last good value,
// and the time checks add kTimeBackwards / kTimeJump.
void StrideEstimator::check_sample(ImuSample& s) {
  ++counters_.samples;
  const bool w_ok = within(s.omega_b, kMaxPlausibleRateRadps);
  const bool f_ok = within(s.f_b, kMaxPlausibleForceMps2);
  if (!w_ok || !f_ok || !std::isfinite(s.t_s)) {
    const bool w_finite = s.omega_b.allFinite(), f_finite = s.f_b.allFinite();
    if (!std::isfinite(s.t_s) || !w_finite || !f_finite)
      s.flags |= kNonFinite;
    if ((!w_ok && w_finite) || (!f_ok && f_finite))
      s.flags |= kImplausible;
  }
  if (!std::isfinite(s.t_s))
    s.t_s = have_prev_ ? prev_t_ : 0.0;
  if (have_prev_) {
    double dt = s.t_s - prev_t_;
    // After a sample whose time went backwards: if this one follows it (and not the samples
    // before it), the sensor's clock restarted there, and its time is the new base. Otherwise
    // it was one bad time stamp, and the old base holds. Either way one time stamp far off
    // (forwards or backwards) or a restart spoils the stride it falls in, not every later one.
    if (back_pending_ && !(dt >= 0.0 && dt <= s_.max_sample_gap_s)) {
      const double db = s.t_s - back_t_;
      if (db >= 0.0 && db <= s_.max_sample_gap_s) {
        prev_t_ = back_t_;
        dt = db;
      }
    }
    back_pending_ = false;
    if (dt < 0.0) {
      s.flags |= kTimeBackwards;
      back_t_ = s.t_s;
      back_pending_ = true;
      s.t_s = prev_t_;  // integrate it as a zero-length step
    } else if (dt > s_.max_sample_gap_s) {
      s.flags |= kTimeJump;
    } else if (dt > gap_step_s_ || (s.flags & kCounterGap) != 0) [[unlikely]] {
      // Lost samples, bridged: the time step says how many, less the steps just before it
      // that were too short (a time stamp repeated, then one step of two periods, is no
      // loss); a counter gap is at least one.
      const double missing = std::round(dt * s_.rate_hz) - 1.0 - short_steps_;
      const bool counter_gap = (s.flags & kCounterGap) != 0;
      if (missing >= 1.0 || counter_gap) {
        s.flags |= kGap;
        s.lost = static_cast<std::uint32_t>(std::max(1.0, missing));
        // Reconstructed where the time step leaves room for them (feed_after_gap).
        if (missing >= 1.0) {
          gap_n_ = s.lost;
          gap_before_ = GapPoint{prev_t_, last_good_omega_, last_good_f_};
        }
        ++counters_.gaps_bridged;
        counters_.samples_lost += s.lost;
      }
    }
    if (dt >= half_period_s_)
      short_steps_ = 0;
    else
      ++short_steps_;
  }
  if ((s.flags & (kNonFinite | kMissingChannel | kImplausible)) != 0) {
    if (!w_ok || (s.flags & kMissingChannel) != 0)
      s.omega_b = last_good_omega_;
    if (!f_ok || (s.flags & kMissingChannel) != 0)
      s.f_b = last_good_f_;
  } else {
    last_good_omega_ = s.omega_b;
    last_good_f_ = s.f_b;
  }
  have_prev_ = true;
  prev_t_ = s.t_s;

  const std::uint32_t f = s.flags;
  if (f == kSampleOk)
    return;
  if ((f & kSaturated) != 0)
    ++counters_.saturated;
  if ((f & kCounterGap) != 0)
    ++counters_.counter_gaps;
  if ((f & kTempOutOfRange) != 0)
    ++counters_.temp_out_of_range;
  if ((f & kTempUnknown) != 0)
    ++counters_.temp_unknown;
  if ((f & kNonFinite) != 0)
    ++counters_.non_finite;
  if ((f & kImplausible) != 0)
    ++counters_.implausible;
  if ((f & kTimeBackwards) != 0)
    ++counters_.time_backwards;
  if ((f & kTimeJump) != 0)
    ++counters_.time_jumps;
  if ((f & kMissingChannel) != 0)
    ++counters_.missing_channel;
}

// The gap_n_ samples lost between gap_before_ and `after`, evenly spaced in time: inside a
// motion from the previous cycle (fill_from_cycle), else the straight line. The cycle is the
// previous interval (prev_seg_) and the current one (seg_, which trails the input by the
// detector's delay), read by time.
void StrideEstimator::make_gap_samples(const ImuSample& after) {
  const std::uint32_t n = gap_n_;
  gap_n_ = 0;
  gap_out_.resize(n);
  const double h = (after.t_s - gap_before_.t_s) / static_cast<double>(n + 1);
  for (std::uint32_t j = 0; j < n; ++j)
    gap_out_[j].t_s = gap_before_.t_s + static_cast<double>(j + 1) * h;
  const GapPoint b{after.t_s, after.omega_b, after.f_b};
  if (s_.gap_fill != GapFill::kCycle || state_ != State::kMotion || prev_seg_.empty()) {
    fill_linear(gap_before_, b, gap_out_);
    return;
  }
  gap_fit_.clear();
  const std::size_t first = seg_.size() > kGapFitSamples ? seg_.size() - kGapFitSamples : 0;
  for (std::size_t k = first; k < seg_.size(); ++k) {
    const ImuSample& x = seg_[k].s;
    if (x.t_s < gap_before_.t_s)
      gap_fit_.push_back({x.t_s, x.omega_b, x.f_b});
  }
  gap_fit_.push_back(gap_before_);
  auto cycle = [this](double t, GapPoint& p) {
    for (const std::vector<Buffered>* buf : {&prev_seg_, &seg_}) {
      const std::vector<Buffered>& v = *buf;
      if (v.empty() || t < v.front().s.t_s || t > v.back().s.t_s)
        continue;
      auto it = std::upper_bound(v.begin(), v.end(), t,
                                 [](double x, const Buffered& e) { return x < e.s.t_s; });
      if (it == v.end())
        --it;
      const ImuSample& hi = it->s;
      const ImuSample& lo = it == v.begin() ? hi : std::prev(it)->s;
      const double span = hi.t_s - lo.t_s;
      const double w = span > 0.0 ? (t - lo.t_s) / span : 0.0;
      p.t_s = t;
      p.omega_b = lo.omega_b + w * (hi.omega_b - lo.omega_b);
      p.f_b = lo.f_b + w * (hi.f_b - lo.f_b);
      return true;
    }
    return false;
  };
  fill_from_cycle(cycle, gap_fit_, b, CycleFit{cycle_period_s_, 1.0 / s_.rate_hz}, gap_out_);
}

// Each sample is copied once, into the buffer that keeps it (candidate_, recent_, pending_
// or seg_), with its index.
void StrideEstimator::process(const ImuSample& sample, bool still) {
  // A reconstructed sample has no index of its own (the next measured one's).
  const std::uint64_t index = (sample.flags & kReconstructed) == 0 ? next_index_++ : next_index_;
  // Most samples are in a motion: their path saves no registers (process_outside_motion does).
  if (state_ == State::kMotion) {
    on_sample_in_motion(sample, index, still);
    return;
  }
  process_outside_motion(sample, index, still);
}

void StrideEstimator::process_outside_motion(const ImuSample& sample, std::uint64_t index,
                                             bool still) {
  switch (state_) {
    case State::kWaitStill:
      if (!still) {
        candidate_.clear();
        break;
      }
      candidate_.emplace_back(sample, index, Quaternion::identity());
      if (candidate_.size() >= min_still_n_) {
        stance_seg_origin_index_ = candidate_.front().index;
        stance_p_seg_.setZero();
        Eigen::Vector3d f = Eigen::Vector3d::Zero();
        for (const Buffered& c : candidate_)
          f += c.s.f_b;
        stance_.start(stance_.tilt_with_heading(f), candidate_.front().s.t_s);
        begin_stance(candidate_.front().s, candidate_.front().index, true);
        for (std::size_t i = 1; i < candidate_.size(); ++i)
          add_to_stance(candidate_[i].s, candidate_[i].index, true);
        candidate_.clear();
        state_ = State::kStance;
      }
      break;
    case State::kStance:
      if (still) {
        on_still_in_stance(sample, index);
      } else {
        on_moving_in_stance(sample, index);
      }
      break;
    case State::kMotion:  // process() took it
      break;
  }
}

void StrideEstimator::begin_stance(const ImuSample& s, std::uint64_t index, bool use_accel,
                                   bool emitted) {
  f_sum_.setZero();
  f_count_ = 0;
  bias_.begin_stance();
  recent_.clear();
  stance_onset_t_ = s.t_s;
  ++counters_.foot_flats;
  stance_cond_ = {};
  add_to_stance(s, index, use_accel, emitted);
}

// A foot-flat sample. The newest preroll_n_ + 1 of them wait in recent_: the motion may have
// begun among them before the detector said so, so a heel-off starts the integration at the
// oldest of them, and they enter the accelerometer mean (if use_accel) and the trajectory
// (if not emitted yet) only once they are older.
void StrideEstimator::add_to_stance(const ImuSample& s, std::uint64_t index, bool use_accel,
                                    bool emitted) {
  if (s.flags != kSampleOk) [[unlikely]]
    stance_cond_.add(s);
  StanceEntry& e = recent_.push_back();
  e.b.s = s;  // e.b.q is not read in a foot-flat
  e.b.index = index;
  e.use_accel = use_accel;
  e.emitted = emitted;
  if (recent_.size() <= preroll_n_ + 1)
    return;
  const StanceEntry& old = recent_.front();
  if (!defer_tracking_)
    stance_.track(old.b.s, old.use_accel, bias_.gyro());
  if (old.use_accel) {
    f_sum_ += old.b.s.f_b;
    ++f_count_;
  }
  bias_.add(old.b.s, old.use_accel, counters_);
  if (!old.emitted)
    emit_stance_point(old.b);
  recent_.pop_front();
}

// The foot-flat's mean specific force: the settled samples, or the recent ones while there
// are no older ones.
Eigen::Vector3d StrideEstimator::stance_mean_f() const {
  if (f_count_ > 0)
    return f_sum_ / static_cast<double>(f_count_);
  Eigen::Vector3d sum = Eigen::Vector3d::Zero();
  std::size_t n = 0;
  for (std::size_t i = 0; i < recent_.size(); ++i) {
    const StanceEntry& e = recent_[i];
    if (e.use_accel || n == 0) {
      sum += e.b.s.f_b;
      ++n;
    }
  }
  return n > 0 ? Eigen::Vector3d(sum / static_cast<double>(n)) : Eigen::Vector3d(0, 0, 1);
}

void StrideEstimator::on_still_in_stance(const ImuSample& s, std::uint64_t index) {
  if (!pending_.empty()) {
    // A motion shorter than min_motion_s: noise or a shuffle, not a heel-off. Its samples
    // stay part of the foot-flat (but not of the accelerometer mean: they were moving).
    ++counters_.ignored_motions;
    for (const Buffered& p : pending_)
      add_to_stance(p.s, p.index, false, false);
    pending_.clear();
  }
  add_to_stance(s, index, true, false);
}

void StrideEstimator::on_moving_in_stance(const ImuSample& s, std::uint64_t index) {
  pending_.emplace_back(s, index, Quaternion::identity());
  if (pending_.size() >= min_motion_n_)
    start_motion();
}

// Heel-off: align on the foot-flat's mean accelerometer and start the interval at k = 0, the
// oldest of the recent foot-flat samples.
// The motion up to the foot-flat that begins at `onset` was labelled with the adaptive
// threshold of its time. Where the threshold rose through it by half or more (it learns a
// walk's foot-flat level in its first strides; a rest before holds it at γ), the detector
// may have missed a foot-flat inside it: the motion's samples are labelled again with the
// threshold there is now, and each run of at least min_still_n_ still samples, with at least
// min_swing_s of motion before and after it, is a foot-flat of the interval. As with
// cycles_per_update = 2, end_interval makes a stride of each cycle (one SLERP correction and
// one velocity drift over the whole interval); no early estimate is made of it.
void StrideEstimator::find_missed_foot_flats(std::size_t onset) {
  const ShoeDetector* d = std::get_if<ShoeDetector>(&detector_);
  if (d == nullptr || !d->adaptive() || !(d->threshold() >= 1.5 * motion_gamma_))
    return;
  // A motion with a foot-flat missed inside is two swings and a stance long: longer by half
  // than the last stride's motion, when there is one.
  const double motion_s = seg_[onset].s.t_s - seg_[heel_off_k_].s.t_s;
  if (last_swing_s_ > 0.0 && !(motion_s > 1.5 * last_swing_s_))
    return;
  const double gamma = d->threshold();
  // Each cycle a stride of at least min_swing_s (a shorter one would be invalid).
  const std::size_t swing_n =
      std::max(min_motion_n_, static_cast<std::size_t>(std::ceil(s_.min_swing_s * s_.rate_hz)));
  d->statistics([this](std::size_t k) -> const ImuSample& { return seg_[k].s; }, onset, relabel_);
  std::size_t moving = 0, still = 0;  // the current run of each
  for (std::size_t k = heel_off_k_; k < onset; ++k) {
    if (relabel_[k] < gamma) {  // NaN (no whole window) compares false: moving
      ++still;
      continue;
    }
    if (still >= min_still_n_ && moving >= swing_n && onset - k >= swing_n) {
      inner_ff_.push_back(k - still);
      inner_heel_off_.push_back(k);
      moving = still = 0;  // the next cycle's motion begins here
    }
    moving += still + 1;  // a short still run is part of the motion
    still = 0;
  }
}

void StrideEstimator::start_motion() {
  if (bias_.at_heel_off(f_sum_, f_count_, counters_))
    std::visit([&](auto& d) { d.set_gyro_bias(bias_.gyro()); }, detector_);
  b_int_ = bias_.gyro();
  gain_int_ = bias_.accel_gain();
  // k = 0: the oldest recent foot-flat sample (the pre-roll), but not before the end of the
  // previous interval — after a foot-flat shorter than the pre-roll, the samples up to its
  // k = M were integrated (and reported) there already.
  std::size_t first = 0;
  for (std::size_t i = 0; i < recent_.size(); ++i) {
    if (recent_[i].emitted)
      first = i;
  }
  for (std::size_t i = 0; i <= first; ++i)
    stance_.track(recent_[i].b.s, false, bias_.gyro());  // on to k = 0
  const Quaternion q0 = stance_.attitude([&] { return stance_mean_f(); });
  stance_.heading_known();
  seg_.clear();
  inner_ff_.clear();
  inner_heel_off_.clear();
  inner_stance_ = false;
  still_run_ = 0;
  motion_run_ = 0;
  seg_cond_ = stance_cond_;
  state_ = State::kMotion;
  Buffered k0 = recent_[first].b;
  if (!recent_[first].emitted)
    emit_stance_point(k0);  // k = 0 belongs to the foot-flat
  k0.q = q0;
  seg_.push_back(k0);
  interval_.clear_xr();  // x_k from k = 0
  early_done_ = false;
  early_out_ = false;
  if (const ShoeDetector* d = std::get_if<ShoeDetector>(&detector_))
    motion_gamma_ = d->threshold();
  for (std::size_t i = first + 1; i < recent_.size(); ++i)
    append_propagated(recent_[i].b.s, recent_[i].b.index);
  heel_off_k_ = recent_.size() - first;  // the first sample the detector called moving
  recent_.clear();
  // append_propagated leaves pending_ alone; it keeps its capacity for the next heel-off.
  for (const Buffered& p : pending_)
    append_propagated(p.s, p.index);
  pending_.clear();
}

// Eq. (3): q_{k+1} = exp(Ω T) q_k with T = t_{k+1} - t_k and, by default, the mean rate of
// the two samples (the paper holds ω_k over the step); less the stance bias estimate. This
// is the step's rotation vector ω T, so that q_{k+1} = q_k ⊗ exp_rotation(ω T) (propagate).
inline Eigen::Vector3d StrideEstimator::step_rotation(const ImuSample& prev,
                                                      const ImuSample& s) const {
  const double dt = step_s(s.t_s, prev.t_s);
  const Eigen::Vector3d w =
      (s_.midpoint_rate ? Eigen::Vector3d(0.5 * (prev.omega_b + s.omega_b)) : prev.omega_b) -
      b_int_;
  return w * dt;
}

// Eq. (3) is exact, so q stays a unit quaternion but for rounding; it is renormalised every
// kRenormalizeEvery-th sample rather than at every step, which keeps |q| - 1 below 1e-14
// and takes the renormalisation off the chain from one sample's attitude to the next.
inline void StrideEstimator::append_with(const ImuSample& s, std::uint64_t index, Quaternion q) {
  if (index % kRenormalizeEvery == 0)
    q = renormalized(q);
  seg_.emplace_back(s, index, q);
  live_.att.q = q;  // its Euler angles when read
  live_euler_stale_ = true;
  live_from_att_ = false;
  live_.t_s = s.t_s;
  live_.moving = true;
  live_.known = true;
  if (s.flags != kSampleOk) [[unlikely]]
    seg_cond_.add(s);
}

// The common case calls nothing, and so saves no registers: a step within the series of
// exp_rotation_small (every step of a walk, 0.025 rad at 10 rad/s and 200 Hz) and room in
// seg_ (reserved for the longest interval). append_propagated_general does the same steps
// for any sample.
void StrideEstimator::append_propagated(const ImuSample& s, std::uint64_t index) {
  const Buffered& prev = seg_.back();
  const Eigen::Vector3d phi = step_rotation(prev.s, s);
  const double y = phi.squaredNorm();
  if (y > kSmallRotationSq || seg_.size() == seg_.capacity()) [[unlikely]] {
    append_propagated_general(s, index);
    return;
  }
  append_with(s, index, prev.q * exp_rotation_small(phi, y));  // propagate()
}

void StrideEstimator::append_propagated_general(const ImuSample& s, std::uint64_t index) {
  const Buffered& prev = seg_.back();
  // q before emplace_back moves prev.
  append_with(s, index, prev.q * exp_rotation(step_rotation(prev.s, s)));  // propagate()
}

void StrideEstimator::on_sample_in_motion(const ImuSample& s, std::uint64_t index, bool still) {
  // The common case, in a path that saves no registers: a moving sample with no foot-flat
  // begun before it (so none ends here) and the motion within its bounds is appended, and
  // the still run stays over. The general path does the same for it.
  if (!still && !inner_stance_ && still_run_ < min_still_n_ && seg_.size() < max_seg_n_) {
    still_run_ = 0;
    append_propagated(s, index);
    return;
  }
  on_sample_in_motion_general(s, index, still);
}

void StrideEstimator::on_sample_in_motion_general(const ImuSample& s, std::uint64_t index,
                                                  bool still) {
  const bool last_ff = static_cast<int>(inner_ff_.size()) + 1 >= s_.cycles_per_update;
  if (!inner_stance_ && !still && last_ff && still_run_ >= min_still_n_) {
    // The foot-flat ended before the end window was full: the interval ends at its last
    // still sample, and this sample is the first of the next motion.
    end_interval(seg_.size() - still_run_);
    on_moving_in_stance(s, index);
    return;
  }
  append_propagated(s, index);
  // The motion (the foot-flat samples at the end not counted) is longer than max_swing_s.
  if (seg_.size() > max_seg_n_ + (still ? still_run_ + 1 : 0)) {
    drop_interval();
    return;
  }
  if (inner_stance_) {
    // D = 2: the intermediate foot-flat is integrated through; wait for its heel-off.
    motion_run_ = still ? 0 : motion_run_ + 1;
    if (motion_run_ >= min_motion_n_) {
      inner_heel_off_.push_back(seg_.size() - motion_run_);
      inner_stance_ = false;
      motion_run_ = 0;
      still_run_ = 0;
    }
    return;
  }
  if (!still) {
    still_run_ = 0;
    return;
  }
  ++still_run_;
  if (still_run_ == min_still_n_ && s_.cycles_per_update == 1)
    find_missed_foot_flats(seg_.size() - still_run_);
  // early_n_ != 0 only with D = 1: last_ff. Not for an interval of several cycles.
  if (still_run_ == early_n_ && !early_done_ && inner_ff_.empty())
    make_early(seg_.size() - still_run_);
  if (still_run_ < (last_ff ? end_n_ : min_still_n_))
    return;
  const std::size_t onset = seg_.size() - still_run_;  // onset of the foot-flat
  if (!last_ff) {
    inner_ff_.push_back(onset);
    inner_stance_ = true;
    motion_run_ = 0;
    return;
  }
  end_interval(onset);
}

// The first stride of the interval begins at the onset of the foot-flat before it, with the
// heading there (kTracked: the foot-flat's onset; kMean: yaw_at_start() at k = 0), or, after
// shuffles, where the first of them began: they are folded into it, with their displacement
// and conditions (EstimatorSettings::min_stride_m). A shuffle itself is folded forward from
// here too.
template <class YawAtStart>
StrideEstimator::StrideStart StrideEstimator::first_stride_start(YawAtStart&& yaw_at_start) const {
  if (fold_.on)
    return {fold_.t_start, fold_.yaw, fold_.d, seg_cond_ | fold_.cond, pre_ic_at(fold_.t_start)};
  return {stance_onset_t_,
          s_.stance_alignment == StanceAlignment::kTracked ? stance_.onset_yaw() : yaw_at_start(),
          Eigen::Vector3d::Zero(), seg_cond_, pre_ic_at(stance_onset_t_)};
}

// The fields StrideResult and EarlyStride share, of the stride from `st` whose motion runs
// from t_heel_off to t_end, moving the foot by d_r (in R) and leaving it with the heading
// yaw_end.
template <class Stride>
void StrideEstimator::describe_stride(Stride& r, const StrideStart& st, double t_heel_off,
                                      double t_end, const Eigen::Vector3d& d_r, double yaw_end,
                                      double correction) const {
  r.t_start_s = st.t_s;
  r.t_heel_off_s = t_heel_off;
  r.t_end_s = t_end;
  r.duration_s = r.t_end_s - r.t_start_s;
  r.stance_s = r.t_heel_off_s - r.t_start_s;
  r.swing_s = r.t_end_s - r.t_heel_off_s;
  const Eigen::Vector3d d = st.d_r + d_r;
  r.displacement_r = d;
  r.length_m = d.head<2>().norm();
  r.heading_change_rad = wrap_angle(yaw_end - st.yaw_rad);
  r.speed_mps = r.duration_s > 0.0 ? r.length_m / r.duration_s : 0.0;
  r.slerp_correction_rad = correction;
  st.cond.write_to(r);
  if (r.swing_s < s_.min_swing_s)
    r.reasons |= kTooShort;
  r.t_pre_ic_s = st.t_pre_ic_s;
}

// The early estimate, early_n_ samples into the new foot-flat (`onset` its first sample), at
// k = M, the newest sample: the stride end_interval would give if the interval ended here
// (early_position, early_estimate.hpp), with the end reference, the error quaternion (7) and
// its weight as in end_interval, over the settled samples of the foot-flat so far.
void StrideEstimator::make_early(std::size_t onset) {
  early_done_ = true;
  interval_.fill_xr(seg_.data(), seg_.size(), gain_int_);
  const Eigen::Vector3d* const xr = interval_.xr();
  const std::size_t m = seg_.size() - 1;
  const Buffered& b0 = seg_.front();
  const Buffered& bm = seg_[m];
  Eigen::Vector3d f_r = Eigen::Vector3d::Zero();  // direction only: the gain does not matter
  for (std::size_t k = onset + settle_n_; k <= m; ++k)
    f_r += xr[k];
  double correction = 0.0;
  const Quaternion qe = end_error(f_r, m, correction);
  const Eigen::Vector3d p_m = early_position(seg_.data(), xr, m, qe, s_.slerp);

  const Quaternion qu_m = s_.slerp ? renormalized(qe * bm.q) : renormalized(bm.q);
  EarlyStride r;
  r.index = stride_index_;
  r.t_s = bm.s.t_s;
  describe_stride(r, first_stride_start([&] { return yaw_of(renormalized(b0.q)); }),
                  seg_[heel_off_k_].s.t_s, seg_[onset].s.t_s, p_m, yaw_of(qu_m), correction);
  // Across a time stamp far off (a corrupt one: a step of 1e300 s, say) the weights of
  // early_position's sums are not finite; the stride itself follows, invalid, and no estimate
  // precedes it.
  if (!p_m.allFinite() || !std::isfinite(r.heading_change_rad) || !std::isfinite(correction))
    return;
  // Possibly a shuffle (its lift is not known here): no early estimate, since its stride may
  // not follow.
  if (r.length_m < s_.min_stride_m)
    return;
  // Of the gait events only the IC before the stride (t_pre_ic_s) is known here (the others
  // need the positions of the whole interval).
  early_out_ = true;
  out_early_.push_back(r);
}

// The gait events of the stride whose samples are seg_[from .. to] (gait_events.hpp), from
// the rate less the bias subtracted in the interval and the positions of its integration.
GaitEventTimes StrideEstimator::stride_events(std::size_t from, std::size_t to) {
  const Buffered* const seg = seg_.data() + from;
  const Eigen::Vector3d b = b_int_;
  return events_.find(
      to - from + 1, [&](std::size_t j) { return seg[j].s.t_s; },
      [&](std::size_t j) { return Eigen::Vector3d(seg[j].s.omega_b - b); },
      [&](std::size_t j) { return Eigen::Vector2d(interval_.p(from + j).head<2>()); }, seg[0].s.t_s,
      seg[to - from].s.t_s);
}

// The error quaternion of an interval ending at k = m (end_interval, make_early), with f_r =
// Σ A(q_k)ᵀ f_k over the settled samples of the end window (its direction is what counts).
// End reference q_ref: the start attitude, or the tilt of f_M = A(q_m) f_r (eq. 4) with the
// heading of q_m; eq. (7) and its weight against the gyro: IntervalIntegrator::error.
Quaternion StrideEstimator::end_error(const Eigen::Vector3d& f_r, std::size_t m,
                                      double& angle) const {
  const Buffered& b0 = seg_.front();
  const Quaternion q_m = normalized(seg_[m].q);
  const Quaternion q_ref = s_.end_reference == EndReference::kStartAttitude
                               ? b0.q
                               : stance_.tilt_with_yaw(rotate_to_body(seg_[m].q, f_r), yaw_of(q_m));
  return interval_.error(q_ref, q_m, seg_[m].s.t_s - b0.s.t_s, angle);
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
  seg_cond_.write_to(r);
  r.reasons |= kTooLong;
  last_ic_t_ = kNaN;  // the next stride follows a realignment: no IC before it is known
  last_end_t_ = kNaN;
  fold_.on = false;  // nor a shuffle before it
  r.n_samples = static_cast<std::uint32_t>(seg_.size());
  out_strides_.push_back(r);
  stance_.keep_heading_of(seg_.back().q);
  seg_.clear();
  prev_seg_.clear();  // not a cycle to fill from
  candidate_.clear();
  state_ = State::kWaitStill;
}

// Ends the integration interval. `onset` is the index of the detected foot-flat onset; the
// integration itself runs on to the last sample of the confirmation window, k = M (the
// paper's T = M T_s), where the foot is at rest for certain: the end reference is measured
// there, so that the SLERP spreads only the drift, not the last rotation of the foot as it
// settles, and null velocity holds there exactly.
void StrideEstimator::end_interval(std::size_t onset) {
  interval_.fill_xr(seg_.data(), seg_.size(), gain_int_);
  const std::size_t m = seg_.size() - 1;
  const Buffered& b0 = seg_.front();
  const Eigen::Vector3d* const xr = interval_.xr();

  // The measured tilt at the end: the foot-flat's samples so far, less its settling ones,
  // each carried into the sensor frame at k = M by the propagated attitudes (the foot may
  // still roll): f_M = A(q_M) mean_k(A(q_k)ᵀ f_k) (eq. 4).
  // The same terms give the gravity the foot-flat tracking (StanceTracker) would build up
  // over the samples k = onset .. j_end - 1 that leave the pre-roll before the next sample
  // arrives: g_b = A(q_j) Σ_k φ(t_j - t_k) A(q_k)ᵀ f_k in the frame of the last of them, the
  // propagated attitudes standing for the steps the tracking would take (the same rates
  // and bias when midpoint_rate is on).
  const std::size_t in_window = m - onset + 1;
  const std::size_t tracked = in_window > preroll_n_ + 1 ? in_window - (preroll_n_ + 1) : 0;
  const bool track_here =
      tracked > 0 && s_.stance_alignment == StanceAlignment::kTracked && s_.midpoint_rate;
  const std::size_t j_end = track_here ? onset + tracked : onset;
  Eigen::Vector3d f_r = Eigen::Vector3d::Zero();
  Eigen::Vector3d track_r = Eigen::Vector3d::Zero();  // Σ φ A(q_k)ᵀ f_k
  for (std::size_t k = onset; k <= m; ++k) {
    const bool settled = k >= onset + settle_n_, track = k < j_end;
    if (track && k > onset)
      track_r *= stance_.forget_factor(step_s(seg_[k].s.t_s, seg_[k - 1].s.t_s));
    if (!settled)
      continue;
    // x_k is A(q_k)ᵀ f_k when the gain is 1 (the default), exactly.
    const Eigen::Vector3d fk_r = gain_int_ == 1.0 ? xr[k] : rotate_to_ref(seg_[k].q, seg_[k].s.f_b);
    f_r += fk_r;
    if (track)
      track_r += fk_r;
  }
  double correction = 0.0;
  const Quaternion qe = end_error(f_r, m, correction);
  // Across a time discontinuity ρ_k may leave [0, 1] (a time stamp far off): it is clamped,
  // which keeps the interval's numbers finite. Other intervals are left as computed.
  interval_.integrate(seg_.data(), m, qe, (seg_cond_.reasons & kTimeDiscontinuity) != 0);
  const Quaternion qu_m = interval_.qu(m);
  report_strides(onset, m, qu_m, correction);
  if (s_.emit_trajectory)
    report_trajectory(onset, m);
  if (live_from_att_)
    refresh_attitudes();  // live_ keeps the foot-flat attitude it had
  attitude_.q = qu_m;     // its Euler angles when read
  att_q_pending_ = false;
  att_euler_stale_ = true;

  // The new foot-flat began at the onset; its heading comes from the corrected end attitude.
  // Until the next heel-off its samples belong to this interval (they are at its end
  // position) for the per-interval position error of §2.5.
  stance_.keep_heading_of(qu_m);
  stance_.start(qu_m, seg_[m].s.t_s);
  stance_seg_origin_index_ = b0.index;
  stance_p_seg_ = interval_.p(m);
  p_origin_r_ += stance_p_seg_;
  // Its samples up to M were reported as part of this interval already. Those tracked here
  // (track_r above) are not tracked again one by one.
  defer_tracking_ = track_here;
  begin_stance(seg_[onset].s, seg_[onset].index, /*use_accel=*/settle_n_ == 0, /*emitted=*/true);
  for (std::size_t k = onset + 1; k <= m; ++k) {
    add_to_stance(seg_[k].s, seg_[k].index, k >= onset + settle_n_, true);
  }
  defer_tracking_ = false;
  if (track_here) {
    const Buffered& last = seg_[j_end - 1];
    stance_.resume(rotate_to_body(last.q, track_r), last.s);
  }
  stance_cond_ = {};  // they were counted in this interval
  // The interval is the cycle the next one's gaps are filled from.
  if (!out_strides_.empty())
    cycle_period_s_ = out_strides_.back().duration_s;
  prev_seg_.swap(seg_);
  seg_.clear();
  state_ = State::kStance;
}

// The strides of the interval that end_interval has integrated, k = 0..m (`onset` the new
// foot-flat's): one per gait cycle in the interval, from a foot-flat onset to the next. The
// times are the detected onsets; positions and attitudes are taken where the foot is at rest
// (the end of the interval, qu_m, for the last stride). A shuffle is folded into the stride
// that follows it.
void StrideEstimator::report_strides(std::size_t onset, std::size_t m, const Quaternion& qu_m,
                                     double correction) {
  std::vector<Bounds>& bounds = bounds_;
  bounds.clear();
  std::size_t start = 0, heel_off = heel_off_k_;
  for (std::size_t i = 0; i < inner_ff_.size(); ++i) {
    bounds.push_back({start, heel_off, inner_ff_[i], inner_ff_[i]});
    start = inner_ff_[i];
    heel_off = inner_heel_off_[i];
  }
  bounds.push_back({start, heel_off, onset, m});
  // Shuffles (min_stride_m): with D = 1 (several cycles come from find_missed_foot_flats
  // only), and not after an early estimate.
  const bool may_shuffle = s_.cycles_per_update == 1 && !early_out_ && s_.min_stride_m > 0.0;
  double pre_ic = kNaN;  // the IC before the stride: the previous stride's, after the first
  for (std::size_t i = 0; i < bounds.size(); ++i) {
    const Bounds& bd = bounds[i];
    auto yaw_at_start = [&] { return yaw_of(interval_.qu(bd.start)); };
    // Where the stride begins: the interval's foot-flat (or the shuffles folded into it) for
    // the first, an inner foot-flat for the others.
    auto start_of = [&] {
      return i == 0 || fold_.on ? first_stride_start(yaw_at_start)
                                : StrideStart{seg_[bd.start].s.t_s, yaw_at_start(),
                                              Eigen::Vector3d::Zero(), seg_cond_, pre_ic};
    };
    const Eigen::Vector3d p_start = interval_.p(bd.start), p_end = interval_.p(bd.end_state);
    if (may_shuffle) {
      const Eigen::Vector3d d = p_end - p_start;
      double lift = 0.0;
      for (std::size_t k = bd.start; k <= bd.end_state && lift < s_.shuffle_max_lift_m; ++k)
        lift = std::max(lift, interval_.p(k).z() - p_start.z());
      if (d.head<2>().norm() < s_.min_stride_m && lift < s_.shuffle_max_lift_m) {
        // Folded into the stride that follows: its time, turn and displacement are that
        // stride's (a shuffle is part of the stance, like a turn on the stance foot).
        ++counters_.shuffles;
        const StrideStart st = start_of();
        // Into a stride of this interval, which has the interval's conditions already, or
        // into the next interval's first.
        const Conditions carried =
            i + 1 < bounds.size() ? (fold_.on ? fold_.cond : Conditions{}) : st.cond;
        fold_ = {true, st.t_s, st.yaw_rad, st.d_r + d, carried};
        continue;
      }
    }
    const StrideStart st = start_of();
    fold_.on = false;  // folded into this stride
    const Quaternion qu_end = bd.end_state == m ? qu_m : interval_.qu(bd.end_state);
    StrideResult r;
    r.index = stride_index_++;
    describe_stride(r, st, seg_[bd.heel_off].s.t_s, seg_[bd.end_time].s.t_s, p_end - p_start,
                    yaw_of(qu_end), correction);
    double zmax = 0.0;
    for (std::size_t k = bd.start; k <= bd.end_state; ++k) {
      zmax = std::max(zmax, interval_.p(k).z() - p_start.z());
    }
    r.max_clearance_m = zmax;
    r.attitude_end = make_attitude(qu_end);
    r.position_end_r = p_origin_r_ + p_end;
    r.n_samples = static_cast<std::uint32_t>(bd.end_time - bd.heel_off + 1);
    const GaitEventTimes ev = stride_events(bd.start, bd.end_state);
    r.t_fc_s = ev.t_fc_s;
    r.t_ic_s = ev.t_ic_s;
    r.stride_time_s = r.t_ic_s - r.t_pre_ic_s;
    r.stance_time_s = r.t_fc_s - r.t_pre_ic_s;
    r.swing_time_s = r.t_ic_s - r.t_fc_s;
    pre_ic = r.t_ic_s;
    last_swing_s_ = r.swing_s;
    last_ic_t_ = r.t_ic_s;
    last_end_t_ = r.t_end_s;
    ++counters_.strides;
    if (!r.valid())
      ++counters_.invalid_strides;
    out_strides_.push_back(r);
  }
}

// The corrected trajectory of the interval that end_interval has integrated, k = 1..m.
void StrideEstimator::report_trajectory(std::size_t onset, std::size_t m) {
  // k = 0 was reported as a foot-flat sample already.
  for (std::size_t k = 1; k <= m; ++k) {
    if ((seg_[k].s.flags & kReconstructed) != 0)
      continue;
    TrajectoryPoint tp;
    tp.sample_index = seg_[k].index;
    tp.t_s = seg_[k].s.t_s;
    tp.q = interval_.qu(k);
    tp.p_seg_r = interval_.p(k);
    tp.p_r = p_origin_r_ + tp.p_seg_r;
    tp.seg_origin_index = seg_.front().index;
    tp.moving = k < onset;
    out_traj_.push_back(tp);
  }
}

void StrideEstimator::refresh_attitudes() const {
  if (att_q_pending_) {
    attitude_.q = StanceTracker::attitude_of(att_in_);
    att_q_pending_ = false;
    att_euler_stale_ = true;
  }
  if (att_euler_stale_) {
    attitude_.euler_rad = to_euler(attitude_.q);
    att_euler_stale_ = false;
  }
  if (live_from_att_) {
    live_.att = attitude_;
    live_from_att_ = false;
    live_euler_stale_ = false;
  } else if (live_euler_stale_) {
    live_.att.euler_rad = to_euler(live_.att.q);
    live_euler_stale_ = false;
  }
}

// The foot-flat attitude of b becomes attitude_ and live_; it is computed here only for the
// trajectory, otherwise when read (refresh_attitudes).
void StrideEstimator::emit_stance_point(const Buffered& b) {
  att_in_ = stance_.inputs([&] { return stance_mean_f(); });
  att_q_pending_ = true;
  att_euler_stale_ = true;
  live_from_att_ = true;
  live_.t_s = b.s.t_s;
  live_.moving = false;
  live_.known = true;
  if (!s_.emit_trajectory || (b.s.flags & kReconstructed) != 0)
    return;
  const Quaternion q = StanceTracker::attitude_of(att_in_);
  attitude_.q = q;
  att_q_pending_ = false;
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
