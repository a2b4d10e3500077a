// Replay sources: every item delivered in order, paced by the recording's own time stamps.
#include "gaitd/drivers/replay.hpp"

#include <gtest/gtest.h>
#include <unistd.h>

#include <filesystem>
#include <fstream>

#include "gaitd/proto/errors.hpp"

namespace gaitd::drivers {
namespace {

std::filesystem::path write_temp(const std::string& name, const std::string& text) {
  const auto p = std::filesystem::temp_directory_path() / (name + "-" + std::to_string(::getpid()));
  std::ofstream(p) << text;
  return p;
}

std::string csv_of(int n, double rate) {
  std::string s = "time_s,gyro_x,gyro_y,gyro_z,acc_x,acc_y,acc_z\n";
  for (int k = 0; k < n; ++k) {
    s += std::to_string(k / rate) + "," + std::to_string(k) + ",0,0,0,0,9.81\n";
  }
  return s;
}

TEST(CsvReplay, AsFastAsPossibleDeliversEverySampleInOrder) {
  const auto path = write_temp("gaitd-replay-a.csv", csv_of(5000, 200.0));
  boost::asio::io_context io;
  std::vector<double> gx;
  bool done = false;
  CsvReplay r(
      io, path.string(), {}, {0.0}, [&](const est::RawSample& s) { gx.push_back(s.gyro.x()); },
      [&](std::exception_ptr e) {
        EXPECT_FALSE(e);
        done = true;
      });
  r.start();
  io.run();
  EXPECT_TRUE(done);
  ASSERT_EQ(gx.size(), 5000u);
  for (int k = 0; k < 5000; ++k)
    EXPECT_EQ(gx[static_cast<std::size_t>(k)], k);
  EXPECT_EQ(r.counters().items, 5000u);
  std::filesystem::remove(path);
}

TEST(CsvReplay, PacedByTheTimeStamps) {
  // 0.5 s of data at 10× real time must take at least 50 ms of wall time: a lower bound on
  // the schedule, not a performance figure.
  const auto path = write_temp("gaitd-replay-b.csv", csv_of(101, 200.0));
  boost::asio::io_context io;
  std::size_t n = 0;
  CsvReplay r(
      io, path.string(), {}, {10.0}, [&](const est::RawSample&) { ++n; },
      [](std::exception_ptr) {});
  const auto t0 = std::chrono::steady_clock::now();
  r.start();
  io.run();
  const double elapsed =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  EXPECT_EQ(n, 101u);
  EXPECT_GE(elapsed, 0.05);
  std::filesystem::remove(path);
}

TEST(CsvReplay, ABadLineEndsTheReplayWithItsError) {
  const auto path = write_temp("gaitd-replay-c.csv",
                               "time_s,gyro_x,gyro_y,gyro_z,acc_x,acc_y,acc_z\n0,0,0,0,0,0,9.8\n"
                               "0.005,x,0,0,0,0,9.8\n");
  boost::asio::io_context io;
  std::string error;
  CsvReplay r(
      io, path.string(), {}, {0.0}, [](const est::RawSample&) {},
      [&](std::exception_ptr e) {
        try {
          if (e)
            std::rethrow_exception(e);
        } catch (const proto::InputError& ie) {
          error = ie.what();
        }
      });
  r.start();
  io.run();
  EXPECT_NE(error.find(":3:"), std::string::npos) << error;
  EXPECT_EQ(r.counters().items, 1u);
  std::filesystem::remove(path);
}

TEST(CandumpReplay, DeliversFramesAndMissingFilesAreNamed) {
  const auto path = write_temp("gaitd-replay-d.log",
                               "(100.000) vcan0 100#0102\n(100.005) vcan0 101#03\n"
                               "(100.010) vcan0 12345678##0AABB\n");
  boost::asio::io_context io;
  std::vector<std::uint32_t> ids;
  CandumpReplay r(
      io, path.string(), {0.0}, [&](const proto::CandumpRecord& f) { ids.push_back(f.frame.id); },
      [](std::exception_ptr e) { EXPECT_FALSE(e); });
  r.start();
  io.run();
  EXPECT_EQ(ids, (std::vector<std::uint32_t>{0x100, 0x101, 0x12345678}));
  std::filesystem::remove(path);
  EXPECT_THROW(CandumpReplay(io, "/nonexistent/x.log", {}, {}, {}), proto::InputError);
}

}  // namespace
}  // namespace gaitd::drivers
