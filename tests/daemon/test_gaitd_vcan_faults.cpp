// gaitd's CAN path under faults, end to end on real virtual CAN (inside User-Mode Linux on hosts
// without SocketCAN: tests/vcan/run-vcan-test.sh). Each case runs gaitd as a process, a sensor
// (gaitd-sim, or this test's own sender on a raw CAN socket) and a client on gaitd's Unix
// socket, and then breaks something:
//  - the interface is deleted and re-created while gaitd runs;
//  - controller error frames and a bus-off arrive (injected with CAN_ERR_FLAG from a raw
//    socket: vcan passes them to every socket whose CAN_RAW_ERR_FILTER has the class);
//  - the sensor goes silent (gaitd-sim --pause-at) and comes back, then is power-cycled
//    (killed and started again: its counter and clock start over);
//  - 16 sensors at 250 Hz flood the bus at its classic saturation rate (~8,000 frames/s);
//  - gaitd is held up (a test fault hook) while a burst overflows its socket's queue.
// GaitdVcanLoad (ctest vcan.gaitd_load; the cases above are vcan.gaitd_faults): 1, 4, 16 and
// 64 sensors, the last on four buses, for the frames lost and the guest's load as sensors grow.
// The link taken down and up, two feet on one bus and the driver's own fault handling are
// covered by test_gaitd_vcan.cpp and tests/vcan/test_socketcan_vcan.cpp; not repeated here.
// Lines starting with "FIGURE" are the measured figures (docs/reliability.md,
// docs/performance.md).
#include <gtest/gtest.h>
#include <linux/can.h>
#include <linux/can/error.h>
#include <linux/can/raw.h>
#include <net/if.h>
#include <sys/socket.h>
#include <time.h>

#include <algorithm>
#include <atomic>
#include <cerrno>
#include <csignal>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <functional>
#include <iostream>
#include <map>
#include <memory>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include "gaitd/drivers/socketcan.hpp"
#include "gaitd/proto/candump_log.hpp"
#include "gaitd_client.hpp"

namespace gaitd::testing {
namespace {

using namespace std::chrono_literals;
using std::chrono::duration;

std::string env_or(const char* name, const char* fallback) {
  const char* e = std::getenv(name);
  return e != nullptr && *e != '\0' ? e : fallback;
}

int run(const std::string& cmd) {
  return std::system(cmd.c_str());
}

double seconds_since(Clock::time_point t0) {
  return duration<double>(Clock::now() - t0).count();
}

std::string slurp(const std::string& path) {
  std::ifstream in(path);
  return std::string(std::istreambuf_iterator<char>(in), {});
}

bool wait_for_file(const std::string& path, std::chrono::milliseconds timeout) {
  const auto end = Clock::now() + timeout;
  while (!std::filesystem::exists(path)) {
    if (Clock::now() > end)
      return false;
    std::this_thread::sleep_for(20ms);
  }
  return true;
}

std::uint64_t counter(const Json& j, const char* key) {
  return j.contains(key) ? j[key].get<std::uint64_t>() : 0;
}

std::string str(const Json& j, const char* key) {
  return j.contains(key) && j[key].is_string() ? j[key].get<std::string>() : std::string();
}

bool is_stride(const Json& j, const std::string& device) {
  return str(j, "class") == "STRIDE" && str(j, "device") == device;
}
bool is_valid_stride(const Json& j, const std::string& device) {
  return is_stride(j, device) && j.value("valid", false);
}
bool is_device(const Json& j, const std::string& device, const std::string& state) {
  return str(j, "class") == "DEVICE" && str(j, "device") == device && str(j, "state") == state;
}

std::string brief(const Json& s) {
  std::ostringstream o;
  o << str(s, "device") << " #" << counter(s, "index") << ", " << s.value("duration_s", 0.0)
    << " s, " << counter(s, "n_samples") << " samples, " << s.value("length_m", 0.0) << " m, "
    << (s.value("valid", false) ? "valid" : "INVALID (" + str(s, "reason") + ")");
  return o.str();
}

std::string counters_of(const Json& d) {
  std::ostringstream o;
  o << "state " << str(d, "state");
  for (const char* k : {"frames", "samples", "decode_errors", "drops", "bus_errors", "counter_gaps",
                        "reopens", "strides", "invalid_strides"})
    o << ", " << k << " " << counter(d, k);
  if (d.contains("detail"))
    o << ", detail \"" << str(d, "detail") << "\"";
  return o.str();
}

// A bound on each case, so that a hang fails that case with the step it hung in (and the
// guest reports a status) instead of the whole guest timing out with the output lost.
char g_step[160] = "start";
extern "C" void on_deadline(int) {
  constexpr char kMsg[] = "\nFATAL: the test case ran past its deadline, in step: ";
  [[maybe_unused]] ssize_t w = ::write(2, kMsg, sizeof kMsg - 1);
  w = ::write(2, g_step, std::strlen(g_step));
  w = ::write(2, "\n", 1);
  ::_exit(3);
}
class Deadline {
 public:
  explicit Deadline(unsigned seconds) {
    std::signal(SIGALRM, on_deadline);
    ::alarm(seconds);
  }
  ~Deadline() { ::alarm(0); }
};
// Marks (and prints, flushed) the step a case is in.
void step(const std::string& what) {
  std::snprintf(g_step, sizeof g_step, "%s", what.c_str());
  std::cout << "  - " << what << std::endl;
}

// gaitd's configuration: sensors on CAN, native protocol (on the rig's interface unless one
// names its own).
struct SensorSpec {
  std::string name;
  int node = 0;
  std::string calibration;
  double rate_hz = 200.0;
  std::string iface = {};  // empty: the rig's interface
};

std::string write_config(const TempDir& dir, const std::string& iface,
                         const std::vector<SensorSpec>& sensors) {
  std::string c = "[daemon]\nsocket = \"" + dir / "gaitd.sock" + "\"\nstore = \"" +
                  dir / "gaitd.db" + "\"\nrecord_dir = \"" + dir / "rec" + "\"\n";
  for (const SensorSpec& s : sensors) {
    c += "\n[[sensor]]\nname = \"" + s.name + "\"\ntransport = \"can\"\ninterface = \"" +
         (s.iface.empty() ? iface : s.iface) + "\"\nnode = " + std::to_string(s.node) +
         "\nrate_hz = " + std::to_string(s.rate_hz) + "\ncalibration = \"" + s.calibration + "\"\n";
  }
  write_file(dir / "gaitd.toml", c);
  return dir / "gaitd.toml";
}

// One request on a connection of its own (so that a reply cannot be confused with a pushed
// object of the same class).
Json query(const std::string& sock, const std::string& request, const std::string& cls) {
  Client q(sock);
  q.send(request + "\n");
  auto j = q.next(cls, 5s);
  if (!j)
    throw std::runtime_error("no " + cls + " reply to " + request);
  return *j;
}

Json device_of(const std::string& sock, const std::string& name) {
  return query(sock, "?DEVICE={\"device\":\"" + name + "\"};", "DEVICE");
}

// A watching client that keeps every object it sees, with its arrival time.
class Watcher {
 public:
  explicit Watcher(const std::string& sock) : c_(sock, 30s) {
    c_.send("?WATCH={\"enable\":true};\n");
  }
  // The next object for which `pred` holds, within `timeout`.
  std::optional<Json> until(const std::function<bool(const Json&)>& pred,
                            std::chrono::milliseconds timeout) {
    const auto end = Clock::now() + timeout;
    while (true) {
      const auto left = std::chrono::duration_cast<std::chrono::milliseconds>(end - Clock::now());
      if (left.count() <= 0)
        return std::nullopt;
      auto j = c_.object(left);
      if (!j)
        return std::nullopt;
      if (str(*j, "class") == "STRIDE")
        strides_.push_back(*j);
      if (str(*j, "class") == "DEVICE") {
        std::cout << "  DEVICE push at " << seconds_since(t0_) << " s: " << str(*j, "device") << " "
                  << counters_of(*j) << "\n";
      }
      if (pred(*j))
        return j;
    }
  }
  // Waits for `n` valid strides of `device` (counted from now); the strides seen meanwhile
  // are in strides().
  bool valid_strides(const std::string& device, int n, std::chrono::milliseconds timeout) {
    const auto end = Clock::now() + timeout;
    for (int i = 0; i < n; ++i) {
      const auto left = std::chrono::duration_cast<std::chrono::milliseconds>(end - Clock::now());
      if (!until([&](const Json& j) { return is_valid_stride(j, device); }, left))
        return false;
    }
    return true;
  }
  const std::vector<Json>& strides() const { return strides_; }
  int fd() const { return c_.fd(); }
  std::size_t stride_count() const { return strides_.size(); }

