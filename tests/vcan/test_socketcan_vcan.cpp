// The SocketCAN transport against a real virtual CAN bus. Needs vcan interfaces, root (for
// `ip link`) and can-utils: tests/vcan/run-vcan-test.sh provides them, natively when the host
// kernel has vcan, otherwise inside User-Mode Linux (docs/testing-vcan.md). Not for running
// directly on a host without CAN: every test would fail, on purpose.
//
// Interfaces (set by the runner): GAITD_VCAN_IF0 (default vcan0) for traffic, GAITD_VCAN_IF1
// (vcan1) for the tests that take the link down or delete it, GAITD_VCAN_SPARE (vcan7) for
// one created during a test. All are created with mtu 72 (CAN FD).
#include <fcntl.h>
#include <linux/can/error.h>
#include <spawn.h>
#include <sys/wait.h>
#include <unistd.h>

#include <gtest/gtest.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <csignal>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <ctime>
#include <fstream>
#include <iostream>
#include <optional>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include <boost/asio/io_context.hpp>

#include "gaitd/drivers/socketcan.hpp"

extern char** environ;

namespace gaitd::drivers {
namespace {

using namespace std::chrono_literals;
using proto::CanFrame;

std::string env_or(const char* name, const char* fallback) {
  const char* v = std::getenv(name);
  return (v != nullptr && *v != '\0') ? v : fallback;
}
const std::string& if0() {
  static const std::string s = env_or("GAITD_VCAN_IF0", "vcan0");
  return s;
}
const std::string& if1() {
  static const std::string s = env_or("GAITD_VCAN_IF1", "vcan1");
  return s;
}
const std::string& spare() {
  static const std::string s = env_or("GAITD_VCAN_SPARE", "vcan7");
  return s;
}

// Runs a shell command; its exit status (-1 when it did not exit normally).
int sh(const std::string& cmd) {
  const int r = std::system(cmd.c_str());
  return (r != -1 && WIFEXITED(r)) ? WEXITSTATUS(r) : -1;
}

double realtime_now() {
  timespec ts{};
  clock_gettime(CLOCK_REALTIME, &ts);
  return static_cast<double>(ts.tv_sec) + 1e-9 * static_cast<double>(ts.tv_nsec);
}

// Runs `io` until pred() or the timeout; whether pred() became true.
template <class Pred>
bool run_until(boost::asio::io_context& io, Pred pred, std::chrono::milliseconds timeout = 5s) {
  const auto end = std::chrono::steady_clock::now() + timeout;
  while (!pred()) {
    if (std::chrono::steady_clock::now() > end)
      return false;
    io.restart();
    io.run_for(2ms);
  }
  return true;
}

void run_for(boost::asio::io_context& io, std::chrono::milliseconds d) {
  run_until(
      io, [] { return false; }, d);
}

// Everything a receiver delivered.
struct Capture {
  std::vector<CanFrame> frames;
  std::vector<CanErrorFrame> errors;
  std::vector<LinkStateChange> states;
  std::vector<KernelDrops> drops;

