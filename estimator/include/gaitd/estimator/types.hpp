// Value types of the gaitd estimator. Frames and units are stated here, once.
//
// Frames (Sabatini 2005, §2.1 and §2.3):
//   R  reference (navigation) frame, fixed to the ground: X anterior (walking direction at
//      the first foot-flat), Y medio-lateral (to the left), Z up. Right-handed.
//   B  body (sensor) frame, fixed to the IMU on the foot.
//
// Attitude: the unit quaternion q "from R onto B" of the paper, scalar first, q = [q0, e].
//   Vectors transform as x_b = q^-1 ⊗ x_r ⊗ q (eq. 16), i.e. x_b = A(q) x_r with the
//   attitude matrix A(q) of eq. (4), and x_r = q ⊗ x_b ⊗ q^-1. The product ⊗ is eq. (12)
//   (Hamilton). Euler angles, where reported, are Z-Y-X (yaw ψ, pitch θ, roll φ):
//   x_r = Rz(ψ) Ry(θ) Rx(φ) x_b; positive pitch turns the toe (+X_b) down.
//
// Units: SI throughout — seconds, metres, radians, rad/s, m/s², degrees Celsius for
//   temperature. Raw sensor outputs are in the sensor's own units (counts, volts, or already
//   physical units), which only the calibration knows.
//
// The accelerometer measures specific force: at rest it reads +g along R's Z (up), i.e.
//   f_b = A(q) (a_r + g_r), g_r = [0, 0, g]^T — the form of eq. (5).
#pragma once

#include <Eigen/Core>
#include <cstdint>
#include <limits>
#include <string>

#include "gaitd/estimator/quaternion.hpp"

