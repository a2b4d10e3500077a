#include "stride_json.hpp"

#include <nlohmann/json.hpp>

#include "number_format.hpp"

namespace gaitd::offline {
namespace {

using Json = nlohmann::ordered_json;

constexpr double kRadToDeg = 180.0 / 3.14159265358979323846;

// Output resolution: 1 µs, 1 µm, 1e-4 degree, 1e-9 for quaternion components.
constexpr int kTimeDecimals = 6;
constexpr int kLengthDecimals = 6;
constexpr int kAngleDecimals = 4;
constexpr int kUnitDecimals = 9;

Json vec(const Eigen::Vector3d& v, int decimals, double factor = 1.0) {
  return Json::array({rounded(factor * v.x(), decimals), rounded(factor * v.y(), decimals),
                      rounded(factor * v.z(), decimals)});
}

double t(double x) {
  return rounded(x, kTimeDecimals);
}
double m(double x) {
  return rounded(x, kLengthDecimals);
}
double deg(double rad) {
  return rounded(rad * kRadToDeg, kAngleDecimals);
}

}  // namespace

std::string stride_json(const est::StrideResult& s) {
  const est::Quaternion& q = s.attitude_end.q;
  Json j;
  j["index"] = s.index;
  j["t_start_s"] = t(s.t_start_s);
  j["t_heel_off_s"] = t(s.t_heel_off_s);
  j["t_end_s"] = t(s.t_end_s);
  j["duration_s"] = t(s.duration_s);
  j["stance_s"] = t(s.stance_s);
  j["swing_s"] = t(s.swing_s);
  j["length_m"] = m(s.length_m);
  j["displacement_m"] = vec(s.displacement_r, kLengthDecimals);
  j["heading_change_deg"] = deg(s.heading_change_rad);
  j["max_clearance_m"] = m(s.max_clearance_m);
  j["speed_mps"] = rounded(s.speed_mps, kLengthDecimals);
  j["q_end"] = Json::array({rounded(q.q0, kUnitDecimals), rounded(q.e.x(), kUnitDecimals),
                            rounded(q.e.y(), kUnitDecimals), rounded(q.e.z(), kUnitDecimals)});
  j["euler_end_deg"] = vec(est::to_euler(q), kAngleDecimals, kRadToDeg);
  j["position_end_m"] = vec(s.position_end_r, kLengthDecimals);
  j["slerp_correction_deg"] = deg(s.slerp_correction_rad);
  j["n_samples"] = s.n_samples;
  j["valid"] = s.valid();
  if (!s.valid())
    j["reason"] = est::stride_reason_string(s.reasons);
  return j.dump(-1, ' ', false, Json::error_handler_t::replace);
}

}  // namespace gaitd::offline
