// Per-sample cost of the estimator and its parts against the floor of any orientation filter.
// Inputs are prepared once, outside the timed loops, from the paper's simulated walk (fixed
// seed); items are samples (or steps), so items_per_second is the per-sample rate.
#include <benchmark/benchmark.h>

#include <algorithm>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <string>
#include <vector>

#include "gaitd/estimator/calibration.hpp"
#include "gaitd/estimator/phase_detector.hpp"
#include "gaitd/estimator/simulation.hpp"
#include "gaitd/estimator/stride_estimator.hpp"

namespace {

using namespace gaitd::est;

constexpr std::uint64_t kSeed = 1;
constexpr double kWalkS = 600.0;  // long enough (about 450 strides) to amortise per-stride work
constexpr double kTempC = 27.3;   // between two table points: the calibration interpolates
const std::vector<double> kTableTemps{15.0, 20.0, 25.0, 30.0, 35.0};  // °C
// Per-sample benchmarks cycle over the first ten strides (2640 samples, about 200 kB): live
// samples arrive one at a time and are in cache, so memory bandwidth must not be measured.
constexpr std::size_t kCycle = 2640;

// The walk at 200 Hz, fair IMU, raw (volts, eq. 10) and calibrated with a five-point table.
struct Walk {
  sim::SensorModel model{sim::SensorModelSettings::quality(sim::ImuQuality::kFair)};
  sim::Recording rec;
  CalibrationTable table;
  std::vector<ImuSample> cal;
  std::vector<RawSample> raw_new_temp;  // the first kCycle raw samples, temperature 15..35 °C

