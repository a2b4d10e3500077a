// Quaternion maths of Sabatini 2005 (Appendix and §2.1–2.2), scalar first: q = [q0, e].
//
// Convention (stated once for the whole estimator, see types.hpp): q is "from R onto B",
// x_b = q^-1 ⊗ x_r ⊗ q (eq. 16) = A(q) x_r (eq. 4), with the Hamilton product of eq. (12).
//
// Note on eq. (2): the paper writes Ω[ω] in Chou's ordering, with the scalar part last.
// Expressed with the product (12) and the transformation (16) used here, the same
// kinematics read  dq/dt = ½ q ⊗ [0, ω_b]  with ω_b the body rate resolved in B; the
// closed-form solution (3) for ω constant over one sample is then
//   q_{k+1} = q_k ⊗ [cos(|ω|T/2), sin(|ω|T/2) ω/|ω|],
// which is exp(Ω_k T) q_k exactly (Ω² = -|ω|²/4 I), with no first-order truncation.
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>  // cross products
#include <algorithm>
#include <cmath>
#include <cstdint>

namespace gaitd::est {

inline constexpr double kPi = 3.14159265358979323846;
inline constexpr double kDegToRad = kPi / 180.0;

struct Quaternion {
  double q0 = 1.0;                   // scalar part
  Eigen::Vector3d e{0.0, 0.0, 0.0};  // vector part [q1, q2, q3]

  Quaternion() = default;
  Quaternion(double s, const Eigen::Vector3d& v) : q0(s), e(v) {}
  Quaternion(double w, double x, double y, double z) : q0(w), e(x, y, z) {}

