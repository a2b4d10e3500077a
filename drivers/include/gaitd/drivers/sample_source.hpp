// Sample sources: a transport and its decoder behind one interface (gpsd's driver table, in
// the small). Whatever the wire — a serial line carrying the native UART frame or Xbus, a
// CAN bus carrying the native protocol or a DBC-mapped one, a candump log or an offline CSV
// replayed — a source hands the estimator's RawSample to its handler, tagged with the
// channel (the sensor's position in the source's list: several feet share one CAN bus), and
// keeps the same counters.
#pragma once

#include <boost/asio/io_context.hpp>
#include <cstdint>
#include <functional>
#include <memory>
#include <string>
#include <vector>

#include "gaitd/drivers/replay.hpp"
#include "gaitd/drivers/serial_port.hpp"
#include "gaitd/estimator/types.hpp"

namespace gaitd::drivers {

struct SourceCounters {
  std::uint64_t frames = 0;         // frames or messages decoded (good ones)
  std::uint64_t samples = 0;        // samples handed on
  std::uint64_t decode_errors = 0;  // CRC / checksum / length errors, bytes skipped in resync
  std::uint64_t drops = 0;          // lost before decoding (kernel drops, overruns)
  std::uint64_t counter_gaps = 0;   // samples flagged kCounterGap
  std::uint64_t reopens = 0;        // times the link was opened again after a failure
  std::uint64_t bus_errors = 0;     // CAN error frames received (bus-off, controller, ...)
};

class SampleSource {
 public:
  using SampleHandler = std::function<void(std::size_t channel, const est::RawSample&)>;
  // The link's state and what went wrong. kUp comes with an empty detail when the link
  // opens, and with a detail when a condition of the bus begins while it stays open (CAN
  // bus-off, error-passive: "can0: bus-off (...)"); kUp with an empty detail again ends it.
  using StateHandler = std::function<void(LinkState, const std::string& detail)>;
  // End of a replay (nullptr) or the error that ended it. Live sources never end.
  using DoneHandler = std::function<void(std::exception_ptr)>;

  virtual ~SampleSource() = default;
  virtual void start() = 0;
  virtual void stop() = 0;
  virtual LinkState state() const = 0;
  virtual SourceCounters counters() const = 0;
  virtual std::string describe() const = 0;  // "serial /dev/ttyUSB0 (native UART v1)"
};

enum class UartProtocol { kNative, kXbus };

// One sensor on a serial line.
std::unique_ptr<SampleSource> make_serial_source(boost::asio::io_context& io,
                                                 const SerialSettings& serial,
                                                 UartProtocol protocol,
                                                 SampleSource::SampleHandler on_sample,
                                                 SampleSource::StateHandler on_state = {});

// One sensor's offline CSV, replayed through the io_context.
std::unique_ptr<SampleSource> make_csv_replay_source(boost::asio::io_context& io,
                                                     const std::string& path,
                                                     const CsvReaderSettings& csv,
                                                     const ReplaySettings& replay,
                                                     SampleSource::SampleHandler on_sample,
                                                     SampleSource::DoneHandler on_done = {});

}  // namespace gaitd::drivers
