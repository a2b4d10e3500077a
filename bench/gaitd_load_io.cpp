#include "gaitd_load_io.hpp"

#include <fcntl.h>
#include <linux/magic.h>
#include <poll.h>
#include <pty.h>
#include <signal.h>
#include <spawn.h>
#include <sys/socket.h>
#include <sys/statfs.h>
#include <sys/un.h>
#include <sys/wait.h>
#include <termios.h>
#include <time.h>
#include <unistd.h>

#include <cerrno>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <sstream>
#include <stdexcept>

extern char** environ;

namespace gaitd::load {

std::int64_t mono_ns() {
  timespec ts{};
  clock_gettime(CLOCK_MONOTONIC, &ts);
  return static_cast<std::int64_t>(ts.tv_sec) * 1'000'000'000 + ts.tv_nsec;
}

// ---- Pty ------------------------------------------------------------------------------

Pty::Pty() {
  int slave = -1;
  char name[256] = {};
  if (openpty(&master_, &slave, name, nullptr, nullptr) != 0)
    throw std::runtime_error(std::string("openpty: ") + std::strerror(errno));
  fcntl(master_, F_SETFD, FD_CLOEXEC);  // not inherited by the gaitd this tool starts
  // Raw before gaitd opens it: every byte value passes unchanged (gaitd sets raw too).
  termios t{};
  tcgetattr(slave, &t);
  cfmakeraw(&t);
  tcsetattr(slave, TCSANOW, &t);
  ::close(slave);  // gaitd opens it by name
  slave_name_ = name;
  fcntl(master_, F_SETFL, fcntl(master_, F_GETFL) | O_NONBLOCK);
}

Pty::~Pty() {
  if (master_ >= 0)
    ::close(master_);
}

bool Pty::write_all(const std::uint8_t* data, std::size_t n, int stall_ms) {
  std::size_t done = 0;
  while (done < n) {
    const ssize_t w = ::write(master_, data + done, n - done);
    if (w > 0) {
      done += static_cast<std::size_t>(w);
      continue;
    }
    if (w < 0 && errno == EINTR)
      continue;
    if (w < 0 && errno != EAGAIN)
      return false;
    // Full: gaitd is not reading. Wait for room (the stall shows as sender lateness).
    pollfd p{master_, POLLOUT, 0};
    const int r = ::poll(&p, 1, stall_ms);
    if (r == 0)
      return false;
    if (r < 0 && errno != EINTR)
      return false;
  }
  return true;
}

// ---- Child ----------------------------------------------------------------------------

Child::Child(const std::vector<std::string>& args, const std::string& log_file) {
  posix_spawn_file_actions_t fa;
  posix_spawn_file_actions_init(&fa);
  posix_spawn_file_actions_addopen(&fa, 1, log_file.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
  posix_spawn_file_actions_adddup2(&fa, 1, 2);
  std::vector<std::string> a = args;
  std::vector<char*> argv;
  for (std::string& s : a)
    argv.push_back(s.data());
  argv.push_back(nullptr);
  const int rc = posix_spawn(&pid_, argv[0], &fa, nullptr, argv.data(), environ);
  posix_spawn_file_actions_destroy(&fa);
  if (rc != 0) {
    pid_ = -1;
    throw std::runtime_error(args[0] + ": cannot start: " + std::strerror(rc));
  }
}

Child::~Child() {
  if (pid_ > 0) {
    ::kill(pid_, SIGKILL);
    int st = 0;
    ::waitpid(pid_, &st, 0);
  }
}

namespace {
int decode_status(int st) {
  if (WIFEXITED(st))
    return WEXITSTATUS(st);
  if (WIFSIGNALED(st))
    return 128 + WTERMSIG(st);
  return 255;
}
}  // namespace

bool Child::running() {
  if (pid_ <= 0)
    return false;
  int st = 0;
  if (::waitpid(pid_, &st, WNOHANG) != pid_)
    return true;
  exit_ = decode_status(st);
  pid_ = -1;
  return false;
}

void Child::signal(int sig) {
  if (pid_ > 0)
    ::kill(pid_, sig);
}

std::optional<int> Child::wait_for(int timeout_ms) {
  const std::int64_t end = mono_ns() + static_cast<std::int64_t>(timeout_ms) * 1'000'000;
  while (running()) {
    if (mono_ns() > end)
      return std::nullopt;
    ::usleep(10'000);
  }
  return exit_;
}

// ---- LineConn -------------------------------------------------------------------------

std::optional<LineConn> LineConn::connect(const std::string& path) {
  const int fd = ::socket(AF_UNIX, SOCK_STREAM | SOCK_CLOEXEC, 0);
  if (fd < 0)
    return std::nullopt;
  sockaddr_un a{};
  a.sun_family = AF_UNIX;
  if (path.size() >= sizeof(a.sun_path)) {
    ::close(fd);
    errno = ENAMETOOLONG;
    return std::nullopt;
  }
  std::memcpy(a.sun_path, path.c_str(), path.size() + 1);
  if (::connect(fd, reinterpret_cast<const sockaddr*>(&a), sizeof(a)) != 0) {
    const int e = errno;
    ::close(fd);
    errno = e;
    return std::nullopt;
  }
  return LineConn(fd);
}

LineConn::LineConn(LineConn&& o) noexcept : fd_(o.fd_), buf_(std::move(o.buf_)) {
  o.fd_ = -1;
}

LineConn::~LineConn() {
  if (fd_ >= 0)
    ::close(fd_);
}

bool LineConn::send(std::string_view text) {
  std::size_t done = 0;
  while (done < text.size()) {
    const ssize_t w = ::send(fd_, text.data() + done, text.size() - done, MSG_NOSIGNAL);
    if (w < 0 && errno == EINTR)
      continue;
    if (w <= 0)
      return false;
    done += static_cast<std::size_t>(w);
  }
  return true;
}

std::optional<std::string> LineConn::read_line(std::int64_t deadline_ns) {
  for (;;) {
    if (const auto nl = buf_.find('\n'); nl != std::string::npos) {
      std::string line = buf_.substr(0, nl);
      buf_.erase(0, nl + 1);
      return line;
    }
    const std::int64_t left_ms = (deadline_ns - mono_ns()) / 1'000'000;
    if (left_ms <= 0)
      return std::nullopt;
    pollfd p{fd_, POLLIN, 0};
    const int r = ::poll(&p, 1, static_cast<int>(left_ms));
    if (r < 0 && errno == EINTR)
      continue;
    if (r <= 0)
      return std::nullopt;
    char tmp[65536];
    const ssize_t n = ::recv(fd_, tmp, sizeof(tmp), 0);
    if (n < 0 && errno == EINTR)
      continue;
    if (n <= 0)
      return std::nullopt;  // closed
    buf_.append(tmp, static_cast<std::size_t>(n));
  }
}

int LineConn::release(std::string& pending) {
  pending = std::move(buf_);
  buf_.clear();
  const int fd = fd_;
  fd_ = -1;
  fcntl(fd, F_SETFL, fcntl(fd, F_GETFL) | O_NONBLOCK);
  return fd;
}

// ---- /proc ----------------------------------------------------------------------------

CpuTimes read_cpu(pid_t pid) {
  CpuTimes c;
  std::ifstream in("/proc/" + std::to_string(pid) + "/stat");
  std::string text((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  // The command name (field 2) is in parentheses and may hold spaces: count from the last ')'.
  const auto close = text.rfind(')');
  if (close == std::string::npos)
    return c;
  std::istringstream fields(text.substr(close + 1));
  std::string f;
  unsigned long long utime = 0, stime = 0;
  for (int i = 3; i <= 15 && (fields >> f); ++i) {  // field 3 is the state
    if (i == 14)
      utime = std::stoull(f);
    if (i == 15)
      stime = std::stoull(f);
  }
  const double tick = static_cast<double>(sysconf(_SC_CLK_TCK));
  c.user_s = static_cast<double>(utime) / tick;
  c.system_s = static_cast<double>(stime) / tick;
  c.ok = true;
  return c;
}

long status_kb(pid_t pid, const std::string& key) {
  std::ifstream in("/proc/" + std::to_string(pid) + "/status");
  std::string line;
  while (std::getline(in, line)) {
    if (line.rfind(key + ":", 0) == 0)
      return std::strtol(line.c_str() + key.size() + 1, nullptr, 10);
  }
  return -1;
}

FsKind fs_kind(const std::filesystem::path& p) {
  struct statfs s {};
  FsKind k;
  if (::statfs(p.c_str(), &s) != 0) {
    k.type = "unknown";
    return k;
  }
  const auto magic = static_cast<unsigned long>(s.f_type);
  switch (magic) {
    case TMPFS_MAGIC:
      k.type = "tmpfs";
      k.memory = true;
      break;
    case RAMFS_MAGIC:
      k.type = "ramfs";
      k.memory = true;
      break;
    case EXT4_SUPER_MAGIC:  // also ext2 / ext3
      k.type = "ext4";
      break;
    case BTRFS_SUPER_MAGIC:
      k.type = "btrfs";
      break;
    case XFS_SUPER_MAGIC:
      k.type = "xfs";
      break;
    case OVERLAYFS_SUPER_MAGIC:
      k.type = "overlay";
      break;
    default: {
      char hex[32];
      std::snprintf(hex, sizeof(hex), "0x%lx", magic);
      k.type = hex;
    }
  }
  return k;
}

}  // namespace gaitd::load
