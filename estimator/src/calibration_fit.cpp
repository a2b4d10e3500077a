#include "gaitd/estimator/calibration_fit.hpp"

#include <Eigen/Cholesky>
#include <Eigen/Eigenvalues>
#include <Eigen/LU>
#include <Eigen/SVD>
#include <algorithm>
#include <charconv>
#include <cmath>
#include <cstdio>
#include <limits>
#include <numeric>
#include <utility>

namespace gaitd::est::cal {
namespace {

constexpr double kPi = 3.14159265358979323846;
constexpr double kDeg = kPi / 180.0;

// Numbers for messages: "25.0", "0.4".
std::string fmt(double x, int decimals = 1) {
  char buf[64];
  std::snprintf(buf, sizeof buf, "%.*f", decimals, x);
  return buf;
}

bool finite(const RawSample& s) {
  return std::isfinite(s.t_s) && s.gyro.allFinite() && s.accel.allFinite() &&
         (!s.has_temp || std::isfinite(s.temp_c));
}

double median(std::vector<double> v) {
  if (v.empty())
    return 0.0;
  const auto mid = v.begin() + static_cast<std::ptrdiff_t>(v.size() / 2);
  std::nth_element(v.begin(), mid, v.end());
  return *mid;
}

double quantile(std::vector<double> v, double q) {
  if (v.empty())
    return 0.0;
  const auto k =
      static_cast<std::ptrdiff_t>(std::clamp(q, 0.0, 1.0) * static_cast<double>(v.size() - 1));
  std::nth_element(v.begin(), v.begin() + k, v.end());
  return v[static_cast<std::size_t>(k)];
}

// 1 / the median positive time step; 0 when there is none.
double rate_from_times(const std::vector<RawSample>& rec) {
  std::vector<double> steps;
  steps.reserve(rec.size());
  for (std::size_t k = 1; k < rec.size(); ++k) {
    const double dt = rec[k].t_s - rec[k - 1].t_s;
    if (std::isfinite(dt) && dt > 0.0)
      steps.push_back(dt);
  }
  const double m = median(std::move(steps));
  return m > 0.0 ? 1.0 / m : 0.0;
}

// The symmetric square root of a symmetric positive-definite matrix; false if not SPD.
bool spd_sqrt(const Eigen::Matrix3d& m, Eigen::Matrix3d* out) {
  const Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> es(0.5 * (m + m.transpose()));
  if (es.info() != Eigen::Success || es.eigenvalues().minCoeff() <= 0.0)
    return false;
  *out =
      es.eigenvectors() * es.eigenvalues().cwiseSqrt().asDiagonal() * es.eigenvectors().transpose();
  return true;
}

// ── Ellipsoid fit ────────────────────────────────────────────────────────────────────────

// Linear start: the quadric uᵀAu + bᵀu + d = 0 through the normalised means (smallest
// singular vector), turned into M_u = A g² / (o_uᵀ A o_u − d) and o_u. False when the means
// do not determine it (rank) or the quadric is not an ellipsoid.
bool linear_quadric(const std::vector<Eigen::Vector3d>& u, const std::vector<double>& w, bool full,
                    double g, Eigen::Matrix3d* m_u, Eigen::Vector3d* o_u) {
  const int cols = full ? 10 : 7;
  Eigen::MatrixXd d(static_cast<Eigen::Index>(u.size()), cols);
  for (std::size_t j = 0; j < u.size(); ++j) {
    const double x = u[j].x(), y = u[j].y(), z = u[j].z(), sw = std::sqrt(w[j]);
    const auto r = static_cast<Eigen::Index>(j);
    if (full) {
      d.row(r) << x * x, y * y, z * z, 2 * x * y, 2 * x * z, 2 * y * z, x, y, z, 1.0;
    } else {
      d.row(r) << x * x, y * y, z * z, x, y, z, 1.0;
    }
    d.row(r) *= sw;
  }
  const Eigen::JacobiSVD<Eigen::MatrixXd> svd(d, Eigen::ComputeFullV);
  const Eigen::VectorXd sv = svd.singularValues();
  // The solution is the null vector; the others must be well determined.
  if (sv.size() < cols - 1 || sv(cols - 2) < 1e-7 * sv(0))
    return false;
  const Eigen::VectorXd p = svd.matrixV().col(cols - 1);
  Eigen::Matrix3d a = Eigen::Matrix3d::Zero();
  Eigen::Vector3d b;
  double c0 = 0.0;
  if (full) {
    a << p(0), p(3), p(4), p(3), p(1), p(5), p(4), p(5), p(2);
    b << p(6), p(7), p(8);
    c0 = p(9);
  } else {
    a.diagonal() << p(0), p(1), p(2);
    b << p(3), p(4), p(5);
    c0 = p(6);
  }
  const Eigen::FullPivLU<Eigen::Matrix3d> lu(a);
  if (!lu.isInvertible())
    return false;
  *o_u = -0.5 * lu.solve(b);
  const double r = o_u->dot(a * *o_u) - c0;
  if (!std::isfinite(r) || r == 0.0)
    return false;
  *m_u = a * (g * g / r);
  Eigen::Matrix3d tmp;
  return spd_sqrt(*m_u, &tmp);
}

// Parameters of T = K⁻¹ (symmetric) and o.
struct EllipsoidParams {
  bool full = false;
  Eigen::VectorXd p;  // full: T00 T11 T22 T01 T02 T12 o0 o1 o2; diagonal: T00 T11 T22 o0 o1 o2

