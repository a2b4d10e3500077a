// gaitd-load: gaitd under load on the host path (issue 8). Many simulated foot units, each on
// its own pseudo-terminal in gaitd's native UART v1 frame at real-time pacing, and many
// watching clients on gaitd's socket; measured over an interval after a warm-up:
//   - frames and samples gaitd received against those written (goal: none lost);
//   - gaitd's CPU time (utime + stime of /proc/PID/stat) as a share of one core;
//   - gaitd's VmRSS and VmHWM (/proc/PID/status);
//   - the STRIDE latency: from the return of the write() of the frame whose sample completes
//     a stride to each client's receipt of that STRIDE line (CLOCK_MONOTONIC), p50/p99/max
//     over every (client, stride) pair. The completing sample is found by running gaitd's
//     own chain (decoder, calibrator, estimator with the settings gaitd derives from the same
//     configuration file) on the same bytes inside this tool;
//   - with --io-floor, the CPU share of a bare reader of the same frames beside gaitd (the
//     floor of any reader on this host).
// `gaitd-load --help` lists the options; --check makes every loss an exit status of 1.
#include <signal.h>
#include <time.h>
#include <unistd.h>

#include <fcntl.h>
#include <poll.h>
#include <sys/epoll.h>
#include <sys/socket.h>
#include <termios.h>
#include <CLI/CLI.hpp>
#include <algorithm>
#include <atomic>
#include <cerrno>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <memory>
#include <nlohmann/json.hpp>
#include <optional>
#include <random>
#include <sstream>
#include <string>
#include <string_view>
#include <thread>
#include <unordered_map>
#include <vector>

#include "config.hpp"
#include "gaitd/proto/errors.hpp"
#include "gaitd_load_io.hpp"
#include "gaitd_load_sim.hpp"

#ifndef GAITD_EXE
#define GAITD_EXE "gaitd"
#endif

namespace gaitd::load {
namespace {

namespace fs = std::filesystem;
using Json = nlohmann::json;

volatile sig_atomic_t g_signalled = 0;
extern "C" void on_signal(int) {
  g_signalled = 1;
}

struct Options {
  std::string gaitd = GAITD_EXE;
  std::size_t sensors = 16;
  double rate_hz = 250.0;
  std::size_t clients = 50;
  double seconds = 30.0;
  double warmup_s = 3.0;
  std::string store_dir;  // "" = inside the temporary folder
  std::string json_file;
  std::uint64_t seed = 1;
  bool aligned = false;  // every unit samples at the same instants (else staggered)
  bool no_early = false;  // the clients watch without EARLY objects (?WATCH "early":false)
  bool check = false;
  bool keep = false;
  std::size_t fault_skip = 0;  // > 0: unit 0's every Nth frame is not written (tests --check)
  bool io_floor = false;       // every frame also to a bare reader beside gaitd (the I/O floor)
};

class Failure : public std::runtime_error {
  using std::runtime_error::runtime_error;
};

// A folder removed on destruction (unless kept).
struct TempDir {
  fs::path path;
  bool keep = false;
  explicit TempDir(const fs::path& parent) {
    std::random_device rd;
    for (int i = 0; i < 100 && path.empty(); ++i) {
      const fs::path p = parent / ("gaitd-load-" + std::to_string(::getpid()) + "-" +
                                   std::to_string(rd() % 1000000));
      if (fs::create_directory(p))
        path = p;
    }
    if (path.empty())
      throw Failure("cannot create a folder in " + parent.string());
  }
  ~TempDir() {
    std::error_code ec;
    if (!keep && !path.empty())
      fs::remove_all(path, ec);
  }
  TempDir(const TempDir&) = delete;
  TempDir& operator=(const TempDir&) = delete;
};

std::string toml_string(const std::string& s) {
  std::string out = "\"";
  for (const char c : s) {
    if (c == '"' || c == '\\')
      out += '\\';
    out += c;
  }
  return out + "\"";
}

std::string number(double v) {
  char b[32];
  std::snprintf(b, sizeof(b), "%.17g", v);
  return b;
}

std::string log_tail(const fs::path& log, std::size_t lines) {
  std::ifstream in(log);
  std::vector<std::string> all;
  std::string l;
  while (std::getline(in, l))
    all.push_back(l);
  std::string out;
  for (std::size_t i = all.size() > lines ? all.size() - lines : 0; i < all.size(); ++i)
    out += "  gaitd: " + all[i] + "\n";
  return out;
}

// One request on a fresh connection (a long-lived idle one would hit gaitd's idle time-out);
// the first reply of class `cls`, or nothing.
std::optional<Json> query(const std::string& sock, const std::string& request,
                          const std::string& cls, int timeout_ms) {
  auto c = LineConn::connect(sock);
  if (!c || !c->send(request + "\n"))
    return std::nullopt;
  const std::int64_t end = mono_ns() + static_cast<std::int64_t>(timeout_ms) * 1'000'000;
  while (auto line = c->read_line(end)) {
    Json j = Json::parse(*line, nullptr, false);
    if (j.is_object() && j.value("class", "") == cls)
      return j;
  }
  return std::nullopt;
}

// ---- clients ----------------------------------------------------------------------------

struct Client {
  int fd = -1;
  std::string buf;
  std::vector<std::vector<std::int64_t>> got;  // [sensor][stride index]: receipt, ns; -1 none
  std::uint64_t lines = 0, dropped = 0, duplicates = 0, unexpected = 0, errors = 0;
  std::uint64_t shutdown = 0;
  bool closed = false;
  std::string first_error;
};

class Receiver {
 public:
  Receiver(std::vector<Client>& clients, const std::unordered_map<std::string, std::size_t>& ix)
      : clients_(clients), index_(ix) {}

  // Reads every client until stop; receipt times are taken when read() returns.
  void run(const std::atomic<bool>& stop) {
    std::vector<pollfd> p(clients_.size());
    for (std::size_t i = 0; i < clients_.size(); ++i) {
      p[i] = {clients_[i].fd, POLLIN, 0};
      lines_of(clients_[i], mono_ns());  // what came with the WATCH reply
    }
    std::vector<char> tmp(1 << 16);
    while (!stop.load(std::memory_order_relaxed)) {
      const int r = ::poll(p.data(), p.size(), 20);
      if (r <= 0)
        continue;
      for (std::size_t i = 0; i < p.size(); ++i) {
        if (p[i].revents == 0)
          continue;
        Client& c = clients_[i];
        for (;;) {
          const ssize_t n = ::recv(c.fd, tmp.data(), tmp.size(), 0);
          const std::int64_t t = mono_ns();
          if (n > 0) {
            c.buf.append(tmp.data(), static_cast<std::size_t>(n));
            lines_of(c, t);
            if (static_cast<std::size_t>(n) < tmp.size())
              break;
            continue;
          }
          if (n < 0 && errno == EINTR)
            continue;
          if (n == 0 || errno != EAGAIN) {  // EWOULDBLOCK is EAGAIN on Linux
            c.closed = true;
            p[i].fd = -1;  // poll ignores it from now on
          }
          break;
        }
      }
    }
  }

