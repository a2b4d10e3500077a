// Per-sample cost of the estimator against the floor of any orientation filter.
#include <benchmark/benchmark.h>

#include "gaitd/estimator/calibration.hpp"
#include "gaitd/estimator/simulation.hpp"
#include "gaitd/estimator/stride_estimator.hpp"

namespace {

using namespace gaitd::est;

// The floor: a bare first-order quaternion step, q ← normalise(q + ½ q ⊗ [0, ω] dt).
void BM_FloorFirstOrderStep(benchmark::State& state) {
  Quaternion q = Quaternion::identity();
  const Eigen::Vector3d w(0.1, 2.0, -0.3);
  const double dt = 1.0 / 200.0;
  for (auto _ : state) {
    const Quaternion dq = q * Quaternion{0.0, w};
    q = normalized(Quaternion{q.q0 + 0.5 * dt * dq.q0, q.e + 0.5 * dt * dq.e});
    benchmark::DoNotOptimize(q);
  }
}
BENCHMARK(BM_FloorFirstOrderStep);

// One exact propagation step, eq. (3).
void BM_PropagateExact(benchmark::State& state) {
  Quaternion q = Quaternion::identity();
  const Eigen::Vector3d w(0.1, 2.0, -0.3);
  for (auto _ : state) {
    q = normalized(propagate(q, w, 1.0 / 200.0));
    benchmark::DoNotOptimize(q);
  }
}
BENCHMARK(BM_PropagateExact);

// The whole estimator per sample over the simulated walk (detector, alignment, propagation,
// SLERP, de-drift and integration amortised over the strides), calibrated samples in.
void BM_EstimatorPerSample(benchmark::State& state) {
  const sim::Trajectory traj{sim::TrajectorySettings{}};
  const sim::SensorModel model(sim::SensorModelSettings::quality(sim::ImuQuality::kFair));
  const sim::Recording rec = sim::simulate(traj, model, 25.0, 1);
  Calibrator cal(model.table({25.0}));
  std::vector<ImuSample> samples;
  samples.reserve(rec.raw.size());
  for (const RawSample& r : rec.raw)
    samples.push_back(cal.apply(r));
  EstimatorSettings es;
  es.detector = static_cast<DetectorKind>(state.range(0));
  for (auto _ : state) {
    StrideEstimator est(es);
    for (const ImuSample& s : samples)
      benchmark::DoNotOptimize(est.feed(s));
    benchmark::DoNotOptimize(est.finish());
  }
  state.SetItemsProcessed(state.iterations() * static_cast<std::int64_t>(samples.size()));
}
BENCHMARK(BM_EstimatorPerSample)
    ->Arg(static_cast<int>(DetectorKind::kShoe))
    ->Arg(static_cast<int>(DetectorKind::kGyro));

}  // namespace
