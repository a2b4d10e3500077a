#include "gaitd_load_sim.hpp"

#include <random>
#include <span>
#include <stdexcept>
#include <string>

#include "gaitd/drivers/sim_unit.hpp"
#include "gaitd/estimator/calibration.hpp"
#include "gaitd/estimator/stride_estimator.hpp"
#include "gaitd/proto/calibration_file.hpp"
#include "gaitd/proto/native_uart.hpp"

namespace gaitd::load {

static_assert(kFrameSize == proto::kNativeUartImuV1FrameSize);

std::vector<SensorWalk> make_walks(const WalkSettings& s, const std::filesystem::path& dir) {
  std::vector<SensorWalk> out;
  std::mt19937_64 rng(s.seed);
  std::uniform_real_distribution<double> u01(0.0, 1.0);
  for (std::size_t i = 0; i < s.sensors; ++i) {
    SensorWalk w;
    w.name = (i < 10 ? "s0" : "s") + std::to_string(i);
    // Stride times of 1.25..1.39 s and start phases spread over the cycle: strides of
    // different units rarely complete together, and drift apart over the run.
    w.stride_time_s = 1.32 * (0.95 + 0.10 * u01(rng));
    w.phase_offset_s =
        w.stride_time_s * (static_cast<double>(i) + u01(rng)) / static_cast<double>(s.sensors);
    w.temp_c = 20.0 + 10.0 * u01(rng);  // inside the calibration table (15..35 °C)

    drivers::SimUnitSettings us;
    us.name = w.name;
    us.trajectory.rate_hz = s.rate_hz;
    us.trajectory.duration_s = s.duration_s;
    us.trajectory.stride_time_s = w.stride_time_s;
    us.trajectory.phase_offset_s = w.phase_offset_s;
    us.quality = est::sim::ImuQuality::kHigh;  // 0.5 °/s, 1 mg of noise
    us.temp_c = w.temp_c;
    us.seed = s.seed * 1000 + i;
    if (const std::string e = us.trajectory.validate(); !e.empty())
      throw std::invalid_argument("simulation: " + e);
    const drivers::SimUnit unit(us);

    w.n_samples = unit.size();
    w.bytes.resize(w.n_samples * kFrameSize);
    for (std::size_t k = 0; k < w.n_samples; ++k) {
      const std::size_t n = proto::encode_native_uart(
          unit.native(k), std::span<std::uint8_t>(w.bytes.data() + k * kFrameSize, kFrameSize));
      if (n != kFrameSize)
        throw std::logic_error("native UART frame of unexpected size");
    }
    w.calibration = dir / ("cal-" + w.name + ".json");
    proto::CalibrationMeta meta;
    meta.sensor = w.name;
    meta.description = "gaitd-load: true calibration of the simulated unit's ADC counts";
    meta.gyro_unit_note = "counts";
    meta.accel_unit_note = "counts";
    proto::save_calibration_file(w.calibration, unit.counts_table({15.0, 25.0, 35.0}), meta);
    out.push_back(std::move(w));
  }
  return out;
}

void reference_strides(SensorWalk& w, const daemon::Config& cfg) {
  const daemon::SensorConfig* sc = nullptr;
  for (const daemon::SensorConfig& c : cfg.sensors) {
    if (c.name == w.name)
      sc = &c;
  }
  if (sc == nullptr || !sc->calibration_table)
    throw std::runtime_error("configuration has no calibrated sensor " + w.name);
  // The same steps as gaitd's Daemon::on_sample.
  proto::NativeUartDecoder decoder;
  est::Calibrator calibrator(*sc->calibration_table);
  est::StrideEstimator estimator(cfg.estimator_for(*sc));
  const bool mounted = !sc->mounting.isIdentity();
  w.completing.clear();
  w.onset_delay_s.clear();
  w.invalid = 0;
  std::size_t k = 0;  // index of the sample being decoded
  for (std::size_t f = 0; f < w.n_samples; ++f) {
    decoder.feed(std::span<const std::uint8_t>(w.bytes.data() + f * kFrameSize, kFrameSize),
                 [&](const est::RawSample& raw) {
                   est::ImuSample cal = calibrator.apply(raw);
                   if (mounted) {
                     cal.omega_b = sc->mounting * cal.omega_b;
                     cal.f_b = sc->mounting * cal.f_b;
                   }
                   const auto o = estimator.feed(cal);
                   for (const est::StrideResult& r : o.strides) {
                     w.completing.push_back(k);
                     w.onset_delay_s.push_back(raw.t_s - r.t_end_s);
                     if (!r.valid())
                       ++w.invalid;
                   }
                   ++k;
                 });
  }
  w.at_finish = estimator.finish().strides.size();  // gaitd's finish_sensor() on stopping
  if (k != w.n_samples)
    throw std::logic_error(w.name + ": the reference decoder lost samples");
}

}  // namespace gaitd::load