  SocketCanReceiver::FrameHandler frame_handler() {
    return [this](std::span<const CanFrame> b) { frames.insert(frames.end(), b.begin(), b.end()); };
  }
  SocketCanReceiver::EventHandler event_handler() {
    return [this](const CanEvent& e) {
      if (const auto* s = std::get_if<LinkStateChange>(&e))
        states.push_back(*s);
      else if (const auto* x = std::get_if<CanErrorFrame>(&e))
        errors.push_back(*x);
      else if (const auto* d = std::get_if<KernelDrops>(&e))
        drops.push_back(*d);
    };
  }
  bool saw(LinkState s, std::size_t from = 0) const {
    return std::any_of(states.begin() + static_cast<std::ptrdiff_t>(std::min(from, states.size())),
                       states.end(), [&](const LinkStateChange& c) { return c.state == s; });
  }
};

CanFrame frame(std::uint32_t id, std::vector<std::uint8_t> bytes, bool extended = false,
               bool fd = false) {
  CanFrame f;
  f.id = id;
  f.extended = extended;
  f.fd = fd;
  f.len = static_cast<std::uint8_t>(bytes.size());
  std::copy(bytes.begin(), bytes.end(), f.data.begin());
  return f;
}

std::vector<std::uint8_t> pattern(std::size_t n, std::uint8_t seed) {
  std::vector<std::uint8_t> v(n);
  for (std::size_t i = 0; i < n; ++i)
    v[i] = static_cast<std::uint8_t>(seed + 7 * i);
  return v;
}

SocketCanSettings rx_settings(const std::string& iface) {
  SocketCanSettings s;
  s.interface = iface;
  s.backoff = {20ms, 160ms};
  return s;
}
SocketCanSenderSettings tx_settings(const std::string& iface, bool fd = false) {
  SocketCanSenderSettings s;
  s.interface = iface;
  s.fd = fd;
  s.backoff = {20ms, 160ms};
  return s;
}

// One line for the acceptance note, also kept as a test property in the XML output.
void report(const std::string& key, const std::string& line) {
  std::cout << "[vcan] " << key << ": " << line << std::endl;
  ::testing::Test::RecordProperty(key, line);
}

// Makes sure a test starts with the interface present and up (a failed test may have left
// it down or deleted).
void ensure_link(const std::string& iface) {
  sh("ip link show dev " + iface + " >/dev/null 2>&1 || ip link add dev " + iface + " type vcan");
  sh("ip link set dev " + iface + " mtu 72 up");
}

// ---------------------------------------------------------------------------------------

TEST(VcanEnvironment, InterfacesAndCanUtilsArePresent) {
  for (const std::string& i : {if0(), if1()})
    ASSERT_EQ(sh("ip link show dev " + i + " >/dev/null"), 0) << i << " missing";
  ASSERT_EQ(sh("command -v cansend >/dev/null && command -v candump >/dev/null"), 0)
      << "can-utils missing (scripts/setup.sh installs it)";
  std::ifstream mtu("/sys/class/net/" + if0() + "/mtu");
  int m = 0;
  mtu >> m;
  EXPECT_EQ(m, 72) << if0() << " should have mtu 72 for CAN FD";
}

TEST(SenderToReceiver, ClassicFramesArriveInOrderWithKernelTimeStamps) {
  boost::asio::io_context io;
  Capture cap;
  SocketCanSettings rs = rx_settings(if0());
  rs.filters = {CanIdFilter::exact(0x123), CanIdFilter::exact(0x18FF1234, true)};
  SocketCanReceiver rx(io, rs, cap.frame_handler(), cap.event_handler());
  SocketCanSender tx(io, tx_settings(if0()));
  rx.start();
  tx.start();
  ASSERT_EQ(rx.state(), LinkState::kUp);
  ASSERT_EQ(tx.state(), LinkState::kUp);

  std::vector<CanFrame> expected;
  int other = 0;
  const double t0 = realtime_now();
  for (int i = 0; i < 200; ++i) {
    const CanFrame f = (i % 2 == 0)
                           ? frame(0x123, pattern(static_cast<std::size_t>(i % 9), 0x10))
                           : frame(0x18FF1234, pattern(8, static_cast<std::uint8_t>(i)), true);
    ASSERT_TRUE(tx.send(f)) << i;
    expected.push_back(f);
    if (i % 4 == 0) {  // an id outside the filters, and the same 0x123 as an extended id
      ASSERT_TRUE(tx.send(frame(i % 8 == 0 ? 0x124 : 0x123, {1, 2}, i % 8 != 0)));
      ++other;
    }
  }
  ASSERT_TRUE(run_until(io, [&] { return cap.frames.size() >= expected.size(); }));
  run_for(io, 50ms);  // nothing more may come
  const double t1 = realtime_now();

  ASSERT_EQ(cap.frames.size(), expected.size());
  std::uint64_t bytes = 0;
  for (std::size_t i = 0; i < expected.size(); ++i) {
    const CanFrame& g = cap.frames[i];
    EXPECT_EQ(g.id, expected[i].id) << i;
    EXPECT_EQ(g.extended, expected[i].extended) << i;
    EXPECT_FALSE(g.fd);
    ASSERT_EQ(g.len, expected[i].len) << i;
    EXPECT_TRUE(std::equal(g.data.begin(), g.data.begin() + g.len, expected[i].data.begin()));
    EXPECT_GE(g.t_s, t0 - 1e-3) << i;
    EXPECT_LE(g.t_s, t1 + 1e-3) << i;
    if (i > 0) {
      EXPECT_GE(g.t_s, cap.frames[i - 1].t_s) << "time stamps go backwards at " << i;
    }
    bytes += g.len;
  }
  const SocketCanCounters& c = rx.counters();
  EXPECT_EQ(c.frames, expected.size());
  EXPECT_EQ(c.bytes, bytes);
  EXPECT_EQ(c.unexpected, 0U);
  EXPECT_EQ(c.kernel_drops, 0U);
  EXPECT_EQ(tx.counters().frames, expected.size() + static_cast<std::size_t>(other));
  report("classic", "sent " + std::to_string(tx.counters().frames) + " (" +
                        std::to_string(expected.size()) + " matching the filters, " +
                        std::to_string(other) + " not), received " + std::to_string(c.frames) +
                        ", bytes " + std::to_string(c.bytes) + ", unexpected " +
                        std::to_string(c.unexpected) + ", kernel drops " +
                        std::to_string(c.kernel_drops) + ", time span " +
                        std::to_string(cap.frames.back().t_s - cap.frames.front().t_s) + " s");
}

TEST(SenderToReceiver, CanFdFramesAndClassicFramesOnAnFdSocket) {
  boost::asio::io_context io;
  Capture fd_cap, classic_cap;
  SocketCanSettings fs = rx_settings(if0());
  fs.fd = true;
  SocketCanReceiver fd_rx(io, fs, fd_cap.frame_handler(), fd_cap.event_handler());
  SocketCanReceiver classic_rx(io, rx_settings(if0()), classic_cap.frame_handler());
  SocketCanSender tx(io, tx_settings(if0(), true));
  SocketCanSender classic_tx(io, tx_settings(if0(), false));
  fd_rx.start();
  classic_rx.start();
  tx.start();
  classic_tx.start();
  ASSERT_EQ(fd_rx.state(), LinkState::kUp);

  std::vector<CanFrame> sent;
  for (std::size_t len : {0, 1, 8, 12, 16, 20, 24, 32, 48, 64}) {
    sent.push_back(frame(0x0F0 + static_cast<std::uint32_t>(len), pattern(len, 0x33), false, true));
    sent.push_back(
        frame(0x1F000000 + static_cast<std::uint32_t>(len), pattern(len, 0x44), true, true));
  }
  sent.push_back(frame(0x7FF, pattern(8, 0x55)));  // classic, through the FD sender
  for (const CanFrame& f : sent)
    ASSERT_TRUE(tx.send(f));
  EXPECT_FALSE(classic_tx.send(sent.front())) << "an FD frame needs an FD sender";

  ASSERT_TRUE(run_until(io, [&] { return fd_cap.frames.size() >= sent.size(); }));
  ASSERT_TRUE(run_until(io, [&] { return !classic_cap.frames.empty(); }));
  run_for(io, 30ms);
  ASSERT_EQ(fd_cap.frames.size(), sent.size());
  for (std::size_t i = 0; i < sent.size(); ++i) {
    const CanFrame& g = fd_cap.frames[i];
    EXPECT_EQ(g.id, sent[i].id);
    EXPECT_EQ(g.extended, sent[i].extended);
    EXPECT_EQ(g.fd, sent[i].fd) << i;
    ASSERT_EQ(g.len, sent[i].len);
    EXPECT_TRUE(std::equal(g.data.begin(), g.data.begin() + g.len, sent[i].data.begin()));
  }
  // A socket without CAN_RAW_FD_FRAMES never sees FD frames: only the classic one arrives.
  ASSERT_EQ(classic_cap.frames.size(), 1U);
  EXPECT_EQ(classic_cap.frames[0].id, 0x7FFU);
  EXPECT_EQ(fd_rx.counters().fd_frames, sent.size() - 1);
  report("fd", "sent " + std::to_string(tx.counters().frames) + " (" +
                   std::to_string(sent.size() - 1) + " FD up to 64 bytes, 1 classic), FD socket " +
                   "received " + std::to_string(fd_rx.counters().frames) + " (" +
                   std::to_string(fd_rx.counters().fd_frames) + " FD), classic socket received " +
                   std::to_string(classic_rx.counters().frames));
}

TEST(Cansend, FramesFromCanUtilsReachTheReceiver) {
  boost::asio::io_context io;
  Capture cap;
  SocketCanSettings s = rx_settings(if0());
  s.fd = true;
  SocketCanReceiver rx(io, s, cap.frame_handler());
  rx.start();
  ASSERT_EQ(rx.state(), LinkState::kUp);
  std::string fd_data;
  for (int i = 0; i < 64; ++i) {
    char b[3];
    std::snprintf(b, sizeof b, "%02X", i);
    fd_data += b;
  }
  ASSERT_EQ(sh("cansend " + if0() + " 123#DEADBEEF"), 0);
  ASSERT_EQ(sh("cansend " + if0() + " 1F334455#1122334455667788"), 0);
  ASSERT_EQ(sh("cansend " + if0() + " 321##1" + fd_data), 0);  // FD with bit-rate switch
  ASSERT_EQ(sh("cansend " + if0() + " 7FF#"), 0);
  ASSERT_TRUE(run_until(io, [&] { return cap.frames.size() >= 4; }));
  ASSERT_EQ(cap.frames.size(), 4U);
  EXPECT_EQ(cap.frames[0].id, 0x123U);
  EXPECT_FALSE(cap.frames[0].extended);
  ASSERT_EQ(cap.frames[0].len, 4);
  EXPECT_EQ(cap.frames[0].data[0], 0xDE);
  EXPECT_EQ(cap.frames[0].data[3], 0xEF);
  EXPECT_EQ(cap.frames[1].id, 0x1F334455U);
  EXPECT_TRUE(cap.frames[1].extended);
  EXPECT_EQ(cap.frames[1].len, 8);
  EXPECT_EQ(cap.frames[1].data[7], 0x88);
  EXPECT_EQ(cap.frames[2].id, 0x321U);
  EXPECT_TRUE(cap.frames[2].fd);
  ASSERT_EQ(cap.frames[2].len, 64);
  EXPECT_EQ(cap.frames[2].data[63], 63);
  EXPECT_EQ(cap.frames[3].id, 0x7FFU);
  EXPECT_EQ(cap.frames[3].len, 0);
  report("cansend", "cansend sent 4 (classic, extended, FD 64 bytes, empty), received " +
                        std::to_string(rx.counters().frames));
}

TEST(KernelFilter, OnlyTheConfiguredIdsArrive) {
  boost::asio::io_context io;
  Capture cap;
  SocketCanSettings s = rx_settings(if0());
  s.filters = {{0x100, 0x700, false}, CanIdFilter::exact(0x1ABCDE, true)};  // 0x100..0x1FF
  SocketCanReceiver rx(io, s, cap.frame_handler());
  SocketCanSender tx(io, tx_settings(if0()));
  rx.start();
  tx.start();
  for (std::uint32_t id = 0; id < 0x400; ++id)
    ASSERT_TRUE(tx.send(frame(id, {static_cast<std::uint8_t>(id)})));
  ASSERT_TRUE(tx.send(frame(0x100, {1}, true)));     // same bits, extended: not wanted
  ASSERT_TRUE(tx.send(frame(0x1ABCDE, {2}, true)));  // wanted
  ASSERT_TRUE(tx.send(frame(0x1ABCDF, {3}, true)));  // not wanted
  ASSERT_EQ(sh("cansend " + if0() + " 150#R"), 0);   // remote frame in range: not wanted
  ASSERT_TRUE(run_until(io, [&] { return cap.frames.size() >= 257; }));
  run_for(io, 50ms);
  ASSERT_EQ(cap.frames.size(), 257U);
  for (std::size_t i = 0; i < 256; ++i) {
    EXPECT_EQ(cap.frames[i].id, 0x100 + i);
    EXPECT_FALSE(cap.frames[i].extended);
  }
  EXPECT_EQ(cap.frames[256].id, 0x1ABCDEU);
  EXPECT_TRUE(cap.frames[256].extended);
  EXPECT_EQ(rx.counters().unexpected, 0U) << "the kernel, not user space, filtered";
  report("filter", "sent " + std::to_string(tx.counters().frames + 1) +
                       " (1024 standard ids, 3 extended, 1 remote), passed the kernel filter " +
                       std::to_string(rx.counters().frames) + " (expected 257), unexpected " +
                       std::to_string(rx.counters().unexpected));
}

// A parsed candump -L line: "(1700000000.123456) vcan0 123#DEADBEEF" or "... 123##1AABB".
struct LogLine {
  double t_s = 0.0;
  std::string iface;
  CanFrame f;
};

std::optional<LogLine> parse_candump_line(const std::string& line) {
  LogLine l;
  std::istringstream in(line);
  std::string ts, frame_text;
  if (!(in >> ts >> l.iface >> frame_text) || ts.size() < 3 || ts.front() != '(' ||
      ts.back() != ')')
    return std::nullopt;
  l.t_s = std::strtod(ts.c_str() + 1, nullptr);
  const auto hash = frame_text.find('#');
  if (hash == std::string::npos)
    return std::nullopt;
  const std::string id = frame_text.substr(0, hash);
  l.f.id = static_cast<std::uint32_t>(std::stoul(id, nullptr, 16));
  l.f.extended = id.size() == 8;
  std::size_t pos = hash + 1;
  if (pos < frame_text.size() && frame_text[pos] == '#') {  // FD: "##<flags nibble><data>"
    l.f.fd = true;
    pos += 2;
  }
  const std::string data = frame_text.substr(std::min(pos, frame_text.size()));
  if (data.size() % 2 != 0 || data.size() / 2 > 64)
    return std::nullopt;
  l.f.len = static_cast<std::uint8_t>(data.size() / 2);
  for (std::size_t i = 0; i < l.f.len; ++i)
    l.f.data[i] = static_cast<std::uint8_t>(std::stoul(data.substr(2 * i, 2), nullptr, 16));
  return l;
}

// Whether a CAN_RAW filter for `hex_id` on `iface` is registered (candump has bound).
bool filter_registered(const std::string& iface, const std::string& hex_id) {
  for (const char* list : {"/proc/net/can/rcvlist_fil", "/proc/net/can/rcvlist_sff"}) {
    std::ifstream in(list);
    std::string line;
    while (std::getline(in, line)) {
      std::istringstream w(line);
      std::string dev, id;
      if (w >> dev >> id && dev == iface && id == hex_id)
        return true;
    }
  }
  return false;
}

TEST(Candump, LogsTheFramesTheSenderSent) {
  constexpr int kFrames = 40;
  char log_path[] = "/tmp/gaitd-candump-XXXXXX";
  const int log_fd = mkstemp(log_path);
  ASSERT_GE(log_fd, 0);
  close(log_fd);

  // candump -L -n 40 <if0>,321:7FF > log_path, terminating after 40 frames (or 5 s idle).
  const std::string filter = if0() + ",321:7FF";
  std::vector<std::string> args = {"candump", "-L",   "-n",  std::to_string(kFrames),
                                   "-T",      "5000", filter};
  std::vector<char*> argv;
  for (std::string& a : args)
    argv.push_back(a.data());
  argv.push_back(nullptr);
  posix_spawn_file_actions_t actions;
  posix_spawn_file_actions_init(&actions);
  posix_spawn_file_actions_addopen(&actions, STDOUT_FILENO, log_path, O_WRONLY | O_TRUNC, 0);
  pid_t pid = -1;
  const int spawned = posix_spawnp(&pid, "candump", &actions, nullptr, argv.data(), environ);
  posix_spawn_file_actions_destroy(&actions);
  ASSERT_EQ(spawned, 0) << "cannot run candump";

  // Wait until candump's filter is registered, so that it sees every frame.
  const auto deadline = std::chrono::steady_clock::now() + 3s;
  while (!filter_registered(if0(), "321") && std::chrono::steady_clock::now() < deadline)
    std::this_thread::sleep_for(5ms);
  const bool ready = filter_registered(if0(), "321");

  boost::asio::io_context io;
  SocketCanSender tx(io, tx_settings(if0()));
  tx.start();
  std::vector<CanFrame> sent;
  for (int i = 0; i < kFrames; ++i) {
    sent.push_back(
        frame(0x321, pattern(static_cast<std::size_t>(i % 9), static_cast<std::uint8_t>(i))));
    tx.send(sent.back());
    tx.send(frame(0x322, {9}));  // outside candump's filter
  }

  int status = 0;
  pid_t done = 0;
  const auto wait_end = std::chrono::steady_clock::now() + 6s;
  while ((done = waitpid(pid, &status, WNOHANG)) == 0 &&
         std::chrono::steady_clock::now() < wait_end)
    std::this_thread::sleep_for(10ms);
  if (done == 0) {
    kill(pid, SIGKILL);
    waitpid(pid, &status, 0);
  }
  ASSERT_TRUE(ready) << "candump's filter never showed in /proc/net/can";
  ASSERT_EQ(done, pid) << "candump did not end after " << kFrames << " frames";
  ASSERT_TRUE(WIFEXITED(status) && WEXITSTATUS(status) == 0);

  std::ifstream in(log_path);
  std::string line;
  std::vector<LogLine> logged;
  while (std::getline(in, line)) {
    auto l = parse_candump_line(line);
    ASSERT_TRUE(l.has_value()) << "cannot parse candump line: " << line;
    logged.push_back(*l);
  }
  std::remove(log_path);
  ASSERT_EQ(logged.size(), sent.size());
  for (std::size_t i = 0; i < sent.size(); ++i) {
    EXPECT_EQ(logged[i].iface, if0());
    EXPECT_EQ(logged[i].f.id, sent[i].id);
    ASSERT_EQ(logged[i].f.len, sent[i].len) << i;
    EXPECT_TRUE(std::equal(sent[i].data.begin(), sent[i].data.begin() + sent[i].len,
                           logged[i].f.data.begin()));
    if (i > 0) {
      EXPECT_GE(logged[i].t_s, logged[i - 1].t_s);
    }
  }
  report("candump", "sender sent " + std::to_string(tx.counters().frames) + " (" +
                        std::to_string(sent.size()) + " with id 321), candump -L logged " +
                        std::to_string(logged.size()) + ", all ids and data equal");
}

TEST(KernelDrops, CountedWhenTheReceiverDoesNotReadDuringABurst) {
  constexpr int kBurst = 2000;
  boost::asio::io_context io;
  Capture cap;
  SocketCanSettings s = rx_settings(if0());
  s.receive_buffer_bytes = 1;  // the kernel's minimum: a few frames
  s.max_batch = 16;
  SocketCanReceiver rx(io, s, cap.frame_handler(), cap.event_handler());
  SocketCanSender tx(io, tx_settings(if0()));
  rx.start();
  tx.start();
  // The io_context does not run during the burst: the receiver reads nothing.
  int sent = 0;
  for (int i = 0; i < kBurst; ++i)
    sent += tx.send(frame(0x200, {static_cast<std::uint8_t>(i), static_cast<std::uint8_t>(i >> 8)}))
                ? 1
                : 0;
  std::size_t queued = 0;
  auto last_change = std::chrono::steady_clock::now();
  run_until(io, [&] {  // read what was queued, until nothing more comes for 50 ms
    if (cap.frames.size() != queued) {
      queued = cap.frames.size();
      last_change = std::chrono::steady_clock::now();
    }
    return std::chrono::steady_clock::now() - last_change > 50ms;
  });
  queued = cap.frames.size();
  // The drop count travels with the next frame queued after the drops.
  ASSERT_TRUE(tx.send(frame(0x201, {0xAA})));
  ++sent;
  ASSERT_TRUE(run_until(io, [&] { return !cap.frames.empty() && cap.frames.back().id == 0x201; }));

  const SocketCanCounters& c = rx.counters();
  EXPECT_GT(c.kernel_drops, 0U);
  EXPECT_EQ(c.frames + c.kernel_drops, static_cast<std::uint64_t>(sent))
      << "every frame sent is either received or counted as dropped";
  ASSERT_EQ(cap.drops.size(), 1U);
  EXPECT_EQ(cap.drops[0].count, c.kernel_drops);
  // The frames that did arrive are the first of the burst, in order.
  for (std::size_t i = 0; i + 1 < cap.frames.size(); ++i)
    EXPECT_EQ(cap.frames[i].data[0], static_cast<std::uint8_t>(i)) << i;
  report("drops", "burst sent " + std::to_string(sent) + " with SO_RCVBUF at the minimum, " +
                      "received " + std::to_string(c.frames) + " (" + std::to_string(queued) +
                      " queued before the marker), kernel drops (SO_RXQ_OVFL) " +
                      std::to_string(c.kernel_drops) +
                      ", received + dropped = " + std::to_string(c.frames + c.kernel_drops));
}

TEST(ErrorFrames, CountedByClassAndReportedAsEvents) {
  boost::asio::io_context io;
  Capture all, bus_off_only, none;
  SocketCanSettings s_all = rx_settings(if0());
  SocketCanSettings s_bus_off = rx_settings(if0());
  s_bus_off.error_classes = CAN_ERR_BUSOFF;
  SocketCanSettings s_none = rx_settings(if0());
  s_none.error_frames = false;
  SocketCanReceiver rx_all(io, s_all, all.frame_handler(), all.event_handler());
  SocketCanReceiver rx_bus_off(io, s_bus_off, bus_off_only.frame_handler(),
                               bus_off_only.event_handler());
  SocketCanReceiver rx_none(io, s_none, none.frame_handler(), none.event_handler());
  SocketCanSender tx(io, tx_settings(if0()));
  for (auto* r : {&rx_all, &rx_bus_off, &rx_none})
    r->start();
  tx.start();

  // From the sender's raw socket (the kernel passes CAN_ERR_FLAG frames on vcan) ...
  ASSERT_TRUE(tx.send_error_frame(CAN_ERR_BUSOFF));
  ASSERT_TRUE(tx.send_error_frame(
      CAN_ERR_CRTL | CAN_ERR_CNT,
      {0, CAN_ERR_CRTL_RX_PASSIVE | CAN_ERR_CRTL_TX_WARNING, 0, 0, 0, 0, 96, 128}));
  ASSERT_TRUE(tx.send(frame(0x010, {1})));  // a data frame between the error frames
  ASSERT_TRUE(
      tx.send_error_frame(CAN_ERR_PROT | CAN_ERR_ACK, {0, 0, CAN_ERR_PROT_FORM, 0, 0, 0, 0, 0}));
  // ... and from can-utils: an 8-digit id with CAN_ERR_FLAG (0x20000000) is an error frame.
  ASSERT_EQ(sh("cansend " + if0() + " 20000100#0000000000000000"), 0);  // restarted
  ASSERT_EQ(sh("cansend " + if0() + " 20000002#0500000000000000"), 0);  // lost arbitration
  ASSERT_EQ(sh("cansend " + if0() + " 20000040#0000000000000000"), 0);  // bus-off
  ASSERT_TRUE(run_until(io, [&] { return all.errors.size() >= 6 && !all.frames.empty(); }));
  run_for(io, 50ms);

  ASSERT_EQ(all.errors.size(), 6U);
  const SocketCanCounters& c = rx_all.counters();
  EXPECT_EQ(c.error_frames, 6U);
  EXPECT_EQ(c.errors_of(CanErrorClass::kBusOff), 2U);
  EXPECT_EQ(c.errors_of(CanErrorClass::kController), 1U);
  EXPECT_EQ(c.errors_of(CanErrorClass::kErrorCounters), 1U);
  EXPECT_EQ(c.errors_of(CanErrorClass::kProtocol), 1U);
  EXPECT_EQ(c.errors_of(CanErrorClass::kNoAck), 1U);
  EXPECT_EQ(c.errors_of(CanErrorClass::kRestarted), 1U);
  EXPECT_EQ(c.errors_of(CanErrorClass::kLostArbitration), 1U);
  EXPECT_EQ(c.errors_of(CanErrorClass::kTxTimeout), 0U);
  EXPECT_EQ(c.frames, 1U) << "error frames are not data frames";
  EXPECT_EQ(describe(all.errors[1]),
            "controller (tx-warning rx-passive), error-counters (tx 96 rx 128)");
  EXPECT_EQ(all.errors[4].data[0], 5) << "lost arbitration in bit 5";
  ASSERT_EQ(bus_off_only.errors.size(), 2U) << "CAN_RAW_ERR_FILTER selects classes";
  EXPECT_TRUE(none.errors.empty());
  EXPECT_EQ(rx_none.counters().error_frames, 0U);
  EXPECT_EQ(rx_none.counters().frames, 1U);
  std::string classes;
  for (std::size_t i = 0; i < kCanErrorClassCount; ++i)
    if (c.error_classes[i] != 0)
      classes += std::string(classes.empty() ? "" : ", ") +
                 std::string(to_string(static_cast<CanErrorClass>(i))) + " " +
                 std::to_string(c.error_classes[i]);
  report("errors", "injected 6 error frames (3 by SocketCanSender::send_error_frame, 3 by " +
                       std::string("cansend 2000xxxx#...); counted ") +
                       std::to_string(c.error_frames) + " (" + classes + "); bus-off-only filter " +
                       std::to_string(bus_off_only.errors.size()) + ", errors off " +
                       std::to_string(rx_none.counters().error_frames));
}

// Waits for the receiver to report `s` (after index `from` of its state events).
bool wait_state(boost::asio::io_context& io, const Capture& cap, LinkState s, std::size_t from,
                std::chrono::milliseconds timeout = 5s) {
  return run_until(
      io, [&] { return cap.saw(s, from); }, timeout);
}

TEST(Robustness, LinkDownThenUpReportsDownRetriesAndResumes) {
  ensure_link(if1());
  boost::asio::io_context io;
  Capture cap;
  std::vector<LinkState> tx_states;
  SocketCanReceiver rx(io, rx_settings(if1()), cap.frame_handler(), cap.event_handler());
  SocketCanSender tx(io, tx_settings(if1()), [&](const CanEvent& e) {
    if (const auto* c = std::get_if<LinkStateChange>(&e))
      tx_states.push_back(c->state);
  });
  rx.start();
  tx.start();
  ASSERT_TRUE(tx.send(frame(0x101, {1})));
  ASSERT_TRUE(run_until(io, [&] { return cap.frames.size() == 1; }));

  const std::size_t mark = cap.states.size();
  ASSERT_EQ(sh("ip link set dev " + if1() + " down"), 0);
  ASSERT_TRUE(wait_state(io, cap, LinkState::kDown, mark)) << "no kDown after link down";
  const LinkStateChange down = cap.states.back();
  EXPECT_EQ(down.error, ENETDOWN) << down.message;
  EXPECT_FALSE(tx.send(frame(0x102, {2}))) << "a down link refuses frames";
  EXPECT_EQ(tx.state(), LinkState::kDown);
  const auto attempts_at_down = rx.counters().reopen_attempts;
  run_for(io, 500ms);
  const auto retries = rx.counters().reopen_attempts - attempts_at_down;
  EXPECT_GE(retries, 2U) << "retried while down";
  EXPECT_EQ(rx.state(), LinkState::kDown);

  const std::size_t mark_up = cap.states.size();
  ASSERT_EQ(sh("ip link set dev " + if1() + " up"), 0);
  ASSERT_TRUE(wait_state(io, cap, LinkState::kUp, mark_up)) << "no kUp after link up";
  ASSERT_TRUE(run_until(io, [&] { return tx.state() == LinkState::kUp; }));
  ASSERT_TRUE(tx.send(frame(0x103, {3})));
  ASSERT_TRUE(run_until(io, [&] { return cap.frames.size() == 2; }));
  EXPECT_EQ(cap.frames[1].id, 0x103U);
  EXPECT_EQ(tx_states.back(), LinkState::kUp);
  report("link-down-up", "receiver: \"" + down.message + "\", " + std::to_string(retries) +
                             " reopen attempts while down, total opens " +
                             std::to_string(rx.counters().opens) + "; frames before 1, after 1, " +
                             "received " + std::to_string(rx.counters().frames));
}

TEST(Robustness, LinkDeletedAndRecreatedReportsAbsentAndResumes) {
  ensure_link(if1());
  boost::asio::io_context io;
  Capture cap, tx_cap;
  SocketCanReceiver rx(io, rx_settings(if1()), cap.frame_handler(), cap.event_handler());
  SocketCanSender tx(io, tx_settings(if1()), tx_cap.event_handler());
  rx.start();
  tx.start();
  ASSERT_TRUE(tx.send(frame(0x111, {1})));
  ASSERT_TRUE(run_until(io, [&] { return cap.frames.size() == 1; }));

  const std::size_t mark = cap.states.size();
  ASSERT_EQ(sh("ip link del dev " + if1()), 0);
  ASSERT_TRUE(wait_state(io, cap, LinkState::kAbsent, mark)) << "no kAbsent after delete";
  const LinkStateChange absent = cap.states.back();
  EXPECT_EQ(absent.error, ENODEV) << absent.message;
  EXPECT_FALSE(tx.send(frame(0x112, {2})));
  EXPECT_EQ(tx.state(), LinkState::kAbsent);
  ASSERT_FALSE(tx_cap.states.empty());
  const std::string tx_absent = tx_cap.states.back().message;
  const auto attempts_at_absent = rx.counters().reopen_attempts;
  run_for(io, 500ms);
  const auto retries = rx.counters().reopen_attempts - attempts_at_absent;
  EXPECT_GE(retries, 2U);

  const std::size_t mark_up = cap.states.size();
  ASSERT_EQ(
      sh("ip link add dev " + if1() + " type vcan && ip link set dev " + if1() + " mtu 72 up"), 0);
  ASSERT_TRUE(wait_state(io, cap, LinkState::kUp, mark_up)) << "no kUp after re-creation";
  ASSERT_TRUE(run_until(io, [&] { return tx.state() == LinkState::kUp; }));
  ASSERT_TRUE(tx.send(frame(0x113, {3})));
  ASSERT_TRUE(run_until(io, [&] { return cap.frames.size() == 2; }));
  EXPECT_EQ(cap.frames[1].id, 0x113U);
  report("link-deleted", "receiver: \"" + absent.message + "\", sender: \"" + tx_absent + "\", " +
                             std::to_string(retries) +
                             " reopen attempts while absent; after re-creation received " +
                             std::to_string(rx.counters().frames) + " of 2 frames sent while up");
}

TEST(Robustness, StartsBeforeTheInterfaceExists) {
  sh("ip link del dev " + spare() + " 2>/dev/null");
  boost::asio::io_context io;
  Capture cap;
  SocketCanReceiver rx(io, rx_settings(spare()), cap.frame_handler(), cap.event_handler());
  rx.start();
  ASSERT_EQ(rx.state(), LinkState::kAbsent);
  run_for(io, 100ms);
  ASSERT_EQ(sh("ip link add dev " + spare() + " type vcan && ip link set dev " + spare() + " up"),
            0);
  ASSERT_TRUE(wait_state(io, cap, LinkState::kUp, 0));
  SocketCanSender tx(io, tx_settings(spare()));
  tx.start();
  ASSERT_TRUE(tx.send(frame(0x7AB, {0xAB})));
  ASSERT_TRUE(run_until(io, [&] { return cap.frames.size() == 1; }));
  const auto attempts = rx.counters().open_attempts;
  rx.stop();
  tx.stop();
  sh("ip link del dev " + spare());
  report("late-interface", "absent at start, up after " + std::to_string(attempts) +
                               " open attempts, received " + std::to_string(cap.frames.size()));
}

}  // namespace
}  // namespace gaitd::drivers
