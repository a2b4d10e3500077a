// gaitd-load's sensors: the simulated walk of each unit (drivers/sim_unit.hpp), encoded as
// native UART v1 frames ahead of time, its calibration file, and the reference chain that
// finds which sample completes each stride.
#pragma once

#include <cstddef>
#include <cstdint>
#include <filesystem>
#include <string>
#include <vector>

#include "config.hpp"

namespace gaitd::load {

struct WalkSettings {
  std::size_t sensors = 16;
  double rate_hz = 250.0;    // Hz
  double duration_s = 33.0;  // s of walk (warm-up + measured)
  std::uint64_t seed = 1;
};

struct SensorWalk {
  std::string name;             // "s00", "s01", ...
  double phase_offset_s = 0.0;  // delay of its gait cycle, s
  double stride_time_s = 1.32;  // s
  double temp_c = 25.0;         // the unit's temperature, °C
  std::filesystem::path calibration;
  std::vector<std::uint8_t> bytes;  // every frame back to back, kFrameSize bytes each
  std::size_t n_samples = 0;

  // From reference_strides(): per stride, in order, the index of the sample whose frame
  // completes it (gaitd announces stride k of this sensor after that sample), and the delay
  // from the stride's end foot-flat onset (t_end_s) to that sample, s.
  std::vector<std::size_t> completing;
  std::vector<double> onset_delay_s;
  std::size_t invalid = 0;  // strides with valid() false (announced all the same)
  // Strides that only the estimator's finish() completes: gaitd announces them when it stops
  // (SIGTERM), with the indices after the others.
  std::size_t at_finish = 0;
};

inline constexpr std::size_t kFrameSize = 27;  // native UART v1 type 0x01

// Builds the walks (different seeds, start phases, stride times and temperatures per unit)
// and writes each calibration file into dir (cal-NAME.json). Throws on a file error.
std::vector<SensorWalk> make_walks(const WalkSettings& s, const std::filesystem::path& dir);

// Runs gaitd's chain on w's bytes — NativeUartDecoder, the Calibrator with the calibration
// table gaitd loaded, the mounting, a StrideEstimator with cfg.estimator_for() — and fills
// w.completing / onset_delay_s / invalid / at_finish. Throws std::runtime_error when cfg has no
// sensor of that name.
void reference_strides(SensorWalk& w, const daemon::Config& cfg);

}  // namespace gaitd::load
