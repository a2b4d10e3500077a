// A simulated sensor inside the process (configuration transport "sim"): the paper's walk
// from a SimUnit, in the native protocol's counts, handed to the pipeline in real time (or
// faster) by a timer on the io_context, with no wire in between. For trying gaitd without
// hardware and for tests; gaitd-sim puts the same walk on a real wire.
#pragma once

#include <boost/asio/io_context.hpp>
#include <memory>

#include "gaitd/drivers/sample_source.hpp"
#include "gaitd/drivers/sim_unit.hpp"

namespace gaitd::drivers {

struct SimSourceSettings {
  SimUnitSettings unit;      // the walk, the IMU quality, the temperature, the seed
  bool endless = true;       // repeat the walk (a whole number of gait cycles) forever;
                             // false: end after unit.trajectory.duration_s
  double speed = 1.0;        // 1 = real time, 2 = twice as fast; > 0
  double tick_s = 0.01;      // samples due are handed on in batches this often, s
};

// Throws std::invalid_argument for settings that cannot be used. The table for the counts
// is SimUnit::counts_table (the unit() accessor of the returned source gives it).
class SimSource final : public SampleSource {
 public:
  SimSource(boost::asio::io_context& io, SimSourceSettings s, SampleHandler on_sample,
            DoneHandler on_done = {});
  ~SimSource() override;
  void start() override;
  void stop() override;
  LinkState state() const override;
  SourceCounters counters() const override;
  std::string describe() const override;
  const SimUnit& unit() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace gaitd::drivers
