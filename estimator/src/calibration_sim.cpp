#include "gaitd/estimator/calibration_sim.hpp"

#include <Eigen/Geometry>
#include <cmath>
#include <limits>
#include <random>
#include <sstream>
#include <stdexcept>

namespace gaitd::est::sim {
namespace {

const Eigen::Vector3d kGravityR(0.0, 0.0, kGravityMps2);  // g_r, m/s²

// Minimum-jerk step and its derivative in τ.
double step_s(double t) {
  return t * t * t * (10.0 + t * (-15.0 + 6.0 * t));
}
double step_ds(double t) {
  return 30.0 * t * t * (1.0 - t) * (1.0 - t);
}

// Builds the samples of a session: the attitude C (body → R) and the sample clock.
class Builder {
 public:
  Builder(const CalibrationSessionSettings& s, const SensorModel& model, std::mt19937_64& rng)
      : s_(s), model_(model), rng_(rng) {}

  // The temperature of the samples from now on: fixed, or a linear ramp in time.
  void set_temperature(double temp_c) {
    ramp_ = false;
    temp_c_ = temp_c;
  }
  void set_ramp(double t0_s, double temp0_c, double c_per_s) {
    ramp_ = true;
    ramp_t0_ = t0_s;
    ramp_temp0_ = temp0_c;
    ramp_rate_ = c_per_s;
  }

  void still(double duration_s) {
    const std::size_t n = count(duration_s);
    for (std::size_t i = 0; i < n; ++i)
      emit(c_, Eigen::Vector3d::Zero());
  }

  // A rotation φ (rad, body axes) with the minimum-jerk profile over duration_s.
  void turn(const Eigen::Vector3d& phi, double duration_s) {
    const std::size_t n = count(duration_s);
    const double angle = phi.norm();
    const Eigen::Vector3d axis =
        angle > 0.0 ? Eigen::Vector3d(phi / angle) : Eigen::Vector3d::UnitZ();
    const Eigen::Matrix3d c0 = c_;
    for (std::size_t i = 0; i < n; ++i) {
      const double tau = (static_cast<double>(i) + 0.5) / static_cast<double>(n);
      const Eigen::Matrix3d c =
          c0 * Eigen::AngleAxisd(step_s(tau) * angle, axis).toRotationMatrix();
      emit(c, phi * (step_ds(tau) / duration_s));
    }
    c_ = c0 * Eigen::AngleAxisd(angle, axis).toRotationMatrix();
  }

  // Sets the unit down with body direction `up` pointing up, by the smallest rotation (via
  // +x or +y when the two directions are nearly opposite).
  void move_to(const Eigen::Vector3d& up_in, double duration_s) {
    const Eigen::Vector3d up = up_in.normalized();
    const Eigen::Vector3d cur = c_.transpose() * Eigen::Vector3d::UnitZ();  // body vector up now
    if (cur.dot(up) < -0.9) {
      const Eigen::Vector3d mid =
          std::abs(cur.x()) < 0.9 ? Eigen::Vector3d::UnitX() : Eigen::Vector3d::UnitY();
      move_to(mid, duration_s);
      still(s_.still_s);
      move_to(up, duration_s);
      return;
    }
    // C_B = C R with Rᵀ cur = up: R takes up to cur.
    const Eigen::AngleAxisd r(Eigen::Quaterniond::FromTwoVectors(up, cur));
    turn(r.angle() * r.axis(), duration_s);
  }

  double time_s() const { return static_cast<double>(k_) / s_.rate_hz; }

  std::vector<RawSample> raw;
  std::vector<TruthSample> truth;

 private:
  std::size_t count(double duration_s) const {
    return static_cast<std::size_t>(std::llround(duration_s * s_.rate_hz));
  }

  void emit(const Eigen::Matrix3d& c, const Eigen::Vector3d& omega_b) {
    TruthSample t;
    t.t_s = time_s();
    const Eigen::Quaterniond q(c);
    t.q = Quaternion(q.w(), q.x(), q.y(), q.z());
    t.omega_b = omega_b;
    t.f_b = c.transpose() * kGravityR;
    const double temp = ramp_ ? ramp_temp0_ + ramp_rate_ * (t.t_s - ramp_t0_) : temp_c_;
    RawSample r = model_.measure(t, temp, rng_);
    r.counter = static_cast<std::uint32_t>(raw.size());
    raw.push_back(r);
    truth.push_back(t);
    ++k_;
  }

