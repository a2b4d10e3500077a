// gaitd under faults (issue 7), as a process: kill -9 during a simulated walk and the store
// afterwards, a stalled io_context and the systemd watchdog, abusive clients next to a
// healthy one, and a serial device that is unplugged, fed garbage, bad CRCs and cut frames.
//
// GAITD_RELIABILITY_KILLS=N runs the kill test N times instead of 5 (by hand: 200).
#include <fcntl.h>
#include <signal.h>
#include <sqlite3.h>
#include <sys/socket.h>
#include <sys/un.h>

#include <gtest/gtest.h>

#include <atomic>
#include <cmath>
#include <cstdlib>
#include <iostream>
#include <map>
#include <random>
#include <set>
#include <sstream>
#include <thread>

#include "../drivers/pty_pair.hpp"
#include "gaitd/drivers/sim_unit.hpp"
#include "gaitd/proto/calibration_file.hpp"
#include "gaitd/proto/native_uart.hpp"
#include "gaitd_client.hpp"

namespace gaitd::testing {
namespace {

using namespace std::chrono_literals;

std::string daemon_section(const TempDir& dir, const std::string& extra = "") {
  return "[daemon]\nsocket = \"" + dir / "gaitd.sock" + "\"\nstore = \"" + dir / "gaitd.db" +
         "\"\nrecord_dir = \"" + dir / "rec" + "\"\nlog_level = \"info\"\n" + extra + "\n";
}

std::string sim_sensor(const std::string& name, double phase_offset_s, double speed) {
  std::ostringstream o;
  o << "[[sensor]]\nname = \"" << name << "\"\ntransport = \"sim\"\nspeed = " << speed
    << "\n[sensor.sim]\nphase_offset_s = " << phase_offset_s << "\nduration_s = 0\n\n";
  return o.str();
}

// --- crash safety ---------------------------------------------------------------------------

// The SQLite file, opened directly (not through gaitd's Store).
class Db {
 public:
  explicit Db(const std::string& path) {
    if (sqlite3_open_v2(path.c_str(), &db_, SQLITE_OPEN_READWRITE, nullptr) != SQLITE_OK)
      throw std::runtime_error("cannot open " + path);
    sqlite3_busy_timeout(db_, 5000);
  }
  ~Db() { sqlite3_close_v2(db_); }
  Db(const Db&) = delete;
  Db& operator=(const Db&) = delete;

  // Every row of the query, its columns as text ("" for NULL).
  std::vector<std::vector<std::string>> rows(const std::string& sql,
                                             const std::vector<std::string>& params = {}) {
    sqlite3_stmt* s = nullptr;
    if (sqlite3_prepare_v2(db_, sql.c_str(), -1, &s, nullptr) != SQLITE_OK)
      throw std::runtime_error(sql + ": " + sqlite3_errmsg(db_));
    for (std::size_t i = 0; i < params.size(); ++i)
      sqlite3_bind_text(s, static_cast<int>(i + 1), params[i].c_str(), -1, SQLITE_TRANSIENT);
    std::vector<std::vector<std::string>> out;
    int rc = 0;
    while ((rc = sqlite3_step(s)) == SQLITE_ROW) {
      std::vector<std::string> row;
      for (int c = 0; c < sqlite3_column_count(s); ++c) {
        const auto* t = reinterpret_cast<const char*>(sqlite3_column_text(s, c));
        row.emplace_back(t ? t : "");
      }
      out.push_back(std::move(row));
    }
    sqlite3_finalize(s);
    if (rc != SQLITE_DONE)
      throw std::runtime_error(sql + ": " + sqlite3_errmsg(db_));
    return out;
  }

