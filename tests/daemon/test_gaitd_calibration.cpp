// gaitd end to end, issue 9: a sensor's calibration in ?STATUS and DEVICE, the warning while
// its temperature is outside the table (pushed to watchers when it starts and ends, not per
// sample), gaitctl's view of both, and a calibration file refused for the declared ranges.
// The sensor is a still unit on a pseudo-terminal speaking the native UART protocol, written
// by the test so that its temperature can be changed while gaitd runs.
#include <fcntl.h>
#include <pty.h>
#include <termios.h>
#include <unistd.h>

#include <gtest/gtest.h>

#include <atomic>
#include <cerrno>
#include <chrono>
#include <cstdint>
#include <filesystem>
#include <string>
#include <thread>
#include <vector>

#include "gaitd/estimator/calibration.hpp"
#include "gaitd/proto/calibration_file.hpp"
#include "gaitd/proto/native_uart.hpp"
#include "gaitd_client.hpp"

namespace gaitd::testing {
namespace {

using namespace std::chrono_literals;

// Raw counts per SI unit of the test's unit (the calibration file's scales).
constexpr double kGyroCountsPerRadps = 100.0;
constexpr double kAccelCountsPerMps2 = 1000.0;

// A still unit on a pty: native UART frames at 200 Hz, in real time, its temperature set by
// the test (0.01 °C). The slave side stays open here so that writes never fail with EIO.
class PtyUnit {
 public:
  explicit PtyUnit(const std::string& link) : link_(link) {
    char name[256] = {};
    if (openpty(&master_, &slave_, name, nullptr, nullptr) != 0)
      throw std::runtime_error("openpty failed");
    fcntl(master_, F_SETFD, FD_CLOEXEC);  // not inherited by the gaitd the test starts
    fcntl(slave_, F_SETFD, FD_CLOEXEC);
    termios t{};
    tcgetattr(slave_, &t);
    cfmakeraw(&t);
    tcsetattr(slave_, TCSANOW, &t);
    fcntl(master_, F_SETFL, fcntl(master_, F_GETFL) | O_NONBLOCK);
    std::filesystem::create_symlink(name, link_);
    thread_ = std::thread([this] { run(); });
  }
  ~PtyUnit() {
    stop_ = true;
    thread_.join();
    std::error_code ec;
    std::filesystem::remove(link_, ec);
    ::close(slave_);
    ::close(master_);
  }
  PtyUnit(const PtyUnit&) = delete;
  PtyUnit& operator=(const PtyUnit&) = delete;

  void set_temp_c(double c) { temp_centi_c_ = static_cast<int>(c * 100.0); }

 private:
  void run() {
    proto::NativeUartSample s;
    s.accel = {0, 0, static_cast<std::int16_t>(9.81 * kAccelCountsPerMps2)};
    auto next = Clock::now();
    while (!stop_) {
      // 10 samples (50 ms) at a time.
      std::vector<std::uint8_t> bytes;
      for (int i = 0; i < 10; ++i) {
        s.temp_centi_c = static_cast<std::int16_t>(temp_centi_c_.load());
        const auto f = proto::encode_native_uart(s);
        bytes.insert(bytes.end(), f.begin(), f.end());
        ++s.counter;
        s.timestamp_us += 5000;
      }
      std::size_t off = 0;
      while (off < bytes.size()) {  // EAGAIN: gaitd not reading yet; the rest is dropped
        const ssize_t n = ::write(master_, bytes.data() + off, bytes.size() - off);
        if (n <= 0 && errno != EINTR)
          break;
        off += n > 0 ? static_cast<std::size_t>(n) : 0;
      }
      next += 50ms;
      std::this_thread::sleep_until(next);
    }
  }

