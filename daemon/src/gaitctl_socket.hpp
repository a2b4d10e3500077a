// gaitctl's connection to gaitd: a blocking AF_UNIX stream socket read with poll(2), one
// line at a time. Plain POSIX; the client needs no event loop.
#pragma once

#include <chrono>
#include <cstddef>
#include <string>
#include <string_view>

namespace gaitd::ctl {

class LineSocket {
 public:
  using Clock = std::chrono::steady_clock;

  LineSocket() = default;
  ~LineSocket();
  LineSocket(LineSocket&& other) noexcept;
  LineSocket& operator=(LineSocket&& other) noexcept;
  LineSocket(const LineSocket&) = delete;
  LineSocket& operator=(const LineSocket&) = delete;

  // Connects to the socket at path. False on failure, with strerror's text in error.
  bool connect(const std::string& path, std::string& error);
  bool is_open() const { return fd_ >= 0; }
  void close();

  // Writes all of data (MSG_NOSIGNAL: a closed peer gives EPIPE, not a signal).
  bool send_all(std::string_view data, std::string& error);

  enum class Read { kLine, kTimeout, kEof, kError };
  // The next line, without its "\n" (and a "\r" before it). kEof once the peer has closed
  // and no complete line is left (a last line without "\n" is still returned as a line).
  Read read_line(std::string& line, Clock::time_point deadline, std::string& error);

  // Lines longer than this are an error (a STRIDES reply of 1000 strides is ~0.7 MB).
  static constexpr std::size_t kMaxLineBytes = 16u << 20;

 private:
  int fd_ = -1;
  std::string buf_;
  std::size_t scan_from_ = 0;  // bytes of buf_ already searched for "\n"
  bool eof_ = false;
};

}  // namespace gaitd::ctl
