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
      "\"\n\n[[sensor]]\nname = \"left_foot\"\n" + "transport = \"can\"\ninterface = \"" + iface +
      "\"\nnode = 0\ncalibration = \"" + cal_left + "\"\n\n" +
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
  gaitd.signal(SIGTERM);
  EXPECT_TRUE(c.next("SHUTDOWN", 5s));
  EXPECT_EQ(gaitd.wait(), 0);
  std::ifstream log(dir / "gaitd.log");
  std::cout << "gaitd log:\n" << std::string(std::istreambuf_iterator<char>(log), {});
}

}  // namespace
}  // namespace gaitd::testing
