// Test helpers for the daemon's end-to-end tests: a client of gaitd's Unix socket (blocking
// POSIX calls with time-outs), a gaitd child process with its own configuration, and a
// temporary directory per test.
#pragma once

#include <poll.h>
#include <sys/socket.h>
#include <sys/un.h>
#include <unistd.h>

#include <chrono>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <memory>
#include <nlohmann/json.hpp>
#include <optional>
#include <random>
#include <stdexcept>
#include <string>
#include <thread>
#include <vector>

#include "sim_support.hpp"

namespace gaitd::testing {

using Json = nlohmann::json;
using Clock = std::chrono::steady_clock;

// A fresh directory under /tmp, removed at the end.
class TempDir {
 public:
  TempDir() {
    std::random_device rd;
    path_ = std::filesystem::temp_directory_path() /
            ("gaitd-test-" + std::to_string(getpid()) + "-" + std::to_string(rd()));
    std::filesystem::create_directories(path_);
  }
  ~TempDir() {
    std::error_code ec;
    std::filesystem::remove_all(path_, ec);
  }
  const std::filesystem::path& path() const { return path_; }
  std::string operator/(const std::string& name) const { return (path_ / name).string(); }

 private:
  std::filesystem::path path_;
};

inline void write_file(const std::string& path, const std::string& text) {
  std::ofstream(path) << text;
}

// How often what occurs in text (overlapping occurrences too).
inline std::size_t count(const std::string& text, const std::string& what) {
  std::size_t n = 0;
  for (auto p = text.find(what); p != std::string::npos; p = text.find(what, p + 1))
    ++n;
  return n;
}

// The test's end of sd_notify: a Unix datagram socket bound at path (give it to gaitd as
// NOTIFY_SOCKET), and its messages one at a time.
class NotifySocket {
 public:
  explicit NotifySocket(const std::string& path) {
    fd_ = ::socket(AF_UNIX, SOCK_DGRAM | SOCK_CLOEXEC, 0);
    sockaddr_un a{};
    a.sun_family = AF_UNIX;
    std::strncpy(a.sun_path, path.c_str(), sizeof(a.sun_path) - 1);
    if (fd_ < 0 || ::bind(fd_, reinterpret_cast<sockaddr*>(&a), sizeof(a)) != 0)
      throw std::runtime_error("cannot bind the notify socket " + path);
  }
  ~NotifySocket() { ::close(fd_); }
  NotifySocket(const NotifySocket&) = delete;
  NotifySocket& operator=(const NotifySocket&) = delete;

  // The next message, or nothing within timeout.
  std::optional<std::string> recv(std::chrono::milliseconds timeout) {
    pollfd p{fd_, POLLIN, 0};
    if (::poll(&p, 1, static_cast<int>(timeout.count())) <= 0)
      return std::nullopt;
    char buf[4096];
    const ssize_t n = ::recv(fd_, buf, sizeof(buf), 0);
    return n > 0 ? std::optional<std::string>(std::string(buf, static_cast<std::size_t>(n)))
                 : std::nullopt;
  }

 private:
  int fd_ = -1;
};

// One connection to gaitd.
class Client {
 public:
  // Connects, retrying for up to timeout (gaitd may still be starting).
  explicit Client(const std::string& socket_path,
                  std::chrono::milliseconds timeout = std::chrono::seconds(10)) {
    const auto end = Clock::now() + timeout;
    while (true) {
      fd_ = ::socket(AF_UNIX, SOCK_STREAM | SOCK_CLOEXEC, 0);
      sockaddr_un a{};
      a.sun_family = AF_UNIX;
      std::strncpy(a.sun_path, socket_path.c_str(), sizeof(a.sun_path) - 1);
      if (::connect(fd_, reinterpret_cast<sockaddr*>(&a), sizeof(a)) == 0)
        return;
      ::close(fd_);
      fd_ = -1;
      if (Clock::now() > end)
        throw std::runtime_error("cannot connect to " + socket_path);
      std::this_thread::sleep_for(std::chrono::milliseconds(20));
    }
  }
  ~Client() {
    if (fd_ >= 0)
      ::close(fd_);
  }
  Client(const Client&) = delete;
  Client& operator=(const Client&) = delete;
  int fd() const { return fd_; }

