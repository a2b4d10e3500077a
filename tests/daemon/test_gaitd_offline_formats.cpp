// gaitd-offline --input on the lab exports (--format, --sensor, --columns; docs/offline-csv.md)
// as a process: each format gives exactly the strides of the same samples in gaitd's own CSV,
// auto-detected or named, from a file or a pipe; the real recordings of ../shared/data against
// their conversion (these tests fail when it is absent); and the messages and exit status for
// bad files and bad command lines.
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <cstdio>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

#include "gaitd/estimator/simulation.hpp"
#include "offline_tool_test.hpp"
#include "tool_test.hpp"

namespace {

namespace fs = std::filesystem;
using ::testing::HasSubstr;

using Result = gaitd::test::ToolResult;
using gaitd::test::lines_of;
using gaitd::test::slurp;

class OfflineFormats : public gaitd::test::OfflineToolTest {
 protected:
  OfflineFormats() : OfflineToolTest("gaitd_offline_formats") {}

  // The strides of `args`, which must succeed.
  std::string strides(const std::string& args) const {
    const Result r = run(args);
    EXPECT_EQ(r.exit_code, 0) << args << "\n" << r.err;
    return r.out;
  }
};

std::string g17(double x) {
  char buf[40];
  std::snprintf(buf, sizeof buf, "%.17g", x);
  return buf;
}

// The paper's noiseless walk (200 Hz), one sample per row: t, gyro rad/s, accel m/s2.
struct Walk {
  std::vector<double> t;
  std::vector<Eigen::Vector3d> w, f;
};

Walk paper_walk() {
  Walk walk;
  const gaitd::est::sim::Trajectory traj;
  for (const auto& s : traj.samples()) {
    walk.t.push_back(s.t_s);
    walk.w.push_back(s.omega_b);
    walk.f.push_back(s.f_b);
  }
  return walk;
}

TEST_F(OfflineFormats, XsensExportGivesTheStridesOfTheSameSamplesInGaitdCsv) {
  const Walk walk = paper_walk();
  std::string xsens =
      "// Start Time: Unknown\r\n// Update Rate: 200.0Hz\r\n// Filter Profile: human (46.1)\r\n"
      "PacketCounter\tAcc_X\tAcc_Y\tAcc_Z\tGyr_X\tGyr_Y\tGyr_Z\tMag_X\r\n";
  std::string gaitd = "time_s,gyro_x,gyro_y,gyro_z,acc_x,acc_y,acc_z\n";
  for (std::size_t k = 0; k < walk.t.size(); ++k) {
    const std::size_t counter = (k + 65000) % 65536;  // wraps after 536 samples
    const Eigen::Vector3d& w = walk.w[k];
    const Eigen::Vector3d& f = walk.f[k];
    xsens += std::to_string(counter) + "\t" + g17(f.x()) + "\t" + g17(f.y()) + "\t" + g17(f.z()) +
             "\t" + g17(w.x()) + "\t" + g17(w.y()) + "\t" + g17(w.z()) + "\t0.5\r\n";
    gaitd += g17(static_cast<double>(k + 65000) / 200.0) + "," + g17(w.x()) + "," + g17(w.y()) +
             "," + g17(w.z()) + "," + g17(f.x()) + "," + g17(f.y()) + "," + g17(f.z()) + "\n";
  }
  const fs::path x = write("walk.txt", xsens), c = write("walk.csv", gaitd);

  const std::string expected = strides("--input " + quoted(c) + " --gyro-unit rad/s");
  EXPECT_GE(lines_of(expected).size(), 20u);
  EXPECT_EQ(strides("--input " + quoted(x)), expected);
  EXPECT_EQ(strides("--input " + quoted(x) + " --format xsens"), expected);
  EXPECT_EQ(strides("--input - < " + quoted(x)), expected);  // detected on stdin
  const Result piped = run_shell("cat " + quoted(x) + " | '" + GAITD_OFFLINE_EXE + "' --input -");
  EXPECT_EQ(piped.exit_code, 0) << piped.err;
  EXPECT_EQ(piped.out, expected);
  EXPECT_THAT(piped.err, HasSubstr("at 200 Hz (the file's preamble, line 2); format xsens, time "
                                   "from the PacketCounter column / 200 Hz, gyro rad/s, accel "
                                   "m/s2"));
  // --gyro-unit overrides the file's unit.
  const Result deg = run("--input " + quoted(x) + " --gyro-unit deg/s");
  EXPECT_EQ(deg.exit_code, 0);
  EXPECT_NE(deg.out, expected);
  EXPECT_THAT(deg.err, HasSubstr("gyro deg/s, accel m/s2"));
}

TEST_F(OfflineFormats, XioAndColumnsGiveTheStridesOfGaitdCsv) {
  const Walk walk = paper_walk();
  constexpr double kDeg = 3.14159265358979323846 / 180.0;
  std::string xio =
      "Time (s),Gyroscope X (deg/s),Gyroscope Y (deg/s),Gyroscope Z (deg/s),Accelerometer X (g),"
      "Accelerometer Y (g),Accelerometer Z (g)\n";
  std::string gaitd = "time_s,gyro_x,gyro_y,gyro_z,acc_x,acc_y,acc_z\n";
  std::string other = "AccZ;AccY;AccX;GyrZ;GyrY;GyrX;t_ms\n";
  for (std::size_t k = 0; k < walk.t.size(); ++k) {
    const Eigen::Vector3d w = walk.w[k] / kDeg, f = walk.f[k] / 9.81;
    const std::string row = g17(w.x()) + "," + g17(w.y()) + "," + g17(w.z()) + "," + g17(f.x()) +
                            "," + g17(f.y()) + "," + g17(f.z()) + "\n";
    xio += g17(walk.t[k]) + "," + row;
    gaitd += g17(walk.t[k]) + "," + row;
    other += g17(f.z()) + ";" + g17(f.y()) + ";" + g17(f.x()) + ";" + g17(w.z()) + ";" +
             g17(w.y()) + ";" + g17(w.x()) + ";" + std::to_string(5 * k) + "\n";
  }
  const fs::path x = write("walk_xio.csv", xio), c = write("walk.csv", gaitd),
                 o = write("walk_other.csv", other);
  const std::string expected = strides("--input " + quoted(c) + " --accel-unit g");
  EXPECT_GE(lines_of(expected).size(), 20u);
  EXPECT_EQ(strides("--input " + quoted(x)), expected);
  EXPECT_EQ(strides("--input " + quoted(c) + " --format gaitd --accel-unit g"), expected);
  // t_ms = 5 k: the same times as k / 200 only to rounding, so compare with --rate.
  const std::string at_rate = strides("--input " + quoted(c) + " --accel-unit g --rate 200");
  EXPECT_EQ(strides("--input " + quoted(o) +
                    " --rate 200 --columns "
                    "gyro_x=GyrX:deg/s,gyro_y=GyrY:deg/s,gyro_z=GyrZ:deg/s,acc_x=AccX:g,"
                    "acc_y=AccY:g,acc_z=AccZ:g"),
            at_rate);
  EXPECT_EQ(strides("--input " + quoted(o) +
                    " --rate 200 --format columns --columns "
                    "'time=t_ms:ms,gyro_x=GyrX,gyro_y=GyrY,gyro_z=GyrZ,acc_x=AccX,acc_y=AccY,"
                    "acc_z=AccZ' --accel-unit g"),
            at_rate);
  const Result ms = run("--input " + quoted(o) +
                        " --columns time=t_ms:ms,gyro_x=GyrX,gyro_y=GyrY,gyro_z=GyrZ,acc_x=AccX:g,"
                        "acc_y=AccY:g,acc_z=AccZ:g");
  EXPECT_EQ(ms.exit_code, 0) << ms.err;
  EXPECT_EQ(lines_of(ms.out).size(), lines_of(expected).size());
  EXPECT_THAT(ms.err, HasSubstr("format columns, time from the t_ms column, gyro deg/s, accel g"));
}

TEST_F(OfflineFormats, GaitmapNeedsItsSensorAndRate) {
  const Walk walk = paper_walk();
  constexpr double kDeg = 3.14159265358979323846 / 180.0;
  std::string gm =
      "sensor,left_sensor,right_sensor,left_sensor,right_sensor,left_sensor,right_sensor,"
      "left_sensor,right_sensor,left_sensor,right_sensor,left_sensor,right_sensor\n"
      "axis,acc_x,acc_x,acc_y,acc_y,acc_z,acc_z,gyr_x,gyr_x,gyr_y,gyr_y,gyr_z,gyr_z\n";
  std::string gaitd = "time_s,gyro_x,gyro_y,gyro_z,acc_x,acc_y,acc_z\n";
  for (std::size_t k = 0; k < walk.t.size(); ++k) {
    const Eigen::Vector3d w = walk.w[k] / kDeg;
    const Eigen::Vector3d& f = walk.f[k];
    gm += std::to_string(k) + "," + g17(f.x()) + ",0," + g17(f.y()) + ",0," + g17(f.z()) +
          ",9.81," + g17(w.x()) + ",0," + g17(w.y()) + ",0," + g17(w.z()) + ",0\n";
    gaitd += "0," + g17(w.x()) + "," + g17(w.y()) + "," + g17(w.z()) + "," + g17(f.x()) + "," +
             g17(f.y()) + "," + g17(f.z()) + "\n";
  }
  const fs::path m = write("imu_sample.csv", gm), c = write("walk.csv", gaitd);
  const std::string expected = strides("--input " + quoted(c) + " --rate 200");
  EXPECT_GE(lines_of(expected).size(), 20u);
  EXPECT_EQ(strides("--input " + quoted(m) + " --sensor left_sensor --rate 200"), expected);
  EXPECT_EQ(strides("--input " + quoted(m) + " --format gaitmap --sensor left_sensor --rate 200"),
            expected);
  Result r = run("--input " + quoted(m) + " --rate 200");
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_EQ(r.err, "gaitd-offline: error: " + m.string() +
                       ":2: the file holds 2 sensors (left_sensor, right_sensor): give --sensor "
                       "NAME\n");
  r = run("--input " + quoted(m) + " --sensor left_sensor");
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_THAT(r.err, HasSubstr(":2: a gaitmap file has no time column, only the sample index: "
                               "give --rate HZ (gaitmap's example data is sampled at 204.8 Hz)"));
}

TEST_F(OfflineFormats, BadFilesNameTheFileTheLineAndTheColumn) {
  const std::string head =
      "Acquisition frequency: 100 Hz\nPacketCounter\tAcc_X\tAcc_Y\tAcc_Z\tGyr_X\tGyr_Y\tGyr_Z\n";
  const fs::path bad = write("bad.txt", head + "0\t0\t0\t9.8\t0\t0\t0\n1\t0\tzero\t9.8\t0\t0\t0\n");
  Result r = run("--input " + quoted(bad));
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_EQ(r.err,
            "gaitd-offline: error: " + bad.string() + ":4: column Acc_Y: 'zero' is not a number\n");
  EXPECT_TRUE(r.out.empty());

  const fs::path cols = write("cols.txt", "Acquisition frequency: 100 Hz\nPacketCounter\tAcc_X\n");
  r = run("--input " + quoted(cols));
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_THAT(r.err, HasSubstr("cols.txt:2: missing columns in the header: Gyr_X, Gyr_Y, Gyr_Z, "
                               "Acc_Y, Acc_Z"));

  const fs::path norate = write("norate.txt",
                                "PacketCounter\tAcc_X\tAcc_Y\tAcc_Z\tGyr_X\tGyr_Y\t"
                                "Gyr_Z\n0\t0\t0\t9.8\t0\t0\t0\n");
  r = run("--input " + quoted(norate));
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_THAT(r.err, HasSubstr("norate.txt:1: no sample rate for the PacketCounter column"));

  const fs::path unknown = write("unknown.csv", "t,gx,gy,gz,ax,ay,az\n0,0,0,0,0,0,9.8\n");
  r = run("--input " + quoted(unknown));
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_EQ(r.err, "gaitd-offline: error: " + unknown.string() +
                       ":1: missing columns in the header: time_s, gyro_x, gyro_y, gyro_z, acc_x, "
                       "acc_y, acc_z (--format auto: the header is none of gaitd's, Xsens', "
                       "x-io's or gaitmap's; give --format, or --columns to name the columns)\n");

  r = run("--input " + quoted(unknown) +
          " --columns time=t,gyro_x=gx,gyro_y=gy,gyro_z=gz,acc_x=ax,acc_y=ay,acc_z=q");
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_THAT(r.err, HasSubstr("unknown.csv:1: --columns acc_z=q: no such column in the header "
                               "(it has: t, gx, gy, gz, ax, ay, az)"));

  const fs::path xio = write("x.csv", "Time (s),Gyroscope X (rpm)\n");
  r = run("--input " + quoted(xio));
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_THAT(r.err, HasSubstr("x.csv:1: column Gyroscope X (rpm): not a gyroscope unit"));
}

TEST_F(OfflineFormats, UsageErrors) {
  const fs::path csv = write("ok.csv", "time_s,gyro_x,gyro_y,gyro_z,acc_x,acc_y,acc_z\n");
  const std::string six = "gyro_x=a,gyro_y=b,gyro_z=c,acc_x=d,acc_y=e,acc_z=f";
  const std::vector<std::pair<std::string, std::string>> cases = {
      {"--input " + quoted(csv) + " --format csv", "--format"},
      {"--input " + quoted(csv) + " --format columns",
       "--format columns needs --columns SPEC (see docs/offline-csv.md)"},
      {"--input " + quoted(csv) + " --format xsens --columns " + six,
       "--columns cannot be used with --format xsens"},
      {"--input " + quoted(csv) + " --format xio --sensor left_sensor",
       "--sensor picks the sensor of a gaitmap file; not with --format xio"},
      {"--input " + quoted(csv) + " --sensor left_sensor",
       "--sensor picks the sensor of a gaitmap file, and " + csv.string() +
           " is read as gaitd (--format auto)"},
      {"--simulate --format xsens", "--format needs --input"},
      {"--simulate --columns " + six, "--columns needs --input"},
      {"--input " + quoted(csv) + " --columns gyro_x=a", "--columns: missing gyro_y"},
      {"--input " + quoted(csv) + " --columns " + six + ",time=t:h",
       "--columns: time: unknown unit 'h'"},
  };
  expect_refused(cases);
}

TEST_F(OfflineFormats, HelpExplainsTheFormats) {
  const Result r = run("--help");
  EXPECT_EQ(r.exit_code, 0);
  for (const char* word : {"--format", "auto|gaitd|xsens|xio|gaitmap|columns", "--sensor",
                           "--columns", "PacketCounter", "SampleTimeFine", "count16", "204.8"})
    EXPECT_THAT(r.out, HasSubstr(word));
}

// ------------------------------------------------------------------------- ../shared/data

fs::path shared_data(const std::string& relative) {
  const fs::path p = fs::path(GAITD_SOURCE_DIR) / ".." / "shared" / "data" / relative;
  EXPECT_TRUE(fs::is_regular_file(p)) << p << " is missing (../shared/data)";
  return p;
}

std::vector<std::string> fields_of(const std::string& line, char delimiter) {
  std::vector<std::string> out;
  std::string f;
  std::istringstream in(line);
  while (std::getline(in, f, delimiter))
    out.push_back(f);
  return out;
}

// Each real recording as gaitd-offline reads it (auto-detected) and as scripts/accuracy.py
// converts it to gaitd's CSV: the same strides, byte for byte.
TEST_F(OfflineFormats, SharedDataGivesTheStridesOfItsConversion) {
  // x-io: the same columns in gaitd's order; only the header changes.
  const fs::path xio = shared_data("xio/short_walk.csv");
  std::string text = slurp(xio);
  ASSERT_FALSE(text.empty());
  text.replace(0, text.find('\n'), "time_s,gyro_x,gyro_y,gyro_z,acc_x,acc_y,acc_z");
  const std::string xio_expected =
      strides("--input " + quoted(write("xio.csv", text)) + " --gyro-unit deg/s --accel-unit g");
  EXPECT_GE(lines_of(xio_expected).size(), 10u);
  EXPECT_EQ(strides("--input " + quoted(xio)), xio_expected);

  // gaitmap, the left foot: time = index / 204.8 (not read with --rate).
  const fs::path gm = shared_data("gaitmap/imu_sample.csv");
  const std::vector<std::string> rows = lines_of(slurp(gm));
  ASSERT_GT(rows.size(), 2u);
  const std::vector<std::string> sensor = fields_of(rows[0], ','), axis = fields_of(rows[1], ',');
  std::vector<std::size_t> at;
  for (const char* a : {"gyr_x", "gyr_y", "gyr_z", "acc_x", "acc_y", "acc_z"}) {
    for (std::size_t i = 0; i < sensor.size(); ++i) {
      if (sensor[i] == "left_sensor" && axis[i] == a)
        at.push_back(i);
    }
  }
  ASSERT_EQ(at.size(), 6u);
  std::string gm_csv = "time_s,gyro_x,gyro_y,gyro_z,acc_x,acc_y,acc_z\n";
  for (std::size_t r = 2; r < rows.size(); ++r) {
    const std::vector<std::string> f = fields_of(rows[r], ',');
    gm_csv += g17(std::stod(f[0]) / 204.8);
    for (const std::size_t i : at)
      gm_csv += "," + f[i];
    gm_csv += "\n";
  }
  const std::string gm_expected = strides("--input " + quoted(write("gm.csv", gm_csv)) +
                                          " --rate 204.8 --gyro-unit deg/s --accel-unit m/s2");
  EXPECT_GE(lines_of(gm_expected).size(), 20u);
  EXPECT_EQ(strides("--input " + quoted(gm) + " --sensor left_sensor --rate 204.8"), gm_expected);

  // ipol-gait (Xsens MTw): time = PacketCounter / 100.
  const fs::path ipol = shared_data("ipol-gait/1-1_lf.txt");
  const std::vector<std::string> lines = lines_of(slurp(ipol));
  ASSERT_GT(lines.size(), 2u);
  EXPECT_EQ(lines[0], "Acquisition frequency: 100 Hz");
  std::string ipol_csv = "time_s,gyro_x,gyro_y,gyro_z,acc_x,acc_y,acc_z\n";
  for (std::size_t r = 2; r < lines.size(); ++r) {
    const std::vector<std::string> f = fields_of(lines[r], '\t');
    ASSERT_GE(f.size(), 7u);
    ipol_csv += g17(std::stod(f[0]) / 100.0) + "," + f[4] + "," + f[5] + "," + f[6] + "," + f[1] +
                "," + f[2] + "," + f[3] + "\n";
  }
  const std::string ipol_expected = strides("--input " + quoted(write("ipol.csv", ipol_csv)) +
                                            " --gyro-unit rad/s --accel-unit m/s2");
  EXPECT_GE(lines_of(ipol_expected).size(), 10u);
  EXPECT_EQ(strides("--input " + quoted(ipol)), ipol_expected);
}

}  // namespace
