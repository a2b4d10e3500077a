// The systemd notify protocol (sd_notify(3)): READY=1 once gaitd serves, STATUS= lines,
// RELOADING=1 / STOPPING=1, and WATCHDOG=1 pings sent from the io_context itself, so that a
// stalled event loop stops the pings and systemd restarts the service (WatchdogSec=).
// Without NOTIFY_SOCKET (not started by systemd) every call is a no-op.
// A message is sent without blocking: a service manager that does not read its socket must
// not stall the event loop (and with it SIGTERM). When the socket's queue is full the message
// is dropped and counted; a state it carried (READY=1, RELOADING=1, STOPPING=1) goes with the
// next message.
#pragma once

#include <boost/asio/io_context.hpp>
#include <boost/asio/steady_timer.hpp>
#include <chrono>
#include <cstdint>
#include <string>
#include <string_view>

namespace gaitd::daemon {

class Notifier {
 public:
  explicit Notifier(boost::asio::io_context& io);

  bool enabled() const { return enabled_; }  // NOTIFY_SOCKET is set
  // The watchdog interval systemd asked for (WATCHDOG_USEC, for this process); 0 = none.
  std::chrono::microseconds watchdog_interval() const { return watchdog_; }

  void ready(std::string_view status);
  void status(std::string_view status);
  void reloading();  // RELOADING=1 (then ready() again when done)
  void stopping(std::string_view status);

  // Starts the pings at half the watchdog interval (nothing when there is none).
  void start_watchdog();
  void stop_watchdog();
  std::uint64_t pings() const { return pings_; }
  std::uint64_t dropped() const { return dropped_; }  // messages the full queue refused

  ~Notifier();
  Notifier(const Notifier&) = delete;
  Notifier& operator=(const Notifier&) = delete;

 private:
  void send(const std::string& state);
  void schedule_ping();

  boost::asio::steady_timer timer_;
  bool enabled_ = false;
  std::chrono::microseconds watchdog_{0};
  bool watchdog_running_ = false;
  std::uint64_t pings_ = 0;
  int fd_ = -1;          // non-blocking datagram socket; -1: use sd_notify
  std::string address_;  // sockaddr_un of NOTIFY_SOCKET, as bytes
  std::string pending_;  // a state line a full queue refused
  std::uint64_t dropped_ = 0;
};

}  // namespace gaitd::daemon