 private:
  Client c_;
  std::vector<Json> strides_;
  Clock::time_point t0_ = Clock::now();
};

// The test's own CAN_RAW socket: receives nothing, sends data and error frames.
class RawCan {
 public:
  explicit RawCan(const std::string& iface) {
    fd_ = ::socket(PF_CAN, SOCK_RAW | SOCK_CLOEXEC, CAN_RAW);
    if (fd_ < 0)
      throw std::runtime_error("socket(PF_CAN): " + std::string(std::strerror(errno)));
    ::setsockopt(fd_, SOL_CAN_RAW, CAN_RAW_FILTER, nullptr, 0);  // no frames to read
    sockaddr_can a{};
    a.can_family = AF_CAN;
    a.can_ifindex = static_cast<int>(if_nametoindex(iface.c_str()));
    if (a.can_ifindex == 0 || ::bind(fd_, reinterpret_cast<sockaddr*>(&a), sizeof a) != 0) {
      ::close(fd_);
      throw std::runtime_error("cannot bind a CAN socket to " + iface);
    }
  }
  ~RawCan() { ::close(fd_); }
  RawCan(const RawCan&) = delete;
  RawCan& operator=(const RawCan&) = delete;

  bool send_error(std::uint32_t classes, std::array<std::uint8_t, 8> data = {}) {
    can_frame k{};
    k.can_id = CAN_ERR_FLAG | (classes & CAN_ERR_MASK);
    k.len = CAN_ERR_DLC;
    std::copy(data.begin(), data.end(), k.data);
    return ::write(fd_, &k, sizeof k) == static_cast<ssize_t>(sizeof k);
  }
  // Sends frames[0..n) with as few system calls as it can (sendmmsg); the count sent.
  std::size_t send_many(const can_frame* frames, std::size_t n) {
    std::size_t done = 0;
    int retries = 0;
    while (done < n) {
      const std::size_t m = std::min<std::size_t>(n - done, kBatch);
      for (std::size_t i = 0; i < m; ++i) {
        iov_[i].iov_base = const_cast<can_frame*>(&frames[done + i]);
        iov_[i].iov_len = sizeof(can_frame);
        msgs_[i] = mmsghdr{};
        msgs_[i].msg_hdr.msg_iov = &iov_[i];
        msgs_[i].msg_hdr.msg_iovlen = 1;
      }
      const int r = ::sendmmsg(fd_, msgs_.data(), static_cast<unsigned>(m), 0);
      if (r > 0) {
        done += static_cast<std::size_t>(r);
        retries = 0;
        continue;
      }
      // ENOBUFS: the interface's queue is full for a moment; anything else is final.
      if (r < 0 && (errno == ENOBUFS || errno == EAGAIN || errno == EINTR) && retries++ < 50) {
        std::this_thread::sleep_for(100us);
        continue;
      }
      break;
    }
    return done;
  }

 private:
  static constexpr std::size_t kBatch = 64;
  int fd_ = -1;
  std::array<iovec, kBatch> iov_{};
  std::array<mmsghdr, kBatch> msgs_{};
};

// Frames the kernel dropped before any socket saw them (the per-CPU backlog of netif_rx):
// the second column of /proc/net/softnet_stat, summed over CPUs.
std::uint64_t backlog_drops() {
  std::ifstream in("/proc/net/softnet_stat");
  std::uint64_t total = 0;
  for (std::string line; std::getline(in, line);) {
    std::istringstream l(line);
    std::string processed, dropped;
    if (l >> processed >> dropped)
      total += std::stoull(dropped, nullptr, 16);
  }
  return total;
}

// The process at the other end of a Unix socket (gaitd itself, not a wrapper).
pid_t peer_pid(int fd) {
  ucred cred{};
  socklen_t len = sizeof cred;
  return ::getsockopt(fd, SOL_SOCKET, SO_PEERCRED, &cred, &len) == 0 ? cred.pid : -1;
}

// CPU time of a process (user + system), s: fields 14 and 15 of /proc/PID/stat.
double cpu_seconds(pid_t pid) {
  const std::string stat = slurp("/proc/" + std::to_string(pid) + "/stat");
  const auto close = stat.rfind(')');  // after the command name, which may hold spaces
  if (close == std::string::npos)
    return 0.0;
  std::istringstream in(stat.substr(close + 1));
  std::string field;
  for (int i = 3; i <= 13 && in >> field; ++i) {
  }
  double utime = 0, stime = 0;
  in >> utime >> stime;
  return (utime + stime) / static_cast<double>(::sysconf(_SC_CLK_TCK));
}

// The (guest) machine's idle time over its CPUs, s: the fourth number of /proc/stat's "cpu".
double idle_seconds() {
  std::istringstream in(slurp("/proc/stat"));
  std::string cpu;
  double user = 0, nice = 0, sys = 0, idle = 0;
  in >> cpu >> user >> nice >> sys >> idle;
  return idle / static_cast<double>(::sysconf(_SC_CLK_TCK));
}

// A running gaitd with its watcher, over sensors on one interface.
struct Rig {
  TempDir dir;
  std::string iface;
  std::string sock;
  std::unique_ptr<Child> sim;
  std::unique_ptr<Child> gaitd;
  std::unique_ptr<Watcher> watch;
  Clock::time_point sim_started;  // the latest start_sim()

  explicit Rig(std::string interface) : iface(std::move(interface)), sock(dir / "gaitd.sock") {}

