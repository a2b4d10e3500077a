#include "notify.hpp"

#include <systemd/sd-daemon.h>

#include <spdlog/spdlog.h>
#include <sys/socket.h>
#include <sys/un.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cstddef>
#include <cstdlib>
#include <cstring>
#include <string_view>

namespace gaitd::daemon {

Notifier::Notifier(boost::asio::io_context& io) : timer_(io) {
  const char* sock = std::getenv("NOTIFY_SOCKET");
  enabled_ = sock != nullptr && *sock != '\0';
  std::uint64_t usec = 0;
  // > 0 when WATCHDOG_USEC is set and WATCHDOG_PID is unset or names this process.
  if (sd_watchdog_enabled(0, &usec) > 0 && usec > 0)
    watchdog_ = std::chrono::microseconds(usec);
  if (!enabled_)
    return;
  // A path, or '@' and a name in the abstract namespace (sd_notify(3)). Anything else (a
  // vsock address, say) is left to sd_notify.
  const std::string_view name(sock);
  sockaddr_un a{};
  a.sun_family = AF_UNIX;
  if ((name[0] == '/' || name[0] == '@') && name.size() < sizeof(a.sun_path)) {
    std::memcpy(a.sun_path, name.data(), name.size());
    if (name[0] == '@')
      a.sun_path[0] = '\0';
    const std::size_t len =
        offsetof(sockaddr_un, sun_path) + name.size() + (name[0] == '/' ? 1 : 0);
    address_.assign(reinterpret_cast<const char*>(&a), len);
    fd_ = ::socket(AF_UNIX, SOCK_DGRAM | SOCK_CLOEXEC | SOCK_NONBLOCK, 0);
    if (fd_ < 0)
      spdlog::warn("sd_notify: cannot create a socket: {}", std::strerror(errno));
  }
}

Notifier::~Notifier() {
  if (fd_ >= 0)
    ::close(fd_);
}

namespace {

// The last state line of msg (READY=1, RELOADING=1 or STOPPING=1), or empty.
std::string state_line(const std::string& msg) {
  std::string last;
  std::size_t b = 0;
  while (b < msg.size()) {
    const std::size_t e = std::min(msg.find('\n', b), msg.size());
    const std::string_view line(msg.data() + b, e - b);
    if (line == "READY=1" || line == "RELOADING=1" || line == "STOPPING=1")
      last = line;
    b = e + 1;
  }
  return last;
}

}  // namespace

void Notifier::send(const std::string& state) {
  if (!enabled_)
    return;
  if (fd_ < 0) {
    const int r = sd_notify(0, state.c_str());
    if (r < 0)
      spdlog::warn("sd_notify: {}", std::strerror(-r));
    return;
  }
  const std::string msg = pending_.empty() ? state : pending_ + "\n" + state;
  const ssize_t n = ::sendto(fd_, msg.data(), msg.size(), MSG_DONTWAIT | MSG_NOSIGNAL,
                             reinterpret_cast<const sockaddr*>(address_.data()),
                             static_cast<socklen_t>(address_.size()));
  if (n >= 0) {
    pending_.clear();
    return;
  }
  const int err = errno;
  ++dropped_;
  pending_ = state_line(msg);
  // The first, and then one in a thousand: a manager that stopped reading gets a ping every
  // half watchdog interval.
  if (dropped_ == 1 || dropped_ % 1000 == 0) {
    spdlog::warn("sd_notify: {} ({} message{} dropped so far{})", std::strerror(err), dropped_,
                 dropped_ == 1 ? "" : "s",
                 err == EAGAIN ? "; the service manager is not reading its notify socket" : "");
  }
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
