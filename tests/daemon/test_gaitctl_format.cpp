// gaitctl: its text output, how it reacts to each object, its socket reader, and the
// executable against a scripted server on a real Unix socket (the end-to-end test against
// gaitd itself is elsewhere).
#include <gtest/gtest.h>
#include <poll.h>
#include <sys/socket.h>
#include <sys/un.h>
#include <sys/wait.h>
#include <unistd.h>

#include <atomic>
#include <chrono>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <thread>

#include "gaitctl_format.hpp"
#include "gaitctl_socket.hpp"
#include "gaitd/estimator/quaternion.hpp"
#include "gaitd/proto/client_protocol.hpp"

namespace gaitd::ctl {
namespace {

namespace client = proto::client;
namespace fs = std::filesystem;

constexpr double kT0 = 1797180614.123;  // 2026-12-13T16:50:14.123Z
const FormatOptions kUtc{true, false};

Json a_stride(std::uint64_t index = 1234, bool valid = true) {
  client::StrideRecord r;
  r.device = "left_foot";
  r.index = index;
  r.session = 3;
  r.time_unix_s = kT0;
  r.result.duration_s = 1.32;
  r.result.length_m = 1.1004;
  r.result.speed_mps = 1.1004 / 1.32;
  r.result.heading_change_rad = -10 * est::kDegToRad;
  r.result.max_clearance_m = 0.1254;
  r.result.stance_time_s = 0.7912;  // the gait events' (1.5): IC to FC
  r.result.swing_time_s = 0.5288;   // FC to IC
  if (!valid)
    r.result.reasons = est::kTooShort;
  return client::stride(r);
}

Json an_early() {
  client::EarlyRecord r;
  r.device = "left_foot";
  r.index = 1235;
  r.session = 3;
  r.time_unix_s = kT0;
  r.early.duration_s = 1.32;
  r.early.length_m = 1.0891;
  r.early.speed_mps = 1.0891 / 1.32;
  r.early.heading_change_rad = -9.5 * est::kDegToRad;
  return client::early(r);
}

Json an_att() {
  client::AttRecord a;
  a.device = "left_foot";
  a.time_unix_s = kT0;
  a.t_s = 5;
  a.att.q = est::from_euler(0, 20 * est::kDegToRad, 90 * est::kDegToRad);
  a.aligned = true;
  a.moving = true;
  return client::att(a);
}

client::DeviceInfo a_device() {
  client::DeviceInfo d;
  d.name = "left_foot";
  d.transport = "can";
  d.path = "can0";
  d.driver = "native CAN v1 node 0";
  d.state = client::DeviceState::kStreaming;
  d.rate_hz = 200;
  d.cal_min_c = 15;
  d.cal_max_c = 35;
  d.temp_c = 24.56;
  d.counters.samples = 5000;
  d.counters.strides = 12;
  d.counters.invalid_strides = 1;
  d.counters.drops = 2;
  d.counters.ignored_motions = 4;
  return d;
}

std::string text(const Json& j) {
  std::string l = client::line(j);
  l.pop_back();
  return l;
}

// ---- formatting ----

TEST(GaitctlFormat, ClockTime) {
  Json j = {{"time", "2026-12-13T16:50:14.123Z"}};
  EXPECT_EQ(clock_time(j, kUtc), "16:50:14.123");
  EXPECT_EQ(clock_time(j, FormatOptions{true, true}), "2026-12-13 16:50:14.123");
  EXPECT_EQ(clock_time(Json::object(), kUtc), "-");
  EXPECT_EQ(clock_time(Json{{"time", "yesterday"}}, kUtc), "-");
  // Local time has the same milliseconds and minutes (zones are whole quarter hours).
  const std::string local = clock_time(j, FormatOptions{});
  ASSERT_EQ(local.size(), 12u);
  EXPECT_EQ(local.substr(6), "14.123");
}

TEST(GaitctlFormat, StrideRowsLineUpWithTheHeader) {
  const std::string header = stride_header(kUtc);
  const std::string row = stride_row(a_stride(), kUtc);
  EXPECT_EQ(header,
            "TIME          DEVICE          INDEX  LENGTH_M   DUR_S  STANCE_S  SWING_S  SPEED_M/S  "
            "DHEAD_DEG  CLEAR_CM  STATUS\n");
  EXPECT_EQ(row,
            "16:50:14.123  left_foot        1234     1.100   1.320     0.791    0.529      0.834  "
            "    -10.0      12.5  valid\n");
  EXPECT_EQ(header.find("STATUS"), row.find("valid"));
  EXPECT_EQ(header.find("CLEAR_CM") + 8, row.find("12.5") + 4);  // right-aligned
  EXPECT_EQ(header.find("STANCE_S") + 8, row.find("0.791") + 5);
  EXPECT_EQ(header.find("SWING_S") + 7, row.find("0.529") + 5);

  // An EARLY whose gait events are not known yet: "-" (no clearance either).
  EXPECT_EQ(early_row(an_early(), kUtc),
            "16:50:14.123  left_foot        1235     1.089   1.320         -        -      0.825  "
            "     -9.5         -  early\n");
  EXPECT_EQ(header.find("STATUS"), early_row(an_early(), kUtc).find("early"));

  const std::string bad = stride_row(a_stride(7, false), kUtc);
  EXPECT_NE(bad.find("invalid: too_short"), std::string::npos) << bad;
  // Missing fields print as "-", never throw.
  const std::string empty = stride_row(Json{{"class", "STRIDE"}}, kUtc);
  EXPECT_EQ(empty.substr(0, 14), "-             ");
  EXPECT_EQ(empty.back(), '\n');

  const FormatOptions dated{true, true};
  EXPECT_EQ(stride_header(dated).find("STATUS"), stride_row(a_stride(), dated).find("valid"));
}

// Protocol 1.5's notes: a stride with a bridged gap says so after its status, with the samples
// lost; a stride from an older gaitd (no events, no samples_lost) prints "-" and no note.
TEST(GaitctlFormat, StrideRowsShowTheGapNote) {
  client::StrideRecord r;
  r.device = "left_foot";
  r.index = 9;
  r.time_unix_s = kT0;
  r.result.notes = est::kNoteGap;
  r.result.samples_lost = 3;
  const std::string gap = stride_row(client::stride(r), kUtc);
  EXPECT_EQ(gap.substr(gap.find("  valid")), "  valid [gap, 3 samples lost]\n") << gap;
  r.result.samples_lost = 1;
  r.result.reasons = est::kSampleCounterGap;
  const std::string bad = stride_row(client::stride(r), kUtc);
  EXPECT_EQ(bad.substr(bad.find("  invalid")), "  invalid: counter_gap [gap, 1 sample lost]\n")
      << bad;

  client::EarlyRecord e;
  e.device = "left_foot";
  e.time_unix_s = kT0;
  e.early.notes = est::kNoteGap;
  e.early.samples_lost = 2;
  const std::string early = early_row(client::early(e), kUtc);
  EXPECT_EQ(early.substr(early.find("  early")), "  early [gap, 2 samples lost]\n") << early;

  // As a gaitd of protocol 1.4 sent it.
  Json old = a_stride();
  for (const char* k : {"samples_lost", "stance_time_s", "swing_time_s", "t_pre_ic_s", "t_fc_s",
                        "t_ic_s", "stride_time_s"})
    old.erase(k);
  const std::string row = stride_row(old, kUtc);
  EXPECT_EQ(row,
            "16:50:14.123  left_foot        1234     1.100   1.320         -        -      0.834  "
            "    -10.0      12.5  valid\n");
}

TEST(GaitctlFormat, AttRow) {
  const std::string row = att_row(an_att(), kUtc);
  EXPECT_EQ(row.rfind("16:50:14.123  left_foot     ATT  roll ", 0), 0u) << row;
  EXPECT_NE(row.find("pitch   20.0"), std::string::npos) << row;
  EXPECT_NE(row.find("yaw   90.0 deg"), std::string::npos) << row;
  EXPECT_NE(row.find("  q 0.6964 "), std::string::npos) << row;  // w first
  EXPECT_NE(row.find("moving"), std::string::npos);
  EXPECT_EQ(row.find("not aligned"), std::string::npos);
  EXPECT_EQ(std::count(row.begin(), row.end(), '\n'), 1);
}

TEST(GaitctlFormat, DeviceLine) {
  client::DeviceInfo d = a_device();
  EXPECT_EQ(device_line(client::device(d)),
            "DEVICE left_foot: streaming (can can0, native CAN v1 node 0, 200.0 Hz, 24.6 C)\n");
  d.state = client::DeviceState::kReconnecting;
  d.detail = "bus-off";
  d.temp_c = 40;
  d.temp_out_of_range_now = true;
  EXPECT_EQ(device_line(client::device(d)),
            "DEVICE left_foot: reconnecting (can can0, native CAN v1 node 0, 200.0 Hz, 40.0 C "
            "(outside the calibration, 15.0..35.0 C)) - bus-off\n");
}

TEST(GaitctlFormat, Table) {
  EXPECT_EQ(table({"A", "BB", "C"}, {{"xxx", "1", "end"}, {"y", "222", ""}}, {false, true}),
            "A     BB  C\n"
            "xxx    1  end\n"
            "y    222\n");
}

TEST(GaitctlFormat, DevicesAndStatus) {
  client::DeviceInfo right = a_device();
  right.name = "right_foot";
  right.state = client::DeviceState::kStale;
  right.temp_c.reset();
  const std::string t = devices_table(client::devices({a_device(), right}));
  std::istringstream in(t);
  std::string header, l1, l2;
  std::getline(in, header);
  std::getline(in, l1);
  std::getline(in, l2);
  EXPECT_EQ(header.rfind("DEVICE      STATE      LINK      RATE_HZ  TEMP_C", 0), 0u) << t;
  EXPECT_EQ(l1.rfind("left_foot   streaming  can:can0    200.0    24.6", 0), 0u) << t;
  EXPECT_EQ(l2.rfind("right_foot  stale      can:can0    200.0       -", 0), 0u) << t;
  EXPECT_NE(l1.find("native CAN v1 node 0"), std::string::npos);
  EXPECT_EQ(devices_table(client::devices({})), "no devices configured\n");

  client::StatusInfo s;
  s.release = "0.4.0";
  s.time_unix_s = kT0;
  s.uptime_s = 3723;
  s.clients = 2;
  s.session = 17;
  s.store = "/var/lib/gaitd/strides.db";
  s.strides_stored = 900;
  s.devices = {a_device()};
  const std::string st = status_text(client::status(s), kUtc);
  EXPECT_EQ(st.rfind("gaitd 0.4.0  up 1h 02m 03s  clients 2  session 17\n"
                     "time  2026-12-13 16:50:14.123 UTC\n"
                     "store /var/lib/gaitd/strides.db  900 strides stored\n\n",
                     0),
            0u)
      << st;
  EXPECT_NE(st.find("drops=2 ignored_motions=4"), std::string::npos) << st;
  EXPECT_NE(st.find("15.0..35.0"), std::string::npos) << st;
}

// Protocol 1.5: a sensor's notice, on its DEVICE line, below the devices table and in status.
TEST(GaitctlFormat, Notice) {
  client::DeviceInfo d = a_device();
  d.notice = "no foot-flat found for 10 s of motion: strides cannot be measured";
  EXPECT_EQ(device_line(client::device(d)),
            "DEVICE left_foot: streaming (can can0, native CAN v1 node 0, 200.0 Hz, 24.6 C) - "
            "NOTICE: no foot-flat found for 10 s of motion: strides cannot be measured\n");
  client::DeviceInfo right = a_device();
  right.name = "right_foot";
  const std::string t = devices_table(client::devices({d, right}));
  const std::string below =
      "\n\nleft_foot: NOTICE: no foot-flat found for 10 s of motion: strides cannot be measured\n";
  ASSERT_GE(t.size(), below.size());
  EXPECT_EQ(t.substr(t.size() - below.size()), below) << t;
  EXPECT_EQ(t.find("NOTICE"), t.rfind("NOTICE")) << t;
  EXPECT_EQ(devices_table(client::devices({right})).find("NOTICE"), std::string::npos);
  client::StatusInfo s;
  s.devices = {right, d};
  const std::string st = status_text(client::status(s), kUtc);
  EXPECT_NE(st.find("\nleft_foot: NOTICE: no foot-flat found for 10 s of motion"),
            std::string::npos)
      << st;
}

TEST(GaitctlFormat, StridesAndPoll) {
  client::StridesReq q;
  q.since = 1233;
  q.limit = 2;
  q.device = "left_foot";
  const std::string t =
      strides_text(client::strides_reply(q, {a_stride(1233), a_stride(1234, false)}, true), kUtc);
  EXPECT_NE(t.find("2026-12-13 16:50:14.123  left_foot"), std::string::npos) << t;
  EXPECT_NE(t.find("(more strides: gaitctl strides --since 1235 --device left_foot)"),
            std::string::npos)
      << t;
  EXPECT_EQ(std::count(t.begin(), t.end(), '\n'), 4);
  // The history's rows are the watch's, stance and swing from the gait events included.
  EXPECT_NE(t.find(stride_row(a_stride(1233), FormatOptions{true, true})), std::string::npos) << t;
  EXPECT_NE(t.find("     0.791    0.529  "), std::string::npos) << t;
  q.device.reset();
  EXPECT_EQ(strides_text(client::strides_reply(q, {}, false), kUtc),
            "no strides from index 1233\n");

  const std::string p = poll_text(client::poll(kT0, 1, {a_stride()}, {an_att()}), kUtc);
  EXPECT_EQ(p.rfind("time 16:50:14.123  1 device(s) streaming\nTIME", 0), 0u) << p;
  EXPECT_NE(p.find("ATT"), std::string::npos);
  EXPECT_NE(poll_text(client::poll(kT0, 0, {}, {}), kUtc).find("no strides yet"),
            std::string::npos);
}

TEST(GaitctlFormat, VersionWatchDuration) {
  EXPECT_EQ(version_text(client::version("0.4.0")), "gaitd 0.4.0, protocol 1.5\n");
  client::WatchState w;
  w.enable = true;
  EXPECT_EQ(watch_text(client::watch(w)),
            "# watching strides and early estimates on all devices\n");
  w.early = false;
  EXPECT_EQ(watch_text(client::watch(w)), "# watching strides on all devices\n");
  w.attitude = true;
  w.rate_hz = 5;
  w.device = "left_foot";
  EXPECT_EQ(watch_text(client::watch(w)),
            "# watching strides and attitude at 5.0 Hz on device left_foot\n");
  EXPECT_EQ(duration_text(12.34), "12.3 s");
  EXPECT_EQ(duration_text(245), "4m 05s");
  EXPECT_EQ(duration_text(90061), "1d 01h 01m");
}

// ---- reacting to lines ----

TEST(GaitctlWatchPrinter, CountsDataObjectsOnly) {
  WatchPrinter p(2, false, kUtc);
  client::WatchState w;
  w.enable = true;
  w.early = false;
  Step s = p.feed(text(client::version("0.4.0")));
  EXPECT_EQ(s.out, "# gaitd 0.4.0, protocol 1.5\n");
  EXPECT_FALSE(s.exit_code);
  s = p.feed(text(client::devices({a_device()})));
  EXPECT_EQ(s.out.rfind("DEVICE left_foot: streaming", 0), 0u);
  s = p.feed(text(client::watch(w)));
  EXPECT_EQ(s.out, "# watching strides on all devices\n" + stride_header(kUtc));
  s = p.feed(text(client::device(a_device())));
  EXPECT_FALSE(s.exit_code);
  s = p.feed(text(client::dropped(5, 4, 9)));
  EXPECT_TRUE(s.out.empty());
  EXPECT_EQ(s.err,
            "gaitctl: gaitd dropped 5 lines for this client (9 in all, 4 of them ATT): it reads "
            "too slowly\n");
  s = p.feed(R"({"class":"DROPPED","lines":5,"total":9})");  // protocol 1.0: no "att"
  EXPECT_EQ(s.err,
            "gaitctl: gaitd dropped 5 lines for this client (9 in all): it reads too slowly\n");
  // EARLY: a row in the table, not counted (its STRIDE follows).
  s = p.feed(text(an_early()));
  EXPECT_EQ(s.out, early_row(an_early(), kUtc));
  EXPECT_FALSE(s.exit_code);
  s = p.feed(text(a_stride()));
  EXPECT_EQ(s.out, stride_row(a_stride(), kUtc));
  EXPECT_FALSE(s.exit_code);
  s = p.feed(text(an_att()));
  EXPECT_EQ(s.out, att_row(an_att(), kUtc));
  EXPECT_EQ(s.exit_code, 0);
  EXPECT_EQ(p.data_count(), 2u);
}

TEST(GaitctlWatchPrinter, JsonShutdownErrorAndVersionMismatch) {
  WatchPrinter j(0, true, kUtc);
  const std::string v = text(client::version("0.4.0"));
  EXPECT_EQ(j.feed(v).out, v + "\n");
  const std::string st = text(a_stride());
  for (int i = 0; i < 5; ++i)
    EXPECT_FALSE(j.feed(st).exit_code);  // -n 0: no limit
  // The line as it came, the gait events and notes (1.5) with it.
  client::StrideRecord gap;
  gap.device = "left_foot";
  gap.result.notes = est::kNoteGap;
  gap.result.samples_lost = 3;
  gap.result.t_fc_s = 10.25;
  const std::string with_gap = text(client::stride(gap));
  EXPECT_EQ(j.feed(with_gap).out, with_gap + "\n");
  const Step down = j.feed(text(client::shutdown("gaitd stopping (SIGTERM)")));
  EXPECT_EQ(down.exit_code, 0);
  EXPECT_EQ(down.out, text(client::shutdown("gaitd stopping (SIGTERM)")) + "\n");

  WatchPrinter t(0, false, kUtc);
  const Step bye = t.feed(text(client::shutdown("gaitd stopping (SIGTERM)")));
  EXPECT_EQ(bye.out, "# gaitd: gaitd stopping (SIGTERM)\n");
  EXPECT_EQ(bye.exit_code, 0);
  const Step err = t.feed(text(client::error("?WATCH: no device \"x\"")));
  EXPECT_EQ(err.err, "gaitctl: gaitd: ?WATCH: no device \"x\"\n");
  EXPECT_EQ(err.exit_code, 1);
  const Step junk = t.feed("not json");
  EXPECT_FALSE(junk.exit_code);
  EXPECT_NE(junk.err.find("unreadable line"), std::string::npos);
  EXPECT_TRUE(t.feed(R"({"class":"FUTURE","x":1})").out.empty());  // newer classes: ignored

  Json v2 = client::version("9.0");
  v2["proto_major"] = 2;
  v2["proto_minor"] = 0;
  const Step old = t.feed(text(v2));
  EXPECT_EQ(old.exit_code, 1);
  EXPECT_EQ(old.err, "gaitctl: gaitd speaks protocol 2.0, this gaitctl speaks 1.5\n");
}

TEST(GaitctlReplyPrinter, WaitsForItsReply) {
  ReplyPrinter p("DEVICES", false, kUtc);
  Step s = p.feed(text(client::version("0.4.0")));
  EXPECT_TRUE(s.out.empty());
  EXPECT_FALSE(s.exit_code);
  s = p.feed(text(client::devices({a_device()})));
  EXPECT_EQ(s.out, devices_table(client::devices({a_device()})));
  EXPECT_EQ(s.exit_code, 0);

  ReplyPrinter v("VERSION", true, kUtc);
  s = v.feed(text(client::version("0.4.0")));
  EXPECT_EQ(s.out, text(client::version("0.4.0")) + "\n");
  EXPECT_EQ(s.exit_code, 0);

  ReplyPrinter e("STRIDES", false, kUtc);
  s = e.feed(text(client::error(R"(?STRIDES: "limit" must be an integer from 1 to 1000)")));
  EXPECT_EQ(s.exit_code, 1);
  EXPECT_EQ(s.err, "gaitctl: gaitd: ?STRIDES: \"limit\" must be an integer from 1 to 1000\n");
  s = e.feed(text(client::shutdown("gaitd stopping (SIGINT)")));
  EXPECT_EQ(s.exit_code, 1);
}

// ---- a scripted server on a real Unix socket ----

fs::path unique_dir() {
  static int n = 0;
  const fs::path d = fs::temp_directory_path() /
                     ("gaitctl-test-" + std::to_string(::getpid()) + "-" + std::to_string(n++));
  fs::create_directories(d);
  return d;
}

// Listens on dir/s.sock; accepts one client, sends greeting lines, reads one request line,
// sends the reply lines, then closes (after linger_ms).
class ScriptedServer {
 public:
  ScriptedServer(std::vector<std::string> greeting, std::vector<std::string> replies,
                 int linger_ms = 0)
      : dir_(unique_dir()), path_((dir_ / "s.sock").string()) {
    fd_ = ::socket(AF_UNIX, SOCK_STREAM | SOCK_CLOEXEC, 0);
    sockaddr_un a{};
    a.sun_family = AF_UNIX;
    std::snprintf(a.sun_path, sizeof a.sun_path, "%s", path_.c_str());
    if (::bind(fd_, reinterpret_cast<sockaddr*>(&a), sizeof a) != 0 || ::listen(fd_, 4) != 0)
      ADD_FAILURE() << "bind/listen " << path_;
    thread_ = std::thread([this, greeting, replies, linger_ms] {
      pollfd p{fd_, POLLIN, 0};
      if (::poll(&p, 1, 5000) != 1)
        return;
      const int c = ::accept(fd_, nullptr, nullptr);
      if (c < 0)
        return;
      for (const auto& l : greeting)
        (void)::send(c, l.data(), l.size(), MSG_NOSIGNAL);
      std::string req;
      char ch = 0;
      pollfd q{c, POLLIN, 0};
      while (::poll(&q, 1, 5000) == 1 && ::recv(c, &ch, 1, 0) == 1 && ch != '\n')
        req += ch;
      request_ = req;
      for (const auto& l : replies)
        (void)::send(c, l.data(), l.size(), MSG_NOSIGNAL);
      if (linger_ms > 0)
        std::this_thread::sleep_for(std::chrono::milliseconds(linger_ms));
      ::close(c);
    });
  }
  ~ScriptedServer() {
    if (thread_.joinable())
      thread_.join();
    ::close(fd_);
    std::error_code ec;
    fs::remove_all(dir_, ec);
  }
  const std::string& path() const { return path_; }
  std::string request() {
    if (thread_.joinable())
      thread_.join();
    return request_;
  }