  // gaitd-sim: one foot (left_foot, node 0) walking in real time on the interface.
  void start_sim(std::vector<std::string> extra, const std::string& log) {
    std::vector<std::string> args{GAITD_SIM_EXE,   "--can",      iface, "--sensor",
                                  "left_foot:0",   "--duration", "60",  "--calibration-out",
                                  dir / "cal.json"};
    args.insert(args.end(), extra.begin(), extra.end());
    std::filesystem::remove(dir / "cal.json");
    step("gaitd-sim " + iface + " " + log);
    sim_started = Clock::now();
    sim = std::make_unique<Child>(args, dir / log, dir / log);
    ASSERT_TRUE(sim->started());
    ASSERT_TRUE(wait_for_file(dir / "cal.json", 15s)) << slurp(dir / log);
  }
  void start_gaitd(const std::vector<SensorSpec>& sensors) {
    step("gaitd on " + iface);
    const std::string config = write_config(dir, iface, sensors);
    gaitd = std::make_unique<Child>(std::vector<std::string>{GAITD_EXE, "--config", config},
                                    dir / "gaitd.log", dir / "gaitd.log");
    ASSERT_TRUE(gaitd->started());
    watch = std::make_unique<Watcher>(sock);
  }
  void start_one_foot(std::vector<std::string> sim_extra = {}) {
    start_sim(std::move(sim_extra), "sim.log");
    start_gaitd({{"left_foot", 0, dir / "cal.json"}});
  }
  std::string log() const { return slurp(dir / "gaitd.log"); }
  ~Rig() {
    if (gaitd && gaitd->running()) {
      gaitd->signal(SIGTERM);
      for (int i = 0; i < 100 && gaitd->running(); ++i)
        std::this_thread::sleep_for(50ms);
      if (gaitd->running())
        std::cout << "gaitd did not stop within 5 s of SIGTERM: killed" << std::endl;
    }
    if (::testing::Test::HasFailure())
      std::cout << "gaitd log:\n" << log();
  }
};

// The strides a watcher saw, per device: (valid, invalid).
std::map<std::string, std::pair<int, int>> strides_by_device(const Watcher& w) {
  std::map<std::string, std::pair<int, int>> per;
  for (const Json& s : w.strides())
    (s.value("valid", false) ? per[str(s, "device")].first : per[str(s, "device")].second)++;
  return per;
}

// The watcher keeps reading (strides, DEVICE lines) while a sender thread runs, for at most
// `limit`; true when the sender had finished (sending false) by then.
bool watch_while_sending(Watcher& w, const std::atomic<bool>& sending, std::chrono::seconds limit) {
  const auto give_up = Clock::now() + limit;
  while (sending && Clock::now() < give_up)
    w.until([](const Json&) { return false; }, 200ms);
  return !sending;
}

// A valid stride after the fault, skipping (and printing) the invalid ones before it.
void expect_strides_resume(Rig& r, const std::string& device, std::size_t strides_before,
                           const char* what) {
  auto s = r.watch->until([&](const Json& j) { return is_valid_stride(j, device); }, 15s);
  ASSERT_TRUE(s) << "no valid stride after " << what;
  EXPECT_NEAR((*s)["length_m"].get<double>(), 1.10, 0.02) << s->dump();
  for (std::size_t i = strides_before; i < r.watch->stride_count(); ++i)
    std::cout << "  after " << what << ": " << brief(r.watch->strides()[i]) << "\n";
}

// ---------------------------------------------------------------------------------------
// The interface deleted and re-created under a running gaitd.

TEST(GaitdVcanFaults, InterfaceDeletedAndRecreated) {
  const Deadline deadline(45);
  // The spare name: deleting vcan0 would touch the other cases' interface.
  const std::string iface = env_or("GAITD_VCAN_SPARE", "vcan7");
  const std::string add =
      "ip link add dev " + iface + " type vcan && ip link set dev " + iface + " mtu 72 up";
  run("ip link del dev " + iface + " 2>/dev/null");
  ASSERT_EQ(run(add), 0);
  struct Del {
    std::string i;
    ~Del() { run("ip link del dev " + i + " 2>/dev/null"); }
  } del{iface};

  Rig r(iface);
  ASSERT_NO_FATAL_FAILURE(r.start_one_foot());
  step("strides before");
  ASSERT_TRUE(r.watch->valid_strides("left_foot", 1, 20s)) << "no strides before the fault";
  const std::size_t before = r.watch->stride_count();
  const Json d0 = device_of(r.sock, "left_foot");

  step("deleting " + iface);
  const auto t_del = Clock::now();
  ASSERT_EQ(run("ip link del dev " + iface), 0);
  auto gone =
      r.watch->until([](const Json& j) { return is_device(j, "left_foot", "reconnecting"); }, 5s);
  ASSERT_TRUE(gone) << "no DEVICE reconnecting after the interface was deleted";
  const double t_told = seconds_since(t_del);
  EXPECT_NE(str(*gone, "detail").find(iface), std::string::npos) << gone->dump();
  std::this_thread::sleep_for(1s);  // gone for a while: several reopen attempts fail
  const Json during = device_of(r.sock, "left_foot");
  EXPECT_EQ(str(during, "state"), "reconnecting") << during.dump();
  EXPECT_NE(str(during, "detail").find(iface), std::string::npos) << during.dump();

  step("re-creating " + iface);
  const auto t_add = Clock::now();
  ASSERT_EQ(run(add), 0);
  auto back =
      r.watch->until([](const Json& j) { return is_device(j, "left_foot", "streaming"); }, 15s);
  ASSERT_TRUE(back) << "gaitd did not stream again after the interface was re-created";
  const double t_back = seconds_since(t_add);
  const std::size_t at_back = r.watch->stride_count();
  ASSERT_NO_FATAL_FAILURE(expect_strides_resume(r, "left_foot", at_back, "re-creation"));
  const Json d1 = device_of(r.sock, "left_foot");
  EXPECT_GE(counter(d1, "reopens"), counter(d0, "reopens") + 1) << d1.dump();
  EXPECT_GT(counter(d1, "frames"), counter(d0, "frames"));
  std::cout << "FIGURE interface deleted/re-created: DEVICE reconnecting " << t_told
            << " s after the delete (detail \"" << str(*gone, "detail")
            << "\"; while gone, ?DEVICE detail \"" << str(during, "detail") << "\"), streaming "
            << t_back << " s after the re-creation (gone "
            << duration<double>(t_add - t_del).count() << " s); strides " << before << " before, "
            << r.watch->stride_count() - at_back << " after; before: " << counters_of(d0)
            << "; after: " << counters_of(d1) << "\n";
}

// ---------------------------------------------------------------------------------------
// Controller error frames and a bus-off.

// The error frames injected: what a controller reports on a troubled bus, then bus-off and
// the restart after it (linux/can/error.h).
struct Injected {
  std::uint32_t classes;
  std::array<std::uint8_t, 8> data;
};
const std::vector<Injected>& error_frames() {
  static const std::vector<Injected> v{
      {CAN_ERR_CRTL, {0, CAN_ERR_CRTL_RX_WARNING, 0, 0, 0, 0, 0, 0}},
      {CAN_ERR_CRTL, {0, CAN_ERR_CRTL_TX_WARNING, 0, 0, 0, 0, 0, 0}},
      {CAN_ERR_CRTL | CAN_ERR_CNT, {0, CAN_ERR_CRTL_RX_PASSIVE, 0, 0, 0, 0, 97, 130}},
      {CAN_ERR_PROT | CAN_ERR_BUSERROR,
       {0, 0, CAN_ERR_PROT_STUFF, CAN_ERR_PROT_LOC_ACK, 0, 0, 0, 0}},
      {CAN_ERR_PROT | CAN_ERR_BUSERROR,
       {0, 0, CAN_ERR_PROT_FORM, CAN_ERR_PROT_LOC_EOF, 0, 0, 0, 0}},
      {CAN_ERR_ACK, {}},
      {CAN_ERR_CRTL, {0, CAN_ERR_CRTL_RX_OVERFLOW, 0, 0, 0, 0, 0, 0}},
      {CAN_ERR_BUSOFF, {}},
      {CAN_ERR_RESTARTED, {}},
  };
  return v;
}

TEST(GaitdVcanFaults, ControllerErrorFramesAndBusOffAreCountedAndStridesGoOn) {
  const Deadline deadline(30);
  Rig r(env_or("GAITD_VCAN_IF1", "vcan1"));
  ASSERT_NO_FATAL_FAILURE(r.start_one_foot());
  step("strides before");
  ASSERT_TRUE(r.watch->valid_strides("left_foot", 2, 20s)) << "no strides before the errors";
  const std::size_t before = r.watch->stride_count();
  const Json d0 = device_of(r.sock, "left_foot");
  EXPECT_EQ(counter(d0, "bus_errors"), 0u) << d0.dump();

  step("injecting error frames");
  RawCan can(r.iface);
  for (const Injected& e : error_frames())
    ASSERT_TRUE(can.send_error(e.classes, e.data));
  const std::uint64_t n = error_frames().size();
  // Counted by the time gaitd has read them (one tick, or a few on a slow guest).
  Json d1;
  for (int i = 0; i < 40; ++i) {
    d1 = device_of(r.sock, "left_foot");
    if (counter(d1, "bus_errors") >= n)
      break;
    std::this_thread::sleep_for(50ms);
  }
  EXPECT_EQ(counter(d1, "bus_errors"), n) << d1.dump();
  // Error frames are no data: not decoded, not decode errors, not drops.
  EXPECT_EQ(counter(d1, "decode_errors"), counter(d0, "decode_errors")) << d1.dump();
  EXPECT_EQ(counter(d1, "drops"), 0u) << d1.dump();
  const Json status = query(r.sock, "?STATUS;", "STATUS");
  ASSERT_TRUE(status.contains("devices") && status["devices"].size() == 1) << status.dump();
  EXPECT_EQ(counter(status["devices"][0], "bus_errors"), n) << status.dump();

  step("strides after");
  // The data frames around them are untouched: strides go on, valid.
  ASSERT_TRUE(r.watch->valid_strides("left_foot", 2, 10s)) << "strides stopped after the errors";
  for (std::size_t i = before; i < r.watch->stride_count(); ++i) {
    EXPECT_TRUE(r.watch->strides()[i].value("valid", false)) << brief(r.watch->strides()[i]);
    std::cout << "  after the error frames: " << brief(r.watch->strides()[i]) << "\n";
  }
  const Json d2 = device_of(r.sock, "left_foot");
  EXPECT_EQ(str(d2, "state"), "streaming") << d2.dump();
  std::cout << "FIGURE error frames: " << n << " injected (controller warning/passive/overflow, "
            << "protocol, no-ack, bus-off, restarted); DEVICE bus_errors "
            << counter(d1, "bus_errors") << ", STATUS bus_errors "
            << counter(status["devices"][0], "bus_errors") << "; strides " << before << " before, "
            << r.watch->stride_count() - before << " after; " << counters_of(d2) << "\n";
}

// A bus-off is a fault of the link: gaitd must say so (a log line, and the DEVICE object's
// `detail`, pushed to watchers), not only add one to a counter that nobody watches.
TEST(GaitdVcanFaults, BusOffIsToldToClientsAndLogged) {
  const Deadline deadline(30);
  Rig r(env_or("GAITD_VCAN_IF1", "vcan1"));
  ASSERT_NO_FATAL_FAILURE(r.start_one_foot());
  step("strides before");
  ASSERT_TRUE(r.watch->valid_strides("left_foot", 1, 20s)) << "no strides before the bus-off";
  step("bus-off");
  RawCan can(r.iface);
  ASSERT_TRUE(can.send_error(CAN_ERR_BUSOFF));
  auto told = r.watch->until(
      [](const Json& j) {
        return str(j, "class") == "DEVICE" && str(j, "detail").find("bus-off") != std::string::npos;
      },
      3s);
  EXPECT_TRUE(told) << "no DEVICE object naming the bus-off was pushed to the watcher";
  const Json d = device_of(r.sock, "left_foot");
  EXPECT_NE(str(d, "detail").find("bus-off"), std::string::npos)
      << "?DEVICE does not name the bus-off: " << d.dump();
  EXPECT_EQ(counter(d, "bus_errors"), 1u) << d.dump();
  EXPECT_NE(r.log().find("bus-off"), std::string::npos) << "gaitd logged nothing about the bus-off";
  // The controller restarts: the restart is told too, and the data go on.
  ASSERT_TRUE(can.send_error(CAN_ERR_RESTARTED));
  ASSERT_TRUE(r.watch->valid_strides("left_foot", 1, 10s)) << "no strides after the restart";
  std::cout << "FIGURE bus-off: pushed DEVICE naming it: " << (told ? "yes" : "NO") << "; ?DEVICE "
            << counters_of(d) << "\n";
}

// gaitd held up (the test fault hook stalls its io_context) while a burst arrives: the
// socket's queue overflows, and the frames the kernel dropped are counted in DEVICE and
// logged, once at once and then at most every 10 s; the strides go on.
TEST(GaitdVcanFaults, KernelDropsAreCountedLoggedRateLimitedAndStridesGoOn) {
  const Deadline deadline(40);
  constexpr int kBurst = 4000;  // far more than net.core.rmem_default (212,992 B) holds
  Rig r(env_or("GAITD_VCAN_IF1", "vcan1"));
  setenv("GAITD_TEST_STALL_MS", "700", 1);
  ASSERT_NO_FATAL_FAILURE(r.start_one_foot());
  unsetenv("GAITD_TEST_STALL_MS");
  step("strides before");
  ASSERT_TRUE(r.watch->valid_strides("left_foot", 1, 20s)) << "no strides before the burst";
  ASSERT_EQ(counter(device_of(r.sock, "left_foot"), "drops"), 0u);
  RawCan can(r.iface);
  std::vector<can_frame> burst(kBurst);
  for (can_frame& k : burst) {
    k.can_id = 0x7F0;  // no sensor's: read and counted, not decoded
    k.len = 8;
  }
  auto stall_and_burst = [&] {
    const std::size_t before = count(r.log(), "stall over");
    r.gaitd->signal(SIGUSR2);
    std::this_thread::sleep_for(100ms);  // the stall has begun
    EXPECT_EQ(can.send_many(burst.data(), burst.size()), burst.size());
    const auto end = Clock::now() + 3s;
    while (count(r.log(), "stall over") == before && Clock::now() < end)
      std::this_thread::sleep_for(20ms);
  };
  step("first burst");
  stall_and_burst();
  // The overflow is reported with the next frame queued (the sensor sends 400 per second).
  std::uint64_t drops = 0;
  for (int i = 0; i < 20 && drops == 0; ++i) {
    std::this_thread::sleep_for(100ms);
    drops = counter(device_of(r.sock, "left_foot"), "drops");
  }
  EXPECT_GT(drops, 0u) << "no frame dropped: the burst fitted in the socket's queue";
  std::this_thread::sleep_for(300ms);  // the next tick (100 ms) logs it
  EXPECT_EQ(count(r.log(), "the kernel dropped"), 1u) << r.log();
  EXPECT_NE(r.log().find("the kernel dropped " + std::to_string(drops) + " frame"),
            std::string::npos)
      << r.log();
  step("second burst, within 10 s");
  stall_and_burst();
  std::uint64_t drops2 = drops;
  for (int i = 0; i < 20 && drops2 == drops; ++i) {
    std::this_thread::sleep_for(100ms);
    drops2 = counter(device_of(r.sock, "left_foot"), "drops");
  }
  EXPECT_GT(drops2, drops);
  std::this_thread::sleep_for(300ms);
  EXPECT_EQ(count(r.log(), "the kernel dropped"), 1u) << "not rate-limited:\n" << r.log();
  ASSERT_TRUE(r.watch->valid_strides("left_foot", 1, 10s)) << "no strides after the bursts";
  std::cout << "FIGURE kernel drops: " << drops << " frames dropped in the first 0.7 s stall, "
            << drops2 - drops << " in the second; logged once" << std::endl;
}

// ---------------------------------------------------------------------------------------
// Frames of a walk, replayed by the test at their own times.

struct TimedFrame {
  double t_s;  // from the start of the walk
  int node;
  can_frame k;
};

// gaitd-sim's arguments for a walk of duration_s written as fast as it can be computed into
// the candump log `log`, with the units' calibration at `cal` (named after each unit when
// there are several); the caller adds --sensor and the like.
std::vector<std::string> walk_to_candump(const std::string& log, const std::string& cal,
                                         double duration_s, double rate_hz = 200.0) {
  return {GAITD_SIM_EXE,
          "--speed",
          "0",
          "--rate",
          std::to_string(rate_hz),
          "--duration",
          std::to_string(duration_s),
          "--candump",
          log,
          "--calibration-out",
          cal};
}

// The data frames of a candump log (gaitd-sim --candump), in time order, those `keep` wants.
std::vector<TimedFrame> read_plan(const std::string& path,
                                  const std::function<bool(double t_s, int node)>& keep) {
  std::vector<TimedFrame> plan;
  std::ifstream in(path);
  std::size_t line_no = 0;
  double t_first = -1.0;
  for (std::string line; std::getline(in, line);) {
    auto rec = proto::parse_candump_line(line, path, ++line_no);
    if (!rec || rec->error_frame || rec->remote)
      continue;
    if (t_first < 0.0)
      t_first = rec->frame.t_s;
    const double t = rec->frame.t_s - t_first;
    const int node = static_cast<int>((rec->frame.id - 0x100) >> 4);
    if (keep(t, node))
      plan.push_back({t, node, drivers::to_kernel_classic(rec->frame)});
  }
  std::stable_sort(plan.begin(), plan.end(),
                   [](const TimedFrame& x, const TimedFrame& y) { return x.t_s < y.t_s; });
  return plan;
}

// ---------------------------------------------------------------------------------------
// The sensor goes silent and comes back; then it is power-cycled.

TEST(GaitdVcanFaults, SensorSilentThenBackThenPowerCycled) {
  const Deadline deadline(50);
  Rig r(env_or("GAITD_VCAN_IF0", "vcan0"));
  // The test sends the walk itself, so that the silence is one of wall time (gaitd-sim's
  // --pause-at counts sample time: a guest starved of CPU sends late and closes the gap).
  // Silent for kPauseFor from kPauseAt (well past gaitd's stale_after_s, 0.5 s); the
  // frames due meanwhile are never sent, so the sample counter jumps, as with a loose cable.
  // At kOffAt the sensor is switched off; gaitd-sim is then switched on (counter and clock
  // from zero).
  constexpr double kPauseAt = 5.0, kPauseFor = 2.0, kOffAt = 12.0;
  step("generating the walk");
  {
    Child gen(walk_to_candump(r.dir / "walk.log", r.dir / "cal.json", 14.0), r.dir / "gen.log",
              r.dir / "gen.log");
    ASSERT_EQ(gen.wait(), 0) << slurp(r.dir / "gen.log");
  }
  const auto plan = read_plan(r.dir / "walk.log", [&](double t, int) {
    return t < kOffAt && !(t >= kPauseAt && t < kPauseAt + kPauseFor);
  });
  ASSERT_GT(plan.size(), 4000u);
  ASSERT_NO_FATAL_FAILURE(r.start_gaitd({{"left_foot", 0, r.dir / "cal.json"}}));
  device_of(r.sock, "left_foot");  // gaitd is up: its CAN socket is open
  std::atomic<bool> done{false};
  std::uint64_t sent = 0;
  const Clock::time_point t0 = Clock::now();
  std::thread sender([&] {
    RawCan can(r.iface);
    std::size_t i = 0;
    while (i < plan.size()) {
      const double now = seconds_since(t0);
      std::size_t j = i;
      while (j < plan.size() && plan[j].t_s <= now)
        ++j;
      std::vector<can_frame> batch;
      for (std::size_t k = i; k < j; ++k)
        batch.push_back(plan[k].k);
      sent += can.send_many(batch.data(), batch.size());
      i = j;
      std::this_thread::sleep_for(1ms);
    }
    done = true;
  });
  struct Join {
    std::thread& t;
    ~Join() { t.join(); }
  } join{sender};

  step("waiting for the silence");
  auto stale =
      r.watch->until([](const Json& j) { return is_device(j, "left_foot", "stale"); }, 20s);
  ASSERT_TRUE(stale) << "no DEVICE stale when the sensor went silent";
  const double t_stale = seconds_since(t0) - kPauseAt;
  const std::size_t before = r.watch->stride_count();
  ASSERT_GE(before, 1u) << "no strides before the silence";
  auto back =
      r.watch->until([](const Json& j) { return is_device(j, "left_foot", "streaming"); }, 10s);
  ASSERT_TRUE(back) << "no DEVICE streaming when the sensor came back";
  const double t_back = seconds_since(t0) - (kPauseAt + kPauseFor);
  // The stride cut by the silence is invalid, with a reason.
  auto cut = r.watch->until([](const Json& j) { return is_stride(j, "left_foot"); }, 10s);
  ASSERT_TRUE(cut) << "no stride after the silence";
  EXPECT_FALSE(cut->value("valid", true)) << "the stride cut by the silence: " << cut->dump();
  const std::string reason = str(*cut, "reason");
  EXPECT_TRUE(reason.find("counter_gap") != std::string::npos ||
              reason.find("time_discontinuity") != std::string::npos)
      << cut->dump();
  ASSERT_NO_FATAL_FAILURE(expect_strides_resume(r, "left_foot", before, "the silence"));
  const Json d1 = device_of(r.sock, "left_foot");
  EXPECT_GE(counter(d1, "counter_gaps"), 1u) << d1.dump();
  EXPECT_GE(counter(d1, "invalid_strides"), 1u) << d1.dump();
  EXPECT_EQ(counter(d1, "reopens"), 0u) << "the link never went down: " << d1.dump();
  std::cout << "FIGURE sensor silent " << kPauseFor << " s: DEVICE stale " << t_stale
            << " s into the silence, streaming " << t_back
            << " s after it ended; cut stride: " << brief(*cut) << "; strides " << before
            << " before; " << counters_of(d1) << "\n";

  step("power cycle");
  // Switched off (the walk's end), silent, then gaitd-sim switched on.
  auto stale2 =
      r.watch->until([](const Json& j) { return is_device(j, "left_foot", "stale"); }, 15s);
  ASSERT_TRUE(stale2) << "no DEVICE stale after the sensor was switched off";
  const double t_stale2 = seconds_since(t0) - kOffAt;
  ASSERT_TRUE(done) << "the sender had not finished";
  std::this_thread::sleep_for(1s);
  const std::size_t before2 = r.watch->stride_count();
  ASSERT_NO_FATAL_FAILURE(r.start_sim({}, "sim2.log"));
  const auto t_on = r.sim_started;
  auto back2 =
      r.watch->until([](const Json& j) { return is_device(j, "left_foot", "streaming"); }, 10s);
  ASSERT_TRUE(back2) << "no DEVICE streaming after the sensor was switched on again";
  const double t_back2 = seconds_since(t_on);
  ASSERT_NO_FATAL_FAILURE(expect_strides_resume(r, "left_foot", before2, "the power cycle"));
  const Json d2 = device_of(r.sock, "left_foot");
  EXPECT_EQ(str(d2, "state"), "streaming") << d2.dump();
  std::cout << "FIGURE sensor power-cycled: " << sent << " frames sent before; DEVICE stale "
            << t_stale2 << " s after the switch-off, streaming " << t_back2
            << " s after gaitd-sim was started (its start-up included); strides " << before2
            << " before, " << r.watch->stride_count() - before2 << " after; " << counters_of(d2)
            << "\n";
}

// ---------------------------------------------------------------------------------------
// A flood at the classic bus's saturation rate.

TEST(GaitdVcanFaults, FloodAtBusSaturationIsCountedAndStridesGoOn) {
  const Deadline deadline(50);
  // 16 sensors at 250 Hz, two frames per sample and a status frame at 10 Hz: 8,160 frames/s,
  // a 1 Mbit/s bus's worth of 8-byte classic frames (~125 bits each with stuffing). For
  // kFloodS every node sends, then node 0 alone (510 frames/s), which also carries the
  // kernel's drop report (SO_RXQ_OVFL comes with the next frame queued after the drops).
  constexpr int kNodes = 16;
  constexpr double kRate = 250.0, kFloodS = 4.0, kWalkS = 9.0;
  Rig r(env_or("GAITD_VCAN_IF0", "vcan0"));
  std::vector<std::string> args =
      walk_to_candump(r.dir / "flood.log", r.dir / "cal.json", kWalkS, kRate);
  for (int n = 0; n < kNodes; ++n) {
    args.push_back("--sensor");
    args.push_back("n" + std::to_string(n) + ":" + std::to_string(n) + ":" +
                   std::to_string(0.02 * n));
  }
  step("generating the flood");
  const auto t_gen = Clock::now();
  {
    Child gen(args, r.dir / "gen.log", r.dir / "gen.log");
    ASSERT_EQ(gen.wait(), 0) << slurp(r.dir / "gen.log");
  }
  const auto plan =
      read_plan(r.dir / "flood.log", [&](double t, int node) { return t < kFloodS || node == 0; });
  const std::size_t in_flood = static_cast<std::size_t>(std::count_if(
      plan.begin(), plan.end(), [&](const TimedFrame& f) { return f.t_s < kFloodS; }));
  std::cout << "  generated " << plan.size() << " frames (" << in_flood << " in the flood) in "
            << seconds_since(t_gen) << " s\n";
  ASSERT_GT(in_flood, static_cast<std::size_t>(0.95 * kFloodS * kRate * 2 * kNodes));

  std::vector<SensorSpec> sensors;
  for (int n = 0; n < kNodes; ++n) {
    const std::string name = "n" + std::to_string(n);
    sensors.push_back({name, n, r.dir / ("cal-" + name + ".json"), kRate});
  }
  ASSERT_NO_FATAL_FAILURE(r.start_gaitd(sensors));
  // gaitd is up when it answers; its socket is bound before the first frame is sent.
  const Json d_start = device_of(r.sock, "n0");
  ASSERT_EQ(counter(d_start, "frames"), 0u) << "the bus was not quiet: " << d_start.dump();
  const std::uint64_t backlog0 = backlog_drops();
  const pid_t gaitd_pid = peer_pid(r.watch->fd());
  const double cpu0 = cpu_seconds(gaitd_pid), idle0 = idle_seconds();
  double cpu_flood = 0.0, idle_flood = 0.0;

  step("flooding");
  // The sender paces the frames at their sample times, several per system call.
  std::atomic<bool> sending{true};
  std::uint64_t sent = 0, sent_in_flood = 0;
  double flood_wall_s = 0.0;
  std::thread sender([&] {
    RawCan can(r.iface);
    const auto t0 = Clock::now();
    std::size_t i = 0;
    while (i < plan.size()) {
      const double now = seconds_since(t0);
      std::size_t j = i;
      while (j < plan.size() && plan[j].t_s <= now)
        ++j;
      std::vector<can_frame> batch;
      batch.reserve(j - i);
      for (std::size_t k = i; k < j; ++k)
        batch.push_back(plan[k].k);
      const std::size_t ok = can.send_many(batch.data(), batch.size());
      sent += ok;
      for (std::size_t k = i; k < j; ++k) {
        if (plan[k].t_s < kFloodS && k - i < ok)
          ++sent_in_flood;
      }
      if (i < in_flood && j >= in_flood) {
        flood_wall_s = seconds_since(t0);
        cpu_flood = cpu_seconds(gaitd_pid) - cpu0;
        idle_flood = idle_seconds() - idle0;
      }
      i = j;
      std::this_thread::sleep_for(1ms);
    }
    sending = false;
  });
  // Strides meanwhile, from every sensor.
  const bool finished = watch_while_sending(*r.watch, sending, 40s);
  sender.join();
  ASSERT_TRUE(finished) << "the sender did not finish in time";
  step("counting");
  // gaitd has read everything when its frame counter stops moving.
  Json d;
  std::uint64_t last = ~0ULL;
  for (int i = 0; i < 50; ++i) {
    d = device_of(r.sock, "n0");
    if (counter(d, "frames") + counter(d, "drops") >= sent || counter(d, "frames") == last)
      break;
    last = counter(d, "frames");
    std::this_thread::sleep_for(200ms);
  }
  const std::uint64_t backlog = backlog_drops() - backlog0;
  const Json status = query(r.sock, "?STATUS;", "STATUS");
  const std::uint64_t frames = counter(d, "frames"), drops = counter(d, "drops");

  auto per = strides_by_device(*r.watch);  // valid, invalid
  std::ostringstream strides_text;
  for (const auto& [dev, vi] : per)
    strides_text << " " << dev << " " << vi.first << "/" << vi.second;
  std::uint64_t gaps = 0, samples = 0;
  for (const Json& dev : status["devices"]) {
    gaps += counter(dev, "counter_gaps");
    samples += counter(dev, "samples");
  }
  std::cout << "FIGURE flood: " << sent << " frames sent (" << sent_in_flood << " in the flood in "
            << flood_wall_s << " s = " << (flood_wall_s > 0 ? sent_in_flood / flood_wall_s : 0)
            << " frames/s, then node 0 alone), gaitd received " << frames << ", kernel drops "
            << drops << " (socket queue), backlog drops " << backlog << ", decode_errors "
            << counter(d, "decode_errors") << ", counter_gaps (all sensors) " << gaps
            << ", samples (all sensors) " << samples
            << "; strides valid/invalid:" << strides_text.str() << "; n0 " << counters_of(d)
            << "\nFIGURE flood: in the flood gaitd was charged " << cpu_flood
            << " s of CPU (UML's tick accounting, not a measure) in " << flood_wall_s
            << " s, the guest was idle " << idle_flood << " s; net.core.rmem_default "
            << slurp("/proc/sys/net/core/rmem_default");
  {
    std::istringstream log(r.log());
    int shown = 0;
    for (std::string l; std::getline(log, l) && shown < 10;) {
      if (l.find("warn") != std::string::npos || l.find("drop") != std::string::npos) {
        std::cout << "  gaitd log: " << l << "\n";
        ++shown;
      }
    }
    std::cout << "  gaitd log lines about drops or warnings: " << shown << "\n";
  }

  EXPECT_EQ(sent, plan.size()) << "the sender could not send every frame";
  ASSERT_GT(flood_wall_s, 0.0);
  EXPECT_GE(sent_in_flood / flood_wall_s, 7000.0) << "not a flood: the sender was too slow";
  // Every frame is accounted for: received, or counted as dropped.
  EXPECT_EQ(frames + drops + backlog, sent) << d.dump();
  // Frames lost show in the decoders too (a sample without its gyro or accel frame, or a gap
  // in a counter).
  if (drops + backlog > 0) {
    EXPECT_GT(counter(d, "decode_errors") + gaps, 0u) << status.dump();
  }
  // Kernel drops are logged too, rate-limited (the first report at once, then one per 10 s).
  if (drops > 0) {
    EXPECT_NE(r.log().find("the kernel dropped"), std::string::npos)
        << "gaitd logged nothing about " << drops << " dropped frames";
  }
  // Strides throughout: nodes 1..15 send only in the flood, so their strides are the flood's
  // (invalid ones too: frames were lost); node 0 gives valid ones after it.
  int flood_strides = 0, sensors_with_strides = 0;
  for (int n = 1; n < kNodes; ++n) {
    const auto& vi = per["n" + std::to_string(n)];
    flood_strides += vi.first + vi.second;
    sensors_with_strides += vi.first + vi.second > 0 ? 1 : 0;
  }
  std::cout << "FIGURE flood: " << flood_strides << " strides from nodes 1..15 in the flood, "
            << sensors_with_strides << " of them gave one\n";
  // A lower bound that gaitd meets even with 60 % of the frames lost (UML, UBSan, a loaded
  // host: the guest's one CPU is saturated); a gaitd that stops reading or computing in the
  // flood gives none.
  EXPECT_GE(flood_strides, 8) << "gaitd stopped producing strides in the flood";
  EXPECT_GE(sensors_with_strides, 5) << "gaitd stopped producing strides in the flood";
  EXPECT_GE(per["n0"].first, 3) << "node 0 gave too few valid strides";
  ASSERT_TRUE(r.gaitd->running()) << "gaitd died in the flood";
}

// ---------------------------------------------------------------------------------------
// Scaling (issue 8): 1, 4 and 16 sensors on one bus and 64 on four, each at 200 Hz (two data
// frames a sample and a status frame at 10 Hz: 410 frames/s a sensor), for the frames lost
// and the guest's load as the sensors grow. Latency is measured on the host path
// (bench/gaitd-load); a guest's clocks are no basis for it, nor for a process's CPU time: UML
// charges its timer ticks in bursts (a 200 Hz sensor's gaitd was charged 24 % of the CPU with
// the guest 83 % idle), so only the guest's idle time is reported. Run it alone with
//   ctest --test-dir build/ci-vcan -R vcan.gaitd_load -V | grep FIGURE

// VmRSS of a process, MB.
double rss_mb(pid_t pid) {
  std::istringstream in(slurp("/proc/" + std::to_string(pid) + "/status"));
  for (std::string line; std::getline(in, line);) {
    if (line.rfind("VmRSS:", 0) == 0)
      return std::stod(line.substr(6)) / 1024.0;  // kB
  }
  return 0.0;
}

struct BusFrame {
  double t_s;  // from the start of the walk
  int bus;
  can_frame k;
};

struct ScalingRow {
  int sensors;
  int buses;  // 16 sensors a bus at most (the native protocol's node ids)
};

void run_scaling_row(const ScalingRow& row) {
  constexpr double kRate = 200.0, kWalkS = 6.0;
  const std::vector<std::string> ifaces{
      env_or("GAITD_VCAN_IF0", "vcan0"), env_or("GAITD_VCAN_IF1", "vcan1"),
      env_or("GAITD_VCAN_IF2", "vcan2"), env_or("GAITD_VCAN_IF3", "vcan3")};
  ASSERT_LE(row.buses, static_cast<int>(ifaces.size()));
  ASSERT_LE(row.sensors, 16 * row.buses);
  const std::string label = std::to_string(row.sensors) + " sensors on " +
                            std::to_string(row.buses) + (row.buses == 1 ? " bus" : " buses");
  Rig r(ifaces[0]);
  // One gaitd-sim walk per bus (its own seed; the sensors' gait cycles staggered), as a
  // candump log that this test then sends at its time stamps.
  std::vector<SensorSpec> sensors;
  std::vector<BusFrame> plan;
  step(label + ": generating the walks");
  for (int b = 0; b < row.buses; ++b) {
    const int n_here = std::min(16, row.sensors - 16 * b);
    const std::string log = r.dir / ("bus" + std::to_string(b) + ".log");
    const std::string cal = r.dir / ("cal" + std::to_string(b) + ".json");
    std::vector<std::string> args = walk_to_candump(log, cal, kWalkS, kRate);
    args.insert(args.end(), {"--seed", std::to_string(1 + 100 * b)});
    for (int n = 0; n < n_here; ++n) {
      const std::string name = "b" + std::to_string(b) + "n" + std::to_string(n);
      args.push_back("--sensor");
      args.push_back(name + ":" + std::to_string(n) + ":" + std::to_string(0.08 * n + 0.02 * b));
      // gaitd-sim writes one calibration per unit, named after it when there are several.
      const std::string cal_of =
          n_here == 1 ? cal : r.dir / ("cal" + std::to_string(b) + "-" + name + ".json");
      sensors.push_back({name, n, cal_of, kRate, ifaces[static_cast<std::size_t>(b)]});
    }
    Child gen(args, r.dir / "gen.log", r.dir / "gen.log");
    ASSERT_EQ(gen.wait(), 0) << slurp(r.dir / "gen.log");
    for (const TimedFrame& f : read_plan(log, [](double, int) { return true; }))
      plan.push_back({f.t_s, b, f.k});
  }
  std::stable_sort(plan.begin(), plan.end(),
                   [](const BusFrame& x, const BusFrame& y) { return x.t_s < y.t_s; });
  ASSERT_GT(plan.size(), static_cast<std::size_t>(0.95 * kWalkS * row.sensors * 2 * kRate));

  ASSERT_NO_FATAL_FAILURE(r.start_gaitd(sensors));
  for (int b = 0; b < row.buses; ++b) {  // gaitd is up and every bus is quiet
    const Json d = device_of(r.sock, "b" + std::to_string(b) + "n0");
    ASSERT_EQ(counter(d, "frames"), 0u) << "bus " << b << " was not quiet: " << d.dump();
  }
  const pid_t gaitd_pid = peer_pid(r.watch->fd());
  const std::uint64_t backlog0 = backlog_drops();

  step(label + ": sending");
  std::atomic<bool> sending{true};
  std::uint64_t sent = 0;
  double wall_s = 0.0, cpu_s = 0.0, idle_s = 0.0, rss = 0.0;
  std::thread sender([&] {
    std::vector<std::unique_ptr<RawCan>> can;
    for (int b = 0; b < row.buses; ++b)
      can.push_back(std::make_unique<RawCan>(ifaces[static_cast<std::size_t>(b)]));
    std::vector<std::vector<can_frame>> batch(static_cast<std::size_t>(row.buses));
    const double cpu0 = cpu_seconds(gaitd_pid), idle0 = idle_seconds();
    const auto t0 = Clock::now();
    std::size_t i = 0;
    while (i < plan.size()) {
      const double now = seconds_since(t0);
      for (auto& bb : batch)
        bb.clear();
      for (; i < plan.size() && plan[i].t_s <= now; ++i)
        batch[static_cast<std::size_t>(plan[i].bus)].push_back(plan[i].k);
      for (int b = 0; b < row.buses; ++b) {
        const auto& bb = batch[static_cast<std::size_t>(b)];
        if (!bb.empty())
          sent += can[static_cast<std::size_t>(b)]->send_many(bb.data(), bb.size());
      }
      std::this_thread::sleep_for(1ms);
    }
    wall_s = seconds_since(t0);
    cpu_s = cpu_seconds(gaitd_pid) - cpu0;
    idle_s = idle_seconds() - idle0;
    rss = rss_mb(gaitd_pid);
    sending = false;
  });
  const bool finished = watch_while_sending(*r.watch, sending, 30s);
  sender.join();
  ASSERT_TRUE(finished) << "the sender did not finish in time";

  step(label + ": counting");
  // gaitd has read everything when its frame counters stop moving; the last strides come
  // end_still_s into the walk's last foot-flat.
  std::uint64_t frames = 0, drops = 0, last = ~0ULL;
  for (int k = 0; k < 50; ++k) {
    r.watch->until([](const Json&) { return false; }, 200ms);
    frames = drops = 0;
    for (int b = 0; b < row.buses; ++b) {
      const Json d = device_of(r.sock, "b" + std::to_string(b) + "n0");
      frames += counter(d, "frames");
      drops += counter(d, "drops");
    }
    if (frames == last)
      break;
    last = frames;
  }
  const std::uint64_t backlog = backlog_drops() - backlog0;
  const Json status = query(r.sock, "?STATUS;", "STATUS");
  std::uint64_t gaps = 0, decode_errors = 0;
  for (const Json& dev : status["devices"]) {
    gaps += counter(dev, "counter_gaps");
    decode_errors += counter(dev, "decode_errors");
  }
  auto per = strides_by_device(*r.watch);  // valid, invalid
  int valid = 0, invalid = 0;
  for (const auto& [dev, vi] : per) {
    valid += vi.first;
    invalid += vi.second;
  }
  const double fps = wall_s > 0 ? static_cast<double>(sent) / wall_s : 0.0;
  std::cout << "FIGURE scaling: " << label << " at " << kRate << " Hz: " << sent
            << " frames sent in " << wall_s << " s (" << fps << " frames/s), gaitd received "
            << frames << ", kernel drops " << drops << " (socket queues), backlog drops " << backlog
            << ", decode_errors " << decode_errors << ", counter_gaps " << gaps
            << "; the guest busy " << wall_s - idle_s << " s of " << wall_s
            << " (the sender, the kernel and gaitd), gaitd charged " << cpu_s
            << " s (UML's tick accounting, not a measure); VmRSS " << rss
            << " MB; strides valid/invalid " << valid << "/" << invalid
            << ", sensors with a stride " << per.size() << " of " << row.sensors << std::endl;

  EXPECT_EQ(sent, plan.size()) << "the sender could not send every frame";
  // Every frame is accounted for: received, or counted as dropped.
  EXPECT_EQ(frames + drops + backlog, sent) << status.dump();
  // Every sensor gives strides when nothing was lost; with frames lost (a guest whose one CPU
  // is saturated by the sender, the kernel and gaitd together) most still do.
  const std::size_t want =
      drops + backlog == 0 ? static_cast<std::size_t>(row.sensors) : (row.sensors + 1) / 2;
  EXPECT_GE(per.size(), want) << "sensors without a stride";
  ASSERT_TRUE(r.gaitd->running()) << "gaitd died";
}

TEST(GaitdVcanLoad, FramesAndCpuFromOneToSixtyFourSensorsOnFourBuses) {
  const Deadline deadline(110);
  for (const ScalingRow& row :
       {ScalingRow{1, 1}, ScalingRow{4, 1}, ScalingRow{16, 1}, ScalingRow{64, 4}}) {
    ASSERT_NO_FATAL_FAILURE(run_scaling_row(row));
  }
}

}  // namespace
}  // namespace gaitd::testing
