// gaitd-load's system pieces: pseudo-terminals, the gaitd child process, line-oriented Unix
// socket connections, and what /proc says about a process.
#pragma once

#include <sys/types.h>

#include <cstdint>
#include <filesystem>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

namespace gaitd::load {

// CLOCK_MONOTONIC, ns.
std::int64_t mono_ns();

// A pseudo-terminal: the master stays here (non-blocking), gaitd opens the slave by name.
class Pty {
 public:
  Pty();  // throws std::runtime_error
  ~Pty();
  Pty(const Pty&) = delete;
  Pty& operator=(const Pty&) = delete;
  // Writes all n bytes; when the pty's buffer is full, waits for room, for at most
  // stall_ms in all. False when it could not (error or stall).
  bool write_all(const std::uint8_t* data, std::size_t n, int stall_ms);
  const std::string& slave_name() const { return slave_name_; }

 private:
  int master_ = -1;
  std::string slave_name_;
};

// A child process, its stdout and stderr into one file. Killed (SIGKILL) and reaped on
// destruction while still running.
class Child {
 public:
  Child(const std::vector<std::string>& args, const std::string& log_file);  // throws
  ~Child();
  Child(const Child&) = delete;
  Child& operator=(const Child&) = delete;
  pid_t pid() const { return pid_; }
  bool running();  // reaps it if it has exited
  void signal(int sig);
  // Waits up to timeout_ms for the exit; the exit status, 128 + signal when killed by a
  // signal, or nothing on time-out.
  std::optional<int> wait_for(int timeout_ms);
  std::optional<int> exit_status() const { return exit_; }

 private:
  pid_t pid_ = -1;
  std::optional<int> exit_;
};

// A connection to gaitd's socket read line by line (blocking with deadlines).
class LineConn {
 public:
  // Connects; nothing on failure (errno kept).
  static std::optional<LineConn> connect(const std::string& path);
  LineConn(LineConn&& o) noexcept;
  LineConn& operator=(LineConn&&) = delete;
  LineConn(const LineConn&) = delete;
  ~LineConn();
  bool send(std::string_view text);
  // The next line (without '\n'), waiting until the deadline (mono_ns), or nothing.
  std::optional<std::string> read_line(std::int64_t deadline_ns);
  // Hands the descriptor over (non-blocking from then on) with what was read past the last
  // line; the connection is empty afterwards.
  int release(std::string& pending);

 private:
  explicit LineConn(int fd) : fd_(fd) {}
  int fd_ = -1;
  std::string buf_;
};

struct CpuTimes {
  bool ok = false;
  double user_s = 0.0, system_s = 0.0;  // utime and stime of /proc/PID/stat, s
  double total() const { return user_s + system_s; }
};
CpuTimes read_cpu(pid_t pid);
// kB of a "Key:  123 kB" line of /proc/PID/status (VmRSS, VmHWM); -1 when missing.
long status_kb(pid_t pid, const std::string& key);
// The file system a path is on, and whether it is memory (tmpfs, ramfs).
struct FsKind {
  std::string type;  // "tmpfs", "ext4", ... or "0x..." for an unknown magic
  bool memory = false;
};
FsKind fs_kind(const std::filesystem::path& p);

}  // namespace gaitd::load
