// End to end on a real SocketCAN interface (vcan0; inside User-Mode Linux on hosts without
// CAN — tests/vcan/run-vcan-test.sh): gaitd-sim sends the simulated 30 s walk of two feet in
// the native protocol in real time; the SocketCAN driver receives it, the native decoder
// pairs the frames, and the estimator finds the same strides as the offline path on the
// simulator's own record of the samples. candump records the bus at the same time, and its
// log, decoded through the shipped DBC and mapping, gives the same samples again. canplayer
// puts a log back on the bus.
#include <fcntl.h>
#include <gtest/gtest.h>
#include <signal.h>
#include <spawn.h>
#include <sys/wait.h>
#include <unistd.h>

#include <boost/asio/io_context.hpp>
#include <chrono>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <map>
#include <string>
#include <thread>
#include <vector>

#include "gaitd/drivers/can_source.hpp"
#include "gaitd/drivers/csv_sample_reader.hpp"
#include "gaitd/drivers/socketcan.hpp"
#include "gaitd/estimator/calibration.hpp"
#include "gaitd/estimator/stride_estimator.hpp"
#include "gaitd/proto/calibration_file.hpp"
#include "gaitd/proto/can_signal_decoder.hpp"
#include "gaitd/proto/candump_log.hpp"
#include "gaitd/proto/native_can.hpp"
#include "sim_support.hpp"

