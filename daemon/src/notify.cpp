#include "notify.hpp"

#include <systemd/sd-daemon.h>

#include <spdlog/spdlog.h>
#include <cstdlib>
#include <cstring>

namespace gaitd::daemon {

Notifier::Notifier(boost::asio::io_context& io) : timer_(io) {
  const char* sock = std::getenv("NOTIFY_SOCKET");
  enabled_ = sock != nullptr && *sock != '\0';
  std::uint64_t usec = 0;
  // > 0 when WATCHDOG_USEC is set and WATCHDOG_PID is unset or names this process.
  if (sd_watchdog_enabled(0, &usec) > 0 && usec > 0)
    watchdog_ = std::chrono::microseconds(usec);
}

void Notifier::send(const std::string& state) {
  if (!enabled_)
    return;
  const int r = sd_notify(0, state.c_str());
  if (r < 0)
    spdlog::warn("sd_notify: {}", std::strerror(-r));
}

void Notifier::ready(std::string_view status) {
  send("READY=1\nSTATUS=" + std::string(status));
}

void Notifier::status(std::string_view status) {
  send("STATUS=" + std::string(status));
}

void Notifier::reloading() {
  send("RELOADING=1\nSTATUS=reloading the configuration");
}

void Notifier::stopping(std::string_view status) {
  send("STOPPING=1\nSTATUS=" + std::string(status));
}

void Notifier::start_watchdog() {
  if (watchdog_.count() == 0 || watchdog_running_)
    return;
  watchdog_running_ = true;
  spdlog::info("watchdog: WATCHDOG=1 every {} ms", watchdog_.count() / 2000);
  send("WATCHDOG=1");
  ++pings_;
  schedule_ping();
}

void Notifier::stop_watchdog() {
  watchdog_running_ = false;
  timer_.cancel();
}

// The ping is a timer handler on the io_context: it runs only while the loop runs.
void Notifier::schedule_ping() {
  timer_.expires_after(watchdog_ / 2);
  timer_.async_wait([this](const boost::system::error_code& ec) {
    if (ec || !watchdog_running_)
      return;
    send("WATCHDOG=1");
    ++pings_;
    schedule_ping();
  });
}

}  // namespace gaitd::daemon