  static Quaternion identity() { return {}; }
  Eigen::Vector4d coeffs() const { return {q0, e.x(), e.y(), e.z()}; }
};

// sin(x)/x, accurate near zero.
inline double sinc(double x) {
  if (std::abs(x) < 1e-4) {
    const double x2 = x * x;
    return 1.0 - x2 / 6.0 + x2 * x2 / 120.0;
  }
  return std::sin(x) / x;
}

// cos(x) and sin(x)/x for a small angle, from x² alone (no square root, no libm): their
// Taylor series to the x⁸ terms. For x² ≤ kSmallAngleSq (|x| ≤ 0.1 rad) the first term left
// out is below 3e-17, a quarter of the rounding unit of 1: the results are those of std::cos
// and std::sin(x)/x to the last bit or two. The series is summed in halves, (c0 + c1 y) +
// y² ((c2 + c3 y) + c4 y²) with y = x² (Estrin's scheme), not by Horner's rule: three
// dependent multiply-adds instead of four, which shortens each propagation step's chain. A
// strap-down step turns the foot by |ω| T / 2 ≈ 0.025 rad at 10 rad/s and 200 Hz, so every step in
// a walk is on this path.
inline constexpr double kSmallAngleSq = 0.01;
inline double cos_small(double x2) {
  const double x4 = x2 * x2;
  return (1.0 + x2 * (-1.0 / 2.0)) +
         x4 * ((1.0 / 24.0 + x2 * (-1.0 / 720.0)) + x4 * (1.0 / 40320.0));
}
inline double sinc_small(double x2) {
  const double x4 = x2 * x2;
  return (1.0 + x2 * (-1.0 / 6.0)) +
         x4 * ((1.0 / 120.0 + x2 * (-1.0 / 5040.0)) + x4 * (1.0 / 362880.0));
}

// Eq. (12): q_a ⊗ q_b = [q_a q_b - e_a·e_b, q_a e_b + q_b e_a + e_a × e_b].
inline Quaternion operator*(const Quaternion& a, const Quaternion& b) {
  return {a.q0 * b.q0 - a.e.dot(b.e), a.q0 * b.e + b.q0 * a.e + a.e.cross(b.e)};
}

inline Quaternion operator-(const Quaternion& a) {
  return {-a.q0, -a.e};
}

// Eq. (13): |q| = sqrt(q0² + |e|²).
inline double norm(const Quaternion& q) {
  return std::sqrt(q.q0 * q.q0 + q.e.squaredNorm());
}

// Precondition: |q| > 0.
inline Quaternion normalized(const Quaternion& q) {
  const double n = norm(q);
  return {q.q0 / n, q.e / n};
}

// normalized(q) for a q that is a unit quaternion but for rounding (a product of unit
// quaternions): with |q|² = 1 + d, 1/|q| = 1 - d/2 + O(d²), exact to below the rounding
// unit while |d| < 1e-8; no square root and no division. Anything further from unit length
// is normalised exactly.
inline Quaternion renormalized(const Quaternion& q) {
  const double n2 = q.q0 * q.q0 + q.e.squaredNorm();
  if (!(std::abs(n2 - 1.0) < 1e-8))
    return normalized(q);
  const double f = 1.5 - 0.5 * n2;
  return {q.q0 * f, q.e * f};
}

// Attitudes propagated by eq. (3) are renormalised at every kRenormalizeEvery-th step: the
// rounding of one step moves |q| by about 1e-16, so |q| - 1 stays far below the 1e-8 within
// which renormalized() is exact, and rotations by such a q are exact to 1e-14.
inline constexpr std::uint64_t kRenormalizeEvery = 8;

// Eq. (14): q^-1 = [q0, -e] / |q|². Precondition: |q| > 0.
inline Quaternion inverse(const Quaternion& q) {
  const double n2 = q.q0 * q.q0 + q.e.squaredNorm();
  return {q.q0 / n2, -q.e / n2};
}

// Conjugate: the inverse of a unit quaternion.
inline Quaternion conjugate(const Quaternion& q) {
  return {q.q0, -q.e};
}

// Eq. (17): [e×], the cross-product matrix.
inline Eigen::Matrix3d skew(const Eigen::Vector3d& v) {
  Eigen::Matrix3d m;
  m << 0.0, -v.z(), v.y(), v.z(), 0.0, -v.x(), -v.y(), v.x(), 0.0;
  return m;
}

// Eq. (4): A(q) = (q0² - eᵀe) I + 2 e eᵀ - 2 q0 [e×]; x_b = A(q) x_r. Precondition: |q| = 1.
inline Eigen::Matrix3d attitude_matrix(const Quaternion& q) {
  return (q.q0 * q.q0 - q.e.squaredNorm()) * Eigen::Matrix3d::Identity() +
         2.0 * q.e * q.e.transpose() - 2.0 * q.q0 * skew(q.e);
}

// Eq. (16): x_b = q^-1 ⊗ [0, x_r] ⊗ q. Precondition: |q| = 1.
inline Eigen::Vector3d rotate_to_body(const Quaternion& q, const Eigen::Vector3d& x_r) {
  // Expanded form of q^-1 ⊗ x ⊗ q for a unit q (avoids two full products).
  const Eigen::Vector3d t = 2.0 * q.e.cross(x_r);
  return x_r - q.q0 * t + q.e.cross(t);
}

// Inverse of (16): x_r = q ⊗ [0, x_b] ⊗ q^-1. Precondition: |q| = 1.
inline Eigen::Vector3d rotate_to_ref(const Quaternion& q, const Eigen::Vector3d& x_b) {
  const Eigen::Vector3d t = 2.0 * q.e.cross(x_b);
  return x_b + q.q0 * t + q.e.cross(t);
}

// Eq. (15): q = [cos(θ/2), sin(θ/2) u] for a rotation θ about the unit axis u (in R, or
// equivalently in B, since u is the rotation's fixed axis).
inline Quaternion from_axis_angle(const Eigen::Vector3d& u, double theta) {
  return {std::cos(0.5 * theta), std::sin(0.5 * theta) * u};
}

// |φ|² within which exp_rotation takes its series (|φ| ≤ 0.2 rad, |φ|/2 within kSmallAngleSq).
inline constexpr double kSmallRotationSq = 4.0 * kSmallAngleSq;

// exp_rotation(φ) for y = |φ|² ≤ kSmallRotationSq: the series alone (see exp_rotation).
inline Quaternion exp_rotation_small(const Eigen::Vector3d& phi, double y) {
  const double y2 = y * y;
  const double c = (1.0 - y * (1.0 / 8.0)) +
                   y2 * ((1.0 / 384.0 - y * (1.0 / 46080.0)) + y2 * (1.0 / 10321920.0));
  const double s = (0.5 - y * (1.0 / 48.0)) +
                   y2 * ((1.0 / 3840.0 - y * (1.0 / 645120.0)) + y2 * (1.0 / 185794560.0));
  return {c, s * phi};
}

// exp of a rotation vector φ (rad): the unit quaternion turning by |φ| about φ/|φ|,
// [cos(|φ|/2), sinc(|φ|/2) φ/2]. Exact at all angles; at φ → 0 it tends to the identity
// without a division by zero. Below |φ| = 0.2 rad (|φ|/2 within kSmallAngleSq) it is
// evaluated by the series of cos_small and ½ sinc_small written in y = |φ|² = 4 (|φ|/2)²
// (the coefficients divided by powers of 4), which saves the product by ¼ and by ½ on the
// propagation's chain.
inline Quaternion exp_rotation(const Eigen::Vector3d& phi) {
  const double y = phi.squaredNorm();  // |φ|² = 4 (|φ|/2)²
  if (y <= kSmallRotationSq)
    return exp_rotation_small(phi, y);
  const double a = 0.5 * std::sqrt(y);
  return {std::cos(a), 0.5 * sinc(a) * phi};
}

// Eq. (3): one exact propagation step for ω_b (rad/s, in B) constant over T (s):
// q_{k+1} = exp(Ω_k T) q_k, written with the product (12) as q_k ⊗ exp_rotation(ω T).
inline Quaternion propagate(const Quaternion& q, const Eigen::Vector3d& omega_b, double T) {
  return q * exp_rotation(omega_b * T);
}

// Rotation angle of a unit quaternion, in [0, π], counting q and -q as the same rotation:
// θ = 2 arccos(|q0|) (§2.5), computed as 2 atan2(|e|, |q0|), which keeps full precision
// near zero where arccos does not.
inline double rotation_angle(const Quaternion& q) {
  return 2.0 * std::atan2(q.e.norm(), std::abs(q.q0));
}

// Angle between two attitudes: the angle of Δq = a^-1 ⊗ b (§2.5).
inline double angle_between(const Quaternion& a, const Quaternion& b) {
  return rotation_angle(conjugate(a) * b);
}

// Eq. (8), general form: the spherical linear interpolation from a (ρ = 0) to b (ρ = 1),
// along the short arc (b is negated when a·b < 0, since b and -b are one rotation).
// Precondition: |a| = |b| = 1. The weights sin((1-ρ)Ω)/sin Ω and sin(ρΩ)/sin Ω are written
// with sinc so that they stay exact as Ω → 0 (they tend to 1-ρ and ρ).
// SlerpPath computes the parts that do not depend on ρ once, for many ρ along the same arc;
// at(ρ) is bit for bit slerp(a, b, ρ).
class SlerpPath {
 public:
  SlerpPath(const Quaternion& a, Quaternion b) : a_(a) {
    double c = a.q0 * b.q0 + a.e.dot(b.e);
    if (c < 0.0) {
      b = -b;
      c = -c;
    }
    b_ = b;
    // Ω = arccos(c), computed from both the cosine and the sine of the angle for precision.
    const double s = std::sqrt(std::max(0.0, 1.0 - c * c));
    omega_ = std::atan2(s, c);
    sinc_omega_ = sinc(omega_);
  }
  Quaternion at(double rho) const {
    const double wa = (1.0 - rho) * sinc((1.0 - rho) * omega_) / sinc_omega_;
    const double wb = rho * sinc(rho * omega_) / sinc_omega_;
    return normalized(Quaternion{wa * a_.q0 + wb * b_.q0, wa * a_.e + wb * b_.e});
  }