  Eigen::Matrix3d t() const {
    Eigen::Matrix3d m = Eigen::Matrix3d::Zero();
    m.diagonal() << p(0), p(1), p(2);
    if (full) {
      m(0, 1) = m(1, 0) = p(3);
      m(0, 2) = m(2, 0) = p(4);
      m(1, 2) = m(2, 1) = p(5);
    }
    return m;
  }
  Eigen::Vector3d o() const { return p.tail<3>(); }
};

// Weighted residuals √w (|T(m − o)| − g) and, if j is given, their Jacobian.
Eigen::VectorXd ellipsoid_residuals(const EllipsoidParams& e, const std::vector<Eigen::Vector3d>& m,
                                    const std::vector<double>& w, double g, Eigen::MatrixXd* jac) {
  const Eigen::Matrix3d t = e.t();
  const Eigen::Vector3d o = e.o();
  const auto n = static_cast<Eigen::Index>(m.size());
  Eigen::VectorXd r(n);
  if (jac)
    jac->resize(n, e.p.size());
  for (Eigen::Index j = 0; j < n; ++j) {
    const double sw = std::sqrt(w[static_cast<std::size_t>(j)]);
    const Eigen::Vector3d dv = m[static_cast<std::size_t>(j)] - o;
    const Eigen::Vector3d a = t * dv;
    const double na = a.norm();
    r(j) = sw * (na - g);
    if (!jac)
      continue;
    const Eigen::Vector3d u = na > 0.0 ? Eigen::Vector3d(a / na) : Eigen::Vector3d::Zero();
    auto row = jac->row(j);
    row(0) = u(0) * dv(0);
    row(1) = u(1) * dv(1);
    row(2) = u(2) * dv(2);
    int k = 3;
    if (e.full) {
      row(3) = u(0) * dv(1) + u(1) * dv(0);
      row(4) = u(0) * dv(2) + u(2) * dv(0);
      row(5) = u(1) * dv(2) + u(2) * dv(1);
      k = 6;
    }
    const Eigen::Vector3d d_o = -(t.transpose() * u);
    row(k) = d_o(0);
    row(k + 1) = d_o(1);
    row(k + 2) = d_o(2);
    row *= sw;
  }
  return r;
}

// Levenberg–Marquardt with Marquardt's diagonal scaling (invariant to the parameters' units).
int refine_ellipsoid(EllipsoidParams* e, const std::vector<Eigen::Vector3d>& m,
                     const std::vector<double>& w, double g) {
  double lambda = 1e-3;
  Eigen::MatrixXd jac;
  Eigen::VectorXd r = ellipsoid_residuals(*e, m, w, g, &jac);
  double cost = r.squaredNorm();
  int it = 0;
  for (; it < 200 && lambda < 1e16; ++it) {
    const Eigen::MatrixXd h = jac.transpose() * jac;
    const Eigen::VectorXd grad = jac.transpose() * r;
    Eigen::MatrixXd a = h;
    a.diagonal() += lambda * h.diagonal().cwiseMax(1e-300);
    const Eigen::VectorXd step = a.ldlt().solve(-grad);
    EllipsoidParams trial = *e;
    trial.p += step;
    Eigen::MatrixXd jac_t;
    const Eigen::VectorXd r_t = ellipsoid_residuals(trial, m, w, g, &jac_t);
    const double cost_t = r_t.squaredNorm();
    if (std::isfinite(cost_t) && cost_t <= cost) {
      const bool converged = cost - cost_t <= 1e-14 * cost || step.norm() <= 1e-13 * e->p.norm();
      *e = trial;
      r = r_t;
      jac = jac_t;
      cost = cost_t;
      lambda = std::max(lambda * 0.1, 1e-12);
      if (converged || cost <= 1e-30 * g * g)
        break;
    } else {
      lambda *= 10.0;
    }
  }
  return it;
}

// ── Fitting one point ────────────────────────────────────────────────────────────────────

struct Motion {
  std::size_t first = 0;  // index into the still periods (global list)
  std::size_t second = 0;
  bool same_orientation = false;
  Eigen::Vector3d phi{0, 0, 0};  // Σ (v_g − o_g(t)) Δt, raw · s
  bool candidate = false;        // a known rotation
  int given = -1;                // index into FitSettings::rotations
};

// Unit direction of a still period's mean accelerometer, centred and scaled.
Eigen::Vector3d direction(const StillPeriod& p, const Eigen::Vector3d& c,
                          const Eigen::Vector3d& h) {
  const Eigen::Vector3d u = (p.mean_accel - c).cwiseQuotient(h);
  const double n = u.norm();
  return n > 0.0 ? Eigen::Vector3d(u / n) : Eigen::Vector3d::UnitZ();
}

double angle_between(const Eigen::Vector3d& a, const Eigen::Vector3d& b) {
  return std::atan2(a.cross(b).norm(), a.dot(b));
}

std::string point_name(double temp_c) {
  return "point at " + fmt(temp_c) + " °C";
}

}  // namespace

// ── Public ───────────────────────────────────────────────────────────────────────────────

StillDetection detect_still(const std::vector<RawSample>& rec, const StillSettings& s,
                            std::size_t recording_index) {
  StillDetection out;
  if (!(s.window_s > 0.0) || !(s.min_duration_s > 0.0) || !(s.floor_quantile > 0.0) ||
      !(s.floor_quantile < 1.0) || !(s.threshold_factor > 1.0)) {
    out.error =
        "still detection settings: window and minimum duration must be > 0, the floor "
        "quantile in (0, 1), the threshold factor > 1";
    return out;
  }
  out.rate_hz = rate_from_times(rec);
  if (!(out.rate_hz > 0.0)) {
    out.error =
        "no time step: the time stamps never increase (" + std::to_string(rec.size()) + " samples)";
    return out;
  }
  const auto half =
      static_cast<std::size_t>(std::max(1.0, std::round(0.5 * s.window_s * out.rate_hz)));
  const std::size_t w = 2 * half + 1;
  const auto min_len =
      static_cast<std::size_t>(std::max(1.0, std::ceil(s.min_duration_s * out.rate_hz - 1e-9)));
  const std::size_t n = rec.size();
  if (n < w + min_len) {
    out.error = "too few samples: " + std::to_string(n) + " at " + fmt(out.rate_hz) +
                " Hz, need at least " + std::to_string(w + min_len) + " (the " +
                fmt(s.window_s, 2) + " s still window and a " + fmt(s.min_duration_s, 2) +
                " s still period)";
    return out;
  }

  // Channel means (finite samples), to centre the sums against cancellation.
  Eigen::Matrix<double, 6, 1> mean = Eigen::Matrix<double, 6, 1>::Zero();
  Eigen::Matrix<double, 6, 1> mean_sq = Eigen::Matrix<double, 6, 1>::Zero();
  std::size_t good = 0;
  for (const RawSample& r : rec) {
    if (!finite(r))
      continue;
    Eigen::Matrix<double, 6, 1> v;
    v << r.gyro, r.accel;
    mean += v;
    mean_sq += v.cwiseProduct(v);
    ++good;
  }
  if (good == 0) {
    out.error = "no finite samples";
    return out;
  }
  mean /= static_cast<double>(good);
  mean_sq /= static_cast<double>(good);

  // Prefix sums of the centred values, their squares and the bad samples.
  std::vector<Eigen::Matrix<double, 6, 1>> s1(n + 1), s2(n + 1);
  std::vector<std::size_t> bad(n + 1, 0);
  s1[0].setZero();
  s2[0].setZero();
  for (std::size_t k = 0; k < n; ++k) {
    Eigen::Matrix<double, 6, 1> v = Eigen::Matrix<double, 6, 1>::Zero();
    const bool ok = finite(rec[k]);
    if (ok)
      v << rec[k].gyro - mean.head<3>(), rec[k].accel - mean.tail<3>();
    s1[k + 1] = s1[k] + v;
    s2[k + 1] = s2[k] + v.cwiseProduct(v);
    bad[k + 1] = bad[k] + (ok ? 0 : 1);
  }
  const double wd = static_cast<double>(w);
  std::vector<double> var_g(n, -1.0), var_a(n, -1.0);  // -1: no full window
  std::vector<double> vg_list, va_list;
  vg_list.reserve(n);
  va_list.reserve(n);
  for (std::size_t k = half; k + half < n; ++k) {
    const std::size_t lo = k - half, hi = k + half + 1;
    if (bad[hi] != bad[lo])
      continue;
    const Eigen::Matrix<double, 6, 1> m1 = (s1[hi] - s1[lo]) / wd;
    const Eigen::Matrix<double, 6, 1> var =
        ((s2[hi] - s2[lo]) / wd - m1.cwiseProduct(m1)).cwiseMax(0.0);
    var_g[k] = var.head<3>().sum();
    var_a[k] = var.tail<3>().sum();
    vg_list.push_back(var_g[k]);
    va_list.push_back(var_a[k]);
  }
  const double tiny = std::numeric_limits<double>::min();
  out.gyro_threshold = s.threshold_factor * quantile(vg_list, s.floor_quantile) +
                       1e-12 * mean_sq.head<3>().sum() + tiny;
  out.accel_threshold = s.threshold_factor * quantile(va_list, s.floor_quantile) +
                        1e-12 * mean_sq.tail<3>().sum() + tiny;

  std::size_t longest = 0;
  auto close_run = [&](std::size_t begin, std::size_t end) {
    const std::size_t len = end - begin;
    longest = std::max(longest, len);
    if (len < min_len)
      return;
    StillPeriod p;
    p.recording = recording_index;
    p.begin = begin;
    p.end = end;
    p.t_begin_s = rec[begin].t_s;
    p.t_end_s = rec[end - 1].t_s;
    p.min_temp_c = std::numeric_limits<double>::infinity();
    p.max_temp_c = -std::numeric_limits<double>::infinity();
    double temp_sum = 0.0;
    for (std::size_t k = begin; k < end; ++k) {
      p.mean_gyro += rec[k].gyro;
      p.mean_accel += rec[k].accel;
      temp_sum += rec[k].temp_c;
      p.min_temp_c = std::min(p.min_temp_c, rec[k].temp_c);
      p.max_temp_c = std::max(p.max_temp_c, rec[k].temp_c);
    }
    const double cnt = static_cast<double>(len);
    p.mean_gyro /= cnt;
    p.mean_accel /= cnt;
    p.mean_temp_c = temp_sum / cnt;
    out.periods.push_back(p);
  };
  std::size_t run_begin = 0;
  bool in_run = false;
  for (std::size_t k = 0; k < n; ++k) {
    const bool still =
        var_g[k] >= 0.0 && var_g[k] < out.gyro_threshold && var_a[k] < out.accel_threshold;
    if (still && !in_run) {
      run_begin = k;
      in_run = true;
    } else if (!still && in_run) {
      close_run(run_begin, k);
      in_run = false;
    }
  }
  if (in_run)
    close_run(run_begin, n);
  out.longest_still_s = static_cast<double>(longest) / out.rate_hz;
  return out;
}

std::optional<KnownRotation> parse_rotation(std::string_view text) {
  const auto colon = text.find(':');
  if (colon == std::string_view::npos)
    return std::nullopt;
  std::string_view axis = text.substr(0, colon);
  std::string_view angle = text.substr(colon + 1);
  double sign = 1.0;
  if (!axis.empty() && (axis[0] == '-' || axis[0] == '+')) {
    sign = axis[0] == '-' ? -1.0 : 1.0;
    axis.remove_prefix(1);
  }
  if (axis.size() != 1)
    return std::nullopt;
  KnownRotation r;
  switch (axis[0]) {
    case 'x':
    case 'X':
      r.axis = Eigen::Vector3d::UnitX();
      break;
    case 'y':
    case 'Y':
      r.axis = Eigen::Vector3d::UnitY();
      break;
    case 'z':
    case 'Z':
      r.axis = Eigen::Vector3d::UnitZ();
      break;
    default:
      return std::nullopt;
  }
  r.axis *= sign;
  if (!angle.empty() && angle[0] == '+')
    angle.remove_prefix(1);
  double deg = 0.0;
  const auto [ptr, ec] = std::from_chars(angle.data(), angle.data() + angle.size(), deg);
  if (angle.empty() || ec != std::errc() || ptr != angle.data() + angle.size() ||
      !std::isfinite(deg) || deg == 0.0) {
    return std::nullopt;
  }
  r.angle_rad = deg * kDeg;
  return r;
}

EllipsoidFit fit_gravity_ellipsoid(const std::vector<Eigen::Vector3d>& means,
                                   const std::vector<double>& weights_in, double g,
                                   bool allow_full) {
  EllipsoidFit out;
  if (means.size() < 6) {
    out.error = "need at least 6 orientations, got " + std::to_string(means.size());
    return out;
  }
  if (!(g > 0.0)) {
    out.error = "gravity must be > 0";
    return out;
  }
  std::vector<double> w = weights_in;
  if (w.size() != means.size())
    w.assign(means.size(), 1.0);
  const double wmean = std::accumulate(w.begin(), w.end(), 0.0) / static_cast<double>(w.size());
  for (double& x : w)
    x = wmean > 0.0 ? x / wmean : 1.0;

  // Normalise: centre of the bounding box, half its extent per axis.
  Eigen::Vector3d lo = means[0], hi = means[0];
  for (const auto& m : means) {
    if (!m.allFinite()) {
      out.error = "an orientation's mean is not finite";
      return out;
    }
    lo = lo.cwiseMin(m);
    hi = hi.cwiseMax(m);
  }
  const Eigen::Vector3d c = 0.5 * (hi + lo);
  const Eigen::Vector3d h = 0.5 * (hi - lo);
  if (h.minCoeff() <= 1e-9 * h.maxCoeff() || !(h.maxCoeff() > 0.0)) {
    out.error =
        "the orientations do not span every accelerometer axis (hold the unit with "
        "each axis up and down)";
    return out;
  }
  std::vector<Eigen::Vector3d> u;
  u.reserve(means.size());
  for (const auto& m : means)
    u.push_back((m - c).cwiseQuotient(h));

  Eigen::Matrix3d m_u;
  Eigen::Vector3d o_u;
  bool full = allow_full && means.size() >= 9 && linear_quadric(u, w, true, g, &m_u, &o_u);
  if (!full && !linear_quadric(u, w, false, g, &m_u, &o_u)) {
    out.error =
        "the orientations do not determine the accelerometer gains and offsets (they "
        "must include each axis up and down: ±x, ±y, ±z)";
    return out;
  }
  // Back to raw units: o = c + H o_u, M = H⁻¹ M_u H⁻¹, T = M^½ (the symmetric gauge).
  const Eigen::Matrix3d h_inv = h.cwiseInverse().asDiagonal();
  Eigen::Matrix3d t;
  if (!spd_sqrt(h_inv * m_u * h_inv, &t)) {
    out.error = "the orientations do not fit an ellipsoid";
    return out;
  }
  EllipsoidParams e;
  e.full = full;
  e.p.resize(full ? 9 : 6);
  if (full) {
    e.p << t(0, 0), t(1, 1), t(2, 2), t(0, 1), t(0, 2), t(1, 2), 0, 0, 0;
  } else {
    e.p << t(0, 0), t(1, 1), t(2, 2), 0, 0, 0;
  }
  e.p.tail<3>() = c + h.cwiseProduct(o_u);
  out.iterations = refine_ellipsoid(&e, means, w, g);

  Eigen::Matrix3d k;
  const Eigen::Matrix3d t_fit = e.t();
  const Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> es(t_fit);
  if (!e.p.allFinite() || es.eigenvalues().minCoeff() <= 0.0) {
    out.error = "the accelerometer fit did not converge to a valid scale";
    return out;
  }
  k = t_fit.inverse();
  out.scale = 0.5 * (k + k.transpose());
  out.bias = e.o();
  out.full = full;
  const Eigen::VectorXd r = ellipsoid_residuals(e, means, w, g, nullptr);
  out.rms_mps2 = std::sqrt(r.squaredNorm() / static_cast<double>(r.size()));
  return out;
}

CalibrationTable FitResult::table() const {
  CalibrationTable t;
  if (!ok() || points.empty())
    return t;
  std::vector<CalibrationPoint> pts;
  for (const PointResult& p : points)
    pts.push_back(p.point);
  t.set_points(std::move(pts));
  return t;
}

FitResult fit_calibration(const std::vector<std::vector<RawSample>>& recordings,
                          const FitSettings& s) {
  FitResult out;
  auto name = [](std::size_t i) { return "recording " + std::to_string(i + 1); };
  if (recordings.empty()) {
    out.error = "no recordings";
    return out;
  }
  if (!(s.g_mps2 > 0.0) || !(s.temp_tolerance_c > 0.0) || !(s.cluster_gap_c > 0.0) ||
      !(s.cluster_span_c > 0.0) || !(s.orientation_tolerance_deg > 0.0) ||
      !(s.rotation_margin_s >= 0.0) || s.min_orientations < 6) {
    out.error = "fit settings: gravity, tolerances and gaps must be > 0, at least 6 orientations";
    return out;
  }
  for (std::size_t i = 0; i < recordings.size(); ++i) {
    const auto& rec = recordings[i];
    if (rec.empty()) {
      out.error = name(i) + ": no samples";
      return out;
    }
    for (std::size_t k = 0; k < rec.size(); ++k) {
      if (!rec[k].has_temp) {
        out.error = name(i) + ": sample " + std::to_string(k + 1) +
                    " has no temperature (a temperature per sample, the temp_c column, is "
                    "needed)";
        return out;
      }
    }
  }

  // 1. Still periods.
  std::vector<double> rates(recordings.size(), 0.0);
  double longest = 0.0;
  for (std::size_t i = 0; i < recordings.size(); ++i) {
    StillDetection d = detect_still(recordings[i], s.still, i);
    if (!d.error.empty()) {
      out.error = name(i) + ": " + d.error;
      return out;
    }
    rates[i] = d.rate_hz;
    longest = std::max(longest, d.longest_still_s);
    out.still.insert(out.still.end(), d.periods.begin(), d.periods.end());
  }
  if (out.still.empty()) {
    out.error = "no still periods: the unit is never held still for " +
                fmt(s.still.min_duration_s, 2) + " s (the longest still stretch is " +
                fmt(longest, 2) + " s)";
    return out;
  }
  const std::vector<StillPeriod>& still = out.still;

  // Directions of the still means, centred and scaled by their spread.
  Eigen::Vector3d lo = still[0].mean_accel, hi = still[0].mean_accel;
  for (const StillPeriod& p : still) {
    lo = lo.cwiseMin(p.mean_accel);
    hi = hi.cwiseMax(p.mean_accel);
  }
  const Eigen::Vector3d centre = 0.5 * (lo + hi);
  Eigen::Vector3d spread = 0.5 * (hi - lo);
  const double spread_max = spread.maxCoeff();
  // An axis the orientations hardly span (less than a tenth of the widest) would only scale
  // its noise up: it gets the widest axis' spread.
  for (int a = 0; a < 3; ++a) {
    if (!(spread(a) > 0.1 * spread_max))
      spread(a) = spread_max > 0.0 ? spread_max : 1.0;
  }
  std::vector<Eigen::Vector3d> dir;
  dir.reserve(still.size());
  for (const StillPeriod& p : still)
    dir.push_back(direction(p, centre, spread));
  const double orient_tol = s.orientation_tolerance_deg * kDeg;

  // 2. Motions between consecutive still periods of a recording; known rotations among them.
  std::vector<Motion> motions;
  for (std::size_t i = 0; i + 1 < still.size(); ++i) {
    const StillPeriod& a = still[i];
    const StillPeriod& b = still[i + 1];
    if (a.recording != b.recording)
      continue;
    const auto& rec = recordings[a.recording];
    const double rate = rates[a.recording];
    const auto margin = static_cast<std::size_t>(std::round(s.rotation_margin_s * rate));
    const std::size_t from = a.end - std::min(margin, a.samples());
    const std::size_t to = b.begin + std::min(margin, b.samples());
    Motion m;
    m.first = i;
    m.second = i + 1;
    m.same_orientation = angle_between(dir[i], dir[i + 1]) < orient_tol;
    const double span = b.t_mid_s() - a.t_mid_s();
    for (std::size_t k = from; k < to; ++k) {
      if (!finite(rec[k]))
        continue;
      const double dt = k + 1 < rec.size() ? rec[k + 1].t_s - rec[k].t_s : 1.0 / rate;
      const double f = span > 0.0 ? std::clamp((rec[k].t_s - a.t_mid_s()) / span, 0.0, 1.0) : 0.5;
      const Eigen::Vector3d bias = (1.0 - f) * a.mean_gyro + f * b.mean_gyro;
      if (std::isfinite(dt) && dt > 0.0)
        m.phi += (rec[k].gyro - bias) * dt;
    }
    motions.push_back(m);
  }
  {
    std::vector<double> moves, same;
    for (const Motion& m : motions)
      (m.same_orientation ? same : moves).push_back(m.phi.norm());
    const double ref = !moves.empty()  ? median(moves)
                       : !same.empty() ? *std::max_element(same.begin(), same.end())
                                       : 0.0;
    for (Motion& m : motions) {
      m.candidate =
          m.same_orientation && m.phi.norm() >= s.min_rotation_fraction * ref && m.phi.norm() > 0.0;
      out.rotations_found += m.candidate ? 1 : 0;
    }
  }
  if (!s.rotations.empty()) {
    const std::size_t given = s.rotations.size();
    if (out.rotations_found == 0 || out.rotations_found % given != 0) {
      out.error = "found " + std::to_string(out.rotations_found) +
                  " known rotations (motions that start and end in the same orientation), "
                  "which is not a multiple of the " +
                  std::to_string(given) + " rotations given (the list repeats for each procedure)";
      return out;
    }
    std::size_t next = 0;
    for (Motion& m : motions) {
      if (!m.candidate)
        continue;
      const std::size_t g = next++ % given;
      m.given = static_cast<int>(g);
      // Φ ≈ K_g θ u with gains > 0: Φ must point along θ u.
      const KnownRotation& kr = s.rotations[g];
      const Eigen::Vector3d expect = (kr.angle_rad * kr.axis).normalized();
      if (m.phi.normalized().dot(expect) < 0.9) {
        const StillPeriod& a = still[m.first];
        const int axis = [&] {
          Eigen::Index i = 0;
          m.phi.cwiseAbs().maxCoeff(&i);
          return static_cast<int>(i);
        }();
        out.error = "known rotation " + std::to_string(next) + " (" + name(a.recording) + " at " +
                    fmt(a.t_end_s) + " s) turned about " +
                    std::string(m.phi(axis) < 0 ? "-" : "+") + std::string(1, "xyz"[axis]) +
                    ", not as given (rotation " + std::to_string(g + 1) +
                    " of the list): check the order of the rotations";
        return out;
      }
    }
  } else if (out.rotations_found > 0) {
    out.notes.push_back(std::to_string(out.rotations_found) +
                        " motions look like known rotations, but no rotation angles are given: "
                        "the gyroscope scale is the nominal one");
  }

  // 3. Temperature points: lists of still period indices.
  std::vector<std::vector<std::size_t>> groups;
  double t_lo = still[0].mean_temp_c, t_hi = still[0].mean_temp_c;
  for (const StillPeriod& p : still) {
    t_lo = std::min(t_lo, p.mean_temp_c);
    t_hi = std::max(t_hi, p.mean_temp_c);
  }
  if (!s.temps_c.empty()) {
    std::vector<double> req = s.temps_c;
    std::sort(req.begin(), req.end());
    groups.resize(req.size());
    std::size_t unused = 0;
    for (std::size_t i = 0; i < still.size(); ++i) {
      std::size_t best = req.size();
      double best_d = s.temp_tolerance_c;
      for (std::size_t r = 0; r < req.size(); ++r) {
        const double d = std::abs(still[i].mean_temp_c - req[r]);
        if (d <= best_d) {
          best = r;
          best_d = d;
        }
      }
      if (best < req.size())
        groups[best].push_back(i);
      else
        ++unused;
    }
    for (std::size_t r = 0; r < req.size(); ++r) {
      if (groups[r].empty()) {
        out.error = "requested temperature " + fmt(req[r]) + " °C: no still periods within ±" +
                    fmt(s.temp_tolerance_c, 2) + " °C (the still periods cover " + fmt(t_lo) +
                    " to " + fmt(t_hi) + " °C)";
        return out;
      }
    }
    if (unused > 0) {
      out.notes.push_back(std::to_string(unused) +
                          " still periods are not within the tolerance of a requested "
                          "temperature: not used");
    }
  } else {
    std::vector<std::size_t> order(still.size());
    std::iota(order.begin(), order.end(), 0);
    std::stable_sort(order.begin(), order.end(), [&](std::size_t a, std::size_t b) {
      return still[a].mean_temp_c < still[b].mean_temp_c;
    });
    double first = 0.0, prev = 0.0;
    for (const std::size_t i : order) {
      const double t = still[i].mean_temp_c;
      if (groups.empty() || t - prev > s.cluster_gap_c || t - first > s.cluster_span_c) {
        groups.emplace_back();
        first = t;
      }
      groups.back().push_back(i);
      prev = t;
    }
  }

  // 4. Each point.
  std::vector<int> point_of(still.size(), -1);
  for (std::size_t gi = 0; gi < groups.size(); ++gi) {
    for (const std::size_t i : groups[gi])
      point_of[i] = static_cast<int>(gi);
  }
  for (std::size_t gi = 0; gi < groups.size(); ++gi) {
    std::vector<std::size_t> members = groups[gi];
    std::sort(members.begin(), members.end());
    PointResult pr;
    double n_total = 0.0, temp_sum = 0.0, tmin = 1e300, tmax = -1e300;
    Eigen::Vector3d gyro_sum = Eigen::Vector3d::Zero();
    for (const std::size_t i : members) {
      const double n = static_cast<double>(still[i].samples());
      n_total += n;
      temp_sum += n * still[i].mean_temp_c;
      gyro_sum += n * still[i].mean_gyro;
      tmin = std::min(tmin, still[i].min_temp_c);
      tmax = std::max(tmax, still[i].max_temp_c);
    }
    const double temp = temp_sum / n_total;
    const std::string pname = point_name(temp);
    pr.point.temp_c = temp;
    pr.temp_spread_c = tmax - tmin;
    pr.still_periods = members.size();
    pr.still_samples = static_cast<std::size_t>(n_total);

    // Orientations.
    struct Orientation {
      Eigen::Vector3d dir_sum{0, 0, 0};
      Eigen::Vector3d accel_sum{0, 0, 0};
      double n = 0.0;
    };
    std::vector<Orientation> orients;
    for (const std::size_t i : members) {
      Orientation* found = nullptr;
      for (Orientation& o : orients) {
        if (angle_between(o.dir_sum.normalized(), dir[i]) < orient_tol) {
          found = &o;
          break;
        }
      }
      if (!found) {
        orients.emplace_back();
        found = &orients.back();
      }
      const double n = static_cast<double>(still[i].samples());
      found->dir_sum += n * dir[i];
      found->accel_sum += n * still[i].mean_accel;
      found->n += n;
    }
    if (orients.size() < s.min_orientations) {
      out.error = pname + ": found " + std::to_string(orients.size()) +
                  " distinct orientations, need at least " + std::to_string(s.min_orientations) +
                  " (the unit held still with each axis up and with each axis down: ±x, ±y, "
                  "±z)";
      return out;
    }
    std::vector<Eigen::Vector3d> means;
    std::vector<double> weights;
    for (const Orientation& o : orients) {
      if (o.n < static_cast<double>(s.min_orientation_samples)) {
        out.error = pname + ": too few still samples: an orientation has " +
                    std::to_string(static_cast<std::size_t>(o.n)) + ", need " +
                    std::to_string(s.min_orientation_samples) + " (hold each orientation longer)";
        return out;
      }
      means.push_back(o.accel_sum / o.n);
      weights.push_back(o.n);
    }
    pr.orientations = orients.size();
    const EllipsoidFit ef = fit_gravity_ellipsoid(means, weights, s.g_mps2, true);
    if (!ef.error.empty()) {
      out.error = pname + ": accelerometer fit: " + ef.error;
      return out;
    }
    pr.point.accel_scale = ef.scale;
    pr.point.accel_bias = ef.bias;
    pr.accel_full = ef.full;
    pr.point.gyro_bias = gyro_sum / n_total;

    // Gyroscope scale from the known rotations of this point.
    std::vector<const Motion*> rots;
    for (const Motion& m : motions) {
      if (m.given >= 0 && point_of[m.first] == static_cast<int>(gi) &&
          point_of[m.second] == static_cast<int>(gi)) {
        rots.push_back(&m);
      }
    }
    Eigen::Matrix3d kg = s.nominal_gyro_scale;
    if (!rots.empty()) {
      Eigen::Matrix3Xd x(3, static_cast<Eigen::Index>(rots.size()));
      Eigen::Matrix3Xd phi(3, static_cast<Eigen::Index>(rots.size()));
      for (std::size_t j = 0; j < rots.size(); ++j) {
        const KnownRotation& kr = s.rotations[static_cast<std::size_t>(rots[j]->given)];
        x.col(static_cast<Eigen::Index>(j)) = kr.angle_rad * kr.axis.normalized();
        phi.col(static_cast<Eigen::Index>(j)) = rots[j]->phi;
      }
      const Eigen::Matrix3d xxt = x * x.transpose();
      const Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> es(xxt);
      if (es.eigenvalues().minCoeff() > 1e-3 * es.eigenvalues().maxCoeff()) {
        kg = phi * x.transpose() * xxt.inverse();
        pr.gyro_full = true;
        pr.gyro_axis_fitted = {true, true, true};
      } else {
        for (int a = 0; a < 3; ++a) {
          double num = 0.0, den = 0.0;
          for (Eigen::Index j = 0; j < x.cols(); ++j) {
            if (std::abs(x(a, j)) > 0.9 * x.col(j).norm()) {
              num += phi(a, j) * x(a, j);
              den += x(a, j) * x(a, j);
            }
          }
          if (den > 0.0) {
            kg(a, a) = num / den;
            pr.gyro_axis_fitted[static_cast<std::size_t>(a)] = true;
          }
        }
      }
      const Eigen::FullPivLU<Eigen::Matrix3d> lu(kg);
      if (!lu.isInvertible()) {
        out.error = pname + ": the gyroscope scale from the rotations is singular";
        return out;
      }
      double sq = 0.0;
      for (Eigen::Index j = 0; j < x.cols(); ++j)
        sq += (lu.solve(Eigen::Vector3d(phi.col(j))) - x.col(j)).squaredNorm();
      pr.rotations = rots.size();
      pr.gyro_rotation_rms_rad = std::sqrt(sq / static_cast<double>(x.cols()));
    }
    pr.point.gyro_scale = kg;

    // Residuals over the still samples.
    const Eigen::Matrix3d ka_inv = pr.point.accel_scale.inverse();
    const Eigen::Matrix3d kg_inv = pr.point.gyro_scale.inverse();
    double sa = 0.0, sg = 0.0;
    std::size_t cnt = 0;
    for (const std::size_t i : members) {
      const auto& rec = recordings[still[i].recording];
      for (std::size_t k = still[i].begin; k < still[i].end; ++k) {
        const double ra = (ka_inv * (rec[k].accel - pr.point.accel_bias)).norm() - s.g_mps2;
        const double rg = (kg_inv * (rec[k].gyro - pr.point.gyro_bias)).norm();
        sa += ra * ra;
        sg += rg * rg;
        ++cnt;
      }
    }
    pr.accel_rms_mps2 = std::sqrt(sa / static_cast<double>(cnt));
    pr.gyro_still_rms_radps = std::sqrt(sg / static_cast<double>(cnt));
    out.points.push_back(pr);
  }
  std::sort(out.points.begin(), out.points.end(), [](const PointResult& a, const PointResult& b) {
    return a.point.temp_c < b.point.temp_c;
  });
  {
    std::size_t unused = 0;
    for (const Motion& m : motions) {
      if (m.given >= 0 && (point_of[m.first] < 0 || point_of[m.first] != point_of[m.second]))
        ++unused;
    }
    if (unused > 0) {
      out.notes.push_back(std::to_string(unused) +
                          " known rotations are not between two still periods of one point: not "
                          "used");
    }
  }
  std::vector<CalibrationPoint> pts;
  for (const PointResult& p : out.points)
    pts.push_back(p.point);
  CalibrationTable check;
  if (const std::string err = check.set_points(std::move(pts)); !err.empty()) {
    out.error = "the fitted table is not usable: " + err;
    out.points.clear();
  }
  return out;
}

}  // namespace gaitd::est::cal