  std::string link_;
  int master_ = -1, slave_ = -1;
  std::atomic<int> temp_centi_c_{2500};
  std::atomic<bool> stop_{false};
  std::thread thread_;
};

// A version-2 calibration file: points at 15 and 35 °C, ranges ±2000 °/s and ±16 g.
void write_calibration(const std::string& path) {
  std::vector<est::CalibrationPoint> points(2);
  for (std::size_t i = 0; i < 2; ++i) {
    points[i].temp_c = i == 0 ? 15.0 : 35.0;
    points[i].gyro_scale = Eigen::Matrix3d::Identity() * kGyroCountsPerRadps;
    points[i].accel_scale = Eigen::Matrix3d::Identity() * kAccelCountsPerMps2;
  }
  est::CalibrationTable table;
  ASSERT_EQ(table.set_points(points), "");
  proto::CalibrationMeta meta;
  meta.sensor = "test unit";
  meta.ranges = proto::CalibrationRanges{2000.0, 16.0};
  proto::save_calibration_file(path, table, meta);
}

std::string config_text(const TempDir& dir, const std::string& tty, const std::string& cal,
                        const std::string& declared) {
  return "[daemon]\nsocket = \"" + dir / "gaitd.sock" + "\"\nstore = \"" + dir / "gaitd.db" +
         "\"\nrecord_dir = \"" + dir / "rec" +
         "\"\nlog_level = \"info\"\n\n[[sensor]]\nname = \"left_foot\"\ntransport = \"uart\"\n"
         "device = \"" +
         tty + "\"\nprotocol = \"native\"\ncalibration = \"" + cal + "\"\n" + declared;
}

// The next DEVICE whose cal_warning presence is `warning`; the DEVICE objects seen on the way
// are counted in *seen.
std::optional<Json> next_device(Client& c, bool warning, int* seen,
                                std::chrono::milliseconds timeout) {
  const auto end = Clock::now() + timeout;
  while (true) {
    const auto left = std::chrono::duration_cast<std::chrono::milliseconds>(end - Clock::now());
    if (left.count() <= 0)
      return std::nullopt;
    auto d = c.next("DEVICE", left);
    if (!d)
      return std::nullopt;
    ++*seen;
    if (d->contains("cal_warning") == warning)
      return d;
  }
}

Json status_device(const TempDir& dir) {
  Client c(dir / "gaitd.sock");
  c.send("?STATUS;\n");
  auto s = c.next("STATUS", 5s);
  if (!s || (*s)["devices"].empty())
    return Json::object();
  return (*s)["devices"][0];
}

std::string gaitctl_status(const TempDir& dir) {
  Child c({GAITCTL_EXE, "--socket", dir / "gaitd.sock", "--utc", "status"}, dir / "ctl.out");
  EXPECT_EQ(c.wait(), 0);
  std::ifstream in(dir / "ctl.out");
  return {std::istreambuf_iterator<char>(in), {}};
}

TEST(GaitdCalibration, TemperatureOutsideTheTableWarnsAndClears) {
  TempDir dir;
  const std::string tty = dir / "tty", cal = dir / "cal.json";
  write_calibration(cal);
  PtyUnit unit(tty);
  GaitdChild g(dir, config_text(dir, tty, cal,
                                "gyro_range_dps = 2000\naccel_range_g = 16\n"
                                "temp_range_c = [15, 35]\n"));
  Client w(dir / "gaitd.sock");
  w.send("?WATCH={\"enable\":true};\n");
  auto devs = w.next("DEVICES");
  ASSERT_TRUE(devs) << g.log();

  // Streaming, inside the table: the calibration shown, no warning.
  // (gaitd may stream before the watch starts: asked with ?DEVICE until it does.)
  int seen = 0;
  std::optional<Json> d;
  for (int i = 0; i < 50; ++i) {
    w.send("?DEVICE={\"device\":\"left_foot\"};\n");
    d = w.next("DEVICE", 5s);
    if (!d || (*d)["state"] == "streaming")
      break;
    std::this_thread::sleep_for(100ms);
  }
  ASSERT_TRUE(d) << g.log();
  ASSERT_EQ((*d)["state"], "streaming") << g.log();
  EXPECT_EQ((*d)["calibration"], cal);
  EXPECT_EQ((*d)["cal_source"], "file");
  EXPECT_EQ((*d)["cal_min_c"], 15.0);
  EXPECT_EQ((*d)["cal_max_c"], 35.0);
  EXPECT_EQ((*d)["cal_points"], 2);
  EXPECT_EQ((*d)["cal_gyro_range_dps"], 2000.0);
  EXPECT_EQ((*d)["cal_accel_range_g"], 16.0);
  EXPECT_FALSE(d->contains("cal_warning")) << d->dump();
  Json st = status_device(dir);
  EXPECT_EQ(st["calibration"], cal);
  EXPECT_EQ(st["cal_source"], "file");
  EXPECT_EQ(st["temp_out_of_range_now"], false);
  EXPECT_FALSE(st.contains("cal_warning")) << st.dump();
  EXPECT_EQ(st["temp_out_of_range"], 0);

  // Too warm: one DEVICE with the warning, STATUS and gaitctl show it.
  unit.set_temp_c(45.0);
  seen = 0;
  d = next_device(w, true, &seen, 5s);
  ASSERT_TRUE(d) << g.log();
  EXPECT_EQ((*d)["cal_warning"],
            "temperature above the calibration table (15.0 to 35.0 °C): calibrated at its high "
            "end, strides invalid");
  EXPECT_EQ((*d)["temp_out_of_range"], true);
  EXPECT_NEAR((*d)["temp_c"].get<double>(), 45.0, 0.01);
  std::this_thread::sleep_for(1200ms);  // 240 more samples out of range
  st = status_device(dir);
  EXPECT_EQ(st["cal_warning"], (*d)["cal_warning"]) << st.dump();
  EXPECT_EQ(st["temp_out_of_range_now"], true);
  EXPECT_GT(st["temp_out_of_range"].get<std::uint64_t>(), 200u) << st.dump();
  const std::string ctl = gaitctl_status(dir);
  EXPECT_NE(ctl.find("left_foot: calibration " + cal +
                     " (15.0..35.0 C, 2 points, +-2000 dps, "
                     "+-16 g)\n"),
            std::string::npos)
      << ctl;
  EXPECT_NE(ctl.find("left_foot: WARNING: temperature above the calibration table"),
            std::string::npos)
      << ctl;
  EXPECT_TRUE(g.log_has("left_foot: temperature above the calibration table")) << g.log();

  // Too cold: the warning changes (one DEVICE, at most a second after the last).
  unit.set_temp_c(5.0);
  while ((d = w.next("DEVICE", 5s)) &&
         d->value("cal_warning", std::string()).find("below") == std::string::npos) {
    ++seen;
  }
  ASSERT_TRUE(d) << g.log();
  EXPECT_EQ((*d)["cal_warning"],
            "temperature below the calibration table (15.0 to 35.0 °C): calibrated at its low "
            "end, strides invalid");

  // Back inside: a DEVICE without the warning.
  unit.set_temp_c(25.0);
  d = next_device(w, false, &seen, 5s);
  ASSERT_TRUE(d) << g.log();
  EXPECT_EQ((*d)["temp_out_of_range"], false);
  EXPECT_NEAR((*d)["temp_c"].get<double>(), 25.0, 0.01);
  // Over ~2.5 s of samples out of range (about 500), a handful of DEVICE objects, not one per
  // sample.
  EXPECT_LE(seen, 4) << "DEVICE objects while the warning changed";
  st = status_device(dir);
  EXPECT_FALSE(st.contains("cal_warning")) << st.dump();
  EXPECT_TRUE(g.log_has("left_foot: calibration warning over")) << g.log();
  // Nothing more while the temperature stays inside.
  EXPECT_FALSE(w.next("DEVICE", 600ms));

  g.child().signal(SIGTERM);
  EXPECT_EQ(g.child().wait(), 0) << g.log();
}

// gaitd (and gaitd --check) refuses a table that does not cover the declared temperatures or
// was made for other ranges: exit 78, the message names the file, line, key and the table.
TEST(GaitdCalibration, RefusesATableThatDoesNotFitTheSensor) {
  TempDir dir;
  const std::string cal = dir / "cal.json";
  write_calibration(cal);
  const std::string tty = dir / "no-tty";  // never opened: the configuration fails first
  GaitdChild narrow(dir, config_text(dir, tty, cal, "temp_range_c = [10, 35]\n"));
  EXPECT_EQ(narrow.child().wait(), 78);
  const std::string log = narrow.log();
  EXPECT_NE(log.find("gaitd.toml:12: sensor[0].calibration: sensor \"left_foot\": the calibration "
                     "file \"" +
                     cal +
                     "\" does not cover the sensor's temperatures: the table covers "
                     "15–35 °C, the sensor is declared for 10–35 °C"),
            std::string::npos)
      << log;

  write_file(dir / "check.toml", config_text(dir, tty, cal, "gyro_range_dps = 250\n"));
  Child check({GAITD_EXE, "--check", "--config", dir / "check.toml"}, dir / "check.log",
              dir / "check.log");
  EXPECT_EQ(check.wait(), 78);
  std::ifstream in(dir / "check.log");
  const std::string out{std::istreambuf_iterator<char>(in), {}};
  EXPECT_NE(out.find("check.toml:12: sensor[0].calibration: sensor \"left_foot\": the calibration "
                     "file \"" +
                     cal +
                     "\" was made for a gyroscope range of ±2000 °/s, the sensor is "
                     "declared with gyro_range_dps = 250 (line 13)"),
            std::string::npos)
      << out;
}

}  // namespace
}  // namespace gaitd::testing
