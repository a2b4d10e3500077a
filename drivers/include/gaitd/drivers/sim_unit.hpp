// A simulated IMU unit for gaitd-sim and the end-to-end tests: the paper's simulated walk
// (estimator/simulation.hpp: trajectory, thermal sensor model eq. 10, noise, seed) as a real
// unit would put it on the wire.
//
//  - native protocols (CAN, UART): the model's output voltages digitised by a 16-bit ADC,
//    kVoltsPerCount per count (±3.2768 V full scale: ±819 °/s of gyro, ±32 g of accelerometer
//    at the 25 °C scale factors); the calibration for those counts is counts_table().
//  - Xsens and J1939 units calibrate inside: physical(k) is the model's output turned back
//    into SI with the true calibration at the unit's temperature (so only the noise remains).
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "gaitd/estimator/calibration.hpp"
#include "gaitd/estimator/simulation.hpp"
#include "gaitd/estimator/types.hpp"
#include "gaitd/proto/native_uart.hpp"

namespace gaitd::drivers {

inline constexpr double kVoltsPerCount = 1e-4;  // the simulated unit's ADC step, V

struct SimUnitSettings {
  std::string name = "left_foot";
  int node = 0;                             // CAN node id / bus position
  est::sim::TrajectorySettings trajectory;  // rate, duration, stride, turns, phase offset
  est::sim::ImuQuality quality = est::sim::ImuQuality::kNoiseless;
  double temp_c = 25.0;    // the unit's temperature during the walk, °C
  std::uint64_t seed = 1;  // noise seed
};

class SimUnit {
 public:
  explicit SimUnit(const SimUnitSettings& s);  // throws std::invalid_argument

  const SimUnitSettings& settings() const { return s_; }
  std::size_t size() const { return rec_.raw.size(); }
  double rate_hz() const { return s_.trajectory.rate_hz; }
  const est::sim::Recording& recording() const { return rec_; }

  // Sample k as the native protocols carry it: counts, counter k mod 2^16, the sensor clock
  // in µs (wrapping), temperature in 0.01 °C, saturation bits.
  proto::NativeUartSample native(std::size_t k) const;
  // The same as a RawSample in counts (what the native decoders produce, time from the
  // model's sample time): the input of the CAN encoder and of the offline tool.
  est::RawSample counts(std::size_t k) const;
  // Sample k in SI (rad/s, m/s²), as an internally calibrated unit reports it.
  est::RawSample physical(std::size_t k) const;

  // The calibration of the native counts: the model's true points at the given temperatures,
  // in counts (for gaitd's calibration file).
  est::CalibrationTable counts_table(const std::vector<double>& temps_c) const;

 private:
  SimUnitSettings s_;
  est::sim::SensorModel model_;
  est::sim::Recording rec_;
  mutable est::Calibrator unit_cal_;  // caches its point: not thread-safe
};

}  // namespace gaitd::drivers
