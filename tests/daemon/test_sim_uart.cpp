// End to end over a pseudo-terminal: gaitd-sim writes the simulated 30 s walk into a pty it
// creates (native UART frame, or Xsens Xbus); the serial driver reads the other side, the
// decoder and the estimator find the strides — the same strides as the offline path on the
// simulator's own record of the samples.
#include <gtest/gtest.h>
#include <spawn.h>
#include <sys/wait.h>
#include <unistd.h>

#include <boost/asio/io_context.hpp>
#include <chrono>
#include <filesystem>
#include <fstream>
#include <string>
#include <thread>
#include <vector>

#include "gaitd/drivers/csv_sample_reader.hpp"
#include "gaitd/drivers/sample_source.hpp"
#include "gaitd/estimator/calibration.hpp"
#include "gaitd/estimator/stride_estimator.hpp"
#include "gaitd/proto/calibration_file.hpp"
#include "gaitd/proto/native_uart.hpp"
#include "gaitd/proto/xbus.hpp"
#include "sim_support.hpp"

namespace gaitd {
namespace {

using testing::Child;
using testing::read_csv;
using testing::strides_of;

using namespace std::chrono_literals;
namespace fs = std::filesystem;

struct PtyRun {
  std::vector<est::RawSample> received;
  std::vector<est::RawSample> recorded;  // gaitd-sim's --sensor-csv (counts)
  est::CalibrationTable counts_table;
  std::uint64_t bad = 0;  // CRC / checksum errors and skipped bytes
};

PtyRun run_over_pty(const std::string& protocol, std::vector<std::string> faults = {},
                    std::size_t expect = 6001) {
  const fs::path dir =
      fs::temp_directory_path() / ("gaitd-sim-uart-" + protocol + "-" + std::to_string(::getpid()));
  fs::create_directories(dir);
  const fs::path link = dir / "tty", csv = dir / "walk.csv", cal = dir / "cal.json";
  std::vector<std::string> args{
      GAITD_SIM_EXE, "--pty",        link.string(), "--serial-protocol", protocol,    "--speed",
      "0",           "--sensor-csv", csv.string(),  "--calibration-out", cal.string()};
  args.insert(args.end(), faults.begin(), faults.end());
  Child sim(args);
  EXPECT_TRUE(sim.started());
  for (int i = 0; i < 500 && !fs::is_symlink(link); ++i)
    std::this_thread::sleep_for(10ms);

  PtyRun run;
  boost::asio::io_context io;
  auto source = drivers::make_serial_source(
      io, {link.string(), 921600, {}},
      protocol == "xbus" ? drivers::UartProtocol::kXbus : drivers::UartProtocol::kNative,
      [&](std::size_t channel, const est::RawSample& s) {
        EXPECT_EQ(channel, 0u);
        run.received.push_back(s);
      });
  source->start();
  const auto end = std::chrono::steady_clock::now() + 30s;
  while (run.received.size() < expect && std::chrono::steady_clock::now() < end) {
    io.restart();
    io.run_for(20ms);
  }
  if (expect < 6001) {  // frames were dropped on purpose: take what is still coming
    io.restart();
    io.run_for(300ms);
  }
  source->stop();
  EXPECT_EQ(sim.wait(), 0);
  const drivers::SourceCounters c = source->counters();
  run.bad = c.decode_errors;
  std::cout << source->describe() << ": frames " << c.frames << ", samples " << c.samples
            << ", decode errors " << c.decode_errors << ", counter gaps " << c.counter_gaps << '\n';
  EXPECT_EQ(c.samples, run.received.size());

  run.recorded = read_csv(csv);
  run.counts_table = proto::load_calibration_file(cal);
  fs::remove_all(dir);
  return run;
}

TEST(SimOverPty, NativeUartGivesTheOfflineStridesExactly) {
  const PtyRun run = run_over_pty("native");
  ASSERT_EQ(run.received.size(), 6001u);
  EXPECT_EQ(run.bad, 0u);
  const auto live = strides_of(run.received, run.counts_table);
  const auto offline = strides_of(run.recorded, run.counts_table);
  ASSERT_EQ(live.size(), 22u);
  ASSERT_EQ(live.size(), offline.size());
  for (std::size_t i = 0; i < live.size(); ++i) {
    EXPECT_DOUBLE_EQ(live[i].length_m, offline[i].length_m) << "stride " << i;
    EXPECT_DOUBLE_EQ(live[i].t_end_s, offline[i].t_end_s) << "stride " << i;
    EXPECT_TRUE(live[i].valid());
    EXPECT_NEAR(live[i].length_m, 1.10, 0.01);
  }
  std::cout << "native UART over pty: " << run.received.size() << " samples, " << live.size()
            << " strides, mean length " << live[5].length_m << " m\n";
}

TEST(SimOverPty, XbusGivesTheOfflineStrides) {
  const PtyRun run = run_over_pty("xbus");
  ASSERT_EQ(run.received.size(), 6001u);
  EXPECT_EQ(run.bad, 0u);
  // Xbus carries calibrated SI values (float32): no table; the offline path has counts.
  const auto live = strides_of(run.received, est::CalibrationTable{});
  const auto offline = strides_of(run.recorded, run.counts_table);
  ASSERT_EQ(live.size(), 22u);
  ASSERT_EQ(live.size(), offline.size());
  for (std::size_t i = 0; i < live.size(); ++i) {
    // The two carry the same walk quantised differently (float32 SI values against 16-bit
    // counts), so the lengths agree to the quantisation, not to the bit.
    EXPECT_NEAR(live[i].length_m, offline[i].length_m, 0.002) << "stride " << i;
    EXPECT_NEAR(live[i].t_end_s, offline[i].t_end_s, 1e-9) << "stride " << i;
    EXPECT_TRUE(live[i].valid());
  }
  std::cout << "Xbus over pty: " << run.received.size() << " samples, " << live.size()
            << " strides\n";
}

TEST(SimOverPty, CorruptAndDroppedFramesAreCountedAndTheirStridesBridged) {
  // 0.2 % of the frames never sent, 0.2 % with a bit flipped: the decoder resynchronises, counts
  // the CRC failures and the counter gaps; the strides that lost samples are bridged (valid,
  // noted "gap" with the samples lost), and every stride keeps its length.
  const PtyRun run =
      run_over_pty("native", {"--drop", "0.002", "--corrupt", "0.002", "--fault-seed", "5"}, 5700);
  ASSERT_GT(run.received.size(), 5950u);
  ASSERT_LT(run.received.size(), 6001u);
  EXPECT_GT(run.bad, 0u);  // the corrupted frames' bytes were skipped
  const auto live = strides_of(run.received, run.counts_table);
  std::size_t noted = 0, lost = 0;
  for (const est::StrideResult& s : live) {
    EXPECT_TRUE(s.valid()) << est::stride_reason_string(s.reasons);
    // One lost sample of a 200 Hz swing costs well under a centimetre.
    EXPECT_NEAR(s.length_m, 1.10, 0.01);
    if (s.notes != est::kNoteNone) {
      ++noted;
      EXPECT_EQ(est::stride_note_string(s.notes), "gap");
      EXPECT_GT(s.samples_lost, 0u);
      lost += s.samples_lost;
    } else {
      EXPECT_EQ(s.samples_lost, 0u);
    }
  }
  EXPECT_GT(noted, 0u);
  EXPECT_LT(noted, live.size());
  std::cout << "with faults: " << run.received.size() << " samples, " << live.size() << " strides, "
            << noted << " bridged (" << lost << " samples lost)\n";
}

}  // namespace
}  // namespace gaitd