  void send(const std::string& text) {
    std::size_t off = 0;
    while (off < text.size()) {
      const ssize_t n = ::send(fd_, text.data() + off, text.size() - off, MSG_NOSIGNAL);
      if (n <= 0)
        throw std::runtime_error("send failed");
      off += static_cast<std::size_t>(n);
    }
  }

  // The next line, or nothing at the time-out or at the end of the connection.
  std::optional<std::string> line(std::chrono::milliseconds timeout = std::chrono::seconds(10)) {
    const auto end = Clock::now() + timeout;
    while (true) {
      const auto nl = buf_.find('\n');
      if (nl != std::string::npos) {
        std::string l = buf_.substr(0, nl);
        buf_.erase(0, nl + 1);
        return l;
      }
      if (eof_)
        return std::nullopt;
      const auto left = std::chrono::duration_cast<std::chrono::milliseconds>(end - Clock::now());
      if (left.count() <= 0)
        return std::nullopt;
      pollfd p{fd_, POLLIN, 0};
      if (::poll(&p, 1, static_cast<int>(left.count())) <= 0)
        continue;
      char tmp[65536];
      const ssize_t n = ::recv(fd_, tmp, sizeof(tmp), 0);
      if (n <= 0) {
        eof_ = true;
        continue;
      }
      buf_.append(tmp, static_cast<std::size_t>(n));
    }
  }

  // The next object, parsed (nothing at the time-out / end).
  std::optional<Json> object(std::chrono::milliseconds timeout = std::chrono::seconds(10)) {
    auto l = line(timeout);
    if (!l)
      return std::nullopt;
    return Json::parse(*l);
  }

  // The next object of the class, skipping others (they are kept in skipped()).
  std::optional<Json> next(const std::string& cls,
                           std::chrono::milliseconds timeout = std::chrono::seconds(10)) {
    const auto end = Clock::now() + timeout;
    while (true) {
      const auto left = std::chrono::duration_cast<std::chrono::milliseconds>(end - Clock::now());
      if (left.count() <= 0)
        return std::nullopt;
      auto j = object(left);
      if (!j)
        return std::nullopt;
      if ((*j)["class"] == cls)
        return j;
      skipped_.push_back(*j);
    }
  }
  std::vector<Json>& skipped() { return skipped_; }
  bool eof() const { return eof_; }

 private:
  int fd_ = -1;
  std::string buf_;
  bool eof_ = false;
  std::vector<Json> skipped_;
};

#ifdef GAITD_EXE
// gaitd as a child process with a configuration file in dir; stdout and stderr into one log
// file in dir. (For tests whose target defines GAITD_EXE.)
class GaitdChild {
 public:
  GaitdChild(const TempDir& dir, const std::string& config, const std::string& log = "gaitd.log")
      : config_(dir / "gaitd.toml"), log_(dir / log) {
    write_file(config_, config);
    child_ = std::make_unique<Child>(std::vector<std::string>{GAITD_EXE, "--config", config_}, log_,
                                     log_);
  }
  Child& child() { return *child_; }
  std::string log() const {
    std::ifstream in(log_);
    return {std::istreambuf_iterator<char>(in), {}};
  }
  // Waits (up to timeout) for text to appear in the log.
  bool log_has(const std::string& text,
               std::chrono::milliseconds timeout = std::chrono::seconds(5)) const {
    const auto end = Clock::now() + timeout;
    while (log().find(text) == std::string::npos) {
      if (Clock::now() > end)
        return false;
      std::this_thread::sleep_for(std::chrono::milliseconds(20));
    }
    return true;
  }
  const std::string& config_path() const { return config_; }

 private:
  std::string config_, log_;
  std::unique_ptr<Child> child_;
};
#endif

}  // namespace gaitd::testing
