// Issue 7, load: gaitd with four simulated feet (two subjects) at an accelerated pace and
// 205 clients on its socket:
//   180 healthy watchers (every tenth also streams attitude at 10 Hz, like a live display),
//    10 stalled flooders: attitude at the highest rate, never read (the drop limit),
//    10 stalled talkers: pipeline requests, never read (the hard limit on replies),
//     5 slow readers: attitude at 20 Hz (at 10x), stop reading for 4 s, then read again:
//       they lose ATT (dropped first) but no stride.
// Checked: every healthy client receives every stride the store holds from its subscription
// on (in practice all of them), in order, exactly as stored, and no DROPPED; the slow readers get
// DROPPED notices that add up and stay connected; every stalled client is disconnected, the
// flooders for the drop limit and the talkers for the hard queue limit; gaitd's resident set size
// stays bounded.
//
// CI runs 8 s of wall time at 10x (80 s of walking, about 240 strides; under ASan 10 s at 4x).
// A longer run, by hand (docs/security.md has the figures):
//   GAITD_LOAD_SECONDS=300 ctest -R Load --output-on-failure -V
// (GAITD_LOAD_SPEED changes the pace.) The figures are printed at the end.
#include <fcntl.h>
#include <poll.h>
#include <signal.h>
#include <spawn.h>
#include <sys/resource.h>
#include <sys/socket.h>
#include <sys/un.h>
#include <sys/wait.h>
#include <unistd.h>

#include <gtest/gtest.h>

#include <algorithm>
#include <cerrno>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <fstream>
#include <functional>
#include <map>
#include <optional>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include "gaitd_client.hpp"
#include "store.hpp"