  std::uint64_t pairs() const { return pairs_.load(); }

 private:
  void lines_of(Client& c, std::int64_t t) {
    std::size_t start = 0;
    for (std::size_t nl; (nl = c.buf.find('\n', start)) != std::string::npos; start = nl + 1)
      line(c, std::string_view(c.buf).substr(start, nl - start), t);
    c.buf.erase(0, start);
  }

  void line(Client& c, std::string_view l, std::int64_t t) {
    ++c.lines;
    // STRIDE lines are many: device and index are found without a full parse ("class" comes
    // first, and no string field before "index" holds these keys).
    if (l.starts_with(R"({"class":"STRIDE")")) {
      const auto d = l.find(R"("device":")");
      const auto x = l.find(R"("index":)");
      if (d == std::string_view::npos || x == std::string_view::npos) {
        ++c.unexpected;
        return;
      }
      const auto d0 = d + 10, d1 = l.find('"', d0);
      const auto it = index_.find(std::string(l.substr(d0, d1 - d0)));
      const std::uint64_t k = std::strtoull(l.data() + x + 8, nullptr, 10);
      if (it == index_.end() || k >= c.got[it->second].size()) {
        ++c.unexpected;
        return;
      }
      std::int64_t& slot = c.got[it->second][k];
      if (slot >= 0) {
        ++c.duplicates;
      } else {
        slot = t;
        pairs_.fetch_add(1, std::memory_order_relaxed);
      }
      return;
    }
    // EARLY lines (one per stride too) are counted, not read.
    if (l.starts_with(R"({"class":"EARLY")"))
      return;
    const Json j = Json::parse(l, nullptr, false);
    const std::string cls = j.is_object() ? j.value("class", "") : "";
    if (cls == "DROPPED") {
      c.dropped += j.value("lines", std::uint64_t{0});
    } else if (cls == "ERROR") {
      if (c.errors++ == 0)
        c.first_error = j.value("message", "");
    } else if (cls == "SHUTDOWN") {
      ++c.shutdown;
    }
  }