  const CalibrationSessionSettings& s_;
  const SensorModel& model_;
  std::mt19937_64& rng_;
  Eigen::Matrix3d c_ = Eigen::Matrix3d::Identity();
  std::size_t k_ = 0;
  bool ramp_ = false;
  double temp_c_ = 25.0;
  double ramp_t0_ = 0.0, ramp_temp0_ = 0.0, ramp_rate_ = 0.0;
};

// One procedure (see the header). Returns the number of distinct orientations.
std::size_t procedure(Builder& b, const CalibrationSessionSettings& s) {
  const double rot = s.rotation_deg * kDeg;
  b.move_to(Eigen::Vector3d::UnitZ(), s.move_s);  // no-op at the start of a recording
  b.still(s.still_s);
  b.turn(rot * Eigen::Vector3d::UnitZ(), s.rotation_s);
  b.still(s.still_s);
  b.move_to(Eigen::Vector3d::UnitX(), s.move_s);
  b.still(s.still_s);
  b.turn(rot * Eigen::Vector3d::UnitX(), s.rotation_s);
  b.still(s.still_s);
  b.move_to(Eigen::Vector3d::UnitY(), s.move_s);
  b.still(s.still_s);
  b.turn(rot * Eigen::Vector3d::UnitY(), s.rotation_s);
  b.still(s.still_s);
  std::size_t n = 3;
  for (const Eigen::Vector3d& up :
       {Eigen::Vector3d(-1, 0, 0), Eigen::Vector3d(0, -1, 0), Eigen::Vector3d(0, 0, -1)}) {
    b.move_to(up, s.move_s);
    b.still(s.still_s);
    ++n;
  }
  if (s.tilted) {
    for (const Eigen::Vector3d& up : {Eigen::Vector3d(1, 1, 0), Eigen::Vector3d(1, 0, 1),
                                      Eigen::Vector3d(0, 1, 1), Eigen::Vector3d(1, -1, -1)}) {
      b.move_to(up, s.move_s);
      b.still(s.still_s);
      ++n;
    }
  }
  return n;
}

}  // namespace

std::string CalibrationSessionSettings::validate() const {
  std::ostringstream p;
  if (temps_c.empty())
    p << "no temperatures\n";
  for (const double t : temps_c) {
    if (!std::isfinite(t) || t < -60.0 || t > 150.0)
      p << "temperature " << t << " °C is not in -60..150\n";
  }
  if (!(rate_hz >= 10.0 && rate_hz <= 10000.0))
    p << "rate must be in 10..10000 Hz\n";
  if (!(still_s > 0.0) || !(move_s > 0.0) || !(rotation_s > 0.0))
    p << "still, move and rotation durations must be > 0\n";
  if (!std::isfinite(rotation_deg) || rotation_deg == 0.0)
    p << "the rotation angle must be finite and non-zero\n";
  if (warming) {
    if (!(warming_step_c > 0.0))
      p << "the warming step must be > 0\n";
    else if (temps_c.size() >= 1 && !(temps_c.back() >= temps_c.front()))
      p << "warming: the last temperature must not be below the first\n";
  }
  std::string out = p.str();
  if (!out.empty())
    out.pop_back();
  return out;
}

CalibrationSession simulate_calibration(const CalibrationSessionSettings& s) {
  if (const std::string err = s.validate(); !err.empty())
    throw std::invalid_argument("CalibrationSessionSettings: " + err);
  const SensorModel model(SensorModelSettings::quality(s.quality));
  std::mt19937_64 rng(s.seed);
  CalibrationSession out;
  auto take = [&out](Builder& b) {
    out.recordings.push_back(std::move(b.raw));
    out.truth.push_back(std::move(b.truth));
  };
  std::size_t procedures = 0;
  if (!s.warming) {
    for (const double t : s.temps_c) {
      Builder b(s, model, rng);
      b.set_temperature(t);
      out.orientations_per_procedure = procedure(b, s);
      take(b);
      out.recording_temps_c.push_back(t);
      ++procedures;
    }
  } else {
    const double t_first = s.temps_c.front();
    const auto n =
        static_cast<std::size_t>(std::llround((s.temps_c.back() - t_first) / s.warming_step_c)) + 1;
    // The duration of one procedure, from a dry run (same settings, discarded noise).
    std::mt19937_64 dry_rng(0);
    Builder dry(s, model, dry_rng);
    procedure(dry, s);
    procedure(dry, s);
    const double first_s = static_cast<double>(dry.raw.size()) / s.rate_hz;
    Builder once(s, model, dry_rng);
    procedure(once, s);
    const double first_only_s = static_cast<double>(once.raw.size()) / s.rate_hz;
    const double period_s = first_s - first_only_s;  // a repeat (with the move back to +z)
    Builder b(s, model, rng);
    // Centre of procedure i ≈ first_only_s / 2 + i · period_s; temperature there t_first + i step.
    b.set_ramp(0.5 * first_only_s, t_first, s.warming_step_c / period_s);
    for (std::size_t i = 0; i < n; ++i)
      out.orientations_per_procedure = procedure(b, s);
    take(b);
    out.recording_temps_c.push_back(std::numeric_limits<double>::quiet_NaN());
    procedures = n;
  }
  out.procedures = procedures;
  std::ostringstream deg;
  deg << s.rotation_deg;
  for (const char* axis : {"z", "x", "y"}) {
    cal::KnownRotation r;
    r.axis = axis[0] == 'z'   ? Eigen::Vector3d::UnitZ()
             : axis[0] == 'x' ? Eigen::Vector3d::UnitX()
                              : Eigen::Vector3d::UnitY();
    r.angle_rad = s.rotation_deg * kDeg;
    out.rotations.push_back(r);
    out.rotation_args.push_back(std::string(axis) + ":" + deg.str());
  }
  return out;
}

}  // namespace gaitd::est::sim