 private:
  fs::path dir_;
  std::string path_;
  int fd_ = -1;
  std::thread thread_;
  std::string request_;
};

TEST(GaitctlSocket, ReadsLinesThenEof) {
  ScriptedServer srv({"first\r\n", "second\nthird"}, {});
  LineSocket s;
  std::string err, line;
  ASSERT_TRUE(s.connect(srv.path(), err)) << err;
  const auto deadline = LineSocket::Clock::now() + std::chrono::seconds(5);
  ASSERT_TRUE(s.send_all("?POLL;\n", err));
  ASSERT_EQ(s.read_line(line, deadline, err), LineSocket::Read::kLine);
  EXPECT_EQ(line, "first");
  ASSERT_EQ(s.read_line(line, deadline, err), LineSocket::Read::kLine);
  EXPECT_EQ(line, "second");
  ASSERT_EQ(s.read_line(line, deadline, err), LineSocket::Read::kLine);  // no final "\n"
  EXPECT_EQ(line, "third");
  EXPECT_EQ(s.read_line(line, deadline, err), LineSocket::Read::kEof);
  EXPECT_EQ(srv.request(), "?POLL;");
}

TEST(GaitctlSocket, TimeoutAndConnectFailure) {
  ScriptedServer srv({}, {}, 600);
  LineSocket s;
  std::string err, line;
  ASSERT_TRUE(s.connect(srv.path(), err)) << err;
  const auto t0 = LineSocket::Clock::now();
  EXPECT_EQ(s.read_line(line, t0 + std::chrono::milliseconds(100), err),
            LineSocket::Read::kTimeout);
  EXPECT_GE(LineSocket::Clock::now() - t0, std::chrono::milliseconds(100));
  ASSERT_TRUE(s.send_all("\n", err));

  LineSocket none;
  EXPECT_FALSE(none.connect("/nonexistent-gaitctl-dir/x.sock", err));
  EXPECT_EQ(err, "No such file or directory");
  EXPECT_FALSE(none.connect(std::string(200, 'a'), err));
  EXPECT_EQ(err, "File name too long");
}

// The executable is tested against a running gaitd in tests/daemon/test_gaitd.cpp.

}  // namespace
}  // namespace gaitd::ctl
