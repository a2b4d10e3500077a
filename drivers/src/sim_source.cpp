#include "gaitd/drivers/sim_source.hpp"

#include <boost/asio/steady_timer.hpp>
#include <chrono>
#include <cmath>
#include <memory>
#include <stdexcept>

namespace gaitd::drivers {

struct SimSource::Impl {
  Impl(boost::asio::io_context& io, SimSourceSettings st, SampleHandler s, DoneHandler d)
      : settings(std::move(st)),
        unit(repeat_whole_cycles(settings)),
        timer(io),
        on_sample(std::move(s)),
        on_done(std::move(d)) {}

  // An endless walk repeats a recording of a whole number of gait cycles, so that its end
  // joins its start without a jump in the signals (the foot is in the same phase).
  static SimUnitSettings repeat_whole_cycles(const SimSourceSettings& s) {
    if (!(s.speed > 0.0) || !std::isfinite(s.speed))
      throw std::invalid_argument("sim: speed must be > 0");
    if (!(s.tick_s > 0.0) || s.tick_s > 1.0)
      throw std::invalid_argument("sim: tick must be in (0, 1] s");
    SimUnitSettings u = s.unit;
    if (s.endless) {
      const double cycle = u.trajectory.stride_time_s;
      const double cycles = std::max(1.0, std::round(60.0 / cycle));
      u.trajectory.duration_s = cycles * cycle;
    }
    return u;
  }

  void tick() {
    const double elapsed =
        std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count() *
        settings.speed;
    const auto due = static_cast<std::uint64_t>(elapsed * unit.rate_hz()) + 1;
    const std::size_t n = unit.size();
    while (running && emitted < due) {
      const std::size_t k = emitted % n;
      const std::uint64_t loop = emitted / n;
      if (loop > 0 && !settings.endless) {
        finish();
        return;
      }
      est::RawSample s = unit.counts(k);
      // Continuous time and counter across the repetitions (the unit's clock runs on).
      s.t_s += static_cast<double>(loop) * static_cast<double>(n) / unit.rate_hz();
      s.counter = static_cast<std::uint32_t>(emitted);
      ++emitted;
      ++counters.samples;
      ++counters.frames;
      on_sample(0, s);
    }
    if (!settings.endless && emitted >= n) {
      finish();
      return;
    }
    if (!running)
      return;
    timer.expires_at(timer.expiry() +
                     std::chrono::microseconds(static_cast<std::int64_t>(settings.tick_s * 1e6)));
    // A handler already queued when the source is stopped and destroyed still runs (cancel
    // cannot recall it): it must not touch the freed Impl.
    timer.async_wait([this, alive = std::weak_ptr<int>(life)](const boost::system::error_code& ec) {
      if (!ec && !alive.expired() && running)
        tick();
    });
  }

  void finish() {
    running = false;
    finished = true;
    if (on_done)
      on_done(nullptr);
  }

  SimSourceSettings settings;
  SimUnit unit;
  boost::asio::steady_timer timer;
  SampleHandler on_sample;
  DoneHandler on_done;
  std::chrono::steady_clock::time_point t0;
  std::uint64_t emitted = 0;
  SourceCounters counters;
  bool running = false, finished = false;
  std::shared_ptr<int> life = std::make_shared<int>(0);  // expires with this Impl
};

SimSource::SimSource(boost::asio::io_context& io, SimSourceSettings s, SampleHandler on_sample,
                     DoneHandler on_done)
    : impl_(std::make_unique<Impl>(io, std::move(s), std::move(on_sample), std::move(on_done))) {}

SimSource::~SimSource() = default;

void SimSource::start() {
  if (impl_->running || impl_->finished)
    return;
  impl_->running = true;
  impl_->t0 = std::chrono::steady_clock::now();
  impl_->timer.expires_at(impl_->t0);
  impl_->tick();
}

void SimSource::stop() {
  impl_->running = false;
  impl_->timer.cancel();
}

LinkState SimSource::state() const {
  if (impl_->finished)
    return LinkState::kDown;
  return impl_->running ? LinkState::kUp : LinkState::kOpening;
}

SourceCounters SimSource::counters() const {
  return impl_->counters;
}

std::string SimSource::describe() const {
  const auto& u = impl_->unit.settings();
  return "simulated walk (" + std::string(impl_->settings.endless ? "endless" : "finite") + ", " +
         std::to_string(static_cast<int>(std::lround(u.temp_c))) + " degC, node " +
         std::to_string(u.node) + ")";
}

const SimUnit& SimSource::unit() const {
  return impl_->unit;
}

}  // namespace gaitd::drivers
