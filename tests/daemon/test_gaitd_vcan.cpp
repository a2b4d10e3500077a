// gaitd end to end on a real SocketCAN interface (vcan0; inside User-Mode Linux on hosts
// without CAN — tests/vcan/run-vcan-test.sh): gaitd-sim sends two feet in the native protocol
// (nodes 0 and 1) on one bus in real time, gaitd reads both from one socket, and a client
// receives STRIDE objects of the simulated walk for each foot. The interface is then taken
// down and up again: gaitd reports the device as reconnecting (DEVICE objects), then
// streaming again, and strides resume.
#include <gtest/gtest.h>

#include <cstdlib>
#include <iostream>
#include <map>
#include <optional>
#include <set>

#include "gaitd_client.hpp"

namespace gaitd::testing {
namespace {

using namespace std::chrono_literals;

std::string vcan_interface() {
  const char* e = std::getenv("GAITD_VCAN_IF0");
  return e != nullptr && *e != '\0' ? e : "vcan0";
}

int run(const std::string& cmd) {
  return std::system(cmd.c_str());
}

TEST(GaitdOverVcan, TwoFeetOnOneBusReachAClientAndSurviveTheLinkGoingDown) {
  const std::string iface = vcan_interface();
  TempDir dir;
  const std::string cal = dir / "cal.json";
  Child sim({GAITD_SIM_EXE, "--can", iface, "--sensor", "left_foot:0", "--sensor",
             "right_foot:1:0.66", "--duration", "40", "--calibration-out", cal},
            dir / "sim.log");
  // With several units, gaitd-sim writes one calibration per unit: cal-NAME.json.
  const std::string cal_left = dir / "cal-left_foot.json", cal_right = dir / "cal-right_foot.json";
  for (int i = 0; i < 200 && !std::filesystem::exists(cal_right); ++i)
    std::this_thread::sleep_for(20ms);
  ASSERT_TRUE(std::filesystem::exists(cal_left));
  ASSERT_TRUE(std::filesystem::exists(cal_right));
  const std::string config =
      "[daemon]\nsocket = \"" + dir / "gaitd.sock" + "\"\nstore = \"" + dir / "gaitd.db" +
      "\"\nrecord_dir = \"" + dir / "rec" + "\"\n\n[[sensor]]\nname = \"left_foot\"\n" +
      "transport = \"can\"\ninterface = \"" + iface + "\"\nnode = 0\nrecord = true\n" +
      "calibration = \"" + cal_left + "\"\n\n" +
      "[[sensor]]\nname = \"right_foot\"\ntransport = \"can\"\n" + "interface = \"" + iface +
      "\"\nnode = 1\ncalibration = \"" + cal_right + "\"\n";
  write_file(dir / "gaitd.toml", config);
  Child gaitd({GAITD_EXE, "--config", dir / "gaitd.toml"}, dir / "gaitd.log", dir / "gaitd.log");
  Client c(dir / "gaitd.sock");
  c.send("?WATCH={\"enable\":true};\n");
  std::map<std::string, std::vector<Json>> got;
  const auto end = Clock::now() + 25s;
  while (Clock::now() < end && (got["left_foot"].size() < 4 || got["right_foot"].size() < 4)) {
    auto s = c.next("STRIDE", 10s);
    ASSERT_TRUE(s);
    got[(*s)["device"]].push_back(*s);
  }
  for (const auto& [dev, list] : got) {
    ASSERT_GE(list.size(), 4u) << dev;
    for (const Json& s : list) {
      EXPECT_EQ(s["valid"], true) << s.dump();
      // Times from the receive clock (native CAN has no time stamps): a few mm.
      EXPECT_NEAR(s["length_m"].get<double>(), 1.10, 0.01) << s.dump();
    }
  }
  // The link goes down: both devices say so, then come back and stream again.
  ASSERT_EQ(run("ip link set " + iface + " down"), 0);
  std::set<std::string> reconnecting;
  while (reconnecting.size() < 2) {
    auto d = c.next("DEVICE", 5s);
    ASSERT_TRUE(d) << "no DEVICE object after the link went down";
    if ((*d)["state"] == "reconnecting")
      reconnecting.insert((*d)["device"].get<std::string>());
  }
  std::this_thread::sleep_for(500ms);
  ASSERT_EQ(run("ip link set " + iface + " up"), 0);
  std::set<std::string> back;
  while (back.size() < 2) {
    auto d = c.next("DEVICE", 10s);
    ASSERT_TRUE(d) << "no DEVICE object after the link came back";
    if ((*d)["state"] == "streaming")
      back.insert((*d)["device"].get<std::string>());
  }
  // The stride cut by the outage is invalid (time jump); valid ones follow.
  std::optional<Json> s;
  for (int i = 0; i < 10; ++i) {
    s = c.next("STRIDE", 10s);
    ASSERT_TRUE(s) << "no stride after the link came back";
    if ((*s)["valid"] == true)
      break;
    std::cout << "after the outage: " << s->dump() << "\n";
  }
  ASSERT_EQ((*s)["valid"], true);
  EXPECT_NEAR((*s)["length_m"].get<double>(), 1.10, 0.01) << s->dump();
  // Every left-foot stride announced, from the store.
  c.send("?STRIDES={\"device\":\"left_foot\",\"limit\":1000};\n");
  auto history = c.next("STRIDES");
  ASSERT_TRUE(history);
  const std::vector<Json> live = (*history)["strides"];
  gaitd.signal(SIGTERM);
  EXPECT_TRUE(c.next("SHUTDOWN", 5s));
  EXPECT_EQ(gaitd.wait(), 0);

  // The left foot's raw recordings, analysed again with gaitd-offline, give the strides gaitd
  // announced (all of them, the one cut by the outage included): the decoded samples (CSV) and
  // the bus's frames (candump log, decoded again by the same driver and sample clock).
  std::string csv, log_file;
  for (const auto& e : std::filesystem::directory_iterator(dir.path() / "rec")) {
    const std::string p = e.path().string();
    if (p.ends_with(".csv"))
      csv = p;
    else if (p.ends_with(".log"))
      log_file = p;
  }
  ASSERT_FALSE(csv.empty());
  ASSERT_FALSE(log_file.empty());
  auto offline = [&](std::vector<std::string> args, const std::string& out) {
    args.insert(args.begin(), GAITD_OFFLINE_EXE);
    Child o(args, dir / out, dir / (out + ".err"));
    EXPECT_EQ(o.wait(), 0);
    std::ifstream in(dir / out);
    std::vector<Json> v;
    for (std::string l; std::getline(in, l);)
      v.push_back(Json::parse(l));
    return v;
  };
  const auto from_csv = offline({"--input", csv, "--calibration", cal_left}, "csv.jsonl");
  const auto from_log =
      offline({"--candump", log_file, "--node", "0", "--calibration", cal_left}, "log.jsonl");
  ASSERT_GE(live.size(), 5u);
  for (const auto* v : {&from_csv, &from_log}) {
    ASSERT_GE(v->size(), live.size());
    for (std::size_t i = 0; i < live.size(); ++i) {
      EXPECT_EQ((*v)[i]["length_m"], live[i]["length_m"]) << i;
      EXPECT_EQ((*v)[i]["t_end_s"], live[i]["t_end_s"]) << i;
      EXPECT_EQ((*v)[i]["valid"], live[i]["valid"]) << i;
    }
  }
  std::cout << "offline: " << from_csv.size() << " strides from the CSV, " << from_log.size()
            << " from the candump log; " << live.size() << " announced live, compared\n";
  std::ifstream log(dir / "gaitd.log");
  std::cout << "gaitd log:\n" << std::string(std::istreambuf_iterator<char>(log), {});
}

}  // namespace
}  // namespace gaitd::testing