namespace gaitd::est {

// Conditions attached to a sample. They are counted and turn a stride invalid; sensor data
// never throws.
enum SampleFlag : std::uint32_t {
  kSampleOk = 0,
  kSaturated = 1u << 0,       // a channel at or beyond its full scale
  kCounterGap = 1u << 1,      // the sensor's sample counter skipped values before this one
  kTempOutOfRange = 1u << 2,  // temperature outside the calibration table (clamped)
  kTempUnknown = 1u << 3,     // no temperature; the table's reference point was used
  kNonFinite = 1u << 4,       // NaN or infinity in a channel or in the time
  kTimeBackwards = 1u << 5,   // time stamp earlier than the previous sample's
  kTimeJump = 1u << 6,        // gap to the previous sample longer than the allowed maximum
  kMissingChannel = 1u << 7,  // gyro without accelerometer (or the reverse) for this sample
  kImplausible = 1u << 8,     // a finite channel beyond any sensor's range (below)
  kGap = 1u << 9,             // samples were lost before this one, and the gap is bridged
                              // (ImuSample::lost; set by the estimator's sample check)
  kReconstructed = 1u << 10,  // not measured: a lost sample the estimator reconstructed
                              // (gap_fill.hpp), with kGap; not in the trajectory output
};

// Beyond these no foot-mounted IMU measures (the widest gyroscopes reach about 350 rad/s,
// the widest accelerometers about 400 g): a channel whose magnitude exceeds them is a
// corrupt value, not a measurement, and is treated as a bad sample (kImplausible).
inline constexpr double kMaxPlausibleRateRadps = 1e3;  // rad/s, about 57,000 °/s
inline constexpr double kMaxPlausibleForceMps2 = 1e4;  // m/s², about 1,000 g

// A time or duration that is not known (a gait event not found).
inline constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

// A sample as the sensor delivered it, before calibration.
struct RawSample {
  double t_s = 0.0;                 // sensor time stamp, s (from the sensor, not a host clock)
  std::uint32_t counter = 0;        // sensor sample counter (wraps at the protocol's width)
  bool has_counter = false;         // false when the transport has no counter
  double temp_c = 0.0;              // sensor temperature, °C
  bool has_temp = false;            // false when the sensor reports no temperature
  Eigen::Vector3d gyro{0, 0, 0};    // gyroscope output v_g along B's axes, sensor units
  Eigen::Vector3d accel{0, 0, 0};   // accelerometer output v_a along B's axes, sensor units
  std::uint32_t flags = kSampleOk;  // SampleFlag bits set by the decoder (e.g. kSaturated)
};

// A calibrated sample: the input of the estimator.
struct ImuSample {
  double t_s = 0.0;                  // s
  Eigen::Vector3d omega_b{0, 0, 0};  // rad/s, angular velocity of B relative to R, in B
  Eigen::Vector3d f_b{0, 0, 0};      // m/s², specific force in B (+g up at rest)
  double temp_c = 0.0;               // °C (as used for the calibration)
  std::uint32_t flags = kSampleOk;   // SampleFlag bits
  std::uint32_t lost = 0;            // samples missing before this one (kGap)
};

// Attitude at one instant.
struct Attitude {
  Quaternion q;                        // from R onto B (see above), unit norm
  Eigen::Vector3d euler_rad{0, 0, 0};  // [roll φ, pitch θ, yaw ψ], rad, Z-Y-X
};

// Why a stride is not valid. Several reasons may hold at once (bit mask).
enum StrideReason : std::uint32_t {
  kStrideValid = 0,
  kTooLong = 1u << 0,   // motion longer than the maximum; samples dropped, re-aligned
  kTooShort = 1u << 1,  // motion shorter than the minimum swing
  kSensorSaturated = 1u << 2,
  kSampleCounterGap = 1u << 3,
  kTemperatureOutOfRange = 1u << 4,
  kBadSample = 1u << 5,          // NaN / infinity, an implausible value, or a missing channel
  kTimeDiscontinuity = 1u << 6,  // time went backwards or jumped
  kTemperatureUnknown = 1u << 7,
};

// Words for a reason mask: "too_long,counter_gap"; empty for a valid stride.
std::string stride_reason_string(std::uint32_t reasons);

// What is worth knowing about a stride that does not make it invalid (bit mask).
enum StrideNote : std::uint32_t {
  kNoteNone = 0,
  kNoteGap = 1u << 0,  // samples were lost inside the motion and bridged (samples_lost)
};

// Words for a note mask: "gap"; empty for none.
std::string stride_note_string(std::uint32_t notes);

// One stride: from the onset of one foot-flat to the onset of the next.
//
// Gait events (the clinician's stance and swing, from the signals, not the foot-flat): the
// foot leaves the ground at final contact (FC, foot off) after the stride's heel-off, and
// lands at initial contact (IC, foot strike) before the next foot-flat's onset. t_pre_ic_s
// is the IC that began the stride's stance (the previous stride's t_ic_s when the two are
// contiguous). A time not found is NaN, and so is every duration formed from it.
struct StrideResult {
  std::uint64_t index = 0;                  // 0, 1, 2, ... in order of completion, per estimator
  double t_start_s = 0.0;                   // onset of the foot-flat that starts the stride, s
  double t_heel_off_s = 0.0;                // end of that foot-flat (start of the motion), s
  double t_end_s = 0.0;                     // onset of the next foot-flat, s
  double duration_s = 0.0;                  // t_end - t_start, s
  double stance_s = 0.0;                    // foot-flat time: t_heel_off - t_start, s
  double swing_s = 0.0;                     // motion time: t_end - t_heel_off, s
  double length_m = 0.0;                    // horizontal displacement between the two foot-flats, m
  Eigen::Vector3d displacement_r{0, 0, 0};  // 3-D displacement over the stride, in R, m
  double heading_change_rad = 0.0;          // yaw(end) - yaw(start), wrapped to (-π, π], rad
  double max_clearance_m = 0.0;             // highest point of the sensor above its start height, m
  double speed_mps = 0.0;                   // length / duration, m/s
  Attitude attitude_end;                    // corrected attitude at the end foot-flat
  Eigen::Vector3d position_end_r{0, 0, 0};  // sensor position at t_end in R, m
  double slerp_correction_rad = 0.0;        // rotation angle of the error quaternion q^e (eq. 7)
  std::uint32_t reasons = kStrideValid;     // StrideReason bits; 0 = valid
  std::uint32_t n_samples = 0;              // samples integrated from heel-off to the end foot-flat
  std::uint32_t notes = kNoteNone;          // StrideNote bits (not reasons: the stride is kept)
  std::uint32_t samples_lost = 0;           // samples missing in bridged gaps of the motion
  double t_pre_ic_s = kNaN;                 // IC that began this stride's stance, s
  double t_fc_s = kNaN;                     // FC (foot off) of this stride's swing, s
  double t_ic_s = kNaN;                     // IC (foot strike) that ends the swing, s
  double stride_time_s = kNaN;              // t_ic - t_pre_ic, s
  double stance_time_s = kNaN;              // t_fc - t_pre_ic (IC to FC), s
  double swing_time_s = kNaN;               // t_ic - t_fc (FC to IC), s
  bool valid() const { return reasons == kStrideValid; }
};

// The early estimate of a stride (EstimatorSettings::early_still_s), for biofeedback: made
// early_still_s into the new foot-flat, before the stride's own end window (end_still_s) is
// complete, as if the integration interval ended there. The StrideResult of the same stride
// (the same index) follows and supersedes it: only that one is the record. Its accuracy is
// that of a short end window (docs/performance.md, "Algorithmic delay").
struct EarlyStride {
  std::uint64_t index = 0;                  // the index its StrideResult will have
  double t_s = 0.0;                         // time of the sample it was made at, s
  double t_start_s = 0.0;                   // as in StrideResult, s
  double t_heel_off_s = 0.0;                // s
  double t_end_s = 0.0;                     // onset of the new foot-flat, s
  double duration_s = 0.0;                  // t_end - t_start, s
  double stance_s = 0.0;                    // t_heel_off - t_start, s
  double swing_s = 0.0;                     // t_end - t_heel_off, s
  double length_m = 0.0;                    // horizontal displacement, m
  Eigen::Vector3d displacement_r{0, 0, 0};  // 3-D displacement, in R, m
  double heading_change_rad = 0.0;          // yaw(t_s) - yaw(start), wrapped to (-π, π], rad
  double speed_mps = 0.0;                   // length / duration, m/s
  double slerp_correction_rad = 0.0;        // rotation angle of its error quaternion q^e (eq. 7)
  std::uint32_t reasons = kStrideValid;     // StrideReason bits so far; 0 = valid
  std::uint32_t notes = kNoteNone;          // StrideNote bits so far
  std::uint32_t samples_lost = 0;           // samples missing in bridged gaps so far
  double t_pre_ic_s = kNaN;                 // gait events as in StrideResult (NaN: not known)
  double t_fc_s = kNaN;                     // s
  double t_ic_s = kNaN;                     // s
  double stride_time_s = kNaN;              // s
  double stance_time_s = kNaN;              // s
  double swing_time_s = kNaN;               // s
  bool valid() const { return reasons == kStrideValid; }
};

// Corrected attitude and position of one sample (optional output).
struct TrajectoryPoint {
  std::uint64_t sample_index = 0;  // 0-based index of the sample since the estimator started
  double t_s = 0.0;
  Quaternion q;                        // corrected attitude (eq. 9), from R onto B
  Eigen::Vector3d p_r{0, 0, 0};        // position in R, m (origin at the first foot-flat)
  Eigen::Vector3d p_seg_r{0, 0, 0};    // position relative to the start of its integration
                                       // interval (the paper's per-stride initial condition), m
  std::uint64_t seg_origin_index = 0;  // sample index where that interval started
  bool moving = false;                 // inside an integration interval (not at foot-flat)
};

}  // namespace gaitd::est
