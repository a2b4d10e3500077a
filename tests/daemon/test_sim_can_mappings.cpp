// gaitd-sim in the Xsens MTi-600 CAN and SAE J1939 ARI/ACCS formats, encoded through the
// shipped DBC files and mappings (proto/can/) into a candump log; the log decoded through
// the same mappings gives the walk's strides, as the offline path does on the simulator's own
// record of the samples (to the formats' resolution).
#include <gtest/gtest.h>
#include <unistd.h>

#include <filesystem>
#include <fstream>
#include <iostream>

#include "gaitd/drivers/can_source.hpp"
#include "gaitd/proto/calibration_file.hpp"
#include "gaitd/proto/can_signal_decoder.hpp"
#include "gaitd/proto/candump_log.hpp"
#include "sim_support.hpp"

namespace gaitd {
namespace {

namespace fs = std::filesystem;

struct Case {
  const char* protocol;
  const char* stride_time_s;  // the walk's pace
  bool saturates;             // its swing turns faster than the format can carry
};

class SimCanMapping : public ::testing::TestWithParam<Case> {};

TEST_P(SimCanMapping, CandumpLogDecodesIntoTheWalksStrides) {
  const std::string protocol = GetParam().protocol;
  const std::string mapping =
      protocol == std::string("xsens") ? "xsens-mti600.toml" : "j1939-ari-accs.toml";
  const fs::path dir =
      fs::temp_directory_path() / ("gaitd-sim-" + protocol + "-" + std::to_string(getpid()));
  fs::create_directories(dir);
  testing::Child sim({GAITD_SIM_EXE, "--speed", "0", "--stride-time", GetParam().stride_time_s,
                      "--duration", "40", "--can-protocol", protocol, "--candump",
                      (dir / "walk.log").string(), "--sensor-csv", (dir / "walk.csv").string(),
                      "--calibration-out", (dir / "cal.json").string()});
  ASSERT_EQ(sim.wait(), 0);

  auto decoder =
      proto::CanSignalDecoder::load(fs::path(GAITD_SOURCE_DIR) / "proto" / "can" / mapping);
  std::ifstream in(dir / "walk.log");
  proto::CandumpReader reader(in, (dir / "walk.log").string());
  proto::CandumpRecord rec;
  std::vector<est::RawSample> decoded;
  std::size_t frames = 0;
  while (reader.next(rec)) {
    ++frames;
    decoder.feed(rec.frame, decoded);
  }
  decoder.flush(decoded);
  const auto recorded = testing::read_csv(dir / "walk.csv");
  EXPECT_EQ(decoded.size(), recorded.size());
  EXPECT_EQ(decoder.counters().unknown_ids, 0u);
  EXPECT_EQ(decoder.counters().missing_gyro + decoder.counters().missing_accel, 0u);
  EXPECT_EQ(decoder.counters().saturated > 0, GetParam().saturates);
  EXPECT_TRUE(decoder.physical_units());

  // Sample by sample, to the format's resolution, where the format could carry the value.
  est::Calibrator cal(proto::load_calibration_file(dir / "cal.json"));
  std::size_t compared = 0;
  for (std::size_t k = 0; k < std::min(decoded.size(), recorded.size()); ++k) {
    if ((decoded[k].flags & est::kSaturated) != 0)
      continue;
    const est::ImuSample truth = cal.apply(recorded[k]);
    ASSERT_LT((decoded[k].gyro - truth.omega_b).norm(), 0.01) << protocol << " sample " << k;
    ASSERT_LT((decoded[k].accel - truth.f_b).norm(), 0.03) << protocol << " sample " << k;
    ++compared;
  }
  EXPECT_GT(compared, recorded.size() * 3 / 4);

  // The unit's own calibration made SI values: the identity table. The times come from the
  // mapping (Xsens SampleTimeFine) or from the arrival order (J1939), i.e. the log.
  const auto a = testing::strides_of(decoded, est::CalibrationTable{});
  const auto b = testing::strides_of(recorded, proto::load_calibration_file(dir / "cal.json"));
  ASSERT_GE(a.size(), 14u);
  ASSERT_EQ(a.size(), b.size());
  for (std::size_t i = 0; i < a.size(); ++i) {
    if (GetParam().saturates) {
      // J1939 ARI carries ±250 °/s; a foot swings at up to 440 °/s at 1.32 s strides: the
      // sensor saturates, and every stride says so instead of giving a wrong length.
      EXPECT_EQ(est::stride_reason_string(a[i].reasons), "saturated");
      continue;
    }
    EXPECT_TRUE(a[i].valid()) << est::stride_reason_string(a[i].reasons);
    // J1939 carries 0.01 m/s² and 1/128 °/s; Xsens 2^-8 m/s² and 2^-9 rad/s.
    EXPECT_NEAR(a[i].length_m, b[i].length_m, 0.01) << protocol << " stride " << i;
  }
  std::cout << protocol << ": " << frames << " frames in the candump log, " << decoded.size()
            << " samples (" << decoder.counters().saturated << " saturated), " << a.size()
            << " strides, stride 5: " << a[5].length_m << " m against " << b[5].length_m
            << " m offline\n";
  fs::remove_all(dir);
}

INSTANTIATE_TEST_SUITE_P(Protocols, SimCanMapping,
                         ::testing::Values(Case{"xsens", "1.32", false},
                                           Case{"j1939", "1.32", true}));

// Two feet on one bus, replayed from a candump log through the CAN sample source: each
// sensor's channel gets exactly the samples the simulator recorded for it.
TEST(CandumpReplaySource, TwoNativeNodesGiveEachSensorItsSamples) {
  const fs::path dir = fs::temp_directory_path() / ("gaitd-sim-replay-" + std::to_string(getpid()));
  fs::create_directories(dir);
  testing::Child sim({GAITD_SIM_EXE, "--speed", "0", "--duration", "10", "--sensor", "left_foot:3",
                      "--sensor", "right_foot:9:0.66", "--candump", (dir / "walk.log").string(),
                      "--sensor-csv", (dir / "walk.csv").string()});
  ASSERT_EQ(sim.wait(), 0);
  boost::asio::io_context io;
  std::vector<std::vector<est::RawSample>> got(2);
  bool done = false;
  auto source = drivers::make_candump_replay_source(
      io, (dir / "walk.log").string(), {0.0}, {{"left_foot", 3, {}}, {"right_foot", 9, {}}},
      [&](std::size_t channel, const est::RawSample& s) { got.at(channel).push_back(s); },
      [&](std::exception_ptr e) {
        EXPECT_FALSE(e);
        done = true;
      });
  source->start();
  io.run();
  EXPECT_TRUE(done);
  const char* names[] = {"left_foot", "right_foot"};
  for (std::size_t ch = 0; ch < 2; ++ch) {
    const auto recorded = testing::read_csv(dir / ("walk-" + std::string(names[ch]) + ".csv"));
    ASSERT_EQ(got[ch].size(), recorded.size()) << names[ch];
    for (std::size_t k = 0; k < recorded.size(); ++k) {
      ASSERT_EQ(got[ch][k].gyro, recorded[k].gyro) << names[ch] << " " << k;
      ASSERT_EQ(got[ch][k].accel, recorded[k].accel) << names[ch] << " " << k;
      ASSERT_EQ(got[ch][k].counter, recorded[k].counter) << names[ch] << " " << k;
    }
  }
  const drivers::SourceCounters c = source->counters();
  EXPECT_EQ(c.samples, got[0].size() + got[1].size());
  EXPECT_EQ(c.decode_errors + c.counter_gaps, 0u);
  std::cout << source->describe() << ": " << c.frames << " frames, " << c.samples << " samples\n";
  fs::remove_all(dir);
}

}  // namespace
}  // namespace gaitd