 private:
  Quaternion a_, b_;  // b_ on the short arc from a_
  double omega_ = 0.0, sinc_omega_ = 1.0;
};

inline Quaternion slerp(const Quaternion& a, Quaternion b, double rho) {
  return SlerpPath(a, b).at(rho);
}

// Eq. (8) as the paper uses it: from q^i_0 = [1, 0, 0, 0] towards the error quaternion q^e.
inline Quaternion slerp_from_identity(const Quaternion& qe, double rho) {
  return slerp(Quaternion::identity(), qe, rho);
}

// The same path, for many ρ: with q^e = [cos Ω, sin Ω u] (short arc, Ω ≤ π/2) eq. (8) from
// the identity is q^i(ρ) = [cos ρΩ, sin ρΩ u] = [cos ρΩ, ρ sinc(ρΩ) / sinc(Ω) e^e]: one cosine
// and one sine per ρ (the series for small angles, as the correction usually is) and no
// normalisation. Equal to slerp_from_identity(q^e, ρ) but for rounding.
class SlerpFromIdentity {
 public:
  explicit SlerpFromIdentity(Quaternion qe) {
    if (qe.q0 < 0.0)
      qe = -qe;
    const double s = qe.e.norm();
    omega_ = std::atan2(s, qe.q0);
    // Ω u = e^e Ω / |e^e| (Ω / |e^e| → 1 as Ω → 0); also right for a q^e not of unit length.
    e_ = s > 0.0 ? Eigen::Vector3d(qe.e * (omega_ / s)) : qe.e;
  }
  Quaternion at(double rho) const {
    const double x = rho * omega_;
    const double x2 = x * x;
    if (x2 <= kSmallAngleSq)
      return {cos_small(x2), rho * sinc_small(x2) * e_};
    return {std::cos(x), rho * sinc(x) * e_};
  }
  // Whether at(ρ) takes its series for every ρ in [0, 1] (with a margin for ρ a few rounding
  // units above 1, as (t_M - t_0) / (t_M - t_0) may be).
  bool small() const { return omega_ * omega_ <= 0.99 * kSmallAngleSq; }
  // y_k = rotate_to_ref(at(ρ_k), x_k) - g for k < n, when small(): at()'s series and
  // rotate_to_ref written out, the same operations in the same order and so the same bits,
  // in a loop with no branch and no call, which the compiler takes two samples at a time.
  void rotate_to_ref_many(const double* rho, const Eigen::Vector3d* x, const Eigen::Vector3d& g,
                          Eigen::Vector3d* y, std::size_t n) const {
    const double ex = e_.x(), ey = e_.y(), ez = e_.z(), om = omega_;
    const double gx = g.x(), gy = g.y(), gz = g.z();
    for (std::size_t k = 0; k < n; ++k) {
      const double r = rho[k];
      const double xa = r * om;
      const double x2 = xa * xa;
      const double q0 = cos_small(x2), sr = r * sinc_small(x2);
      const double qx = sr * ex, qy = sr * ey, qz = sr * ez;
      const double vx = x[k].x(), vy = x[k].y(), vz = x[k].z();
      const double tx = 2.0 * (qy * vz - qz * vy), ty = 2.0 * (qz * vx - qx * vz),
                   tz = 2.0 * (qx * vy - qy * vx);
      const double cx = qy * tz - qz * ty, cy = qz * tx - qx * tz, cz = qx * ty - qy * tx;
      y[k] =
          Eigen::Vector3d(vx + q0 * tx + cx - gx, vy + q0 * ty + cy - gy, vz + q0 * tz + cz - gz);
    }
  }

