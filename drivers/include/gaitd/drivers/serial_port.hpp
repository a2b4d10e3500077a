// Serial (UART) transport on boost::asio::serial_port: a byte source for the UART decoders
// (proto/native-uart-v1.md, proto/xbus.md). 8N1, raw mode, no flow control, the baud rate
// from configuration. When the device disappears (USB unplug, a closed pseudo-terminal) or a
// read fails, it closes, reports kDown (kAbsent while the path does not exist), and reopens the
// same path with exponential backoff until the device is back; it never throws into the io_context
// and never exits.
#pragma once

#include <array>
#include <boost/asio/io_context.hpp>
#include <boost/asio/serial_port.hpp>
#include <boost/asio/steady_timer.hpp>
#include <cstdint>
#include <functional>
#include <memory>
#include <span>
#include <string>

#include "gaitd/drivers/link_state.hpp"

namespace gaitd::drivers {

struct SerialSettings {
  std::string device;       // e.g. /dev/ttyUSB0, or a pseudo-terminal's path
  unsigned baud = 115200;   // bit/s
  BackoffSettings backoff;  // retries after a failure: 100 ms doubling to 5 s
};

struct SerialCounters {
  std::uint64_t bytes = 0;
  std::uint64_t reads = 0;
  std::uint64_t opens = 0;  // successful opens
  std::uint64_t open_failures = 0;
  std::uint64_t read_errors = 0;  // reads that ended the link (EOF, EIO, ...)
};

class SerialByteSource {
 public:
  using BytesHandler = std::function<void(std::span<const std::uint8_t>)>;
  using StateHandler = std::function<void(LinkState, const std::string& detail)>;

  SerialByteSource(boost::asio::io_context& io, SerialSettings settings, BytesHandler on_bytes,
                   StateHandler on_state = {});
  ~SerialByteSource();
  SerialByteSource(const SerialByteSource&) = delete;
  SerialByteSource& operator=(const SerialByteSource&) = delete;

  void start();  // opens (or schedules the first retry); returns at once
  void stop();   // closes; no handler runs after it returns

  LinkState state() const { return state_; }
  const SerialCounters& counters() const { return counters_; }
  const SerialSettings& settings() const { return s_; }

 private:
  void try_open();
  void read_more();
  void fail(const std::string& what, bool absent);
  void set_state(LinkState s, const std::string& detail);

  SerialSettings s_;
  boost::asio::serial_port port_;
  boost::asio::steady_timer timer_;
  BytesHandler on_bytes_;
  StateHandler on_state_;
  Backoff backoff_;
  LinkState state_ = LinkState::kOpening;
  SerialCounters counters_;
  bool running_ = false;
  std::array<std::uint8_t, 4096> buf_{};
  // Handlers still queued in the io_context after destruction see this expire and return.
  std::shared_ptr<int> alive_ = std::make_shared<int>(0);
};

}  // namespace gaitd::drivers