 private:
  sqlite3* db_ = nullptr;
};

struct Received {
  std::string device;
  std::uint64_t index = 0;
  std::string line;  // exactly as it arrived, without "\n"
};

// Reads lines until the deadline, or until stop(received so far) says so; keeps the STRIDEs.
template <typename Stop>
void collect(Client& c, std::vector<Received>& got, Clock::time_point deadline, Stop stop) {
  while (!stop(got)) {
    const auto left =
        std::chrono::duration_cast<std::chrono::milliseconds>(deadline - Clock::now());
    if (left.count() <= 0)
      return;
    auto l = c.line(left);
    if (!l)
      return;
    const Json j = Json::parse(*l);
    if (j["class"] == "STRIDE")
      got.push_back({j["device"], j["index"].get<std::uint64_t>(), *l});
  }
}

int kills_wanted() {
  const char* e = std::getenv("GAITD_RELIABILITY_KILLS");
  const int n = e != nullptr ? std::atoi(e) : 0;
  return n > 0 ? n : 5;
}

// kill -9 at different moments of a walk (two feet, 8x real time), then a restart on the same
// store: every stride a client received is in the store, byte for byte; the store passes
// PRAGMA integrity_check after every kill; indices have no holes; the sessions that were
// killed are marked unclean.
TEST(Reliability, KillNineLosesNoAnnouncedStride) {
  TempDir dir;
  const std::string cfg =
      daemon_section(dir) + sim_sensor("left_foot", 0.0, 8.0) + sim_sensor("right_foot", 0.66, 8.0);
  const int kills = kills_wanted();
  std::mt19937 rng(20261213);
  std::size_t received_total = 0, stored_not_seen = 0;
  std::map<std::string, std::set<std::uint64_t>> seen;
  static const char* kMoments[] = {"during start-up", "at the first stride", "watching for a while",
                                   "right after a stride", "some time after a stride"};
  for (int k = 0; k < kills; ++k) {
    const int moment = k % 5;
    std::vector<Received> got;
    {
      GaitdChild g(dir, cfg, "gaitd" + std::to_string(k) + ".log");
      std::optional<Client> c;
      if (moment == 0) {
        // Opening the store, beginning the session, binding the socket.
        std::this_thread::sleep_for(
            std::chrono::milliseconds(std::uniform_int_distribution<int>(0, 150)(rng)));
      } else {
        c.emplace(dir / "gaitd.sock");
        c->send("?WATCH={\"enable\":true};\n");
        const auto deadline = Clock::now() + 15s;
        if (moment == 1) {
          collect(*c, got, deadline, [](const auto& v) { return !v.empty(); });
        } else if (moment == 2) {
          const int ms = std::uniform_int_distribution<int>(200, 1500)(rng);
          collect(*c, got, Clock::now() + std::chrono::milliseconds(ms),
                  [](const auto&) { return false; });
        } else {
          const std::size_t n = std::uniform_int_distribution<std::size_t>(2, 8)(rng);
          collect(*c, got, deadline, [n](const auto& v) { return v.size() >= n; });
          if (moment == 4) {
            const int ms = std::uniform_int_distribution<int>(1, 160)(rng);
            collect(*c, got, Clock::now() + std::chrono::milliseconds(ms),
                    [](const auto&) { return false; });
          }
        }
        // (Watching for a while may end before the first stride.)
        ASSERT_TRUE(moment == 2 || !got.empty()) << kMoments[moment] << ": no stride\n" << g.log();
      }
      g.child().signal(SIGKILL);
      EXPECT_EQ(g.child().wait(), 128);
      // What was written to the socket before the kill is still there to read.
      if (c) {
        collect(*c, got, Clock::now() + 2s, [](const auto&) { return false; });
        EXPECT_TRUE(c->eof());
      }
    }
    if (!std::filesystem::exists(dir / "gaitd.db")) {
      ASSERT_TRUE(got.empty());  // killed before it opened the store
      continue;
    }
    Db db(dir / "gaitd.db");
    const auto check = db.rows("PRAGMA integrity_check");
    ASSERT_EQ(check.size(), 1u);
    ASSERT_EQ(check[0][0], "ok") << "after kill " << k;
    for (const Received& r : got) {
      const auto row = db.rows("SELECT json FROM strides WHERE device = ?1 AND idx = ?2",
                               {r.device, std::to_string(r.index)});
      ASSERT_EQ(row.size(), 1u) << "kill " << k << " (" << kMoments[moment] << "): " << r.device
                                << " #" << r.index << " was announced but is not in the store";
      EXPECT_EQ(row[0][0], r.line);
      seen[r.device].insert(r.index);
    }
    received_total += got.size();
  }
  Db db(dir / "gaitd.db");
  EXPECT_EQ(db.rows("PRAGMA integrity_check")[0][0], "ok");
  // Per device, the indices 0 .. n-1, none missing: a killed session does not leave holes.
  std::map<std::string, std::uint64_t> next;
  std::size_t stored = 0;
  for (const auto& row :
       db.rows("SELECT device, count(*), max(idx) FROM strides GROUP BY device")) {
    const std::uint64_t n = std::stoull(row[1]);
    EXPECT_EQ(std::stoull(row[2]) + 1, n) << row[0];
    next[row[0]] = n;
    stored += n;
    stored_not_seen += n - seen[row[0]].size();
  }
  // One session per start that got as far as beginning it (a kill during start-up may come
  // before); none ended cleanly; the last one is "running" until the next start marks it.
  const int sessions = std::stoi(db.rows("SELECT count(*) FROM sessions")[0][0]);
  EXPECT_LE(sessions, kills);
  EXPECT_GE(sessions, kills - (kills + 4) / 5);
  EXPECT_EQ(db.rows("SELECT count(*) FROM sessions WHERE end_state = 'clean'")[0][0], "0");
  EXPECT_EQ(db.rows("SELECT count(*) FROM sessions WHERE end_state = 'running'")[0][0], "1");

  // A restart on the store: it opens, goes on from the last index, ends cleanly.
  GaitdChild g(dir, cfg, "gaitd-final.log");
  Client c(dir / "gaitd.sock");
  c.send("?WATCH={\"enable\":true,\"device\":\"left_foot\"};\n");
  auto s = c.next("STRIDE", 15s);
  ASSERT_TRUE(s) << g.log();
  EXPECT_EQ((*s)["index"].get<std::uint64_t>(), next["left_foot"]);
  g.child().signal(SIGTERM);
  EXPECT_EQ(g.child().wait(), 0) << g.log();
  EXPECT_EQ(db.rows("SELECT count(*) FROM sessions WHERE end_state = 'unclean'")[0][0],
            std::to_string(sessions));
  EXPECT_EQ(db.rows("SELECT end_state FROM sessions ORDER BY id DESC LIMIT 1")[0][0], "clean");
  EXPECT_EQ(db.rows("PRAGMA integrity_check")[0][0], "ok");
  std::cout << "kill -9: " << kills << " kills, " << received_total << " strides received, "
            << received_total << " of them in the store, " << stored << " stored in all ("
            << stored_not_seen << " stored but not seen by the client), " << sessions
            << " sessions, integrity ok after every kill\n";
}

// --- the watchdog ---------------------------------------------------------------------------

// The test fault hook (GAITD_TEST_STALL_MS, test builds only): SIGUSR2 blocks the io_context;
// the WATCHDOG=1 pings (every 100 ms for WATCHDOG_USEC = 200 ms) stop for the stall, then
// resume.
TEST(Reliability, StalledIoContextStopsTheWatchdogPings) {
  TempDir dir;
  const std::string path = dir / "notify.sock";
  NotifySocket notify(path);
  setenv("NOTIFY_SOCKET", path.c_str(), 1);
  setenv("WATCHDOG_USEC", "200000", 1);
  setenv("GAITD_TEST_STALL_MS", "1500", 1);
  GaitdChild g(dir, daemon_section(dir) + sim_sensor("left_foot", 0.0, 4.0));
  unsetenv("NOTIFY_SOCKET");
  unsetenv("WATCHDOG_USEC");
  unsetenv("GAITD_TEST_STALL_MS");
  // Pings (WATCHDOG=1) until the deadline; the time of each.
  auto pings_until = [&](Clock::time_point end) {
    std::vector<Clock::time_point> t;
    while (true) {
      const auto left = std::chrono::duration_cast<std::chrono::milliseconds>(end - Clock::now());
      if (left.count() <= 0)
        break;
      auto m = notify.recv(left);
      if (m && *m == "WATCHDOG=1")
        t.push_back(Clock::now());
    }
    return t;
  };
  auto m = notify.recv(10s);
  ASSERT_TRUE(m);
  ASSERT_EQ(m->rfind("READY=1", 0), 0u) << *m;
  ASSERT_TRUE(g.log_has("test fault hook armed")) << g.log();
  EXPECT_GE(pings_until(Clock::now() + 600ms).size(), 4u);

  g.child().signal(SIGUSR2);
  const auto t0 = Clock::now();
  // A ping sent just before the signal may still arrive; none after that until the stall ends.
  pings_until(t0 + 150ms);
  const auto during = pings_until(t0 + 1300ms);
  EXPECT_TRUE(during.empty()) << during.size() << " pings during the stall";
  EXPECT_TRUE(g.log_has("stalling the io_context for 1500 ms", 1s)) << g.log();
  // The stall ends: the pings come back, gaitd serves again.
  const auto after = pings_until(t0 + 2500ms);
  ASSERT_GE(after.size(), 3u);
  EXPECT_GE(after[0] - t0, 1400ms);
  EXPECT_TRUE(g.log_has("stall over", 1s));
  Client c(dir / "gaitd.sock", 1s);
  EXPECT_TRUE(c.next("VERSION", 2s));
  g.child().signal(SIGTERM);
  EXPECT_EQ(g.child().wait(), 0) << g.log();
}

// --- abusive clients ------------------------------------------------------------------------

// Clients that send garbage, too much, never read, never send or leave mid-line: each gets
// ERRORs or is disconnected, with a log line; a healthy watcher gets every stride meanwhile,
// and is not taken for idle however long it stays silent.
// (The plain bad requests over one connection: Gaitd.AnswersEveryRequestAndRefusesBadOnes.)
TEST(Reliability, AbusiveClientsAreAnsweredOrDroppedOthersCarryOn) {
  TempDir dir;
  constexpr auto kIdle = 2s;  // client_idle_timeout_s
  GaitdChild g(dir, daemon_section(dir, "client_queue_bytes = 65536\nclient_idle_timeout_s = 2") +
                        sim_sensor("left_foot", 0.0, 8.0));
  // Client ids are given in connection order from 1; each connection below is accepted (its
  // VERSION read) before the next is made.
  Client healthy(dir / "gaitd.sock");
  ASSERT_TRUE(healthy.next("VERSION"));
  healthy.send("?WATCH={\"enable\":true};\n");
  std::vector<std::uint64_t> indices;
  auto healthy_gets_a_stride = [&](const std::string& after) {
    auto s = healthy.next("STRIDE", 5s);
    ASSERT_TRUE(s) << "no stride after: " << after << "\n" << g.log();
    indices.push_back((*s)["index"].get<std::uint64_t>());
  };
  healthy_gets_a_stride("start");

  // 2: connects and never sends: after client_idle_timeout_s an ERROR, then the end (checked
  // below, once the others are done).
  Client idle(dir / "gaitd.sock");
  const auto idle_since = std::chrono::steady_clock::now();
  ASSERT_TRUE(idle.next("VERSION"));
  EXPECT_TRUE(g.log_has("client 2 connected (pid " + std::to_string(getpid())));

  // 3: garbage in many forms, every line an ERROR with valid JSON (invalid UTF-8 replaced).
  {
    Client c(dir / "gaitd.sock");
    ASSERT_TRUE(c.next("VERSION"));
    const std::vector<std::string> bad = {
        // Control bytes: none may reach the log raw (a '\r' could forge a log line).
        "?X\x1b[2J\rFORGED;",
        "?WATCH={\"device\":\"a\rFORGED\x1b[2J\"};",
        "?WATCH={\"device\":\"\xff\xfe\"};",
        std::string("?VER\0SION;", 10),
        "\x01\x02\x03\x7f",
        "{\"class\":\"WATCH\"}",
        "?WATCH=[1,2];",
        "?WATCH={\"enable\":\"yes\"};",
        "?STRIDES={\"since\":\"0\"};",
        "?STRIDES={\"limit\":1e400};",
        "?STRIDES={\"since\":-1};",
        "?WATCH={\"enable\":true,\"enable\":false,\"nonsense\":1};",
        "?WATCH=" + std::string(2000, '[') + std::string(2000, ']') + ";",
        "?\xc3\x28;",
    };
    for (const std::string& b : bad) {
      c.send(b + "\n");
      auto l = c.line(5s);
      ASSERT_TRUE(l) << b;
      const Json j = Json::parse(*l);  // throws on invalid JSON or UTF-8
      EXPECT_EQ(j["class"], "ERROR") << b << " -> " << *l;
      // A line with several commands may give several ERRORs: skip to the next request.
      c.send("?VERSION;\n");
      ASSERT_TRUE(c.next("VERSION", 5s)) << b;
    }
    EXPECT_TRUE(g.log_has("client 3: bad request"));
    EXPECT_EQ(g.log().find_first_of("\r\x1b"), std::string::npos);
  }
  healthy_gets_a_stride("garbage");

  // 4: a flood of bad requests: every one answered, the log rate-limited.
  {
    Client c(dir / "gaitd.sock");
    ASSERT_TRUE(c.next("VERSION"));
    std::string burst;
    for (int i = 0; i < 400; ++i)
      burst += "?FOO;";
    int errors = 0;
    for (int i = 0; i < 10; ++i) {
      c.send(burst + "\n");
      for (int e = 0; e < 400; ++e) {
        auto j = c.object(5s);
        ASSERT_TRUE(j);
        errors += (*j)["class"] == "ERROR" ? 1 : 0;
      }
    }
    EXPECT_EQ(errors, 4000);
    ASSERT_TRUE(g.log_has("client 4: more bad requests"));
    const std::size_t logged = count(g.log(), "client 4: bad request");
    EXPECT_GE(logged, 10u);
    EXPECT_LE(logged, 14u);  // the first 10, then one in 1000
  }
  healthy_gets_a_stride("a flood of bad requests");

  // 5: a line that never ends (200 kB, no newline): one ERROR as soon as it passes the limit,
  // the rest discarded; the next line is served.
  {
    Client c(dir / "gaitd.sock");
    ASSERT_TRUE(c.next("VERSION"));
    for (int i = 0; i < 50; ++i)
      c.send(std::string(4000, 'y'));
    auto e = c.object(5s);
    ASSERT_TRUE(e);
    EXPECT_EQ((*e)["class"], "ERROR");
    EXPECT_NE((*e)["message"].get<std::string>().find("too long"), std::string::npos);
    c.send("\n?VERSION;\n");
    auto v = c.object(5s);
    ASSERT_TRUE(v);
    EXPECT_EQ((*v)["class"], "VERSION") << v->dump();
    EXPECT_TRUE(g.log_has("client 5: request longer than 4096 bytes refused"));
  }
  healthy_gets_a_stride("an endless line");

  // 6: sends requests and never reads: disconnected once its replies pass the hard limit
  // (1 MiB queued).
  {
    Client c(dir / "gaitd.sock");
    int small = 4096;
    setsockopt(c.fd(), SOL_SOCKET, SO_RCVBUF, &small, sizeof(small));
    std::string many;
    for (int i = 0; i < 400; ++i)
      many += "?DEVICES;";
    many += "\n";
    bool refused = false;
    for (int i = 0; i < 100 && !refused; ++i) {
      try {
        c.send(many);
      } catch (const std::runtime_error&) {
        refused = true;  // EPIPE / ECONNRESET: gaitd closed it
      }
      if (g.log().find("client 6 (pid") != std::string::npos)
        break;
    }
    EXPECT_TRUE(
        g.log_has("client 6 (pid " + std::to_string(getpid()) + ") disconnected: not reading"))
        << g.log();
    // Reading now: what was in flight, then the end.
    for (int i = 0; i < 100000 && c.line(2s);)
      ++i;
    EXPECT_TRUE(c.eof());
  }
  healthy_gets_a_stride("a client that does not read");

  // 7: leaves in the middle of a line.
  {
    Client c(dir / "gaitd.sock");
    ASSERT_TRUE(c.next("VERSION"));
    c.send("?WATCH={\"enable\":tr");
    std::this_thread::sleep_for(50ms);
  }
  EXPECT_TRUE(
      g.log_has("client 7 (pid " + std::to_string(getpid()) + ") disconnected: closed by client"));
  healthy_gets_a_stride("a client that left mid-line");

  // 2, the idle one: told why, then closed, not before the time-out.
  {
    auto e = idle.next("ERROR", kIdle + 5s);
    ASSERT_TRUE(e) << g.log();
    EXPECT_GE(std::chrono::steady_clock::now() - idle_since, kIdle);
    EXPECT_EQ((*e)["message"], "no request for 2 s while not watching: closing the connection");
    EXPECT_FALSE(idle.line(5s));
    EXPECT_TRUE(idle.eof());
    EXPECT_TRUE(g.log_has("client 2 (pid " + std::to_string(getpid()) +
                          ") disconnected: idle, no request for 2 s"));
  }
  // The healthy watcher has not sent a line for longer than that, and is still served.
  healthy_gets_a_stride("the idle client's time-out");

  // The healthy watcher missed nothing (consecutive indices, no DROPPED notice); gaitd has
  // only the healthy client left.
  for (std::size_t i = 1; i < indices.size(); ++i)
    EXPECT_EQ(indices[i], indices[i - 1] + 1);
  for (const Json& j : healthy.skipped())
    EXPECT_NE(j["class"], "DROPPED") << j.dump();
  healthy.send("?STATUS;\n");
  auto st = healthy.next("STATUS");
  ASSERT_TRUE(st);
  EXPECT_EQ((*st)["clients"], 1);
  EXPECT_TRUE(g.child().running());
}

// --- the serial line ------------------------------------------------------------------------

// A native UART unit on a pseudo-terminal (written by this test at 8x real time): a garbage
// burst, frames with a bit flipped, frames cut at every offset, then the device unplugged
// and plugged in again. gaitd pushes the device's state in DEVICE objects, counts the skipped
// bytes, the lost samples and the reopen, and produces valid strides again.
TEST(Reliability, SerialFaultsAreReportedAndStridesResume) {
  TempDir dir;
  drivers::SimUnitSettings us;
  us.trajectory.duration_s = 40.0;
  const drivers::SimUnit unit(us);
  const std::string cal = dir / "cal.json";
  proto::save_calibration_file(cal, unit.counts_table({25.0}));
  PtyDevice pty(dir.path() / "tty");
  // The master must not leak into gaitd (an open copy there would keep the pty from hanging
  // up at the unplug), and the writer must never block on it.
  auto own_master = [&pty] {
    ::fcntl(pty.master_fd(), F_SETFD, FD_CLOEXEC);
    ::fcntl(pty.master_fd(), F_SETFL, ::fcntl(pty.master_fd(), F_GETFL) | O_NONBLOCK);
  };
  own_master();

  // Sensor time (s) of the faults.
  constexpr double kGarbageAt = 6.0, kCrcFrom = 7.0, kCrcTo = 8.0, kCutFrom = 8.5, kUnplugAt = 11;
  constexpr double kUnplugFor = 0.5;  // real time, s; at 8x the unit goes on for 4 s meanwhile
  constexpr double kSpeed = 8.0;
  std::atomic<bool> stop{false}, unplugged{false}, replugged{false};
  std::atomic<std::uint64_t> written{0};
  const std::size_t frame_size = proto::kNativeUartImuV1FrameSize;
  std::thread writer([&] {
    std::mt19937 rng(3);
    auto put = [&](const std::vector<std::uint8_t>& b) {
      std::size_t off = 0;
      while (off < b.size() && !stop) {
        pollfd p{pty.master_fd(), POLLOUT, 0};
        if (::poll(&p, 1, 50) <= 0)
          continue;
        const ssize_t n = ::write(pty.master_fd(), b.data() + off, b.size() - off);
        if (n > 0)
          off += static_cast<std::size_t>(n);
      }
    };
    const auto t0 = Clock::now();
    double skipped_s = 0.0;  // sensor time spent unplugged
    std::size_t cut = 1;
    for (std::size_t k = 0; k < unit.size() && !stop; ++k) {
      const double t = static_cast<double>(k) / unit.rate_hz();
      // Real time pacing: sensor time / speed.
      std::this_thread::sleep_until(t0 + std::chrono::duration_cast<Clock::duration>(
                                             std::chrono::duration<double>(t / kSpeed)));
      if (t >= kUnplugAt && !unplugged) {
        pty.unplug();
        unplugged = true;
        std::this_thread::sleep_for(std::chrono::duration<double>(kUnplugFor));
        pty.plug();
        own_master();
        replugged = true;
        skipped_s = kUnplugFor * kSpeed;
      }
      if (t < kUnplugAt + skipped_s && unplugged)
        continue;  // the samples taken while unplugged never arrive
      std::vector<std::uint8_t> f = proto::encode_native_uart(unit.native(k));
      if (std::abs(t - kGarbageAt) < 0.5 / unit.rate_hz()) {
        std::vector<std::uint8_t> junk(700);
        for (auto& b : junk)
          b = static_cast<std::uint8_t>(rng());
        for (std::size_t i = 0; i + 1 < junk.size(); i += 97) {  // false sync pairs too
          junk[i] = proto::kNativeUartSync0;
          junk[i + 1] = proto::kNativeUartSync1;
        }
        put(junk);
      } else if (t >= kCrcFrom && t < kCrcTo && k % 10 == 0) {
        f[5 + rng() % (frame_size - 5)] ^= static_cast<std::uint8_t>(1u << (rng() % 8));
      } else if (t >= kCutFrom && cut < frame_size && k % 4 == 0) {
        f.resize(cut++);  // the frame cut after `cut` bytes; the next one follows at once
      }
      put(f);
      ++written;
    }
  });
  struct JoinWriter {
    std::thread& t;
    std::atomic<bool>& stop;
    ~JoinWriter() {
      stop = true;
      t.join();
    }
  } join{writer, stop};

  GaitdChild g(dir, daemon_section(dir) +
                        "[[sensor]]\nname = \"left_foot\"\ntransport = \"uart\"\ndevice = \"" +
                        pty.path().string() + "\"\nprotocol = \"native\"\ncalibration = \"" + cal +
                        "\"\n");
  Client c(dir / "gaitd.sock");
  c.send("?WATCH={\"enable\":true};\n");
  std::vector<std::string> states;
  std::vector<Json> before, after;  // strides before the unplug, and after the replug
  const auto end = Clock::now() + 20s;
  while (Clock::now() < end && after.size() < 5) {
    auto j = c.object(std::chrono::duration_cast<std::chrono::milliseconds>(end - Clock::now()));
    if (!j)
      break;
    if ((*j)["class"] == "DEVICE") {
      states.push_back((*j)["state"]);
      if ((*j)["state"] == "reconnecting") {
        EXPECT_TRUE(j->contains("detail")) << j->dump();  // what went wrong with the link
      }
    } else if ((*j)["class"] == "STRIDE") {
      (replugged ? after : before).push_back(*j);
    }
  }
  ASSERT_GE(after.size(), 5u) << g.log();
  // Streaming, then not (the unplug), then streaming again.
  const auto down = std::find_if(states.begin(), states.end(),
                                 [](const std::string& s) { return s != "streaming"; });
  ASSERT_NE(down, states.end()) << "no state change pushed";
  EXPECT_NE(std::find(down, states.end(), "streaming"), states.end());
  EXPECT_TRUE(g.log_has("left_foot: streaming -> reconnecting")) << g.log();
  c.send("?DEVICE={\"device\":\"left_foot\"};\n");
  auto d = c.next("DEVICE");
  ASSERT_TRUE(d);
  EXPECT_EQ((*d)["state"], "streaming");
  EXPECT_GE((*d)["reopens"].get<int>(), 1) << d->dump();
  // The garbage burst, the bad CRCs and the cut frames: bytes skipped (>= the 700 of junk).
  EXPECT_GE((*d)["decode_errors"].get<int>(), 700) << d->dump();
  EXPECT_GE((*d)["counter_gaps"].get<int>(), 3) << d->dump();
  EXPECT_GT((*d)["invalid_strides"].get<int>(), 0) << d->dump();
  std::size_t valid_before = 0, valid_after = 0;
  for (const Json& s : before)
    valid_before += s["valid"] == true ? 1 : 0;
  for (const Json& s : after) {
    if (s["valid"] == true) {
      ++valid_after;
      EXPECT_NEAR(s["length_m"].get<double>(), 1.10, 0.01) << s.dump();
    } else {
      EXPECT_TRUE(s.contains("reason")) << s.dump();
    }
  }
  EXPECT_GE(valid_before, 2u);
  EXPECT_GE(valid_after, 3u);
  // Indices run on across the faults.
  std::vector<Json> all = before;
  all.insert(all.end(), after.begin(), after.end());
  for (std::size_t i = 1; i < all.size(); ++i)
    EXPECT_EQ(all[i]["index"].get<int>(), all[i - 1]["index"].get<int>() + 1);
  std::cout << "serial faults: " << written << " frames written, DEVICE " << d->dump() << "\n"
            << before.size() << " strides before the unplug (" << valid_before << " valid), "
            << after.size() << " after (" << valid_after << " valid); states:";
  for (const auto& s : states)
    std::cout << ' ' << s;
  std::cout << '\n';
}

}  // namespace
}  // namespace gaitd::testing
