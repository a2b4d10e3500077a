#include "gaitd/estimator/phase_detector.hpp"

#include <algorithm>
#include <cmath>
#include <cstddef>
#include <limits>
#include <sstream>

namespace gaitd::est {
namespace {

std::string join_lines(const std::ostringstream& o) {
  std::string s = o.str();
  if (!s.empty())
    s.pop_back();
  return s;
}

}  // namespace

std::string GyroDetectorSettings::validate() const {
  std::ostringstream o;
  if (axis < 0 || axis > 2)
    o << "gyro detector axis must be 0 (X), 1 (Y) or 2 (Z)\n";
  if (!(still_threshold_radps > 0.0))
    o << "gyro detector still threshold must be > 0 rad/s\n";
  if (!(motion_threshold_radps >= still_threshold_radps)) {
    o << "gyro detector motion threshold must be >= the still threshold\n";
  }
  return join_lines(o);
}

std::string ShoeDetectorSettings::validate() const {
  std::ostringstream o;
  if (!(window_s > 0.0))
    o << "SHOE window must be > 0 s\n";
  if (!(sigma_accel_mps2 > 0.0))
    o << "SHOE sigma_accel must be > 0 m/s²\n";
  if (!(sigma_gyro_radps > 0.0))
    o << "SHOE sigma_gyro must be > 0 rad/s\n";
  if (!(gamma > 0.0))
    o << "SHOE gamma must be > 0\n";
  if (!(gravity_mps2 > 0.0))
    o << "SHOE gravity must be > 0 m/s²\n";
  if (!(adaptive_horizon_s > 0.0 && adaptive_horizon_s <= 60.0))
    o << "SHOE adaptive horizon must be in (0, 60] s\n";
  if (!(adaptive_factor >= 1.0 && adaptive_factor <= 1000.0))
    o << "SHOE adaptive factor must be in [1, 1000]\n";
  return join_lines(o);
}

GyroPhaseDetector::GyroPhaseDetector(const GyroDetectorSettings& s) : s_(s) {}

LabelView GyroPhaseDetector::push_view(const ImuSample& s) {
  const double w = std::abs(s.omega_b[s_.axis] - bias_[s_.axis]);
  if (w < s_.still_threshold_radps) {
    still_ = true;
  } else if (w > s_.motion_threshold_radps || !std::isfinite(w)) {
    still_ = false;
  }  // in between: hysteresis keeps the previous label
  return {&s, still_, w};
}

std::optional<LabelledSample> GyroPhaseDetector::push(const ImuSample& s) {
  const LabelView v = push_view(s);
  return LabelledSample{*v.sample, v.still, v.statistic};
}

ShoeDetector::ShoeDetector(const ShoeDetectorSettings& s, double rate_hz) : s_(s) {
  const double n = std::max(3.0, std::round(s.window_s * rate_hz));
  half_ = static_cast<std::size_t>(n) / 2;  // W = 2*half+1 ≥ 3
  if (half_ < 1)
    half_ = 1;
  sa2_ = s_.sigma_accel_mps2 * s_.sigma_accel_mps2;
  inv_sa2_ = 1.0 / sa2_;
  inv_sg2_ = 1.0 / (s_.sigma_gyro_radps * s_.sigma_gyro_radps);
  inv_w_ = 1.0 / static_cast<double>(window());
  buf_.resize(4 * window());
  gyro_term_.resize(buf_.size());
  gamma_k_ = s_.gamma;
  if (s_.adaptive) {
    // Blocks of about 0.1 s: the levels move in steps of a block, a small part of a stride.
    block_len_ = static_cast<std::size_t>(std::max(1.0, std::round(0.1 * rate_hz)));
    blocks_ = static_cast<std::size_t>(std::max(
        1.0, std::ceil(s_.adaptive_horizon_s * rate_hz / static_cast<double>(block_len_))));
    ring_min_.assign(blocks_, 0.0);
    ring_max_.assign(blocks_, 0.0);
    work_.reserve(blocks_);
    block_min_ = std::numeric_limits<double>::infinity();
    block_max_ = 0.0;
  }
}

// adaptive: a block is complete. L_s, L_min and L_max over the blocks of the horizon (those
// there are yet), and γ_k = max(γ, min(c L_s, sqrt(L_min L_max))). A block whose statistics
// are not finite (a bad sample in the window) says nothing about the levels and is left out;
// so are the quiet blocks of a rest after its first three.
void ShoeDetector::end_block() {
  const bool finite = std::isfinite(block_min_) && std::isfinite(block_max_);
  const bool quiet = block_max_ < 2.0 * s_.gamma;
  quiet_run_ = quiet ? quiet_run_ + 1 : 0;
  if (finite && quiet_run_ <= 3) {
    // work_ holds the ring's minima in order: the oldest out, the new one in.
    if (blocks_full_ == blocks_)
      work_.erase(std::lower_bound(work_.begin(), work_.end(), ring_min_[block_next_]));
    work_.insert(std::upper_bound(work_.begin(), work_.end(), block_min_), block_min_);
    ring_min_[block_next_] = block_min_;
    ring_max_[block_next_] = block_max_;
    block_next_ = block_next_ + 1 == blocks_ ? 0 : block_next_ + 1;
    blocks_full_ = std::min(blocks_full_ + 1, blocks_);
  }
  block_n_ = 0;
  block_min_ = std::numeric_limits<double>::infinity();
  block_max_ = 0.0;
  // Until half the horizon is known the levels may be those of one phase only (a recording
  // that starts in the middle of a swing): γ.
  if (2 * blocks_full_ < blocks_ || quiet_run_ > 3)
    return;
  double lw = 0.0;
  for (std::size_t i = 0; i < blocks_full_; ++i)
    lw = std::max(lw, ring_max_[i]);
  const double l_min = work_.front(), l_s = work_[blocks_full_ / 4];
  gamma_k_ = std::max(s_.gamma, std::min(s_.adaptive_factor * l_s, std::sqrt(l_min * lw)));
}

void ShoeDetector::set_gyro_bias(const Eigen::Vector3d& b) {
  bias_ = b;
  for (std::size_t j = first_; j < first_ + n_; ++j)
    gyro_term_[j] = gyro_term(buf_[j]);
  recompute_sums();
}

void ShoeDetector::recompute_sums() {
  sum_f_.setZero();
  sum_f2_ = 0.0;
  sum_gt_ = 0.0;
  for (std::size_t j = first_; j < first_ + n_; ++j) {
    sum_f_ += buf_[j].f_b;
    sum_f2_ += buf_[j].f_b.squaredNorm();
    sum_gt_ += gyro_term_[j];
  }
}

// T_k over the window [lo, hi), centred on the window's sample `centre` (Skog et al. 2010,
// SHOE).
LabelledSample ShoeDetector::label(std::size_t centre) const {
  const ImuSample* const w = buf_.data() + first_;
  const double* const gt = gyro_term_.data() + first_;
  const std::size_t lo = centre >= half_ ? centre - half_ : 0;
  const std::size_t hi = std::min(n_, centre + half_ + 1);
  Eigen::Vector3d f_mean = Eigen::Vector3d::Zero();
  for (std::size_t j = lo; j < hi; ++j)
    f_mean += w[j].f_b;
  const double n = static_cast<double>(hi - lo);
  f_mean /= n;
  const double fn = f_mean.norm();
  const Eigen::Vector3d g_dir = fn > 0.0 ? Eigen::Vector3d(f_mean / fn) : Eigen::Vector3d::UnitZ();
  const double inv_sa2 = inv_sa2_;
  double t = 0.0;
  for (std::size_t j = lo; j < hi; ++j)
    t += (w[j].f_b - s_.gravity_mps2 * g_dir).squaredNorm() * inv_sa2 + gt[j];
  t /= n;
  // NaN compares false: a non-finite sample in the window reads as motion.
  return LabelledSample{w[centre], t < gamma_k_, t};
}

// T_k of the window's centre sample when the window is all of buf_[first_, first_ + n_),
// from the running sums: with f̄ = Σ f_j / n and ĝ = f̄/|f̄|,
//   Σ |f_j - g ĝ|² = (Σ |f_j|² - n |f̄|²) + n (|f̄| - g)²,
// the spread about the mean plus the mean's distance from g (no cancellation in the second).
double ShoeDetector::statistic_whole_window() const {
  return statistic_of_sums();
}

// The label of the same sample, T_k < γ, without the square root |f̄| that T_k needs (it
// is on every sample's path; the statistic is only read for tuning). With S = Σ f_j,
// Σ |f_j - g ĝ|² = Σ |f_j|² - 2 g |S| + n g² (both branches above), so
//   T_k < γ  ⇔  A < 2 g |S|,  A = Σ |f_j|² + n g² - (γ n - Σ gyro_term_j) σ_a²,
// that is A < 0 or A² < 4 g² |S|². A sum that is not finite gives false (motion), as above.
bool ShoeDetector::still_whole_window() const {
  const double n = static_cast<double>(n_);
  const double g = s_.gravity_mps2;
  const double a = sum_f2_ + n * g * g - (s_.gamma * n - sum_gt_) * sa2_;
  return a < 0.0 || a * a < 4.0 * g * g * sum_f_.squaredNorm();
}

std::optional<LabelledSample> ShoeDetector::push(const ImuSample& s) {
  const LabelView v = push_view(s);
  if (v.sample == nullptr)
    return std::nullopt;
  return LabelledSample{*v.sample, v.still, v.statistic};
}

// The storage is used up (slot()): the window moves to its front.
void ShoeDetector::move_window_to_front() {
  std::copy(buf_.begin() + static_cast<std::ptrdiff_t>(first_),
            buf_.begin() + static_cast<std::ptrdiff_t>(first_ + n_), buf_.begin());
  std::copy(gyro_term_.begin() + static_cast<std::ptrdiff_t>(first_),
            gyro_term_.begin() + static_cast<std::ptrdiff_t>(first_ + n_), gyro_term_.begin());
  first_ = 0;
  fresh_ = true;
}

LabelView ShoeDetector::push_slot() {
  const bool fresh = fresh_;
  fresh_ = false;
  const ImuSample& s = buf_[first_ + n_];
  const double gt = gyro_term(s);
  gyro_term_[first_ + n_] = gt;
  sum_f_ += s.f_b;
  sum_f2_ += s.f_b.squaredNorm();
  sum_gt_ += gt;
  if (++n_ > window()) {
    const ImuSample& old = buf_[first_];
    sum_f_ -= old.f_b;
    sum_f2_ -= old.f_b.squaredNorm();
    sum_gt_ -= gyro_term_[first_];
    ++first_;
    --n_;
  }
  if (fresh || !std::isfinite(sum_f2_ + sum_gt_ + sum_f_.sum()))
    recompute_sums();
  // The sample half_ samples back has its full window once half_ newer samples exist. At the
  // start the first samples are labelled with the (shorter) window they have. Either way
  // the window is all of what the buffer holds.
  if (n_ < half_ + 1)
    return {};
  const ImuSample* centre = &buf_[first_ + n_ - 1 - half_];
  if (!s_.adaptive)
    return {centre, still_whole_window(), std::numeric_limits<double>::quiet_NaN()};
  const double t = statistic_of_sums();
  const bool still = t < gamma_k_;  // NaN compares false: motion
  learn(t);
  return {centre, still, t};
}

std::vector<LabelledSample> ShoeDetector::flush() {
  std::vector<LabelledSample> out;
  // The last half_ samples never got a centred window: label them with what is left.
  const std::size_t first = n_ > half_ ? n_ - half_ : 0;
  for (std::size_t c = first; c < n_; ++c)
    out.push_back(label(c));
  first_ = 0;
  n_ = 0;
  recompute_sums();
  return out;
}

}  // namespace gaitd::est
