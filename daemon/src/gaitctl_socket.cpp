#include "gaitctl_socket.hpp"

#include <poll.h>
#include <sys/socket.h>
#include <sys/un.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cstring>
#include <utility>

namespace gaitd::ctl {

LineSocket::~LineSocket() {
  close();
}

LineSocket::LineSocket(LineSocket&& other) noexcept
    : fd_(std::exchange(other.fd_, -1)),
      buf_(std::move(other.buf_)),
      scan_from_(other.scan_from_),
      eof_(other.eof_) {}

LineSocket& LineSocket::operator=(LineSocket&& other) noexcept {
  if (this != &other) {
    close();
    fd_ = std::exchange(other.fd_, -1);
    buf_ = std::move(other.buf_);
    scan_from_ = other.scan_from_;
    eof_ = other.eof_;
  }
  return *this;
}

void LineSocket::close() {
  if (fd_ >= 0)
    ::close(fd_);
  fd_ = -1;
  buf_.clear();
  scan_from_ = 0;
  eof_ = false;
}

bool LineSocket::connect(const std::string& path, std::string& error) {
  close();
  sockaddr_un addr{};
  addr.sun_family = AF_UNIX;
  if (path.empty() || path.size() >= sizeof addr.sun_path) {
    error = std::strerror(path.empty() ? ENOENT : ENAMETOOLONG);
    return false;
  }
  std::memcpy(addr.sun_path, path.data(), path.size());
  const int fd = ::socket(AF_UNIX, SOCK_STREAM | SOCK_CLOEXEC, 0);
  if (fd < 0) {
    error = std::strerror(errno);
    return false;
  }
  int rc = 0;
  do {
    rc = ::connect(fd, reinterpret_cast<const sockaddr*>(&addr), sizeof addr);
  } while (rc < 0 && errno == EINTR);
  if (rc < 0) {
    error = std::strerror(errno);
    ::close(fd);
    return false;
  }
  fd_ = fd;
  return true;
}

bool LineSocket::send_all(std::string_view data, std::string& error) {
  while (!data.empty()) {
    const ssize_t n = ::send(fd_, data.data(), data.size(), MSG_NOSIGNAL);
    if (n < 0) {
      if (errno == EINTR)
        continue;
      error = std::strerror(errno);
      return false;
    }
    data.remove_prefix(static_cast<std::size_t>(n));
  }
  return true;
}

LineSocket::Read LineSocket::read_line(std::string& line, Clock::time_point deadline,
                                       std::string& error) {
  while (true) {
    const auto nl = buf_.find('\n', scan_from_);
    if (nl != std::string::npos) {
      std::size_t len = nl;
      if (len > 0 && buf_[len - 1] == '\r')
        --len;
      line.assign(buf_, 0, len);
      buf_.erase(0, nl + 1);
      scan_from_ = 0;
      return Read::kLine;
    }
    scan_from_ = buf_.size();
    if (eof_) {
      if (buf_.empty())
        return Read::kEof;
      line = std::move(buf_);
      buf_.clear();
      scan_from_ = 0;
      return Read::kLine;
    }
    if (buf_.size() > kMaxLineBytes) {
      error = "line from gaitd longer than " + std::to_string(kMaxLineBytes) + " bytes";
      return Read::kError;
    }
    // Rounded up, so that the timeout is never reported before the deadline.
    const auto left = std::chrono::ceil<std::chrono::milliseconds>(deadline - Clock::now()).count();
    if (left <= 0)
      return Read::kTimeout;
    pollfd p{fd_, POLLIN, 0};
    const int rc = ::poll(&p, 1, static_cast<int>(std::min<long long>(left, 60000)));
    if (rc < 0) {
      if (errno == EINTR)
        continue;
      error = std::strerror(errno);
      return Read::kError;
    }
    if (rc == 0)
      continue;  // the deadline check above decides
    char chunk[65536];
    const ssize_t n = ::recv(fd_, chunk, sizeof chunk, 0);
    if (n < 0) {
      if (errno == EINTR || errno == EAGAIN)
        continue;
      if (errno == ECONNRESET) {
        eof_ = true;
        continue;
      }
      error = std::strerror(errno);
      return Read::kError;
    }
    if (n == 0)
      eof_ = true;
    else
      buf_.append(chunk, static_cast<std::size_t>(n));
  }
}

}  // namespace gaitd::ctl