  Walk() {
    sim::TrajectorySettings ts;
    ts.duration_s = kWalkS;
    rec = sim::simulate(sim::Trajectory(ts), model, kTempC, kSeed);
    table = model.table(kTableTemps);
    Calibrator c(table);
    cal.reserve(rec.raw.size());
    for (const RawSample& r : rec.raw)
      cal.push_back(c.apply(r));
    raw_new_temp.assign(rec.raw.begin(), rec.raw.begin() + kCycle);
    for (std::size_t k = 0; k < kCycle; ++k)
      raw_new_temp[k].temp_c = 15.0 + 20.0 * static_cast<double>(k) / kCycle;
  }
};

const Walk& walk() {
  static const Walk w;  // built once per process, outside every timed loop
  return w;
}

// Samples per iteration as a time per sample (s), next to items_per_second.
void per_sample(benchmark::State& state, std::size_t n) {
  state.SetItemsProcessed(state.iterations() * static_cast<std::int64_t>(n));
  state.counters["t_per_item"] =
      benchmark::Counter(static_cast<double>(n), benchmark::Counter::kIsIterationInvariantRate |
                                                     benchmark::Counter::kInvert);
}

// The floor's step: a bare first-order quaternion step, q ← normalise(q + ½ q ⊗ [0, ω] dt).
inline Quaternion floor_step(const Quaternion& q, const Eigen::Vector3d& w, double dt) {
  const Quaternion dq = q * Quaternion{0.0, w};
  return normalized(Quaternion{q.q0 + 0.5 * dt * dq.q0, q.e + 0.5 * dt * dq.e});
}

// The floor: one attitude, step after step.
void BM_FloorFirstOrderStep(benchmark::State& state) {
  Quaternion q = Quaternion::identity();
  const Eigen::Vector3d w(0.1, 2.0, -0.3);
  const double dt = 1.0 / 200.0;
  for (auto _ : state) {
    q = floor_step(q, w, dt);
    benchmark::DoNotOptimize(q);
  }
  per_sample(state, 1);
}
BENCHMARK(BM_FloorFirstOrderStep);

// Not the goal's floor but a gauge of the core it runs on: the same step for eight
// independent attitudes at once (eight sensors), per step. The floor above is one chain of
// dependent latencies and runs at the same speed whether or not the core's other hardware
// thread is busy; this one, like the estimator, is bound by how many instructions the core
// completes, and slows down with it. The estimator's ratio to this gauge stays put when the
// core is shared; its ratio to the floor does not (docs/performance.md).
void BM_FloorFirstOrderStepEightChains(benchmark::State& state) {
  constexpr std::size_t kChains = 8;
  Quaternion q[kChains];
  Eigen::Vector3d w[kChains];
  for (std::size_t i = 0; i < kChains; ++i)
    w[i] = Eigen::Vector3d(0.1 + 0.01 * static_cast<double>(i), 2.0, -0.3);
  const double dt = 1.0 / 200.0;
  for (auto _ : state) {
    for (std::size_t i = 0; i < kChains; ++i)
      q[i] = floor_step(q[i], w[i], dt);
    benchmark::DoNotOptimize(q);
  }
  per_sample(state, kChains);
}
BENCHMARK(BM_FloorFirstOrderStepEightChains);

// One exact propagation step, eq. (3).
void BM_PropagateExact(benchmark::State& state) {
  Quaternion q = Quaternion::identity();
  const Eigen::Vector3d w(0.1, 2.0, -0.3);
  for (auto _ : state) {
    q = normalized(propagate(q, w, 1.0 / 200.0));
    benchmark::DoNotOptimize(q);
  }
  per_sample(state, 1);
}
BENCHMARK(BM_PropagateExact);

// The estimator's step (midpoint_rate, the default): the mean rate of the two samples
// bounding the step, over the walk's calibrated rates.
void BM_PropagateExactMidpointWalk(benchmark::State& state) {
  const std::vector<ImuSample>& s = walk().cal;
  Quaternion q = Quaternion::identity();
  std::size_t k = 1;
  for (auto _ : state) {
    const Eigen::Vector3d w = 0.5 * (s[k - 1].omega_b + s[k].omega_b);
    q = normalized(propagate(q, w, s[k].t_s - s[k - 1].t_s));
    benchmark::DoNotOptimize(q);
    if (++k == kCycle)
      k = 1;
  }
  per_sample(state, 1);
}
BENCHMARK(BM_PropagateExactMidpointWalk);

// Calibration of one raw sample with the five-point table. steady_temp: the walk's constant
// 27.3 °C (interpolated once, then the cached inverses: what a sensor at a stable temperature
// costs). new_temp_every_sample: every sample at another temperature in 15..35 °C, so each
// one interpolates the table and inverts both 3×3 scales (the worst case).
void BM_CalibrateSample(benchmark::State& state, bool new_temp_every_sample) {
  const std::vector<RawSample>& raw = new_temp_every_sample ? walk().raw_new_temp : walk().rec.raw;
  Calibrator cal(walk().table);
  std::size_t k = 0;
  for (auto _ : state) {
    ImuSample s = cal.apply(raw[k]);
    benchmark::DoNotOptimize(s);
    if (++k == kCycle)
      k = 0;
  }
  per_sample(state, 1);
}
BENCHMARK_CAPTURE(BM_CalibrateSample, steady_temp, false);
BENCHMARK_CAPTURE(BM_CalibrateSample, new_temp_every_sample, true);

// The zero-velocity detector, one sample pushed (and one labelled sample out), over the
// walk's calibrated samples with the estimator's default settings at 200 Hz, as the
// estimator pushes it (slot() and push_slot(): the label, without the statistic).
template <class Detector>
void run_detector(benchmark::State& state, Detector& det) {
  const std::vector<ImuSample>& s = walk().cal;
  std::size_t k = 0;
  for (auto _ : state) {
    det.slot() = s[k];
    const LabelView out = det.push_slot();
    benchmark::DoNotOptimize(out);
    if (++k == kCycle)
      k = 0;
  }
  per_sample(state, 1);
}

void BM_DetectorShoe(benchmark::State& state) {
  const EstimatorSettings es;
  ShoeDetector det(es.shoe_detector, es.rate_hz);
  state.counters["window"] = static_cast<double>(det.window());
  run_detector(state, det);
}
BENCHMARK(BM_DetectorShoe);

void BM_DetectorGyroPhase(benchmark::State& state) {
  const EstimatorSettings es;
  GyroPhaseDetector det(es.gyro_detector);
  run_detector(state, det);
}
BENCHMARK(BM_DetectorGyroPhase);

// The whole estimator per sample over the 600 s walk (detector, alignment, propagation,
// SLERP, de-drift and integration amortised over its strides), calibrated samples in. One
// iteration is the whole walk with a new estimator.
void BM_EstimatorPerSample(benchmark::State& state, DetectorKind detector, bool early = true) {
  const std::vector<ImuSample>& samples = walk().cal;
  EstimatorSettings es;
  es.detector = detector;
  if (!early)
    es.early_still_s = 0.0;  // without the early estimates (EARLY), for their cost
  std::uint64_t strides = 0;
  for (auto _ : state) {
    StrideEstimator est(es);
    for (const ImuSample& s : samples)
      benchmark::DoNotOptimize(est.feed(s));
    benchmark::DoNotOptimize(est.finish());
    strides = est.counters().strides;
  }
  per_sample(state, samples.size());
  state.counters["samples"] = static_cast<double>(samples.size());
  state.counters["strides"] = static_cast<double>(strides);
}
BENCHMARK_CAPTURE(BM_EstimatorPerSample, shoe, DetectorKind::kShoe)->Unit(benchmark::kMillisecond);
BENCHMARK_CAPTURE(BM_EstimatorPerSample, gyro, DetectorKind::kGyro)->Unit(benchmark::kMillisecond);
BENCHMARK_CAPTURE(BM_EstimatorPerSample, shoe_no_early, DetectorKind::kShoe, false)
    ->Unit(benchmark::kMillisecond);

// Not a cost: the algorithmic delay a biofeedback user feels, from the true foot-flat onset
// (the simulation's) to the sample whose arrival completes the stride, in sample time. It is
// the detector's window (half of it, centred) plus end_still_s, or the foot-flat's own length
// when that is shorter; likewise for the early estimate (EARLY) with early_still_s (0.06 s).
// Reported as counters (ms): delay_p50, delay_max, early_p50, early_max; the benchmark's time
// is that of one pass over the walk. Argument: end_still_s in ms (300 = the default).
void BM_StrideAnnouncementDelay(benchmark::State& state) {
  const Walk& w = walk();
  sim::TrajectorySettings ts;
  ts.duration_s = kWalkS;
  const std::vector<double> onsets = sim::Trajectory(ts).foot_flat_onsets();
  EstimatorSettings es;
  es.end_still_s = static_cast<double>(state.range(0)) / 1000.0;
  // The true onset nearest the detected one.
  auto onset_near = [&](double t) {
    return *std::min_element(onsets.begin(), onsets.end(),
                             [&](double a, double b) { return std::abs(a - t) < std::abs(b - t); });
  };
  std::vector<double> delays, early;
  for (auto _ : state) {
    delays.clear();
    early.clear();
    StrideEstimator est(es);
    for (const ImuSample& s : w.cal) {
      const auto out = est.feed(s);
      for (const StrideResult& r : out.strides)
        delays.push_back(s.t_s - onset_near(r.t_end_s));
      for (const EarlyStride& e : out.early)
        early.push_back(s.t_s - onset_near(e.t_end_s));
    }
    benchmark::DoNotOptimize(delays.data());
  }
  auto report = [&](std::vector<double>& d, const std::string& name) {
    std::sort(d.begin(), d.end());
    if (d.empty())
      return;
    state.counters[name + "_p50_ms"] = 1000.0 * d[d.size() / 2];
    state.counters[name + "_max_ms"] = 1000.0 * d.back();
  };
  state.counters["strides"] = static_cast<double>(delays.size());
  state.counters["early"] = static_cast<double>(early.size());
  report(delays, "delay");
  report(early, "early");
}
BENCHMARK(BM_StrideAnnouncementDelay)
    ->Arg(300)
    ->Arg(200)
    ->Arg(150)
    ->Arg(100)
    ->Arg(60)
    ->Unit(benchmark::kMillisecond);

// The live path per sample: calibration (steady temperature) and then the estimator.
void BM_CalibrateAndEstimatePerSample(benchmark::State& state) {
  const std::vector<RawSample>& raw = walk().rec.raw;
  const EstimatorSettings es;
  for (auto _ : state) {
    Calibrator cal(walk().table);
    StrideEstimator est(es);
    for (const RawSample& r : raw)
      benchmark::DoNotOptimize(est.feed(cal.apply(r)));
    benchmark::DoNotOptimize(est.finish());
  }
  per_sample(state, raw.size());
}
BENCHMARK(BM_CalibrateAndEstimatePerSample)->Unit(benchmark::kMillisecond);

}  // namespace
