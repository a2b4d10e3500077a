// gaitd as a process, end to end: its configuration, its sensors (simulated in process, or
// gaitd-sim over a pseudo-terminal), its client protocol on the Unix socket, the store across
// restarts, signals, the systemd notify protocol, raw recordings analysed again offline.
#include <signal.h>
#include <sys/socket.h>
#include <sys/stat.h>
#include <sys/un.h>

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <fstream>
#include <map>
#include <set>
#include <sstream>

#include "config.hpp"
#include "gaitd/estimator/simulation.hpp"
#include "gaitd_client.hpp"
#include "store.hpp"
#include "test_recordings.hpp"

namespace gaitd::testing {
namespace {

using namespace std::chrono_literals;

// The simulated walk: 1.10 m strides every 1.32 s (noiseless, 25 °C, calibrated at 25 °C),
// where the estimator gives 1.0999 m (docs/estimator.md); 2 mm is the tolerance here.
constexpr double kStrideM = 1.10;
constexpr double kTolM = 0.002;

struct SimSensor {
  std::string name = "left_foot";
  double phase_offset_s = 0.0;
  double duration_s = 0.0;  // 0 = endless
  bool record = false;
};

std::string daemon_section(const TempDir& dir, const std::string& extra = "") {
  return "[daemon]\nsocket = \"" + dir / "gaitd.sock" + "\"\nstore = \"" + dir / "gaitd.db" +
         "\"\nrecord_dir = \"" + dir / "rec" + "\"\nlog_level = \"info\"\n" + extra + "\n";
}

std::string sim_sensor(const SimSensor& s, double speed = 4.0) {
  std::ostringstream o;
  o << "[[sensor]]\nname = \"" << s.name << "\"\ntransport = \"sim\"\nspeed = " << speed
    << "\nrecord = " << (s.record ? "true" : "false")
    << "\n[sensor.sim]\nphase_offset_s = " << s.phase_offset_s << "\nduration_s = " << s.duration_s
    << "\n\n";
  return o.str();
}

// Collects STRIDE objects until n per device (or the time-out).
std::map<std::string, std::vector<Json>> strides_per_device(Client& c, std::size_t n,
                                                            std::size_t devices,
                                                            std::chrono::milliseconds timeout) {
  std::map<std::string, std::vector<Json>> got;
  const auto end = Clock::now() + timeout;
  while (Clock::now() < end) {
    auto j =
        c.next("STRIDE", std::chrono::duration_cast<std::chrono::milliseconds>(end - Clock::now()));
    if (!j)
      break;
    got[(*j)["device"]].push_back(*j);
    std::size_t done = 0;
    for (auto& [d, v] : got)
      done += v.size() >= n ? 1 : 0;
    if (done >= devices)
      break;
  }
  return got;
}

// The gait events of a STRIDE (protocol 1.5): those present are numbers, and each duration is
// there exactly when both its events are, their difference (to the 1 us rounding).
void expect_gait_events_consistent(const Json& s) {
  for (const char* k :
       {"t_pre_ic_s", "t_fc_s", "t_ic_s", "stride_time_s", "stance_time_s", "swing_time_s"})
    if (s.contains(k)) {
      EXPECT_TRUE(s[k].is_number()) << k << ": " << s.dump();
    }
  const auto duration = [&s](const char* d, const char* from, const char* to) {
    const bool both = s.contains(from) && s.contains(to);
    EXPECT_EQ(s.contains(d), both) << d << ": " << s.dump();
    if (both && s.contains(d)) {
      EXPECT_NEAR(s[d].get<double>(), s[to].get<double>() - s[from].get<double>(), 2.5e-6)
          << d << ": " << s.dump();
    }
  };
  duration("stride_time_s", "t_pre_ic_s", "t_ic_s");
  duration("stance_time_s", "t_pre_ic_s", "t_fc_s");
  duration("swing_time_s", "t_fc_s", "t_ic_s");
}

TEST(Gaitd, TwoSimulatedFeetStreamStridesToAWatcher) {
  TempDir dir;
  GaitdChild g(
      dir, daemon_section(dir) + sim_sensor({"left_foot", 0.0}) + sim_sensor({"right_foot", 0.66}));
  Client c(dir / "gaitd.sock");
  auto v = c.object();
  ASSERT_TRUE(v);
  EXPECT_EQ((*v)["class"], "VERSION");
  EXPECT_EQ((*v)["proto_major"], 1);
  // Nothing streams until asked.
  EXPECT_FALSE(c.line(300ms));
  c.send("?WATCH={\"enable\":true};\n");
  auto devs = c.object();
  ASSERT_TRUE(devs);
  EXPECT_EQ((*devs)["class"], "DEVICES");
  EXPECT_EQ((*devs)["devices"].size(), 2u);
  auto w = c.object();
  ASSERT_TRUE(w);
  EXPECT_EQ((*w)["class"], "WATCH");
  EXPECT_EQ((*w)["enable"], true);
  EXPECT_FALSE(w->contains("device"));  // absent, not null

  const auto got = strides_per_device(c, 4, 2, 20s);
  ASSERT_EQ(got.size(), 2u);
  for (const auto& [device, list] : got) {
    ASSERT_GE(list.size(), 4u) << device;
    for (std::size_t i = 0; i < list.size(); ++i) {
      const Json& s = list[i];
      EXPECT_EQ(s["valid"], true) << s.dump();
      EXPECT_NEAR(s["length_m"].get<double>(), kStrideM, kTolM) << s.dump();
      // The first stride of a session starts at the first still sample, not at an onset.
      if (s["index"].get<int>() > 0) {
        EXPECT_NEAR(s["duration_s"].get<double>(), 1.32, 0.02) << s.dump();
      }
      EXPECT_FALSE(s.contains("reason"));
      EXPECT_EQ(s["q_end"].size(), 4u);
      // Protocol 1.5: samples_lost always there, no gap in the simulated walk, the gait events
      // (where the estimator found them) consistent.
      EXPECT_EQ(s["samples_lost"], 0) << s.dump();
      EXPECT_FALSE(s.contains("notes")) << s.dump();
      expect_gait_events_consistent(s);
      if (i > 0) {
        EXPECT_EQ(s["index"].get<int>(), list[i - 1]["index"].get<int>() + 1);
      }
    }
  }
  g.child().signal(SIGTERM);
  auto bye = c.next("SHUTDOWN", 5s);
  ASSERT_TRUE(bye);
  EXPECT_EQ(g.child().wait(), 0) << g.log();
}

// EARLY (protocol 1.3): each stride's early estimate comes before its STRIDE, with the index
// the STRIDE will have; a watch with "early":false gets none.
TEST(Gaitd, AnnouncesAnEarlyEstimateBeforeEachStride) {
  TempDir dir;
  GaitdChild g(dir, daemon_section(dir) + sim_sensor({"left_foot", 0.0}));
  Client c(dir / "gaitd.sock");
  Client quiet(dir / "gaitd.sock");
  c.send("?WATCH={\"enable\":true};\n");
  quiet.send("?WATCH={\"enable\":true,\"early\":false};\n");
  auto w = c.next("WATCH");
  ASSERT_TRUE(w);
  EXPECT_EQ((*w)["early"], true);
  auto wq = quiet.next("WATCH");
  ASSERT_TRUE(wq);
  EXPECT_EQ((*wq)["early"], false);

  std::optional<Json> early;
  std::size_t pairs = 0;
  const auto end = Clock::now() + 20s;
  while (pairs < 4 && Clock::now() < end) {
    auto j = c.object(std::chrono::duration_cast<std::chrono::milliseconds>(end - Clock::now()));
    if (!j)
      break;
    if ((*j)["class"] == "EARLY") {
      EXPECT_FALSE(early) << "two EARLY objects without a STRIDE between them";
      early = *j;
    } else if ((*j)["class"] == "STRIDE") {
      if (!early) {
        EXPECT_EQ(pairs, 0u) << "a STRIDE without its EARLY: " << j->dump();
        continue;  // the first stride may have begun before the watch
      }
      const Json& e = *early;
      EXPECT_EQ(e["device"], (*j)["device"]);
      EXPECT_EQ(e["index"], (*j)["index"]);
      EXPECT_EQ(e["session"], (*j)["session"]);
      EXPECT_EQ(e["t_end_s"], (*j)["t_end_s"]);
      EXPECT_EQ(e["t_heel_off_s"], (*j)["t_heel_off_s"]);
      EXPECT_EQ(e["valid"], true) << e.dump();
      EXPECT_NEAR(e["length_m"].get<double>(), kStrideM, 0.02) << e.dump();
      // Made early_still_s (0.06 s) into the foot-flat, the STRIDE end_still_s (0.3 s).
      EXPECT_NEAR(e["t_s"].get<double>() - e["t_end_s"].get<double>(), 0.055, 0.006);
      EXPECT_FALSE(e.contains("max_clearance_m"));
      early.reset();
      ++pairs;
    }
  }
  EXPECT_EQ(pairs, 4u);
  // The quiet watcher got the strides and no EARLY.
  std::size_t strides = 0;
  while (strides < 3) {
    auto j = quiet.object(5s);
    ASSERT_TRUE(j);
    EXPECT_NE((*j)["class"], "EARLY");
    strides += (*j)["class"] == "STRIDE" ? 1 : 0;
  }
  g.child().signal(SIGTERM);
  EXPECT_EQ(g.child().wait(), 0) << g.log();
}

TEST(Gaitd, AnswersEveryRequestAndRefusesBadOnes) {
  TempDir dir;
  GaitdChild g(dir, daemon_section(dir) + sim_sensor({"left_foot", 0.0}));
  Client c(dir / "gaitd.sock");
  ASSERT_TRUE(c.next("VERSION"));
  // A stride first, for POLL and STRIDES.
  c.send("?WATCH={\"enable\":true,\"attitude\":true,\"rate\":20};\n");
  ASSERT_TRUE(c.next("STRIDE", 15s));
  c.send("?WATCH={\"enable\":false};\n");
  auto w = c.next("WATCH");
  ASSERT_TRUE(w);
  EXPECT_EQ((*w)["enable"], false);
  // Attitude arrived at about the requested rate (20 Hz of sensor time).
  std::vector<double> att_t;
  for (const Json& j : c.skipped()) {
    if (j["class"] == "ATT") {
      att_t.push_back(j["t_s"].get<double>());
      EXPECT_EQ(j["q"].size(), 4u);
      EXPECT_TRUE(j.contains("roll") && j.contains("pitch") && j.contains("yaw"));
    }
  }
  ASSERT_GE(att_t.size(), 5u);
  for (std::size_t i = 1; i < att_t.size(); ++i) {
    EXPECT_GE(att_t[i] - att_t[i - 1], 0.045);
  }

  c.send("?VERSION;?DEVICES;\n");
  EXPECT_TRUE(c.next("VERSION"));
  auto devs = c.next("DEVICES");
  ASSERT_TRUE(devs);
  const Json& d = (*devs)["devices"][0];
  EXPECT_EQ(d["device"], "left_foot");
  EXPECT_EQ(d["transport"], "sim");
  EXPECT_EQ(d["state"], "streaming");
  EXPECT_GT(d["samples"].get<int>(), 0);

  c.send("?DEVICE={\"device\":\"left_foot\"};\n");
  auto one = c.next("DEVICE");
  ASSERT_TRUE(one);
  EXPECT_EQ((*one)["device"], "left_foot");

  c.send("?STATUS;\n");
  auto st = c.next("STATUS");
  ASSERT_TRUE(st);
  EXPECT_EQ((*st)["clients"], 1);
  EXPECT_GE((*st)["strides_stored"].get<int>(), 1);
  EXPECT_EQ((*st)["devices"].size(), 1u);

  c.send("?POLL;\n");
  auto p = c.next("POLL");
  ASSERT_TRUE(p);
  EXPECT_EQ((*p)["strides"].size(), 1u);
  EXPECT_EQ((*p)["att"].size(), 1u);
  EXPECT_EQ((*p)["active"], 1);

  c.send("?STRIDES={\"device\":\"left_foot\",\"since\":0,\"limit\":1};\n");
  auto h = c.next("STRIDES");
  ASSERT_TRUE(h);
  ASSERT_EQ((*h)["strides"].size(), 1u);
  EXPECT_EQ((*h)["strides"][0]["index"], 0);
  EXPECT_EQ((*h)["strides"][0]["class"], "STRIDE");

  // Bad requests: each an ERROR, and the connection carries on.
  for (const std::string bad :
       {"?FOO;", "?WATCH={\"enable\":tru;", "?WATCH={\"rate\":\"fast\"};",
        "?WATCH={\"device\":\"nose\"};", "?STRIDES={\"limit\":-1};", "WATCH;", "?POLL"}) {
    c.send(bad + "\n");
    auto e = c.object();
    ASSERT_TRUE(e) << bad;
    EXPECT_EQ((*e)["class"], "ERROR") << bad << " -> " << e->dump();
    EXPECT_FALSE((*e)["message"].get<std::string>().empty());
  }
  c.send(std::string(10000, 'x') + "\n");
  auto e = c.object();
  ASSERT_TRUE(e);
  EXPECT_EQ((*e)["class"], "ERROR");
  EXPECT_NE((*e)["message"].get<std::string>().find("too long"), std::string::npos);
  c.send("?VERSION;\n");
  EXPECT_TRUE(c.next("VERSION"));
}

// Every stride in the store survives a restart; indices go on from there.
TEST(Gaitd, RestartKeepsTheStrideHistory) {
  TempDir dir;
  const std::string cfg = daemon_section(dir) + sim_sensor({"left_foot", 0.0});
  std::vector<Json> first;
  {
    GaitdChild g(dir, cfg);
    Client c(dir / "gaitd.sock");
    c.send("?WATCH={\"enable\":true};\n");
    for (int i = 0; i < 3; ++i) {
      auto s = c.next("STRIDE", 15s);
      ASSERT_TRUE(s);
      first.push_back(*s);
    }
    g.child().signal(SIGTERM);
    EXPECT_TRUE(c.next("SHUTDOWN", 5s));
    EXPECT_EQ(g.child().wait(), 0);
  }
  // The store's columns of schema 2 hold what the STRIDE said: samples_lost, notes, and each
  // gait event the STRIDE has (NULL, read as NaN, for each it has not).
  {
    gaitd::daemon::Store store(dir / "gaitd.db");
    const auto rows = store.strides(std::string("left_foot"), 0, 100);
    for (const Json& f : first) {
      const auto i = f["index"].get<std::size_t>();
      ASSERT_LT(i, rows.size());
      const gaitd::daemon::StoredStride& r = rows[i];
      EXPECT_EQ(r.index, i);
      ASSERT_TRUE(r.samples_lost);
      EXPECT_EQ(*r.samples_lost, f["samples_lost"].get<std::uint32_t>());
      EXPECT_EQ(r.notes, f.value("notes", std::string()));
      const std::pair<const char*, double> events[] = {{"t_pre_ic_s", r.t_pre_ic_s},
                                                       {"t_fc_s", r.t_fc_s},
                                                       {"t_ic_s", r.t_ic_s},
                                                       {"stride_time_s", r.stride_time_s},
                                                       {"stance_time_s", r.stance_time_s},
                                                       {"swing_time_s", r.swing_time_s}};
      for (const auto& [key, value] : events) {
        if (f.contains(key)) {
          EXPECT_NEAR(value, f[key].get<double>(), 5e-7) << key << " of stride " << i;
        } else {
          EXPECT_TRUE(std::isnan(value)) << key << " of stride " << i;
        }
      }
    }
  }
  GaitdChild g(dir, cfg, "gaitd2.log");
  Client c(dir / "gaitd.sock");
  c.send("?STRIDES={\"device\":\"left_foot\"};\n");
  auto h = c.next("STRIDES");
  ASSERT_TRUE(h);
  ASSERT_GE((*h)["strides"].size(), first.size());
  // Every stride a client saw is in the history, unchanged.
  for (const Json& f : first) {
    const auto i = f["index"].get<std::size_t>();
    ASSERT_LT(i, (*h)["strides"].size());
    EXPECT_EQ((*h)["strides"][i], f) << "stride " << i;
  }
  const auto last_index = (*h)["strides"].back()["index"].get<int>();
  c.send("?WATCH={\"enable\":true};\n");
  auto s = c.next("STRIDE", 15s);
  ASSERT_TRUE(s);
  EXPECT_EQ((*s)["index"].get<int>(), last_index + 1);
  EXPECT_NE((*s)["session"], first[0]["session"]);
}

// A second gaitd on the same store stops at once, naming the first one's pid; the first
// serves on, and its session is not marked unclean.
TEST(Gaitd, ASecondGaitdOnTheSameStoreStops) {
  TempDir dir;
  GaitdChild first(dir, daemon_section(dir) + sim_sensor({"left_foot", 0.0}));
  Client c(dir / "gaitd.sock");
  ASSERT_TRUE(c.next("VERSION"));
  const pid_t owner = first.child().pid();
  TempDir other;  // its own socket, the first one's store
  const std::string cfg = "[daemon]\nsocket = \"" + other / "gaitd.sock" + "\"\nstore = \"" +
                          dir / "gaitd.db" + "\"\nlog_level = \"info\"\n" +
                          sim_sensor({"left_foot", 0.0});
  GaitdChild second(other, cfg);
  for (int i = 0; i < 100 && second.child().running(); ++i)  // up to 10 s
    std::this_thread::sleep_for(100ms);
  ASSERT_FALSE(second.child().running()) << "the second gaitd runs: " << second.log();
  EXPECT_EQ(second.child().wait(), 1);
  EXPECT_NE(
      second.log().find("store " + dir / "gaitd.db" + ": in use by another gaitd (pid " +
                        std::to_string(owner) + ", which holds " + dir / "gaitd.db" + ".lock)"),
      std::string::npos)
      << second.log();
  c.send("?WATCH={\"enable\":true};\n");
  EXPECT_TRUE(c.next("STRIDE", 15s));
  first.child().signal(SIGTERM);
  EXPECT_EQ(first.child().wait(), 0);
  // One session, the first one's, ended cleanly: the second never got as far as its own.
  const auto sessions = gaitd::daemon::Store(dir / "gaitd.db").sessions();
  ASSERT_EQ(sessions.size(), 1u);
  EXPECT_EQ(sessions[0].end_state, "clean");
}

// A client that asks for everything and never reads loses lines (counted), is disconnected
// past the limit, and a healthy client gets every stride meanwhile.
TEST(Gaitd, StalledClientDoesNotDelayAHealthyOne) {
  TempDir dir;
  GaitdChild g(dir, daemon_section(dir, "client_queue_bytes = 4096\nclient_drop_limit = 300") +
                        sim_sensor({"left_foot", 0.0}, 8.0));
  Client stalled(dir / "gaitd.sock");
  int small = 4096;
  setsockopt(stalled.fd(), SOL_SOCKET, SO_RCVBUF, &small, sizeof(small));
  stalled.send("?WATCH={\"enable\":true,\"attitude\":true,\"rate\":200};\n");
  Client healthy(dir / "gaitd.sock");
  healthy.send("?WATCH={\"enable\":true};\n");
  std::vector<Json> got;
  while (got.size() < 8) {
    auto s = healthy.next("STRIDE", 15s);
    ASSERT_TRUE(s);
    got.push_back(*s);
  }
  for (std::size_t i = 1; i < got.size(); ++i) {
    EXPECT_EQ(got[i]["index"].get<int>(), got[i - 1]["index"].get<int>() + 1);
  }
  healthy.send("?STATUS;\n");
  auto st = healthy.next("STATUS");
  ASSERT_TRUE(st);
  EXPECT_EQ((*st)["clients"], 1) << "the stalled client is still connected";
  EXPECT_NE(g.log().find("disconnected"), std::string::npos) << g.log();
}

// sd_notify: READY=1 once serving, WATCHDOG=1 at half WATCHDOG_USEC, STOPPING=1 at SIGTERM.
TEST(Gaitd, TellsSystemdReadyWatchdogAndStopping) {
  TempDir dir;
  const std::string path = dir / "notify.sock";
  NotifySocket notify(path);
  setenv("NOTIFY_SOCKET", path.c_str(), 1);
  setenv("WATCHDOG_USEC", "200000", 1);
  GaitdChild g(dir, daemon_section(dir) + sim_sensor({"left_foot", 0.0}));
  unsetenv("NOTIFY_SOCKET");
  unsetenv("WATCHDOG_USEC");
  std::optional<std::string> m = notify.recv(10s);
  ASSERT_TRUE(m);
  EXPECT_EQ(m->rfind("READY=1", 0), 0u) << *m;
  EXPECT_NE(m->find("STATUS="), std::string::npos);
  // The socket is listening when READY=1 is sent.
  Client c(dir / "gaitd.sock", 100ms);
  int pings = 0;
  const auto t0 = Clock::now();
  while (Clock::now() - t0 < 1s) {
    auto p = notify.recv(500ms);
    ASSERT_TRUE(p) << "no WATCHDOG=1 within 500 ms";
    pings += *p == "WATCHDOG=1" ? 1 : 0;
  }
  // 100 ms apart: 10 in a second (a loaded machine may delay one or two).
  EXPECT_GE(pings, 8);
  EXPECT_LE(pings, 12);
  g.child().signal(SIGTERM);
  bool stopping = false;
  while (auto p = notify.recv(5s)) {
    if (p->rfind("STOPPING=1", 0) == 0) {
      stopping = true;
      break;
    }
  }
  EXPECT_TRUE(stopping);
  EXPECT_EQ(g.child().wait(), 0);
}

TEST(Gaitd, ReloadsItsConfigurationOnSighup) {
  TempDir dir;
  GaitdChild g(dir, daemon_section(dir) + sim_sensor({"left_foot", 0.0}));
  Client c(dir / "gaitd.sock");
  c.send("?DEVICES;\n");
  auto d = c.next("DEVICES");
  ASSERT_TRUE(d);
  EXPECT_EQ((*d)["devices"].size(), 1u);
  // A broken file is refused and the running configuration kept.
  write_file(g.config_path(), daemon_section(dir) + "[[sensor]]\nname = 3\n");
  g.child().signal(SIGHUP);
  std::this_thread::sleep_for(300ms);
  c.send("?DEVICES;\n");
  d = c.next("DEVICES");
  ASSERT_TRUE(d);
  EXPECT_EQ((*d)["devices"].size(), 1u);
  EXPECT_NE(g.log().find("reload failed"), std::string::npos) << g.log();
  write_file(g.config_path(), daemon_section(dir) + sim_sensor({"left_foot", 0.0}) +
                                  sim_sensor({"right_foot", 0.66}));
  g.child().signal(SIGHUP);
  std::this_thread::sleep_for(300ms);
  c.send("?DEVICES;\n");
  d = c.next("DEVICES");
  ASSERT_TRUE(d);
  ASSERT_EQ((*d)["devices"].size(), 2u);
  EXPECT_EQ((*d)["devices"][1]["device"], "right_foot");
  EXPECT_TRUE(g.child().running());
}

TEST(Gaitd, ConfigurationErrorsNameTheLineAndExit78) {
  TempDir dir;
  GaitdChild g(dir, daemon_section(dir) +
                        "[[sensor]]\nname = \"left_foot\"\ntransport = \"sim\"\nnode = \"x\"\n");
  EXPECT_EQ(g.child().wait(), 78);
  const std::string log = g.log();
  EXPECT_NE(log.find("gaitd.toml:"), std::string::npos) << log;
  EXPECT_NE(log.find("node"), std::string::npos) << log;
}

// The raw recording of a session analysed again with gaitd-offline gives the same strides.
TEST(Gaitd, RawRecordingGivesTheSameStridesOffline) {
  TempDir dir;
  GaitdChild g(dir, daemon_section(dir) + sim_sensor({"left_foot", 0.0, 12.0, true}, 8.0));
  Client c(dir / "gaitd.sock");
  c.send("?WATCH={\"enable\":true};\n");
  // The walk ends: the device reports "ended".
  while (true) {
    auto d = c.next("DEVICE", 15s);
    ASSERT_TRUE(d);
    if ((*d)["state"] == "ended")
      break;
  }
  // Every stride of the session, from the store.
  c.send("?STRIDES={\"device\":\"left_foot\",\"limit\":1000};\n");
  auto h = c.next("STRIDES");
  ASSERT_TRUE(h);
  const std::vector<Json> live = (*h)["strides"];
  ASSERT_GE(live.size(), 5u);
  g.child().signal(SIGTERM);
  EXPECT_EQ(g.child().wait(), 0);
  std::string csv, cal;
  for (const auto& e : std::filesystem::directory_iterator(dir.path() / "rec")) {
    const std::string p = e.path().string();
    if (p.ends_with(".calibration.json"))
      cal = p;
    else if (p.ends_with(".csv"))
      csv = p;
  }
  ASSERT_FALSE(csv.empty());
  ASSERT_FALSE(cal.empty());
  Child off({GAITD_OFFLINE_EXE, "--input", csv, "--calibration", cal}, dir / "offline.jsonl");
  ASSERT_EQ(off.wait(), 0);
  std::ifstream in(dir / "offline.jsonl");
  std::vector<Json> offline;
  for (std::string l; std::getline(in, l);)
    offline.push_back(Json::parse(l));
  ASSERT_EQ(offline.size(), live.size());
  for (std::size_t i = 0; i < live.size(); ++i) {
    EXPECT_EQ(offline[i]["length_m"], live[i]["length_m"]) << i;
    EXPECT_EQ(offline[i]["t_end_s"], live[i]["t_end_s"]) << i;
    EXPECT_EQ(offline[i]["q_end"], live[i]["q_end"]) << i;
  }
}

// The serial path end to end: gaitd-sim on a pseudo-terminal (native UART frames, ADC
// counts) → gaitd's serial driver, decoder, calibration file, estimator → a client.
TEST(Gaitd, SimulatorOverAPseudoTerminalToAClient) {
  TempDir dir;
  const std::string tty = dir / "tty", cal = dir / "cal.json";
  Child sim(
      {GAITD_SIM_EXE, "--pty", tty, "--duration", "20", "--speed", "4", "--calibration-out", cal},
      dir / "sim.log");
  for (int i = 0; i < 200 && !(std::filesystem::exists(tty) && std::filesystem::exists(cal)); ++i)
    std::this_thread::sleep_for(20ms);
  ASSERT_TRUE(std::filesystem::exists(tty));
  GaitdChild g(dir, daemon_section(dir) +
                        "[[sensor]]\nname = \"left_foot\"\ntransport = \"uart\"\n"
                        "device = \"" +
                        tty + "\"\nprotocol = \"native\"\ncalibration = \"" + cal + "\"\n");
  Client c(dir / "gaitd.sock");
  c.send("?WATCH={\"enable\":true,\"device\":\"left_foot\"};\n");
  std::vector<Json> got;
  while (got.size() < 6) {
    auto s = c.next("STRIDE", 20s);
    ASSERT_TRUE(s) << g.log();
    got.push_back(*s);
  }
  for (const Json& s : got) {
    EXPECT_EQ(s["valid"], true) << s.dump();
    EXPECT_NEAR(s["length_m"].get<double>(), kStrideM, kTolM) << s.dump();
  }
  c.send("?DEVICE={\"device\":\"left_foot\"};\n");
  auto d = c.next("DEVICE");
  ASSERT_TRUE(d);
  EXPECT_EQ((*d)["transport"], "uart");
  EXPECT_EQ((*d)["path"], tty);
  EXPECT_EQ((*d)["decode_errors"], 0);
  EXPECT_EQ((*d)["calibration"], cal);
}

struct CtlRun {
  int rc = -1;
  std::string out, err;
};

// gaitctl ARGS..., its exit status and output.
CtlRun gaitctl(const TempDir& dir, std::vector<std::string> args) {
  args.insert(args.begin(), {GAITCTL_EXE, "--socket", dir / "gaitd.sock", "--utc"});
  Child c(args, dir / "ctl.out", dir / "ctl.err");
  CtlRun r;
  r.rc = c.wait();
  auto slurp = [](const std::string& p) {
    std::ifstream in(p);
    return std::string(std::istreambuf_iterator<char>(in), {});
  };
  r.out = slurp(dir / "ctl.out");
  r.err = slurp(dir / "ctl.err");
  return r;
}

// gaitctl against a running gaitd: every command, text and JSON, its limits and exit codes.
TEST(Gaitctl, TalksToARunningGaitd) {
  TempDir dir;
  CtlRun none = gaitctl(dir, {"status"});
  EXPECT_EQ(none.rc, 1);
  EXPECT_NE(none.err.find("cannot connect"), std::string::npos) << none.err;

  GaitdChild g(
      dir, daemon_section(dir) + sim_sensor({"left_foot", 0.0}) + sim_sensor({"right_foot", 0.66}));
  { Client wait_for_socket(dir / "gaitd.sock"); }

  CtlRun json = gaitctl(dir, {"-n", "3", "--json", "watch"});
  ASSERT_EQ(json.rc, 0) << json.err;
  EXPECT_EQ(count(json.out, "\"class\":\"STRIDE\""), 3u) << json.out;
  EXPECT_EQ(count(json.out, "\"class\":\"VERSION\""), 1u);

  CtlRun table = gaitctl(dir, {"-n", "2", "watch", "--device", "right_foot"});
  ASSERT_EQ(table.rc, 0) << table.err;
  // Two stride rows, of the right foot only (DEVICE lines list every sensor).
  std::size_t rows = 0, left_rows = 0;
  std::istringstream lines(table.out);
  for (std::string l; std::getline(lines, l);) {
    if (l.find("  valid") == std::string::npos)
      continue;
    ++rows;
    left_rows += l.find("left_foot") != std::string::npos ? 1 : 0;
    EXPECT_NE(l.find("1.100"), std::string::npos) << l;
  }
  EXPECT_EQ(rows, 2u) << table.out;
  EXPECT_EQ(left_rows, 0u) << table.out;

  CtlRun att = gaitctl(dir, {"-n", "4", "--json", "watch", "--attitude", "--no-strides"});
  ASSERT_EQ(att.rc, 0) << att.err;
  EXPECT_EQ(count(att.out, "\"class\":\"ATT\""), 4u) << att.out;

  CtlRun devices = gaitctl(dir, {"devices"});
  ASSERT_EQ(devices.rc, 0) << devices.err;
  EXPECT_NE(devices.out.find("left_foot"), std::string::npos) << devices.out;
  EXPECT_NE(devices.out.find("right_foot"), std::string::npos);
  EXPECT_NE(devices.out.find("streaming"), std::string::npos);

  CtlRun status = gaitctl(dir, {"status"});
  ASSERT_EQ(status.rc, 0) << status.err;
  EXPECT_NE(status.out.find("left_foot"), std::string::npos) << status.out;

  CtlRun strides = gaitctl(dir, {"--json", "strides", "--since", "0", "--device", "left_foot"});
  ASSERT_EQ(strides.rc, 0) << strides.err;
  EXPECT_EQ(count(strides.out, "\"class\":\"STRIDES\""), 1u) << strides.out;
  EXPECT_GE(count(strides.out, "\"device\":\"left_foot\""), 2u) << strides.out;

  CtlRun poll = gaitctl(dir, {"poll"});
  ASSERT_EQ(poll.rc, 0) << poll.err;
  EXPECT_NE(poll.out.find("right_foot"), std::string::npos) << poll.out;

  CtlRun bad = gaitctl(dir, {"watch", "--device", "nose"});
  EXPECT_EQ(bad.rc, 1);
  EXPECT_NE(bad.err.find("no such device"), std::string::npos) << bad.err;

  // A watch ends cleanly when gaitd stops.
  Child w({GAITCTL_EXE, "--socket", dir / "gaitd.sock", "--json", "watch"}, dir / "w.out");
  std::this_thread::sleep_for(300ms);
  g.child().signal(SIGTERM);
  EXPECT_EQ(w.wait(), 0);
  EXPECT_EQ(g.child().wait(), 0);
  std::ifstream in(dir / "w.out");
  const std::string out(std::istreambuf_iterator<char>(in), {});
  EXPECT_NE(out.find("\"class\":\"SHUTDOWN\""), std::string::npos) << out;
}

// Socket activation (gaitd.socket): systemd-socket-activate listens, starts gaitd on the
// first connection and hands it the socket (LISTEN_FDS); gaitd serves on it without binding.
TEST(Gaitd, ServesASocketPassedBySystemd) {
  if (std::system("command -v systemd-socket-activate >/dev/null") != 0)
    GTEST_SKIP() << "systemd-socket-activate not installed (package systemd)";
  TempDir dir;
  const std::string sock = dir / "activated.sock";
  write_file(dir / "gaitd.toml", daemon_section(dir) + sim_sensor({"left_foot", 0.0}));
  Child act({"systemd-socket-activate", "-l", sock, GAITD_EXE, "--config", dir / "gaitd.toml"},
            dir / "gaitd.log", dir / "gaitd.log");
  Client c(sock);
  auto v = c.next("VERSION");
  ASSERT_TRUE(v);
  c.send("?WATCH={\"enable\":true};\n");
  auto s = c.next("STRIDE", 15s);
  ASSERT_TRUE(s);
  EXPECT_NEAR((*s)["length_m"].get<double>(), kStrideM, kTolM);
  // Its own socket path was not created: it used the one it was given.
  EXPECT_FALSE(std::filesystem::exists(dir / "gaitd.sock"));
  act.signal(SIGTERM);
  EXPECT_TRUE(c.next("SHUTDOWN", 5s));
  EXPECT_EQ(act.wait(), 0);
}

// The protocol is plain text: socat (or any line tool) is a client.
TEST(Gaitd, SocatIsAClient) {
  if (std::system("command -v socat >/dev/null") != 0)
    GTEST_SKIP() << "socat not installed";
  TempDir dir;
  GaitdChild g(dir, daemon_section(dir) + sim_sensor({"left_foot", 0.0}));
  { Client wait_for_socket(dir / "gaitd.sock"); }
  const std::string cmd =
      "printf '?DEVICES;\\n' | timeout 10 socat -t 1 - UNIX-CONNECT:" + dir / "gaitd.sock" + " > " +
      dir / "socat.out";
  ASSERT_EQ(std::system(cmd.c_str()), 0);
  std::ifstream in(dir / "socat.out");
  std::vector<Json> got;
  for (std::string l; std::getline(in, l);)
    got.push_back(Json::parse(l));
  ASSERT_GE(got.size(), 2u);
  EXPECT_EQ(got[0]["class"], "VERSION");
  EXPECT_EQ(got[1]["class"], "DEVICES");
  EXPECT_EQ(got[1]["devices"][0]["device"], "left_foot");
}

// Mounting: a unit strapped on turned (here 90° about its X axis, then 30° about Z) reports
// x_unit = Mᵀ x_B; with mounting = M in the configuration gaitd turns every sample back into
// the foot frame and finds the same strides, attitude included, as for a unit mounted
// straight. Without it the attitude comes out turned.
TEST(Gaitd, MountingTurnsTheUnitIntoTheFootFrame) {
  TempDir dir;
  const std::string mounting = "mounting_rpy_deg = [90.0, 0.0, 30.0]\n";
  auto replay = [&](const std::string& name, const std::string& file, const std::string& extra) {
    return "[[sensor]]\nname = \"" + name + "\"\ntransport = \"replay\"\nfile = \"" + file +
           "\"\nspeed = 0\ngyro_unit = \"rad/s\"\n" + extra + "\n";
  };
  const std::string config = daemon_section(dir) + replay("straight", dir / "straight.csv", "") +
                             replay("turned", dir / "turned.csv", mounting) +
                             replay("uncorrected", dir / "turned.csv", "");
  // The files must exist before the configuration is read.
  write_file(dir / "straight.csv", "time_s,gyro_x,gyro_y,gyro_z,acc_x,acc_y,acc_z\n");
  write_file(dir / "turned.csv", "time_s,gyro_x,gyro_y,gyro_z,acc_x,acc_y,acc_z\n");
  const Eigen::Matrix3d m = daemon::parse_config(config, dir / "gaitd.toml").sensors[1].mounting;
  ASSERT_FALSE(m.isIdentity(1e-6));
  std::ofstream straight(dir / "straight.csv"), turned(dir / "turned.csv");
  for (auto* out : {&straight, &turned}) {
    *out << "time_s,gyro_x,gyro_y,gyro_z,acc_x,acc_y,acc_z\n";
    out->precision(17);
  }
  const est::sim::Trajectory traj{est::sim::TrajectorySettings{}};
  for (const auto& t : traj.samples()) {
    const Eigen::Vector3d w = m.transpose() * t.omega_b, f = m.transpose() * t.f_b;
    straight << t.t_s << ',' << t.omega_b.x() << ',' << t.omega_b.y() << ',' << t.omega_b.z() << ','
             << t.f_b.x() << ',' << t.f_b.y() << ',' << t.f_b.z() << '\n';
    turned << t.t_s << ',' << w.x() << ',' << w.y() << ',' << w.z() << ',' << f.x() << ',' << f.y()
           << ',' << f.z() << '\n';
  }
  straight.close();
  turned.close();

  GaitdChild g(dir, config);
  Client c(dir / "gaitd.sock");
  // The replays run as fast as they can: wait until all three ended, then read the store.
  for (int tries = 0;; ++tries) {
    ASSERT_LT(tries, 200) << g.log();
    c.send("?DEVICES;\n");
    auto d = c.next("DEVICES");
    ASSERT_TRUE(d);
    std::size_t ended = 0;
    for (const Json& dev : (*d)["devices"])
      ended += dev["state"] == "ended" ? 1 : 0;
    if (ended == 3)
      break;
    std::this_thread::sleep_for(50ms);
  }
  std::map<std::string, std::vector<Json>> got;
  for (const std::string name : {"straight", "turned", "uncorrected"}) {
    c.send("?STRIDES={\"device\":\"" + name + "\",\"limit\":1000};\n");
    auto h = c.next("STRIDES");
    ASSERT_TRUE(h);
    got[name] = (*h)["strides"].get<std::vector<Json>>();
  }
  ASSERT_GE(got["straight"].size(), 15u) << g.log();
  ASSERT_EQ(got["turned"].size(), got["straight"].size());
  ASSERT_EQ(got["uncorrected"].size(), got["straight"].size());
  double uncorrected_diff = 0.0;
  for (std::size_t i = 0; i < got["straight"].size(); ++i) {
    const Json& a = got["straight"][i];
    const Json& b = got["turned"][i];
    EXPECT_NEAR(b["length_m"].get<double>(), a["length_m"].get<double>(), 1e-6);
    for (int k = 0; k < 3; ++k) {
      EXPECT_NEAR(b["euler_end_deg"][k].get<double>(), a["euler_end_deg"][k].get<double>(), 1e-3)
          << i;
    }
    double diff = 0.0;
    for (int k = 0; k < 3; ++k) {
      diff += std::abs(got["uncorrected"][i]["euler_end_deg"][k].get<double>() -
                       a["euler_end_deg"][k].get<double>());
    }
    uncorrected_diff = std::max(uncorrected_diff, diff);
  }
  // Without the mounting the attitude is the unit's, turned by tens of degrees.
  EXPECT_GT(uncorrected_diff, 30.0);
}

using gaitd::test::spinning_csv;

// Issue 26: a unit that moves and shows no foot-flat for 10 s of its samples gets a notice in
// words, in DEVICE (pushed to watchers when it starts and when it ends, and in ?DEVICES),
// STATUS and gaitctl devices, and in the log once when it starts and once when it ends. A unit
// lying still never does. Three replays at 4x: "spinning" turns from its first sample for
// 14 s; "recovers" lies still for 8 s, turns for 12 s (a too_long motion, then nothing) and lies
// still again for 4 s; "still" lies still for 24 s.
TEST(Gaitd, SaysSoWhenAUnitThatMovesShowsNoFootFlat) {
  TempDir dir;
  write_file(dir / "spinning.csv", spinning_csv(0, 14, 0));
  write_file(dir / "recovers.csv", spinning_csv(8, 12, 4));
  write_file(dir / "still.csv", spinning_csv(24, 0, 0));
  auto replay = [&](const std::string& name) {
    return "[[sensor]]\nname = \"" + name + "\"\ntransport = \"replay\"\nfile = \"" +
           dir / (name + ".csv") + "\"\nspeed = 4\ngyro_unit = \"rad/s\"\n\n";
  };
  GaitdChild g(dir,
               daemon_section(dir) + replay("spinning") + replay("recovers") + replay("still"));
  const std::string notice =
      "no foot-flat found for 10 s of motion: the detector cannot see this unit's foot-flats "
      "(see docs/estimator.md, 'The adaptive foot-flat threshold'); strides cannot be measured";

  // Every DEVICE the watcher gets, per sensor: with the notice or without, in order, until all
  // three replays ended.
  Client w(dir / "gaitd.sock");
  w.send("?WATCH={\"enable\":true,\"strides\":false,\"early\":false};\n");
  std::map<std::string, std::vector<bool>> seen;
  auto devs = w.next("DEVICES");
  ASSERT_TRUE(devs) << g.log();
  for (const Json& d : (*devs)["devices"])
    seen[d["device"].get<std::string>()].push_back(d.contains("notice"));
  std::set<std::string> ended;
  while (ended.size() < 3) {
    auto d = w.next("DEVICE", 20s);
    ASSERT_TRUE(d) << g.log();
    seen[(*d)["device"].get<std::string>()].push_back(d->contains("notice"));
    if (d->contains("notice")) {
      EXPECT_EQ((*d)["notice"], notice);
    }
    if ((*d)["state"] == "ended")
      ended.insert((*d)["device"].get<std::string>());
  }
  // "spinning": the notice came and stayed, to the end of the replay.
  ASSERT_FALSE(seen["spinning"].empty());
  EXPECT_TRUE(seen["spinning"].back()) << g.log();
  // "recovers": it came (10 s after the heel-off of the too_long motion) and went.
  const auto& r = seen["recovers"];
  const auto on = std::find(r.begin(), r.end(), true);
  ASSERT_NE(on, r.end()) << g.log();
  EXPECT_NE(std::find(on, r.end(), false), r.end()) << g.log();
  EXPECT_FALSE(r.back());
  // "still": never.
  EXPECT_EQ(std::count(seen["still"].begin(), seen["still"].end(), true), 0) << g.log();

  w.send("?DEVICES;\n");
  devs = w.next("DEVICES");
  ASSERT_TRUE(devs);
  std::map<std::string, Json> dev;
  for (const Json& d : (*devs)["devices"])
    dev[d["device"].get<std::string>()] = d;
  EXPECT_EQ(dev["spinning"]["notice"], notice) << dev["spinning"].dump();
  EXPECT_EQ(dev["spinning"]["aligned"], false);
  EXPECT_EQ(dev["spinning"]["strides"], 0);
  EXPECT_FALSE(dev["recovers"].contains("notice")) << dev["recovers"].dump();
  EXPECT_EQ(dev["recovers"]["aligned"], true);
  EXPECT_EQ(dev["recovers"]["strides"], 1);  // the too_long motion
  EXPECT_EQ(dev["recovers"]["invalid_strides"], 1);
  EXPECT_FALSE(dev["still"].contains("notice")) << dev["still"].dump();
  EXPECT_EQ(dev["still"]["aligned"], true);

  w.send("?STATUS;\n");
  auto st = w.next("STATUS");
  ASSERT_TRUE(st);
  for (const Json& d : (*st)["devices"])
    EXPECT_EQ(d.contains("notice"), d["device"] == "spinning") << d.dump();

  CtlRun devices = gaitctl(dir, {"devices"});
  ASSERT_EQ(devices.rc, 0) << devices.err;
  EXPECT_NE(devices.out.find("\nspinning: NOTICE: " + notice + "\n"), std::string::npos)
      << devices.out;
  EXPECT_EQ(count(devices.out, "NOTICE"), 1u) << devices.out;

  // The log: once when it starts, once when it ends; nothing for the still unit.
  const std::string log = g.log();
  EXPECT_EQ(count(log, "spinning: " + notice + "\n"), 1u) << log;
  EXPECT_EQ(count(log, "recovers: " + notice + "\n"), 1u) << log;
  EXPECT_EQ(count(log, "recovers: a foot-flat found again, after 1"), 1u) << log;
  EXPECT_EQ(count(log, "spinning: a foot-flat found again"), 0u) << log;
  EXPECT_EQ(count(log, "still: no foot-flat"), 0u) << log;
  EXPECT_EQ(count(log, "still: a foot-flat"), 0u) << log;

  g.child().signal(SIGTERM);
  EXPECT_EQ(g.child().wait(), 0) << g.log();
}

}  // namespace
}  // namespace gaitd::testing
