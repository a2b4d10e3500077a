// Test helper: a pseudo-terminal pair standing in for a serial device, reachable through a
// stable path (a symbolic link) so that it can be "unplugged" and "plugged in" again.
#pragma once

#include <fcntl.h>
#include <pty.h>
#include <termios.h>
#include <unistd.h>

#include <cstdint>
#include <filesystem>
#include <span>
#include <stdexcept>
#include <string>

namespace gaitd::testing {

class PtyDevice {
 public:
  explicit PtyDevice(std::filesystem::path link) : link_(std::move(link)) { plug(); }
  ~PtyDevice() {
    unplug();
    std::error_code ec;
    std::filesystem::remove(link_, ec);
  }
  PtyDevice(const PtyDevice&) = delete;
  PtyDevice& operator=(const PtyDevice&) = delete;

  // A new pseudo-terminal behind the link (the device appears).
  void plug() {
    int slave = -1;
    char name[256] = {};
    if (openpty(&master_, &slave, name, nullptr, nullptr) != 0) {
      throw std::runtime_error("openpty failed");
    }
    fcntl(master_, F_SETFD, FD_CLOEXEC);  // a child the test starts must not hold it open
    termios t{};
    tcgetattr(slave, &t);
    cfmakeraw(&t);
    tcsetattr(slave, TCSANOW, &t);
    ::close(slave);  // the driver opens it by name
    std::error_code ec;
    std::filesystem::remove(link_, ec);
    std::filesystem::create_symlink(name, link_);
  }

  // Closes the master: the driver's reads fail with EIO, and the path dangles.
  void unplug() {
    if (master_ >= 0)
      ::close(master_);
    master_ = -1;
  }

  void write(std::span<const std::uint8_t> bytes) {
    std::size_t done = 0;
    while (done < bytes.size()) {
      const ssize_t n = ::write(master_, bytes.data() + done, bytes.size() - done);
      if (n <= 0)
        throw std::runtime_error("pty write failed");
      done += static_cast<std::size_t>(n);
    }
  }

  int master_fd() const { return master_; }
  const std::filesystem::path& path() const { return link_; }

 private:
  std::filesystem::path link_;
  int master_ = -1;
};

}  // namespace gaitd::testing