namespace gaitd {
namespace {

using testing::Child;
using testing::read_csv;
using testing::strides_of;

using namespace std::chrono_literals;
namespace fs = std::filesystem;

// The interface the harness made (tests/vcan/run-vcan-test.sh).
std::string vcan_interface() {
  const char* e = std::getenv("GAITD_VCAN_IF0");
  return e != nullptr && *e != '\0' ? e : "vcan0";
}

TEST(SimOverVcan, TwoFeetInRealTimeGiveTheOfflineStrides) {
  const std::string iface = vcan_interface();
  const fs::path dir = fs::temp_directory_path() / ("gaitd-sim-vcan-" + std::to_string(getpid()));
  fs::create_directories(dir);
  const std::vector<std::string> names{"left_foot", "right_foot"};

  boost::asio::io_context io;
  drivers::SocketCanSettings cs;
  cs.interface = iface;
  for (std::uint8_t node : {0, 1}) {
    for (auto kind : {proto::NativeFrameKind::kGyro, proto::NativeFrameKind::kAccel,
                      proto::NativeFrameKind::kStatus}) {
      cs.filters.push_back(drivers::CanIdFilter::exact(proto::native_can_id(node, kind)));
    }
  }
  std::map<std::size_t, std::vector<est::RawSample>> live;  // by channel = node here
  auto source = drivers::make_socketcan_source(
      io, cs, {{names[0], 0, {}}, {names[1], 1, {}}},
      [&](std::size_t channel, const est::RawSample& s) { live[channel].push_back(s); });
  source->start();
  ASSERT_EQ(source->state(), drivers::LinkState::kUp)
      << "no " << iface << ": run through tests/vcan/run-vcan-test.sh";

  const fs::path candump_log = dir / "candump.log";
  Child candump({"candump", "-L", iface}, candump_log.string());
  std::this_thread::sleep_for(200ms);  // candump bound before the first frame
  Child sim({GAITD_SIM_EXE, "--can", iface, "--sensor", "left_foot:0", "--sensor",
             "right_foot:1:0.66", "--sensor-csv", (dir / "walk.csv").string(), "--calibration-out",
             (dir / "cal.json").string(), "--candump", (dir / "sent.log").string()});
  ASSERT_TRUE(sim.started());
  const auto end = std::chrono::steady_clock::now() + 60s;
  while (sim.running() && std::chrono::steady_clock::now() < end) {
    io.restart();
    io.run_for(20ms);
  }
  io.restart();
  io.run_for(200ms);  // the last frames
  EXPECT_EQ(sim.wait(), 0);
  std::this_thread::sleep_for(200ms);
  candump.signal(SIGINT);
  candump.wait();
  source->stop();

  // Frames sent (the simulator's own log), received, dropped, rejected.
  std::size_t sent = 0;
  {
    std::ifstream in(dir / "sent.log");
    for (std::string line; std::getline(in, line);)
      ++sent;
  }
  const drivers::SourceCounters c = source->counters();
  std::cout << source->describe() << ": frames sent " << sent << ", received " << c.frames
            << ", kernel drops " << c.drops << ", rejected or incomplete " << c.decode_errors
            << ", counter gaps " << c.counter_gaps << '\n';
  EXPECT_EQ(c.frames, sent);
  EXPECT_EQ(c.drops, 0u);
  EXPECT_EQ(c.decode_errors + c.counter_gaps, 0u);

  for (std::uint8_t node : {0, 1}) {
    const std::string& name = names[node];
    const auto recorded = read_csv(dir / ("walk-" + name + ".csv"));
    const auto table = proto::load_calibration_file(dir / ("cal-" + name + ".json"));
    ASSERT_EQ(live[node].size(), recorded.size()) << name;
    const auto a = strides_of(live[node], table);
    const auto b = strides_of(recorded, table);
    ASSERT_GE(a.size(), 21u) << name;
    ASSERT_EQ(a.size(), b.size()) << name;
    // The samples themselves arrive exactly as the simulator recorded them.
    for (std::size_t k = 0; k < recorded.size(); ++k) {
      ASSERT_EQ(live[node][k].gyro, recorded[k].gyro) << name << " sample " << k;
      ASSERT_EQ(live[node][k].accel, recorded[k].accel) << name << " sample " << k;
      ASSERT_EQ(live[node][k].counter, recorded[k].counter) << name << " sample " << k;
    }
    // Their times do not: the native CAN protocol carries no time stamp, and the sample
    // clock (proto/can/native-can-v1.md, SampleClock) anchors counter × period to receive
    // times with a slow filter; the receive jitter of the guest kernel still moves single
    // steps by microseconds, and the integrated lengths by a millimetre or two (up to
    // 2.4 mm seen here while another build loaded both cores).
    double worst = 0.0;
    for (std::size_t i = 0; i < a.size(); ++i) {
      EXPECT_NEAR(a[i].length_m, b[i].length_m, 0.005) << name << " stride " << i;
      // Stride 0 starts at the first sample, timed before the clock settled on the earliest
      // receive times (the first frames of a guest arrive late): its duration may be short.
      EXPECT_NEAR(a[i].duration_s, b[i].duration_s, i == 0 ? 0.02 : 0.005)
          << name << " stride " << i;
      EXPECT_EQ(a[i].valid(), b[i].valid());
      worst = std::max(worst, std::abs(a[i].length_m - b[i].length_m));
    }
    std::cout << name << ": largest stride-length difference to the offline path " << worst * 1e3
              << " mm\n";
    std::cout << name << ": " << live[node].size() << " samples, " << a.size()
              << " strides over vcan, " << b.size() << " offline\n";
  }

  // candump saw the same frames; decoded through the shipped DBC and mapping they give the
  // same samples as the native decoder.
  std::ifstream in(candump_log);
  proto::CandumpReader reader(in, candump_log.string());
  auto dbc_decoder = proto::CanSignalDecoder::load(fs::path(GAITD_SOURCE_DIR) / "proto" / "can" /
                                                   "native-v1-node0.toml");
  std::vector<est::RawSample> via_dbc;
  proto::CandumpRecord rec;
  std::size_t logged = 0;
  while (reader.next(rec)) {
    ++logged;
    dbc_decoder.feed(rec.frame, via_dbc);
  }
  dbc_decoder.flush(via_dbc);
  std::cout << "candump -L: " << logged << " frames logged, " << via_dbc.size()
            << " node-0 samples decoded through proto/can/gaitd-native-v1.dbc\n";
  EXPECT_EQ(logged, sent);
  ASSERT_EQ(via_dbc.size(), live[0].size());
  for (std::size_t k = 0; k < via_dbc.size(); ++k) {
    ASSERT_EQ(via_dbc[k].gyro, live[0][k].gyro) << k;
    ASSERT_EQ(via_dbc[k].accel, live[0][k].accel) << k;
  }
  fs::remove_all(dir);
}

// canplayer (can-utils) replays a candump log onto the bus; the driver receives its frames.
TEST(Canplayer, ReplaysALogOntoTheBus) {
  const std::string iface = vcan_interface();
  const fs::path log =
      fs::temp_directory_path() / ("gaitd-canplayer-" + std::to_string(getpid()) + ".log");
  {
    std::ofstream out(log);
    for (int i = 0; i < 20; ++i) {
      proto::CanFrame f;
      f.id = 0x100 + static_cast<std::uint32_t>(i % 3);
      f.len = 8;
      f.data[0] = static_cast<std::uint8_t>(i);
      f.t_s = 1000.0 + i * 0.001;
      out << proto::format_candump_line(f, "vcan0") << '\n';
    }
  }
  boost::asio::io_context io;
  drivers::SocketCanSettings cs;
  cs.interface = iface;
  std::vector<proto::CanFrame> got;
  drivers::SocketCanReceiver rx(io, cs, [&](std::span<const proto::CanFrame> frames) {
    got.insert(got.end(), frames.begin(), frames.end());
  });
  rx.start();
  ASSERT_EQ(rx.state(), drivers::LinkState::kUp);
  Child player({"canplayer", "-I", log.string(), iface + "=vcan0"});
  const auto end = std::chrono::steady_clock::now() + 10s;
  while ((player.running() || got.size() < 20) && std::chrono::steady_clock::now() < end) {
    io.restart();
    io.run_for(20ms);
  }
  EXPECT_EQ(player.wait(), 0);
  rx.stop();
  ASSERT_EQ(got.size(), 20u);
  for (int i = 0; i < 20; ++i) {
    EXPECT_EQ(got[static_cast<std::size_t>(i)].id, 0x100u + static_cast<std::uint32_t>(i % 3));
    EXPECT_EQ(got[static_cast<std::size_t>(i)].data[0], i);
  }
  std::cout << "canplayer: 20 frames replayed, " << got.size() << " received\n";
  fs::remove(log);
}

}  // namespace
}  // namespace gaitd