 private:
  double omega_ = 0.0;   // Ω, half the rotation angle of q^e, rad
  Eigen::Vector3d e_{};  // Ω u, so that q^i(ρ) = [cos ρΩ, sinc(ρΩ) ρ Ω u]
};

// The yaw ψ of to_euler(q) alone, by the same arithmetic (one atan2 instead of three
// transcendental calls, where only the heading is needed). Precondition: |q| = 1.
inline double yaw_of(const Quaternion& q) {
  const double w = q.q0, x = q.e.x(), y = q.e.y(), z = q.e.z();
  return std::atan2(2.0 * (w * z + x * y), 1.0 - 2.0 * (y * y + z * z));
}

// Z-Y-X Euler angles [roll φ, pitch θ, yaw ψ] (rad) of q (x_r = Rz(ψ)Ry(θ)Rx(φ) x_b).
// Precondition: |q| = 1. At |θ| = 90° roll and yaw are not separable; yaw gets it all.
inline Eigen::Vector3d to_euler(const Quaternion& q) {
  const double w = q.q0, x = q.e.x(), y = q.e.y(), z = q.e.z();
  const double roll = std::atan2(2.0 * (w * x + y * z), 1.0 - 2.0 * (x * x + y * y));
  const double pitch = std::asin(std::clamp(2.0 * (w * y - z * x), -1.0, 1.0));
  return {roll, pitch, yaw_of(q)};
}

// The inverse of to_euler: q = qz(ψ) ⊗ qy(θ) ⊗ qx(φ).
inline Quaternion from_euler(double roll, double pitch, double yaw) {
  return from_axis_angle(Eigen::Vector3d::UnitZ(), yaw) *
         from_axis_angle(Eigen::Vector3d::UnitY(), pitch) *
         from_axis_angle(Eigen::Vector3d::UnitX(), roll);
}

// Wraps an angle to (-π, π].
inline double wrap_angle(double a) {
  a = std::fmod(a + kPi, 2.0 * kPi);
  if (a <= 0.0)
    a += 2.0 * kPi;
  return a - kPi;
}

}  // namespace gaitd::est