  std::vector<Client>& clients_;
  const std::unordered_map<std::string, std::size_t>& index_;
  std::atomic<std::uint64_t> pairs_{0};
};

// ---- sender -----------------------------------------------------------------------------

struct SendResult {
  std::vector<std::vector<std::int64_t>> write_ns;  // [sensor][sample]: write() returned
  std::uint64_t frames = 0, frames_measured = 0;
  std::int64_t t0 = 0, t_warm = 0, t_end = 0;
  CpuTimes cpu_warm, cpu_end;
  long wakes_warm = -1, wakes_end = -1;    // the reader's voluntary context switches (main thread)
  CpuTimes floor_cpu_warm, floor_cpu_end;  // the I/O floor's reader (--io-floor)
  long floor_wakes_warm = -1, floor_wakes_end = -1;
  std::uint64_t floor_frames = 0;
  double self_cpu_warm = 0.0, self_cpu_end = 0.0;  // this tool, s
  std::int64_t max_late_ns = 0;
  std::uint64_t late_1ms = 0;  // frames written more than 1 ms after their due time
  std::string error;           // a write that failed or stalled
  bool interrupted = false;
};

double self_cpu_s() {
  timespec ts{};
  clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &ts);
  return static_cast<double>(ts.tv_sec) + static_cast<double>(ts.tv_nsec) * 1e-9;
}

// Every unit's frame k is due at t0 + (k + offset_i) / rate, offset_i = i / N (staggered: the
// units' clocks are independent) or 0 (aligned). Frames already due are written at once
// (a batch); otherwise the thread sleeps until the next due time.
// With floor_ptys, every frame is written again to the I/O floor's terminal of the same
// unit right after gaitd's.
void send_all(const std::vector<SensorWalk>& walks, std::vector<std::unique_ptr<Pty>>& ptys,
              double rate_hz, std::size_t warm_k, bool aligned, std::size_t fault_skip, pid_t gaitd,
              std::vector<std::unique_ptr<Pty>>* floor_ptys, pid_t floor_pid,
              const std::atomic<bool>& stop, SendResult& r) {
  const std::size_t n = walks.size();
  std::size_t n_k = 0;
  for (const SensorWalk& w : walks)
    n_k = std::max(n_k, w.n_samples);
  r.write_ns.assign(n, std::vector<std::int64_t>(n_k, -1));
  const double period_ns = 1e9 / rate_hz;
  r.t0 = mono_ns() + 20'000'000;  // 20 ms from now
  r.t_warm = r.t0;
  for (std::size_t k = 0; k < n_k; ++k) {
    if (stop.load(std::memory_order_relaxed) || g_signalled) {
      r.interrupted = true;
      break;
    }
    for (std::size_t i = 0; i < n; ++i) {
      if (k >= walks[i].n_samples)
        continue;
      const double offset = aligned ? 0.0 : static_cast<double>(i) / static_cast<double>(n);
      const std::int64_t due =
          r.t0 +
          static_cast<std::int64_t>(std::llround((static_cast<double>(k) + offset) * period_ns));
      std::int64_t now = mono_ns();
      if (due > now + 20'000) {  // not worth a sleep below 20 µs
        const timespec ts{static_cast<time_t>(due / 1'000'000'000),
                          static_cast<long>(due % 1'000'000'000)};
        while (clock_nanosleep(CLOCK_MONOTONIC, TIMER_ABSTIME, &ts, nullptr) == EINTR) {
        }
        now = mono_ns();
      }
      if (k == warm_k && i == 0) {  // the measured interval starts here
        r.cpu_warm = read_cpu(gaitd);
        r.wakes_warm = status_kb(gaitd, "voluntary_ctxt_switches");
        if (floor_ptys != nullptr) {
          r.floor_cpu_warm = read_cpu(floor_pid);
          r.floor_wakes_warm = status_kb(floor_pid, "voluntary_ctxt_switches");
        }
        r.self_cpu_warm = self_cpu_s();
        r.t_warm = mono_ns();
        now = r.t_warm;
      }
      const std::int64_t late = now - due;
      r.max_late_ns = std::max(r.max_late_ns, late);
      if (late > 1'000'000)
        ++r.late_1ms;
      const bool skip = fault_skip > 0 && i == 0 && k % fault_skip == fault_skip - 1;
      if (!skip && !ptys[i]->write_all(walks[i].bytes.data() + k * kFrameSize, kFrameSize, 5000)) {
        r.error = walks[i].name + ": write to " + ptys[i]->slave_name() + " failed or stalled 5 s";
        r.interrupted = true;
        break;
      }
      r.write_ns[i][k] = mono_ns();
      if (floor_ptys != nullptr) {
        if (!(*floor_ptys)[i]->write_all(walks[i].bytes.data() + k * kFrameSize, kFrameSize,
                                         5000)) {
          r.error = walks[i].name + ": write to the I/O floor's " + (*floor_ptys)[i]->slave_name() +
                    " failed or stalled 5 s";
          r.interrupted = true;
          break;
        }
        ++r.floor_frames;
      }
      ++r.frames;
      if (k >= warm_k)
        ++r.frames_measured;
    }
    if (r.interrupted)
      break;
  }
  r.t_end = mono_ns();
  r.cpu_end = read_cpu(gaitd);
  r.wakes_end = status_kb(gaitd, "voluntary_ctxt_switches");
  if (floor_ptys != nullptr) {
    r.floor_cpu_end = read_cpu(floor_pid);
    r.floor_wakes_end = status_kb(floor_pid, "voluntary_ctxt_switches");
  }
  r.self_cpu_end = self_cpu_s();
}

// ---- the I/O floor ----------------------------------------------------------------------
// What any reader pays on this host to take these frames as they arrive: a child process
// with pseudo-terminals of its own that does, per wake-up, what gaitd's loop does at the
// least and nothing else: epoll_wait (edge-triggered, as Asio registers descriptors), then
// read() on each ready terminal until it is empty (EAGAIN), as an edge-triggered reader
// must. send_all writes every frame to it right after writing it to gaitd, so gaitd's CPU
// share has a floor measured on the same machine over the same interval.

volatile sig_atomic_t g_floor_stop = 0;
extern "C" void on_floor_signal(int) {
  g_floor_stop = 1;
}

// `gaitd-load --io-floor-reader DEVICE...`: prints "ready" once every device is open, and
// "bytes N reads R" on SIGTERM.
int io_floor_reader(int argc, char** argv) {
  struct sigaction sa {};
  sa.sa_handler = on_floor_signal;
  sigaction(SIGTERM, &sa, nullptr);
  const int ep = ::epoll_create1(EPOLL_CLOEXEC);
  if (ep < 0) {
    std::perror("gaitd-load --io-floor-reader: epoll_create1");
    return 2;
  }
  std::vector<int> fds;
  for (int i = 2; i < argc; ++i) {
    const int fd = ::open(argv[i], O_RDWR | O_NOCTTY | O_NONBLOCK | O_CLOEXEC);
    termios t{};
    if (fd < 0 || ::tcgetattr(fd, &t) != 0) {
      std::fprintf(stderr, "gaitd-load --io-floor-reader: %s: %s\n", argv[i], std::strerror(errno));
      return 2;
    }
    ::cfmakeraw(&t);  // as gaitd's serial port: raw, 8N1
    epoll_event ev{};
    ev.events = EPOLLIN | EPOLLET;
    ev.data.fd = fd;
    if (::tcsetattr(fd, TCSANOW, &t) != 0 || ::epoll_ctl(ep, EPOLL_CTL_ADD, fd, &ev) != 0) {
      std::fprintf(stderr, "gaitd-load --io-floor-reader: %s: %s\n", argv[i], std::strerror(errno));
      return 2;
    }
    fds.push_back(fd);
  }
  std::printf("ready\n");
  std::fflush(stdout);
  std::uint64_t bytes = 0, reads = 0;
  std::vector<std::uint8_t> buf(4096);
  epoll_event evs[64];
  while (!g_floor_stop) {
    const int n = ::epoll_wait(ep, evs, 64, -1);
    for (int i = 0; i < n; ++i) {
      for (;;) {
        const ssize_t r = ::read(evs[i].data.fd, buf.data(), buf.size());
        if (r <= 0)
          break;  // EAGAIN: empty until the next edge
        bytes += static_cast<std::uint64_t>(r);
        ++reads;
      }
    }
  }
  std::printf("bytes %llu reads %llu\n", static_cast<unsigned long long>(bytes),
              static_cast<unsigned long long>(reads));
  return 0;
}

// Voluntary context switches over the measured interval per frame sent in it; -1 when
// /proc did not say.
double wakeups_per_frame(long warm, long end, std::uint64_t frames) {
  if (warm < 0 || end < 0 || frames == 0)
    return -1.0;
  return static_cast<double>(end - warm) / static_cast<double>(frames);
}

struct FloorFigures {
  double share = 0.0, user_s = 0.0, system_s = 0.0, interval_s = 0.0;
  double wakes_per_frame = -1.0;
  std::uint64_t bytes_sent = 0, bytes_read = 0;
  std::string problem;  // empty: it read every byte and exited 0
};

// The I/O floor's reader, on pseudo-terminals of its own, running beside gaitd through the
// same measured interval (send_all feeds both), so both see the same machine.
class IoFloor {
 public:
  IoFloor(std::size_t units, const fs::path& work) : log_(work / "io-floor.log") {
    std::vector<std::string> args{fs::read_symlink("/proc/self/exe").string(), "--io-floor-reader"};
    for (std::size_t i = 0; i < units; ++i) {
      ptys.push_back(std::make_unique<Pty>());
      args.push_back(ptys.back()->slave_name());
    }
    reader_.emplace(args, log_.string());
    const std::int64_t end = mono_ns() + 10'000'000'000;
    while (log_text().find("ready\n") == std::string::npos) {
      if (!reader_->running() || mono_ns() > end || g_signalled)
        throw Failure("the I/O floor's reader did not start: " + log_text());
      ::usleep(20'000);
    }
  }
  pid_t pid() const { return reader_->pid(); }

  // Stops the reader and checks that it read every byte written to it.
  FloorFigures finish(const SendResult& sent) {
    reader_->signal(SIGTERM);
    const std::optional<int> rc = reader_->wait_for(5000);
    FloorFigures f;
    f.interval_s = static_cast<double>(sent.t_end - sent.t_warm) * 1e-9;
    f.user_s = sent.floor_cpu_end.user_s - sent.floor_cpu_warm.user_s;
    f.system_s = sent.floor_cpu_end.system_s - sent.floor_cpu_warm.system_s;
    f.share = f.interval_s > 0 ? (f.user_s + f.system_s) / f.interval_s : 0.0;
    f.wakes_per_frame =
        wakeups_per_frame(sent.floor_wakes_warm, sent.floor_wakes_end, sent.frames_measured);
    f.bytes_sent = sent.floor_frames * kFrameSize;
    const std::string text = log_text();
    const std::size_t at = text.find("bytes ");
    if (at != std::string::npos)
      f.bytes_read = std::strtoull(text.c_str() + at + 6, nullptr, 10);
    if (!rc || *rc != 0)
      f.problem = "the I/O floor's reader did not exit 0 after SIGTERM";
    else if (f.bytes_read != f.bytes_sent)
      f.problem = "the I/O floor's reader read " + std::to_string(f.bytes_read) + " of " +
                  std::to_string(f.bytes_sent) + " bytes";
    return f;
  }

  std::vector<std::unique_ptr<Pty>> ptys;

 private:
  std::string log_text() const {
    std::ifstream f(log_);
    return std::string(std::istreambuf_iterator<char>(f), {});
  }
  fs::path log_;
  std::optional<Child> reader_;
};

double percentile(const std::vector<double>& sorted, double p) {
  if (sorted.empty())
    return 0.0;
  const auto rank = static_cast<std::size_t>(std::ceil(p * static_cast<double>(sorted.size())));
  return sorted[std::min(sorted.size() - 1, rank == 0 ? 0 : rank - 1)];
}

// ---- the run ----------------------------------------------------------------------------

int run(const Options& o) {
  TempDir work(fs::temp_directory_path());
  work.keep = o.keep;
  std::optional<TempDir> store_parent;
  fs::path store_dir = work.path / "store";
  if (!o.store_dir.empty()) {
    store_parent.emplace(fs::path(o.store_dir));
    store_parent->keep = o.keep;
    store_dir = store_parent->path;
  } else {
    fs::create_directory(store_dir);
  }
  const FsKind store_fs = fs_kind(store_dir);
  const std::string sock = (work.path / "gaitd.sock").string();

  // The walks, their frames and calibration files.
  const std::size_t warm_k = static_cast<std::size_t>(std::llround(o.warmup_s * o.rate_hz));
  WalkSettings ws;
  ws.sensors = o.sensors;
  ws.rate_hz = o.rate_hz;
  ws.duration_s = o.warmup_s + o.seconds;
  ws.seed = o.seed;
  std::vector<SensorWalk> walks = make_walks(ws, work.path);
  std::vector<std::unique_ptr<Pty>> ptys;
  for (std::size_t i = 0; i < walks.size(); ++i) {
    try {
      ptys.push_back(std::make_unique<Pty>());
    } catch (const std::exception& e) {
      throw Failure("pseudo-terminal " + std::to_string(i + 1) + " of " +
                    std::to_string(walks.size()) + ": " + e.what());
    }
  }

  // gaitd's configuration, read back with gaitd's own reader for the reference chain.
  const fs::path config_file = work.path / "gaitd.toml";
  {
    std::ofstream f(config_file);
    f << "# gaitd-load: " << walks.size() << " simulated units on pseudo-terminals\n"
      << "[daemon]\nsocket = " << toml_string(sock)
      << "\nstore = " << toml_string((store_dir / "gaitd.db").string())
      << "\nrecord_dir = " << toml_string((work.path / "recordings").string())
      << "\nlog_level = \"info\"\n";
    if (o.clients + 8 > 256)
      f << "max_clients = " << o.clients + 8 << "\n";
    for (std::size_t i = 0; i < walks.size(); ++i) {
      f << "\n[[sensor]]\nname = " << toml_string(walks[i].name)
        << "\ntransport = \"uart\"\ndevice = " << toml_string(ptys[i]->slave_name())
        << "\nprotocol = \"native\"\nbaud = 921600\nrate_hz = " << number(o.rate_hz)
        << "\ncalibration = " << toml_string(walks[i].calibration.string()) << "\n";
    }
    if (!f)
      throw Failure(config_file.string() + ": write failed");
  }
  const daemon::Config cfg = daemon::load_config(config_file);
  std::unordered_map<std::string, std::size_t> index;
  std::size_t ref_strides = 0, ref_invalid = 0, ref_finish = 0;
  std::vector<double> algo_delay;
  for (std::size_t i = 0; i < walks.size(); ++i) {
    reference_strides(walks[i], cfg);
    index[walks[i].name] = i;
    ref_strides += walks[i].completing.size();
    ref_invalid += walks[i].invalid;
    ref_finish += walks[i].at_finish;
    algo_delay.insert(algo_delay.end(), walks[i].onset_delay_s.begin(),
                      walks[i].onset_delay_s.end());
  }
  std::sort(algo_delay.begin(), algo_delay.end());

  // gaitd.
  const fs::path log = work.path / "gaitd.log";
  Child gaitd({o.gaitd, "--config", config_file.string()}, log.string());
  auto fail = [&](const std::string& what) {
    return Failure(what + "\n" + log_tail(log, 15) +
                   "  (--keep keeps gaitd's log and configuration)");
  };
  {
    const std::int64_t end = mono_ns() + 20'000'000'000;
    while (!LineConn::connect(sock)) {
      if (!gaitd.running())
        throw fail("gaitd exited at start-up (status " + std::to_string(*gaitd.exit_status()) +
                   ")");
      if (mono_ns() > end || g_signalled)
        throw fail("gaitd's socket did not come up within 20 s");
      ::usleep(20'000);
    }
  }
  // Every pseudo-terminal open in gaitd (state "stale": link up, no sample yet) before the
  // first frame, so none is written before gaitd reads.
  {
    const std::int64_t end = mono_ns() + 20'000'000'000;
    for (;;) {
      const auto d = query(sock, "?DEVICES;", "DEVICES", 5000);
      std::size_t up = 0;
      if (d) {
        for (const Json& dev : (*d)["devices"])
          up += dev.value("state", "") == "stale" || dev.value("state", "") == "streaming";
      }
      if (up == walks.size())
        break;
      if (!gaitd.running() || mono_ns() > end || g_signalled)
        throw fail("gaitd did not open every pseudo-terminal (" + std::to_string(up) + " of " +
                   std::to_string(walks.size()) + ")");
      ::usleep(50'000);
    }
  }
  const long rss_idle_kb = status_kb(gaitd.pid(), "VmRSS");

  // The watching clients: subscribed (the WATCH reply read) before the first frame.
  std::vector<Client> clients(o.clients);
  for (std::size_t c = 0; c < o.clients; ++c) {
    auto conn = LineConn::connect(sock);
    if (!conn)
      throw fail("client " + std::to_string(c) + ": cannot connect: " + std::strerror(errno));
    const std::int64_t end = mono_ns() + 10'000'000'000;
    conn->send(o.no_early ? "?WATCH={\"enable\":true,\"early\":false};\n"
                          : "?WATCH={\"enable\":true};\n");
    bool watching = false;
    while (!watching) {
      const auto l = conn->read_line(end);
      if (!l)
        throw fail("client " + std::to_string(c) + ": no WATCH reply within 10 s");
      if (l->find(R"("class":"ERROR")") != std::string::npos)
        throw fail("client " + std::to_string(c) + ": " + *l);
      watching = l->starts_with(R"({"class":"WATCH")");
    }
    clients[c].fd = conn->release(clients[c].buf);
    clients[c].got.resize(walks.size());
    for (std::size_t s = 0; s < walks.size(); ++s)
      clients[c].got[s].assign(walks[s].completing.size() + walks[s].at_finish, -1);
  }
  struct FdCloser {
    std::vector<Client>& c;
    ~FdCloser() {
      for (Client& x : c) {
        if (x.fd >= 0)
          ::close(x.fd);
      }
    }
  } closer{clients};

  std::atomic<bool> stop_recv{false}, stop_send{false};
  Receiver receiver(clients, index);
  std::thread recv_thread([&] { receiver.run(stop_recv); });
  struct Joiner {
    std::atomic<bool>& stop;
    std::thread& t;
    ~Joiner() {
      stop = true;
      if (t.joinable())
        t.join();
    }
  } recv_joiner{stop_recv, recv_thread};

  std::fprintf(stderr, "gaitd-load: %zu units x %g Hz, %zu clients: %g s warm-up + %g s...\n",
               walks.size(), o.rate_hz, o.clients, o.warmup_s, o.seconds);
  std::optional<IoFloor> io_floor;
  if (o.io_floor)
    io_floor.emplace(walks.size(), work.path);
  SendResult sent;
  std::atomic<bool> send_done{false};
  std::thread send_thread([&] {
    send_all(walks, ptys, o.rate_hz, warm_k, o.aligned, o.fault_skip, gaitd.pid(),
             io_floor ? &io_floor->ptys : nullptr, io_floor ? io_floor->pid() : -1, stop_send,
             sent);
    send_done = true;
  });
  bool gaitd_died = false;
  while (!send_done) {
    if (!gaitd.running()) {
      gaitd_died = true;
      stop_send = true;
    }
    ::usleep(50'000);
  }
  send_thread.join();
  if (gaitd_died || !gaitd.running())
    throw fail("gaitd exited during the run (status " +
               std::to_string(gaitd.exit_status().value_or(-1)) + ")");
  if (!sent.error.empty())
    throw fail(sent.error);
  if (sent.interrupted)
    throw Failure("interrupted");

  // Drain: every client has every stride of the run (or 5 s passed). The strides finish()
  // completes come after SIGTERM.
  const std::uint64_t live_pairs = static_cast<std::uint64_t>(ref_strides) * o.clients;
  const std::uint64_t want_pairs = static_cast<std::uint64_t>(ref_strides + ref_finish) * o.clients;
  {
    const std::int64_t end = mono_ns() + 5'000'000'000;
    while (receiver.pairs() < live_pairs && mono_ns() < end && !g_signalled)
      ::usleep(10'000);
    ::usleep(200'000);  // late or surplus lines still show up
  }
  // gaitd's counters, once it has taken every frame (or 3 s passed).
  std::optional<Json> devices, status;
  {
    const std::int64_t end = mono_ns() + 3'000'000'000;
    for (;;) {
      devices = query(sock, "?DEVICES;", "DEVICES", 5000);
      std::uint64_t samples = 0;
      if (devices) {
        for (const Json& d : (*devices)["devices"])
          samples += d.value("samples", std::uint64_t{0});
      }
      if (samples >= sent.frames || mono_ns() > end)
        break;
      ::usleep(50'000);
    }
    status = query(sock, "?STATUS;", "STATUS", 5000);
  }
  const long rss_kb = status_kb(gaitd.pid(), "VmRSS");
  const long hwm_kb = status_kb(gaitd.pid(), "VmHWM");
  const long threads = status_kb(gaitd.pid(), "Threads");
  gaitd.signal(SIGTERM);
  std::optional<int> exit_code = gaitd.wait_for(20'000);
  if (!exit_code)
    gaitd.signal(SIGKILL);
  ::usleep(100'000);
  stop_recv = true;
  recv_thread.join();
  std::optional<FloorFigures> floor;
  if (io_floor)
    floor = io_floor->finish(sent);

  // ---- figures ----
  std::vector<std::string> problems;
  Json per_sensor = Json::array();
  std::uint64_t g_frames = 0, g_samples = 0, g_decode = 0, g_drops = 0, g_gaps = 0;
  std::uint64_t g_strides = 0, g_invalid = 0;
  std::vector<std::uint64_t> sent_per(walks.size(), 0);
  for (std::size_t i = 0; i < walks.size(); ++i) {
    for (const std::int64_t t : sent.write_ns[i])
      sent_per[i] += t >= 0;
  }
  if (!devices) {
    problems.push_back("no DEVICES reply at the end");
  } else {
    std::vector<bool> seen(walks.size(), false);
    for (const Json& d : (*devices)["devices"]) {
      const auto it = index.find(d.value("device", ""));
      if (it == index.end())
        continue;
      const std::size_t i = it->second;
      seen[i] = true;
      const auto u = [&](const char* k) { return d.value(k, std::uint64_t{0}); };
      g_frames += u("frames");
      g_samples += u("samples");
      g_decode += u("decode_errors");
      g_drops += u("drops");
      g_gaps += u("counter_gaps");
      g_strides += u("strides");
      g_invalid += u("invalid_strides");
      const SensorWalk& w = walks[i];
      Json s = {{"device", w.name},
                {"sent", sent_per[i]},
                {"frames", u("frames")},
                {"samples", u("samples")},
                {"decode_errors", u("decode_errors")},
                {"counter_gaps", u("counter_gaps")},
                {"strides_tool", w.completing.size()},
                {"strides_at_stop", w.at_finish},
                {"strides_gaitd", u("strides")},
                {"invalid_tool", w.invalid},
                {"invalid_gaitd", u("invalid_strides")}};
      per_sensor.push_back(s);
      if (u("frames") != sent_per[i] || u("samples") != sent_per[i])
        problems.push_back(w.name + ": gaitd received " + std::to_string(u("frames")) +
                           " frames, " + std::to_string(u("samples")) + " samples of " +
                           std::to_string(sent_per[i]) + " sent");
      if (u("decode_errors") != 0 || u("counter_gaps") != 0 || u("drops") != 0)
        problems.push_back(w.name + ": decode errors " + std::to_string(u("decode_errors")) +
                           ", counter gaps " + std::to_string(u("counter_gaps")) + ", drops " +
                           std::to_string(u("drops")));
      if (u("strides") != w.completing.size() || u("invalid_strides") != w.invalid)
        problems.push_back(w.name + ": strides: gaitd " + std::to_string(u("strides")) + " (" +
                           std::to_string(u("invalid_strides")) + " invalid), this tool " +
                           std::to_string(w.completing.size()) + " (" + std::to_string(w.invalid) +
                           " invalid)");
    }
    for (std::size_t i = 0; i < walks.size(); ++i) {
      if (!seen[i])
        problems.push_back(walks[i].name + ": not in gaitd's DEVICES reply");
    }
  }

  // Latency over the strides completed inside the measured interval.
  std::vector<double> lat_ms;
  std::uint64_t got_pairs = 0, dropped = 0, duplicates = 0, unexpected = 0, errors = 0;
  std::uint64_t shutdowns = 0, closed_early = 0;
  std::string first_error;
  for (const Client& c : clients) {
    dropped += c.dropped;
    duplicates += c.duplicates;
    unexpected += c.unexpected;
    errors += c.errors;
    shutdowns += c.shutdown;
    closed_early += c.closed && c.shutdown == 0;
    if (first_error.empty())
      first_error = c.first_error;
    for (std::size_t s = 0; s < walks.size(); ++s) {
      for (std::size_t k = 0; k < c.got[s].size(); ++k) {
        const std::int64_t t = c.got[s][k];
        if (t < 0)
          continue;
        ++got_pairs;
        if (k >= walks[s].completing.size())
          continue;  // announced on stopping: no completing sample
        const std::size_t sample = walks[s].completing[k];
        if (sample >= warm_k && sent.write_ns[s][sample] >= 0)
          lat_ms.push_back(static_cast<double>(t - sent.write_ns[s][sample]) * 1e-6);
      }
    }
  }
  std::sort(lat_ms.begin(), lat_ms.end());
  // Per stride: the first client's latency (gaitd's pipeline, the store's commit included)
  // and the spread to the last client (gaitd's fan-out and this tool's one reading thread).
  std::vector<double> first_ms, spread_ms;
  for (std::size_t s = 0; s < walks.size(); ++s) {
    for (std::size_t k = 0; k < walks[s].completing.size(); ++k) {
      const std::size_t sample = walks[s].completing[k];
      if (sample < warm_k || sent.write_ns[s][sample] < 0)
        continue;
      std::int64_t lo = -1, hi = -1;
      for (const Client& c : clients) {
        const std::int64_t t = c.got[s][k];
        if (t < 0)
          continue;
        lo = lo < 0 ? t : std::min(lo, t);
        hi = std::max(hi, t);
      }
      if (lo < 0)
        continue;
      first_ms.push_back(static_cast<double>(lo - sent.write_ns[s][sample]) * 1e-6);
      spread_ms.push_back(static_cast<double>(hi - lo) * 1e-6);
    }
  }
  std::sort(first_ms.begin(), first_ms.end());
  std::sort(spread_ms.begin(), spread_ms.end());
  double lat_mean = 0.0;
  for (const double v : lat_ms)
    lat_mean += v / static_cast<double>(lat_ms.size());
  if (got_pairs != want_pairs)
    problems.push_back("clients received " + std::to_string(got_pairs) + " of " +
                       std::to_string(want_pairs) + " (client, stride) pairs");
  if (dropped || duplicates || unexpected || errors)
    problems.push_back("clients: DROPPED " + std::to_string(dropped) + ", duplicates " +
                       std::to_string(duplicates) + ", unexpected strides " +
                       std::to_string(unexpected) + ", errors " + std::to_string(errors) +
                       (first_error.empty() ? "" : " (" + first_error + ")"));
  if (closed_early)
    problems.push_back(std::to_string(closed_early) + " clients were disconnected during the run");
  if (!exit_code || *exit_code != 0)
    problems.push_back(exit_code ? "gaitd exited with status " + std::to_string(*exit_code) +
                                       " after SIGTERM"
                                 : "gaitd did not exit within 20 s of SIGTERM (killed)");

  if (floor && !floor->problem.empty())
    problems.push_back(floor->problem);
  const double interval_s = static_cast<double>(sent.t_end - sent.t_warm) * 1e-9;
  const double wakes_per_frame =
      wakeups_per_frame(sent.wakes_warm, sent.wakes_end, sent.frames_measured);
  const double cpu_s = sent.cpu_end.total() - sent.cpu_warm.total();
  const double cpu_share = interval_s > 0 ? cpu_s / interval_s : 0.0;
  const double self_share =
      interval_s > 0 ? (sent.self_cpu_end - sent.self_cpu_warm) / interval_s : 0.0;
  const double fps = interval_s > 0 ? static_cast<double>(sent.frames_measured) / interval_s : 0.0;
  const double p50 = percentile(lat_ms, 0.50), p99 = percentile(lat_ms, 0.99);
  const double lmax = lat_ms.empty() ? 0.0 : lat_ms.back();
  double load1 = -1;
  {
    std::ifstream la("/proc/loadavg");
    la >> load1;
  }

  // ---- output ----
  std::printf(
      "gaitd-load: %zu units x %g Hz (native UART v1, one frame per sample, %s), %zu watching "
      "clients (%s), %.1f s measured after %.1f s warm-up; load average %.2f\n",
      walks.size(), o.rate_hz, o.aligned ? "aligned" : "staggered", o.clients,
      o.no_early ? "STRIDE only" : "EARLY and STRIDE", interval_s, o.warmup_s, load1);
  std::printf("  store     %s (%s: %s)\n", store_dir.c_str(), store_fs.type.c_str(),
              store_fs.memory ? "memory" : "disk");
  std::printf(
      "  frames    sent %llu (%.0f/s measured)  gaitd: frames %llu, samples %llu, lost %lld, "
      "decode errors %llu, counter gaps %llu, drops %llu\n",
      static_cast<unsigned long long>(sent.frames), fps, static_cast<unsigned long long>(g_frames),
      static_cast<unsigned long long>(g_samples),
      static_cast<long long>(sent.frames) - static_cast<long long>(g_samples),
      static_cast<unsigned long long>(g_decode), static_cast<unsigned long long>(g_gaps),
      static_cast<unsigned long long>(g_drops));
  std::printf(
      "  strides   this tool %zu (%zu invalid) + %zu on stopping, gaitd %llu (%llu invalid) before "
      "SIGTERM; clients got %llu of %llu pairs, DROPPED %llu\n",
      ref_strides, ref_invalid, ref_finish, static_cast<unsigned long long>(g_strides),
      static_cast<unsigned long long>(g_invalid), static_cast<unsigned long long>(got_pairs),
      static_cast<unsigned long long>(want_pairs), static_cast<unsigned long long>(dropped));
  std::printf(
      "  gaitd     CPU %.2f %% of one core (%.2f s user + %.2f s system over %.2f s), VmRSS "
      "%.1f MB (%.1f MB before the clients), VmHWM %.1f MB, %ld threads; exit status %s after "
      "SIGTERM\n",
      100.0 * cpu_share, sent.cpu_end.user_s - sent.cpu_warm.user_s,
      sent.cpu_end.system_s - sent.cpu_warm.system_s, interval_s,
      static_cast<double>(rss_kb) / 1024.0, static_cast<double>(rss_idle_kb) / 1024.0,
      static_cast<double>(hwm_kb) / 1024.0, threads,
      exit_code ? std::to_string(*exit_code).c_str() : "none (killed)");
  std::printf("            %.2f wake-ups of gaitd's main thread per frame\n", wakes_per_frame);
  if (floor) {
    std::printf(
        "  I/O floor a bare reader of the same frames (edge-triggered epoll_wait, read until "
        "EAGAIN): "
        "CPU %.2f %% of one core (%.2f s user + %.2f s system over %.2f s), %.2f wake-ups per "
        "frame; gaitd / floor = %.2f\n",
        100.0 * floor->share, floor->user_s, floor->system_s, floor->interval_s,
        floor->wakes_per_frame, floor->share > 0 ? cpu_share / floor->share : 0.0);
  }
  std::printf(
      "  latency   write of the completing frame -> STRIDE line at the client: p50 %.3f ms, p99 "
      "%.3f ms, max %.3f ms, mean %.3f ms (%zu pairs)\n",
      p50, p99, lmax, lat_mean, lat_ms.size());
  std::printf(
      "            first client per stride: p50 %.3f ms, p99 %.3f ms; first -> last client: "
      "p50 %.3f ms, p99 %.3f ms (%zu strides)\n",
      percentile(first_ms, 0.5), percentile(first_ms, 0.99), percentile(spread_ms, 0.5),
      percentile(spread_ms, 0.99), first_ms.size());
  std::printf(
      "  detector  foot-flat onset -> completing sample (end_still_s %.3g s): p50 %.3f s, max "
      "%.3f s\n",
      cfg.estimator.end_still_s, percentile(algo_delay, 0.5),
      algo_delay.empty() ? 0.0 : algo_delay.back());
  std::printf(
      "  sender    max lateness %.3f ms, %llu frames more than 1 ms late; this tool's CPU %.1f %% "
      "of one core\n",
      static_cast<double>(sent.max_late_ns) * 1e-6, static_cast<unsigned long long>(sent.late_1ms),
      100.0 * self_share);
  std::printf(
      "  row       | %zu | %g | %.0f | %llu | %llu | %.2f %% | %.1f | %.1f | %.3f | %.3f | %.3f "
      "|\n",
      walks.size(), o.rate_hz, fps, static_cast<unsigned long long>(sent.frames),
      static_cast<unsigned long long>(g_samples), 100.0 * cpu_share,
      static_cast<double>(rss_kb) / 1024.0, static_cast<double>(hwm_kb) / 1024.0, p50, p99, lmax);
  std::printf(
      "            (sensors | Hz | frames/s | sent | received | CPU | RSS MB | HWM MB | "
      "p50 ms | p99 ms | max ms)\n");
  for (const std::string& p : problems)
    std::printf("  PROBLEM   %s\n", p.c_str());
  if (problems.empty())
    std::printf(
        "  checks    none lost: every frame decoded, every stride announced to every "
        "client, stride counts agree, gaitd exited 0\n");

  if (!o.json_file.empty()) {
    Json j = {
        {"tool", "gaitd-load"},
        {"sensors", walks.size()},
        {"rate_hz", o.rate_hz},
        {"clients", o.clients},
        {"seconds", o.seconds},
        {"warmup_s", o.warmup_s},
        {"seed", o.seed},
        {"pacing", o.aligned ? "aligned" : "staggered"},
        {"early", !o.no_early},
        {"load_average_1min", load1},
        {"store",
         {{"dir", store_dir.string()}, {"fs", store_fs.type}, {"memory", store_fs.memory}}},
        {"frames",
         {{"sent", sent.frames},
          {"sent_measured", sent.frames_measured},
          {"sent_per_s", fps},
          {"received", g_frames},
          {"samples", g_samples},
          {"decode_errors", g_decode},
          {"counter_gaps", g_gaps},
          {"drops", g_drops}}},
        {"strides",
         {{"tool", ref_strides},
          {"tool_invalid", ref_invalid},
          {"tool_at_finish", ref_finish},
          {"gaitd", g_strides},
          {"gaitd_invalid", g_invalid}}},
        {"clients_result",
         {{"pairs_expected", want_pairs},
          {"pairs_received", got_pairs},
          {"dropped", dropped},
          {"duplicates", duplicates},
          {"unexpected", unexpected},
          {"errors", errors},
          {"shutdown_lines", shutdowns}}},
        {"cpu",
         {{"gaitd_share_of_core", cpu_share},
          {"gaitd_user_s", sent.cpu_end.user_s - sent.cpu_warm.user_s},
          {"gaitd_system_s", sent.cpu_end.system_s - sent.cpu_warm.system_s},
          {"interval_s", interval_s},
          {"tool_share_of_core", self_share},
          {"gaitd_wakeups_per_frame", wakes_per_frame}}},
        {"io_floor", floor ? Json{{"share_of_core", floor->share},
                                  {"user_s", floor->user_s},
                                  {"system_s", floor->system_s},
                                  {"interval_s", floor->interval_s},
                                  {"wakeups_per_frame", floor->wakes_per_frame},
                                  {"bytes_sent", floor->bytes_sent},
                                  {"bytes_read", floor->bytes_read}}
                           : Json(nullptr)},
        {"memory_kb", {{"rss", rss_kb}, {"hwm", hwm_kb}, {"rss_before_clients", rss_idle_kb}}},
        {"gaitd_threads", threads},
        {"latency_ms",
         {{"pairs", lat_ms.size()},
          {"p50", p50},
          {"p99", p99},
          {"max", lmax},
          {"mean", lat_mean},
          {"strides", first_ms.size()},
          {"first_client_p50", percentile(first_ms, 0.5)},
          {"first_client_p99", percentile(first_ms, 0.99)},
          {"spread_to_last_client_p50", percentile(spread_ms, 0.5)},
          {"spread_to_last_client_p99", percentile(spread_ms, 0.99)}}},
        {"detector_delay_s",
         {{"end_still_s", cfg.estimator.end_still_s},
          {"p50", percentile(algo_delay, 0.5)},
          {"max", algo_delay.empty() ? 0.0 : algo_delay.back()}}},
        {"sender",
         {{"max_late_ms", static_cast<double>(sent.max_late_ns) * 1e-6},
          {"late_over_1ms", sent.late_1ms}}},
        {"gaitd_exit", exit_code ? Json(*exit_code) : Json("killed")},
        {"problems", problems},
        {"per_sensor", per_sensor}};
    std::ofstream f(o.json_file);
    f << j.dump(2) << '\n';
    if (!f)
      throw Failure(o.json_file + ": write failed");
  }
  return o.check && !problems.empty() ? 1 : 0;
}

}  // namespace
}  // namespace gaitd::load

int main(int argc, char** argv) {
  using gaitd::load::Options;
  Options o;
  CLI::App app{
      "gaitd-load: gaitd under load on the host path. Simulated foot units on pseudo-terminals\n"
      "(native UART v1, real-time pacing) and watching clients; reports frames lost, gaitd's\n"
      "CPU share and memory, and the latency from the write of the frame that completes a\n"
      "stride to each client's receipt of its STRIDE line."};
  app.add_option("--gaitd", o.gaitd, "The gaitd executable")->capture_default_str();
  app.add_option("--sensors", o.sensors, "Simulated units, one pseudo-terminal each")
      ->check(CLI::Range(1, 1024))
      ->capture_default_str();
  app.add_option("--rate", o.rate_hz, "Sample rate of every unit, Hz (one frame per sample)")
      ->check(CLI::Range(10.0, 10000.0))
      ->capture_default_str();
  app.add_option("--clients", o.clients, "Watching clients (?WATCH={\"enable\":true})")
      ->check(CLI::Range(0, 4000))
      ->capture_default_str();
  app.add_option("--seconds", o.seconds, "Measured run, s")
      ->check(CLI::Range(1.0, 3600.0))
      ->capture_default_str();
  app.add_option("--warmup", o.warmup_s, "Warm-up before the measured run (frames flow), s")
      ->check(CLI::Range(0.0, 600.0))
      ->capture_default_str();
  app.add_option("--store-dir", o.store_dir,
                 "Folder for gaitd's store (a fresh subfolder, removed after); default: inside "
                 "the temporary folder. Its file system (tmpfs or a disk) is reported: the "
                 "store commits each stride before it is announced");
  app.add_option("--json", o.json_file, "Write the figures to this file (JSON)");
  app.add_option("--seed", o.seed, "Seed of the walks (phases, stride times, noise)")
      ->capture_default_str();
  app.add_flag("--aligned", o.aligned,
               "All units sample at the same instants (default: staggered by 1/N period)");
  app.add_flag("--check", o.check,
               "Exit 1 if a frame was lost, a client missed a stride, the stride counts "
               "disagree or gaitd did not exit 0 (no timing is checked)");
  app.add_option("--fault-skip", o.fault_skip,
                 "For testing --check: unit 0's every Nth frame is not written (but counted as "
                 "sent)");
  app.add_flag("--no-early", o.no_early,
               "The clients watch without EARLY objects (gaitd then makes no early estimates)");
  app.add_flag("--keep", o.keep, "Keep the temporary folder (configuration, log, store)");
  app.add_flag("--io-floor", o.io_floor,
               "Write every frame also to a bare reader beside gaitd, on terminals of its own "
               "(edge-triggered epoll_wait, read until EAGAIN, nothing else), and report its "
               "CPU over the same interval: the floor of any reader on this host");
  if (argc >= 2 && std::string_view(argv[1]) == "--io-floor-reader")
    return gaitd::load::io_floor_reader(argc, argv);
  CLI11_PARSE(app, argc, argv);

  struct sigaction sa {};
  sa.sa_handler = gaitd::load::on_signal;
  sigaction(SIGINT, &sa, nullptr);
  sigaction(SIGTERM, &sa, nullptr);
  signal(SIGPIPE, SIG_IGN);
  // gaitd must not talk to a service manager this tool may run under.
  for (const char* v : {"NOTIFY_SOCKET", "LISTEN_FDS", "LISTEN_PID", "LISTEN_FDNAMES",
                        "WATCHDOG_USEC", "WATCHDOG_PID"})
    unsetenv(v);
  try {
    return gaitd::load::run(o);
  } catch (const gaitd::proto::ConfigError& e) {
    std::fprintf(stderr, "gaitd-load: error: generated configuration: %s\n", e.what());
  } catch (const std::exception& e) {
    std::fprintf(stderr, "gaitd-load: error: %s\n", e.what());
  }
  return 2;
}