namespace gaitd::testing {
namespace {

using namespace std::chrono_literals;

double env_number(const char* name, double fallback) {
  const char* v = std::getenv(name);
  if (v == nullptr || *v == '\0')
    return fallback;
  char* end = nullptr;
  const double d = std::strtod(v, &end);
  return end != v && d > 0 ? d : fallback;
}

std::string read_text(const std::string& path) {
  std::ifstream in(path);
  return {std::istreambuf_iterator<char>(in), {}};
}

// kB from a "Key:   123 kB" line of /proc/<pid>/status; -1 when missing.
long status_kb(pid_t pid, const std::string& key) {
  std::ifstream in("/proc/" + std::to_string(pid) + "/status");
  std::string line;
  while (std::getline(in, line)) {
    if (line.rfind(key + ":", 0) == 0)
      return std::strtol(line.c_str() + key.size() + 1, nullptr, 10);
  }
  return -1;
}

#if defined(__SANITIZE_ADDRESS__)
constexpr bool kAsan = true;
#else
constexpr bool kAsan = false;
#endif

// gaitd as a child with its log in a file. Under ASan (gaitd is built as this test is) its
// quarantine of freed memory is capped at 8 MiB so that RSS shows gaitd's own memory, not
// 256 MiB of ASan's bookkeeping.
class Gaitd {
 public:
  Gaitd(const std::string& config_path, const std::string& log_path) : log_(log_path) {
    posix_spawn_file_actions_t fa;
    posix_spawn_file_actions_init(&fa);
    posix_spawn_file_actions_addopen(&fa, 1, log_.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
    posix_spawn_file_actions_adddup2(&fa, 1, 2);
    std::vector<std::string> env;
    std::string asan = "ASAN_OPTIONS=quarantine_size_mb=8";
    for (char** e = environ; *e != nullptr; ++e) {
      if (std::strncmp(*e, "ASAN_OPTIONS=", 13) == 0)
        asan = std::string(*e) + ":quarantine_size_mb=8";
      else
        env.emplace_back(*e);
    }
    env.push_back(asan);
    std::vector<char*> envp;
    for (std::string& e : env)
      envp.push_back(e.data());
    envp.push_back(nullptr);
    std::string exe = GAITD_EXE, opt = "--config", conf = config_path;
    std::vector<char*> argv{exe.data(), opt.data(), conf.data(), nullptr};
    if (posix_spawn(&pid_, exe.c_str(), &fa, nullptr, argv.data(), envp.data()) != 0)
      pid_ = -1;
    posix_spawn_file_actions_destroy(&fa);
  }
  ~Gaitd() {
    if (pid_ > 0) {
      ::kill(pid_, SIGKILL);
      ::waitpid(pid_, nullptr, 0);
    }
  }
  Gaitd(const Gaitd&) = delete;
  Gaitd& operator=(const Gaitd&) = delete;
  pid_t pid() const { return pid_; }
  bool running() {
    int st = 0;
    return pid_ > 0 && ::waitpid(pid_, &st, WNOHANG) == 0;
  }
  void signal(int sig) {
    if (pid_ > 0)
      ::kill(pid_, sig);
  }
  int wait(std::chrono::milliseconds timeout) {  // exit status; 128: a signal; -1: timed out
    int st = 0;
    const auto end = Clock::now() + timeout;
    while (::waitpid(pid_, &st, WNOHANG) == 0) {
      if (Clock::now() > end)
        return -1;
      std::this_thread::sleep_for(10ms);
    }
    pid_ = -1;
    return WIFEXITED(st) ? WEXITSTATUS(st) : 128;
  }
  std::string log() const { return read_text(log_); }
  // The end of the log (a sanitizer report, the last disconnects), for failure messages.
  std::string log_tail(std::size_t bytes = 12000) const {
    const std::string l = log();
    return l.size() <= bytes ? l : "...\n" + l.substr(l.size() - bytes);
  }

 private:
  std::string log_;
  pid_t pid_ = -1;
};

enum class Kind { kHealthy, kFlooder, kTalker, kSlow, kMonitor };

// One client socket, non-blocking, read by the poll loop below.
struct Conn {
  Kind kind = Kind::kHealthy;
  int fd = -1;
  bool eof = false;
  std::optional<Clock::time_point> hung_up;  // stalled: when gaitd closed it
  std::string partial;
  bool paused = false;  // slow readers, for a while
  // Strides per device: hashes of the lines in arrival order, and the first index.
  std::map<std::string, std::vector<std::size_t>> stride_hash;
  std::map<std::string, std::uint64_t> first_index, last_index;
  std::uint64_t out_of_order = 0;
  std::uint64_t strides = 0, atts = 0, lines = 0, shutdowns = 0;
  std::uint64_t dropped_notices = 0, dropped_lines_sum = 0, dropped_total_last = 0;
  std::uint64_t dropped_att_sum = 0;  // of dropped_lines_sum, ATT objects (DROPPED "att")
  std::uint64_t dropped_inconsistent = 0;
  std::vector<std::string> errors;
  std::string status;       // the last STATUS object
  double watch_unix_s = 0;  // when its WATCH reply arrived (gaitd had applied it by then)
};

double unix_now() {
  return std::chrono::duration<double>(std::chrono::system_clock::now().time_since_epoch()).count();
}

int connect_unix(const std::string& path) {
  const int fd = ::socket(AF_UNIX, SOCK_STREAM | SOCK_CLOEXEC, 0);
  if (fd < 0)
    return -1;
  sockaddr_un a{};
  a.sun_family = AF_UNIX;
  std::strncpy(a.sun_path, path.c_str(), sizeof(a.sun_path) - 1);
  for (int i = 0; i < 500; ++i) {  // gaitd may still be starting: up to 10 s
    if (::connect(fd, reinterpret_cast<sockaddr*>(&a), sizeof(a)) == 0) {
      ::fcntl(fd, F_SETFL, ::fcntl(fd, F_GETFL) | O_NONBLOCK);
      return fd;
    }
    if (errno != ENOENT && errno != ECONNREFUSED && errno != EAGAIN)
      break;
    std::this_thread::sleep_for(20ms);
  }
  ::close(fd);
  return -1;
}

bool send_all(int fd, const std::string& text) {
  std::size_t off = 0;
  for (int spins = 0; off < text.size() && spins < 1000; ++spins) {
    const ssize_t n = ::send(fd, text.data() + off, text.size() - off, MSG_NOSIGNAL);
    if (n > 0) {
      off += static_cast<std::size_t>(n);
    } else if (n < 0 && errno == EAGAIN) {
      std::this_thread::sleep_for(1ms);
    } else {
      return false;
    }
  }
  return off == text.size();
}

// A number after `"key":` in a line, or nothing.
std::optional<std::uint64_t> field_u64(std::string_view line, std::string_view key) {
  const std::string k = "\"" + std::string(key) + "\":";
  const auto at = line.find(k);
  if (at == std::string_view::npos)
    return std::nullopt;
  return std::strtoull(line.data() + at + k.size(), nullptr, 10);
}

std::string field_string(std::string_view line, std::string_view key) {
  const std::string k = "\"" + std::string(key) + "\":\"";
  const auto at = line.find(k);
  if (at == std::string_view::npos)
    return {};
  const auto end = line.find('"', at + k.size());
  return std::string(line.substr(at + k.size(), end - at - k.size()));
}

void handle_line(Conn& c, std::string_view line) {
  ++c.lines;
  if (line.rfind("{\"class\":\"ATT\"", 0) == 0) {
    ++c.atts;
    return;
  }
  if (line.rfind("{\"class\":\"STRIDE\"", 0) == 0) {
    ++c.strides;
    const std::string dev = field_string(line, "device");
    const auto idx = field_u64(line, "index");
    if (dev.empty() || !idx) {
      c.errors.push_back("bad STRIDE: " + std::string(line.substr(0, 120)));
      return;
    }
    auto& list = c.stride_hash[dev];
    if (list.empty())
      c.first_index[dev] = *idx;
    else if (*idx != c.last_index[dev] + 1)
      ++c.out_of_order;
    c.last_index[dev] = *idx;
    list.push_back(std::hash<std::string_view>{}(line));
    return;
  }
  if (line.rfind("{\"class\":\"DROPPED\"", 0) == 0) {
    ++c.dropped_notices;
    const auto lines = field_u64(line, "lines").value_or(0);
    const auto total = field_u64(line, "total").value_or(0);
    c.dropped_lines_sum += lines;
    c.dropped_att_sum += field_u64(line, "att").value_or(0);
    if (lines == 0 || total != c.dropped_lines_sum)
      ++c.dropped_inconsistent;
    c.dropped_total_last = total;
    return;
  }
  if (line.rfind("{\"class\":\"SHUTDOWN\"", 0) == 0) {
    ++c.shutdowns;
    return;
  }
  if (line.rfind("{\"class\":\"STATUS\"", 0) == 0)
    c.status = line;
  if (line.rfind("{\"class\":\"WATCH\"", 0) == 0 && c.watch_unix_s == 0)
    c.watch_unix_s = unix_now();
  if (line.rfind("{\"class\":\"ERROR\"", 0) == 0)
    c.errors.push_back(std::string(line));
}

// Reads what is there; false at the end of the stream.
bool read_some(Conn& c) {
  char buf[65536];
  while (true) {
    const ssize_t n = ::recv(c.fd, buf, sizeof buf, 0);
    if (n > 0) {
      c.partial.append(buf, static_cast<std::size_t>(n));
      std::size_t start = 0;
      for (std::size_t nl; (nl = c.partial.find('\n', start)) != std::string::npos;
           start = nl + 1) {
        handle_line(c, std::string_view(c.partial).substr(start, nl - start));
      }
      c.partial.erase(0, start);
      continue;
    }
    if (n < 0 && errno == EINTR)
      continue;
    if (n < 0 && errno == EAGAIN)
      return true;
    c.eof = true;
    return false;
  }
}

struct RssSample {
  double t_s;
  long rss_kb;
};

TEST(Load, TwoHundredWatchersTwentyStalledEveryStrideDeliveredMemoryBounded) {
  const double seconds = env_number("GAITD_LOAD_SECONDS", kAsan ? 10.0 : 8.0);
  // Under ASan gaitd runs several times slower: 4x instead of 10x keeps it ahead of the
  // samples on a shared 2-core machine (the figures are for the 10x run without ASan).
  const double speed = env_number("GAITD_LOAD_SPEED", kAsan ? 4.0 : 10.0);
  constexpr int kHealthy = 180, kFlooders = 10, kTalkers = 10, kSlow = 5;
  constexpr std::size_t kQueueBytes = 256 * 1024;  // the default
  constexpr std::uint64_t kDropLimit = 3000;
  constexpr double kSlowPauseS = 4.0;
  const std::vector<std::pair<std::string, double>> feet = {
      {"s1_left", 0.0}, {"s1_right", 0.66}, {"s2_left", 0.2}, {"s2_right", 0.86}};

  // 205 client sockets here, as many in gaitd (which inherits the limit).
  rlimit nofile{};
  ASSERT_EQ(::getrlimit(RLIMIT_NOFILE, &nofile), 0);
  if (nofile.rlim_cur < 1024) {
    nofile.rlim_cur = std::min<rlim_t>(nofile.rlim_max, 4096);
    ASSERT_EQ(::setrlimit(RLIMIT_NOFILE, &nofile), 0);
  }
  ASSERT_GE(nofile.rlim_cur, 512u) << "RLIMIT_NOFILE too low for 205 clients";

  TempDir dir;
  const std::string sock = dir / "gaitd.sock";
  std::ostringstream cfg;
  cfg << "[daemon]\nsocket = \"" << sock << "\"\nstore = \"" << dir / "gaitd.db"
      << "\"\nlog_level = \"info\"\n"
      << "max_clients = 512\n"  // the default 256 would do; explicit, as a lab would set it
      << "client_queue_bytes = " << kQueueBytes << "\nclient_drop_limit = " << kDropLimit
      << "\nwatch_rate_max_hz = 100\n\n";
  for (const auto& [name, phase] : feet) {
    cfg << "[[sensor]]\nname = \"" << name << "\"\ntransport = \"sim\"\nspeed = " << speed
        << "\n[sensor.sim]\nphase_offset_s = " << phase << "\n\n";
  }
  write_file(dir / "gaitd.toml", cfg.str());
  Gaitd g(dir / "gaitd.toml", dir / "gaitd.log");
  ASSERT_GT(g.pid(), 0);

  std::vector<Conn> conns;
  conns.reserve(kHealthy + kFlooders + kTalkers + kSlow + 1);
  auto add = [&](Kind kind) -> Conn& {
    Conn c;
    c.kind = kind;
    c.fd = connect_unix(sock);
    conns.push_back(std::move(c));
    return conns.back();
  };
  Conn& monitor = add(Kind::kMonitor);
  ASSERT_GE(monitor.fd, 0) << g.log_tail();
  // Wait for VERSION: gaitd is up; its RSS before any load.
  {
    const auto end = Clock::now() + 10s;
    while (monitor.lines == 0 && Clock::now() < end && read_some(monitor))
      std::this_thread::sleep_for(10ms);
    ASSERT_EQ(monitor.lines, 1u) << g.log_tail();
  }
  const long rss_start = status_kb(g.pid(), "VmRSS");
  const auto t0 = Clock::now();

  for (int i = 0; i < kHealthy; ++i) {
    Conn& c = add(Kind::kHealthy);
    ASSERT_GE(c.fd, 0) << "client " << i;
    ASSERT_TRUE(send_all(c.fd, i % 10 == 0
                                   ? "?WATCH={\"enable\":true,\"attitude\":true,\"rate\":10};\n"
                                   : "?WATCH={\"enable\":true};\n"));
  }
  for (int i = 0; i < kSlow; ++i) {
    Conn& c = add(Kind::kSlow);
    ASSERT_GE(c.fd, 0);
    c.paused = true;
    // About 800 ATT lines a second over the four feet, whatever the pace.
    ASSERT_TRUE(send_all(c.fd, "?WATCH={\"enable\":true,\"attitude\":true,\"rate\":" +
                                   std::to_string(200.0 / speed) + "};\n"));
  }
  for (int i = 0; i < kFlooders; ++i) {
    Conn& c = add(Kind::kFlooder);
    ASSERT_GE(c.fd, 0);
    ASSERT_TRUE(send_all(c.fd, "?WATCH={\"enable\":true,\"attitude\":true,\"rate\":1000};\n"));
  }
  std::string requests;
  for (int i = 0; i < 2000; ++i)
    requests += "?DEVICES;\n";
  for (int i = 0; i < kTalkers; ++i) {
    Conn& c = add(Kind::kTalker);
    ASSERT_GE(c.fd, 0);
    ASSERT_TRUE(send_all(c.fd, "?WATCH={\"enable\":true};\n" + requests));
  }
  const double connect_s = std::chrono::duration<double>(Clock::now() - t0).count();

  // The run: read healthy and slow clients; watch the stalled ones for their hang-up only.
  std::vector<RssSample> rss;
  auto sample_rss = [&] {
    rss.push_back(
        {std::chrono::duration<double>(Clock::now() - t0).count(), status_kb(g.pid(), "VmRSS")});
  };
  sample_rss();
  std::optional<double> all_stalled_gone_s;
  long rss_steady = -1;  // once every stalled client is gone
  auto next_sample = Clock::now() + 250ms;
  auto poll_round = [&](int timeout_ms) {
    std::vector<pollfd> pfds;
    std::vector<std::size_t> which;
    const double now_s = std::chrono::duration<double>(Clock::now() - t0).count();
    for (std::size_t i = 0; i < conns.size(); ++i) {
      Conn& c = conns[i];
      if (c.fd < 0 || c.eof)
        continue;
      if (c.kind == Kind::kSlow && c.paused && now_s >= kSlowPauseS)
        c.paused = false;
      const bool stalled = c.kind == Kind::kFlooder || c.kind == Kind::kTalker || c.paused;
      // Stalled: POLLIN not asked for; the hang-up is reported anyway (POLLHUP / POLLRDHUP).
      pfds.push_back({c.fd, static_cast<short>(stalled ? POLLRDHUP : POLLIN), 0});
      which.push_back(i);
    }
    if (pfds.empty())
      return false;
    ::poll(pfds.data(), pfds.size(), timeout_ms);
    for (std::size_t k = 0; k < pfds.size(); ++k) {
      Conn& c = conns[which[k]];
      if (pfds[k].revents == 0)
        continue;
      if (c.kind == Kind::kFlooder || c.kind == Kind::kTalker) {
        if (pfds[k].revents & (POLLHUP | POLLRDHUP | POLLERR)) {
          c.hung_up = Clock::now();
          c.eof = true;
          ::close(c.fd);
          c.fd = -1;
        }
        continue;
      }
      if (c.paused) {
        if (pfds[k].revents & (POLLHUP | POLLERR))
          c.eof = true;  // disconnected while paused: counted below
        continue;
      }
      read_some(c);
    }
    return true;
  };

  const auto run_end = t0 + std::chrono::duration<double>(seconds);
  // The monitor asks for the status every 5 s, as a lab's monitoring display would (a client
  // that neither watches nor asks is closed after client_idle_timeout_s, 60 s).
  auto next_status = Clock::now() + 5s;
  while (Clock::now() < run_end) {
    poll_round(50);
    if (Clock::now() >= next_status) {
      ASSERT_TRUE(send_all(conns[0].fd, "?STATUS;\n")) << "the monitor was disconnected";
      next_status += 5s;
    }
    if (Clock::now() >= next_sample) {
      sample_rss();
      next_sample += 250ms;
    }
    if (!all_stalled_gone_s) {
      const bool gone = std::all_of(conns.begin(), conns.end(), [](const Conn& c) {
        return (c.kind != Kind::kFlooder && c.kind != Kind::kTalker) || c.hung_up;
      });
      if (gone) {
        all_stalled_gone_s = std::chrono::duration<double>(Clock::now() - t0).count();
        rss_steady = status_kb(g.pid(), "VmRSS");
      }
    }
  }
  ASSERT_TRUE(g.running()) << g.log_tail();
  // Who is still connected, from gaitd: the monitor, the healthy and the slow clients.
  conns[0].status.clear();
  ASSERT_TRUE(send_all(conns[0].fd, "?STATUS;\n"));
  {
    const auto end = Clock::now() + 10s;
    while (Clock::now() < end && conns[0].status.empty())
      poll_round(50);
  }
  const std::string status = conns[0].status;
  const long rss_end = status_kb(g.pid(), "VmRSS");
  const long hwm_end = status_kb(g.pid(), "VmHWM");
  const long threads = status_kb(g.pid(), "Threads");  // a count, not kB
  std::size_t fds_open = 0;
  for ([[maybe_unused]] const auto& e :
       std::filesystem::directory_iterator("/proc/" + std::to_string(g.pid()) + "/fd"))
    ++fds_open;
  const std::string log_before_stop = g.log();

  // Stop: the last strides (the estimators' finish), then SHUTDOWN and the end of stream.
  g.signal(SIGTERM);
  {
    const auto end = Clock::now() + 20s;
    while (Clock::now() < end) {
      const bool open = std::any_of(conns.begin(), conns.end(), [](const Conn& c) {
        return c.fd >= 0 && !c.eof && (c.kind == Kind::kHealthy || c.kind == Kind::kSlow);
      });
      if (!open)
        break;
      poll_round(50);
    }
  }
  // 0: a clean stop. (Any sanitizer report from gaitd also ends it with 1.)
  const int exit_status = g.wait(15s);
  EXPECT_EQ(exit_status, 0) << g.log_tail();
  for (Conn& c : conns) {
    if (c.fd >= 0)
      ::close(c.fd);
    c.fd = -1;
  }

  // The store: every stride of the session, per device.
  std::map<std::string, std::vector<std::size_t>> stored;
  std::map<std::string, std::vector<double>> stored_time;  // time_unix_s, by index
  std::map<std::string, std::uint64_t> stored_first;
  bool stored_contiguous = true;
  {
    daemon::Store store(dir / "gaitd.db");
    for (const auto& [name, phase] : feet) {
      std::uint64_t since = 0;
      bool more = true;
      while (more) {
        const auto page = store.strides(name, since, 1000, &more);
        for (const auto& s : page) {
          if (stored[name].empty())
            stored_first[name] = s.index;
          stored_contiguous = stored_contiguous && s.index == stored[name].size();
          stored[name].push_back(std::hash<std::string_view>{}(s.json));
          stored_time[name].push_back(s.time_unix_s);
          since = s.index + 1;
        }
        if (page.empty())
          break;
      }
    }
  }
  std::size_t stored_total = 0;
  for (const auto& [name, list] : stored)
    stored_total += list.size();

  // ---- figures ----
  const std::string log = g.log();
  // "disconnected: not reading, N lines dropped" (drop limit) and "disconnected: not reading,
  // B bytes queued, M lines dropped" (hard limit). (No std::regex: GCC 12's -O1 + ASan warns
  // inside it.)
  std::vector<std::uint64_t> drop_limit_drops, hard_bytes, hard_drops;
  const std::string kNotReading = "disconnected: not reading, ";
  for (std::size_t at = log.find(kNotReading); at != std::string::npos;
       at = log.find(kNotReading, at + 1)) {
    const std::string_view rest = std::string_view(log).substr(at + kNotReading.size());
    char* end = nullptr;
    const std::uint64_t first = std::strtoull(rest.data(), &end, 10);
    const std::string_view after(end, static_cast<std::size_t>(rest.data() + rest.size() - end));
    if (after.rfind(" lines dropped", 0) == 0) {
      drop_limit_drops.push_back(first);
    } else if (after.rfind(" bytes queued, ", 0) == 0) {
      hard_bytes.push_back(first);
      hard_drops.push_back(std::strtoull(after.data() + 15, nullptr, 10));
    }
  }
  double flood_gone_max = 0, talk_gone_max = 0;
  std::uint64_t min_healthy = ~0ull, max_healthy = 0, healthy_dropping = 0, healthy_dropped = 0;
  for (const Conn& c : conns) {
    const double at = c.hung_up ? std::chrono::duration<double>(*c.hung_up - t0).count() : -1;
    if (c.kind == Kind::kFlooder)
      flood_gone_max = std::max(flood_gone_max, at);
    if (c.kind == Kind::kTalker)
      talk_gone_max = std::max(talk_gone_max, at);
    if (c.kind == Kind::kHealthy) {
      min_healthy = std::min(min_healthy, c.strides);
      max_healthy = std::max(max_healthy, c.strides);
      healthy_dropping += c.dropped_notices > 0 ? 1 : 0;
      healthy_dropped += c.dropped_lines_sum;
    }
  }
  long rss_peak = 0;
  for (const auto& s : rss)
    rss_peak = std::max(rss_peak, s.rss_kb);
  std::printf(
      "\n[load] %.0f s wall at %.0fx, %zu feet; %d healthy + %d slow + %d flooders + %d talkers "
      "(+1 monitor), connected in %.2f s\n",
      seconds, speed, feet.size(), kHealthy, kSlow, kFlooders, kTalkers, connect_s);
  std::printf(
      "[load] strides stored: %zu; per healthy client received: min %llu, max %llu; healthy "
      "clients with DROPPED: %llu (%llu lines)\n",
      stored_total, static_cast<unsigned long long>(min_healthy),
      static_cast<unsigned long long>(max_healthy),
      static_cast<unsigned long long>(healthy_dropping),
      static_cast<unsigned long long>(healthy_dropped));
  for (const Conn& c : conns) {
    if (c.kind == Kind::kSlow)
      std::printf(
          "[load] slow client: %llu DROPPED notices, %llu lines dropped (%llu ATT), %llu strides, "
          "%llu ATT\n",
          static_cast<unsigned long long>(c.dropped_notices),
          static_cast<unsigned long long>(c.dropped_lines_sum),
          static_cast<unsigned long long>(c.dropped_att_sum),
          static_cast<unsigned long long>(c.strides), static_cast<unsigned long long>(c.atts));
  }
  std::printf(
      "[load] flooders disconnected (drop limit %llu): %zu, dropped lines each: %s; last at "
      "%.2f s\n",
      static_cast<unsigned long long>(kDropLimit), drop_limit_drops.size(),
      drop_limit_drops.empty() ? "-" : std::to_string(drop_limit_drops[0]).c_str(), flood_gone_max);
  std::printf(
      "[load] talkers disconnected (hard limit): %zu, bytes queued %llu..%llu, stream lines "
      "dropped %llu..%llu; last at %.2f s\n",
      hard_bytes.size(),
      static_cast<unsigned long long>(
          hard_bytes.empty() ? 0 : *std::min_element(hard_bytes.begin(), hard_bytes.end())),
      static_cast<unsigned long long>(
          hard_bytes.empty() ? 0 : *std::max_element(hard_bytes.begin(), hard_bytes.end())),
      static_cast<unsigned long long>(
          hard_drops.empty() ? 0 : *std::min_element(hard_drops.begin(), hard_drops.end())),
      static_cast<unsigned long long>(
          hard_drops.empty() ? 0 : *std::max_element(hard_drops.begin(), hard_drops.end())),
      talk_gone_max);
  std::printf(
      "[load] gaitd VmRSS: start %ld kB, peak %ld kB, after the stalled left %ld kB "
      "(%.2f s), end %ld kB; VmHWM %ld kB; %ld threads, %zu fds%s\n",
      rss_start, rss_peak, rss_steady, all_stalled_gone_s.value_or(-1), rss_end, hwm_end, threads,
      fds_open, kAsan ? " (ASan build)" : "");
  ::testing::Test::RecordProperty("strides_stored", static_cast<int>(stored_total));
  ::testing::Test::RecordProperty("rss_start_kb", static_cast<int>(rss_start));
  ::testing::Test::RecordProperty("rss_peak_kb", static_cast<int>(rss_peak));
  ::testing::Test::RecordProperty("rss_end_kb", static_cast<int>(rss_end));
  ::testing::Test::RecordProperty("hwm_kb", static_cast<int>(hwm_end));

  // ---- checks ----
  // The walk produced strides on every foot: about seconds * speed / 1.32 s each.
  const double expected_per_foot = seconds * speed / 1.32;
  ASSERT_EQ(stored.size(), feet.size());
  for (const auto& [name, list] : stored) {
    EXPECT_GE(static_cast<double>(list.size()), 0.8 * expected_per_foot - 2) << name;
    EXPECT_EQ(stored_first[name], 0u) << name;
  }
  // Healthy clients: every stored stride computed after gaitd applied the client's WATCH
  // (all of them, bar the first few for the clients subscribed last), exactly as stored, in
  // order, up to the last; nothing dropped. (Counted over all clients, one failure line per
  // kind.)
  EXPECT_TRUE(stored_contiguous) << "the store's stride indices have gaps";
  std::uint64_t late_subscribed = 0;
  // Whether c has every stored stride of every foot from its subscription on, as stored.
  auto has_every_stride = [&](const Conn& c) {
    bool all = c.watch_unix_s > 0 && c.stride_hash.size() == stored.size();
    for (const auto& [name, list] : stored) {
      const auto it = c.stride_hash.find(name);
      if (it == c.stride_hash.end()) {
        all = false;
        continue;
      }
      const std::uint64_t first = c.first_index.at(name);
      // The first stride computed after the client's WATCH reply arrived: it must have it.
      const auto& times = stored_time[name];
      const std::size_t due =
          std::upper_bound(times.begin(), times.end(), c.watch_unix_s) - times.begin();
      late_subscribed += first > 0 ? 1 : 0;
      const bool suffix =
          first <= due && first + it->second.size() == list.size() &&
          std::equal(it->second.begin(), it->second.end(), list.begin() + static_cast<long>(first));
      all = all && suffix;
    }
    return all;
  };
  int healthy_checked = 0, not_all = 0, disordered = 0, dropping = 0, no_shutdown = 0, errs = 0;
  std::uint64_t fewest = ~0ull;
  for (const Conn& c : conns) {
    if (c.kind != Kind::kHealthy)
      continue;
    ++healthy_checked;
    not_all += has_every_stride(c) ? 0 : 1;
    fewest = std::min(fewest, c.strides);
    disordered += c.out_of_order > 0 ? 1 : 0;
    dropping += c.dropped_notices > 0 ? 1 : 0;
    no_shutdown += c.shutdowns != 1 ? 1 : 0;
    errs += c.errors.empty() ? 0 : 1;
  }
  std::printf(
      "[load] healthy (client, device) pairs whose first stride was not index 0 (watch "
      "applied after it): %llu\n",
      static_cast<unsigned long long>(late_subscribed));
  EXPECT_EQ(healthy_checked, kHealthy);
  EXPECT_EQ(not_all, 0) << "healthy clients without every stored stride (fewest: " << fewest
                        << " of " << stored_total << ")";
  EXPECT_EQ(disordered, 0) << "healthy clients with strides out of order";
  EXPECT_EQ(dropping, 0) << "healthy clients that got DROPPED";
  EXPECT_EQ(no_shutdown, 0) << "healthy clients without SHUTDOWN at the end";
  EXPECT_EQ(errs, 0) << "healthy clients that got ERROR";
  // Slow readers: DROPPED notices that add up, and still connected at the end (SHUTDOWN).
  // ATT is dropped first (past half the queue): all they missed was ATT, never a stride.
  for (const Conn& c : conns) {
    if (c.kind != Kind::kSlow)
      continue;
    EXPECT_GE(c.dropped_notices, 1u);
    EXPECT_GT(c.dropped_lines_sum, 0u);
    EXPECT_LT(c.dropped_lines_sum, kDropLimit);
    EXPECT_EQ(c.dropped_att_sum, c.dropped_lines_sum) << "a slow client lost more than ATT";
    EXPECT_TRUE(has_every_stride(c)) << "a slow client lost strides";
    EXPECT_EQ(c.out_of_order, 0u);
    EXPECT_EQ(c.dropped_inconsistent, 0u);
    EXPECT_EQ(c.shutdowns, 1u) << "a slow client was disconnected";
    EXPECT_GT(c.strides, 0u);
  }
  // Stalled clients: all gone, the flooders for the drop limit (after exactly limit + 1 lines
  // missed in a row), the talkers for the hard limit on the reply queue.
  EXPECT_TRUE(all_stalled_gone_s.has_value()) << "stalled clients still connected at the end";
  EXPECT_EQ(drop_limit_drops.size(), static_cast<std::size_t>(kFlooders)) << log_before_stop;
  for (std::uint64_t d : drop_limit_drops)
    EXPECT_EQ(d, kDropLimit + 1);
  EXPECT_EQ(hard_bytes.size(), static_cast<std::size_t>(kTalkers)) << log_before_stop;
  const std::size_t hard_limit = std::max<std::size_t>(4 * kQueueBytes, 1 << 20);
  for (std::uint64_t b : hard_bytes) {
    EXPECT_LE(b, hard_limit);
    EXPECT_GT(b, hard_limit - 4096);  // it went up to the limit: one more reply did not fit
  }
  // gaitd's answer: the monitor + healthy + slow clients.
  EXPECT_NE(status.find("\"clients\":" + std::to_string(1 + kHealthy + kSlow) + ","),
            std::string::npos)
      << status.substr(0, 200);
  // Memory: per client an 8 KiB read buffer and its queue, at most 256 KiB of stream lines
  // (STRIDE lines are one buffer shared by all clients; ATT lines are copied per client) or
  // 1 MiB of replies (a talker): for the 18 ATT watchers, 15 slow/flooding clients and a
  // talker at a time about 12 MiB over the start; 48 MiB is the bound, and no growth once
  // the stalled clients are gone (+ ASan's 8 MiB quarantine and shadow).
  const long slack_kb = kAsan ? 32 * 1024 : 0;
  EXPECT_LT(std::max(hwm_end, rss_peak) - rss_start, 48 * 1024 + slack_kb);
  if (rss_steady > 0) {
    EXPECT_LT(rss_end - rss_steady, 8 * 1024 + slack_kb / 2);
  }
}

}  // namespace
}  // namespace gaitd::testing
