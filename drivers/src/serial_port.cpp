#include "gaitd/drivers/serial_port.hpp"

#include <boost/asio/error.hpp>
#include <chrono>

namespace gaitd::drivers {

namespace asio = boost::asio;

SerialByteSource::SerialByteSource(asio::io_context& io, SerialSettings settings,
                                   BytesHandler on_bytes, StateHandler on_state)
    : s_(std::move(settings)),
      port_(io),
      timer_(io),
      on_bytes_(std::move(on_bytes)),
      on_state_(std::move(on_state)),
      backoff_(s_.backoff) {}

SerialByteSource::~SerialByteSource() {
  stop();
}

void SerialByteSource::start() {
  if (running_)
    return;
  running_ = true;
  try_open();
}

void SerialByteSource::stop() {
  running_ = false;
  timer_.cancel();
  boost::system::error_code ec;
  port_.close(ec);  // cancels the pending read; its handler sees running_ == false
}

void SerialByteSource::set_state(LinkState s, const std::string& detail) {
  if (s == state_ && s != LinkState::kDown && s != LinkState::kAbsent)
    return;
  state_ = s;
  if (on_state_)
    on_state_(s, detail);
}

void SerialByteSource::try_open() {
  if (!running_)
    return;
  boost::system::error_code ec;
  port_.open(s_.device, ec);  // Asio sets raw mode (no echo, no canonical input, CS8)
  if (!ec)
    port_.set_option(asio::serial_port::baud_rate(s_.baud), ec);
  if (!ec)
    port_.set_option(asio::serial_port::character_size(8), ec);
  if (!ec)
    port_.set_option(asio::serial_port::parity(asio::serial_port::parity::none), ec);
  if (!ec)
    port_.set_option(asio::serial_port::stop_bits(asio::serial_port::stop_bits::one), ec);
  if (!ec) {
    port_.set_option(asio::serial_port::flow_control(asio::serial_port::flow_control::none), ec);
  }
  if (ec) {
    ++counters_.open_failures;
    boost::system::error_code ignored;
    port_.close(ignored);
    fail(s_.device + ": " + ec.message(), ec == boost::system::errc::no_such_file_or_directory ||
                                              ec == boost::system::errc::no_such_device ||
                                              ec == boost::system::errc::no_such_device_or_address);
    return;
  }
  ++counters_.opens;
  backoff_.reset();
  set_state(LinkState::kUp, s_.device);
  read_more();
}

void SerialByteSource::read_more() {
  port_.async_read_some(
      asio::buffer(buf_), [this, alive = std::weak_ptr<int>(alive_)](
                              const boost::system::error_code& ec, std::size_t n) {
        if (alive.expired() || !running_ || ec == asio::error::operation_aborted)
          return;
        if (n > 0) {
          ++counters_.reads;
          counters_.bytes += n;
          on_bytes_(std::span<const std::uint8_t>(buf_.data(), n));
          if (!running_)
            return;  // the handler may have stopped us
        }
        if (ec) {
          ++counters_.read_errors;
          boost::system::error_code ignored;
          port_.close(ignored);
          fail(s_.device + ": " +
                   (ec == asio::error::eof ? std::string("device closed") : ec.message()),
               false);
          return;
        }
        read_more();
      });
}

// Reports the link down and retries after the next backoff interval.
void SerialByteSource::fail(const std::string& what, bool absent) {
  set_state(absent ? LinkState::kAbsent : LinkState::kDown, what);
  if (!running_)
    return;
  timer_.expires_after(backoff_.next());
  timer_.async_wait(
      [this, alive = std::weak_ptr<int>(alive_)](const boost::system::error_code& ec) {
        if (alive.expired() || ec || !running_)
          return;
        set_state(LinkState::kOpening, s_.device);
        try_open();
      });
}

}  // namespace gaitd::drivers
