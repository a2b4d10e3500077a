// The readers of lab exports (docs/offline-csv.md): Xsens MT Manager text, x-io CSV, gaitmap's
// two-header-row CSV and --columns; the --columns syntax; the detection of a recording's
// format; and the real recordings of ../shared/data (these tests fail when it is absent).
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

#include "gaitd/proto/column_spec.hpp"
#include "gaitd/proto/lab_export_reader.hpp"
#include "gaitd/proto/recording_format.hpp"
#include "pieces_buf.hpp"

namespace gaitd::proto {
namespace {

using ::testing::HasSubstr;

LabExportSettings settings_for(RecordingFormat f, double rate = 0.0, std::string sensor = {}) {
  LabExportSettings s;
  s.format = f;
  s.rate_hz = rate;
  s.sensor = std::move(sensor);
  return s;
}

LabExportSettings columns(const std::string& spec, double rate = 0.0) {
  LabExportSettings s = settings_for(RecordingFormat::kColumns, rate);
  s.columns = parse_column_spec(spec);
  return s;
}

std::vector<est::RawSample> read_all(const std::string& text, const LabExportSettings& s) {
  std::istringstream in(text);
  LabExportReader r(in, "rec.txt", s);
  std::vector<est::RawSample> out;
  est::RawSample x;
  while (r.next(x))
    out.push_back(x);
  return out;
}

// The message of the InputError that reading `text` throws.
std::string error_of(const std::string& text, const LabExportSettings& s) {
  try {
    read_all(text, s);
  } catch (const InputError& e) {
    return e.what();
  }
  ADD_FAILURE() << "no InputError for:\n" << text;
  return {};
}

// ------------------------------------------------------------------------------------ Xsens

const LabExportSettings kXsens = settings_for(RecordingFormat::kXsens);

const std::string kIpolHead =
    "Acquisition frequency: 100 Hz\n"
    "PacketCounter\tAcc_X\tAcc_Y\tAcc_Z\tGyr_X\tGyr_Y\tGyr_Z\tMag_X\tMag_Y\tMag_Z\n";

TEST(XsensExport, ReadsTheIpolLayoutWithTimeFromThePacketCounter) {
  const std::string text = kIpolHead +
                           "0.0\t5.09\t0.41\t8.92\t-0.0025\t0.0089\t-0.0178\t-0.62\t-0.01\t-0.40\n"
                           "1.0\t5.05\t0.44\t8.96\t-0.011\t0.0089\t-0.016\t-0.63\t-0.01\t-0.40\n";
  std::istringstream in(text);
  LabExportReader r(in, "1-1_lf.txt", kXsens);
  EXPECT_EQ(r.gyro_unit(), GyroUnit::kRadPerS);
  EXPECT_EQ(r.accel_unit(), AccelUnit::kMps2);
  EXPECT_EQ(r.nominal_rate_hz(), 100.0);
  EXPECT_EQ(r.rate_source(), "the file's preamble, line 1");
  EXPECT_EQ(r.time_source(), "the PacketCounter column / 100 Hz");
  EXPECT_FALSE(r.has_temp());
  est::RawSample s;
  ASSERT_TRUE(r.next(s));
  EXPECT_EQ(s.t_s, 0.0);
  EXPECT_EQ(s.accel, Eigen::Vector3d(5.09, 0.41, 8.92));
  EXPECT_EQ(s.gyro, Eigen::Vector3d(-0.0025, 0.0089, -0.0178));
  EXPECT_FALSE(s.has_counter);
  EXPECT_FALSE(s.has_temp);
  EXPECT_EQ(s.flags, est::kSampleOk);
  ASSERT_TRUE(r.next(s));
  EXPECT_EQ(s.t_s, 1.0 / 100.0);
  EXPECT_FALSE(r.next(s));
  EXPECT_EQ(r.samples_read(), 2u);
  EXPECT_EQ(r.line_number(), 4u);
}

TEST(XsensExport, LostPacketsStayGapsInTheTime) {
  const auto v = read_all(kIpolHead +
                              "10\t0\t0\t9.8\t0\t0\t0\t0\t0\t0\n"
                              "11\t0\t0\t9.8\t0\t0\t0\t0\t0\t0\n"
                              "14\t0\t0\t9.8\t0\t0\t0\t0\t0\t0\n"
                              "15\t0\t0\t9.8\t0\t0\t0\t0\t0\t0\n",
                          kXsens);
  ASSERT_EQ(v.size(), 4u);  // nothing filled in
  EXPECT_EQ(v[0].t_s, 10 / 100.0);
  EXPECT_EQ(v[1].t_s, 11 / 100.0);
  EXPECT_EQ(v[2].t_s, 14 / 100.0);
  EXPECT_EQ(v[3].t_s, 15 / 100.0);
  for (const auto& s : v)
    EXPECT_EQ(s.flags, est::kSampleOk);  // the estimator sees the gap in the time stamps
}

TEST(XsensExport, UnwrapsThe16BitPacketCounter) {
  const auto v = read_all(kIpolHead +
                              "65534\t0\t0\t9.8\t0\t0\t0\t0\t0\t0\n"
                              "65535\t0\t0\t9.8\t0\t0\t0\t0\t0\t0\n"
                              "0\t0\t0\t9.8\t0\t0\t0\t0\t0\t0\n"
                              "3\t0\t0\t9.8\t0\t0\t0\t0\t0\t0\n"
                              "2\t0\t0\t9.8\t0\t0\t0\t0\t0\t0\n",
                          kXsens);
  ASSERT_EQ(v.size(), 5u);
  EXPECT_EQ(v[0].t_s, 65534 / 100.0);
  EXPECT_EQ(v[1].t_s, 65535 / 100.0);
  EXPECT_EQ(v[2].t_s, 65536 / 100.0);
  EXPECT_EQ(v[3].t_s, 65539 / 100.0);  // two packets lost across the wrap
  EXPECT_EQ(v[4].t_s, 65538 / 100.0);  // a step back stays a step back (the estimator flags it)
}

TEST(XsensExport, MtManagerPreambleAndSampleTimeFineWithItsWrap) {
  const std::string text =
      "// Start Time: Unknown\n"
      "// Update Rate: 100.0Hz\n"
      "// Filter Profile: human (46.1)\n"
      "// Option Flags: AHS Disabled, ICC Disabled\n"
      "// Firmware Version: 4.0.2\n"
      "PacketCounter\tSampleTimeFine\tAcc_X\tAcc_Y\tAcc_Z\tGyr_X\tGyr_Y\tGyr_Z\tTemperature\t"
      "Quat_q0\n"
      "65535\t4294967000\t1\t2\t3\t4\t5\t6\t31.5\t1\n"
      "0\t0\t1\t2\t3\t4\t5\t6\t31.6\t1\n"
      "2\t200\t1\t2\t3\t4\t5\t6\t31.6\t1\n";
  std::istringstream in(text);
  LabExportReader r(in, "mt.txt", kXsens);
  EXPECT_EQ(r.nominal_rate_hz(), 100.0);
  EXPECT_EQ(r.rate_source(), "the file's preamble, line 2");
  EXPECT_EQ(r.time_source(), "the SampleTimeFine column (10 kHz ticks)");
  EXPECT_TRUE(r.has_temp());
  std::vector<est::RawSample> v;
  for (est::RawSample s; r.next(s);)
    v.push_back(s);
  ASSERT_EQ(v.size(), 3u);
  EXPECT_EQ(v[0].t_s, 4294967000.0 / 1e4);
  EXPECT_EQ(v[1].t_s, 4294967296.0 / 1e4);  // 296 ticks later, across the 32-bit wrap
  EXPECT_EQ(v[2].t_s, 4294967496.0 / 1e4);
  EXPECT_EQ(v[0].accel, Eigen::Vector3d(1, 2, 3));
  EXPECT_EQ(v[0].gyro, Eigen::Vector3d(4, 5, 6));
  EXPECT_TRUE(v[0].has_temp);
  EXPECT_EQ(v[0].temp_c, 31.5);
}

TEST(XsensExport, OtherPreambleRateLinesAndRateFlag) {
  const std::string body =
      "PacketCounter\tAcc_X\tAcc_Y\tAcc_Z\tGyr_X\tGyr_Y\tGyr_Z\n5\t0\t0\t9.8\t0\t0\t0\n";
  std::istringstream a("// Sample rate: 60\n" + body);
  EXPECT_EQ(LabExportReader(a, "a.txt", kXsens).nominal_rate_hz(), 60.0);
  // --rate wins over the preamble.
  std::istringstream b("Acquisition frequency: 100 Hz\n" + body);
  LabExportReader rb(b, "b.txt", settings_for(RecordingFormat::kXsens, 40.0));
  EXPECT_EQ(rb.nominal_rate_hz(), 40.0);
  EXPECT_EQ(rb.rate_source(), "--rate");
  est::RawSample s;
  ASSERT_TRUE(rb.next(s));
  EXPECT_EQ(s.t_s, 5 / 40.0);
  // No preamble: --rate is needed.
  EXPECT_THAT(error_of(body, kXsens),
              HasSubstr("rec.txt:1: no sample rate for the PacketCounter column"));
  EXPECT_THAT(error_of(body, kXsens), HasSubstr("give --rate HZ"));
  EXPECT_THAT(error_of("// Update Rate: fast\n" + body, kXsens),
              HasSubstr("rec.txt:1: the preamble line '// Update Rate: fast' gives no rate"));
}

TEST(XsensExport, WindowsLineEndsSemicolonsAndDecimalCommas) {
  const auto v = read_all(
      "\xEF\xBB\xBF"
      "Acquisition frequency: 100 Hz\r\n"
      "\"PacketCounter\";\"Acc_X\";\"Acc_Y\";\"Acc_Z\";\"Gyr_X\";\"Gyr_Y\";\"Gyr_Z\"\r\n"
      "7;9,81;-0,5;0;0,25;1e-3;-2\r\n"
      "\r\n"
      "8;9.80;-0.5;0;0.25;1e-3;-2\r\n",
      kXsens);
  ASSERT_EQ(v.size(), 2u);
  EXPECT_EQ(v[0].t_s, 7 / 100.0);
  EXPECT_EQ(v[0].accel, Eigen::Vector3d(9.81, -0.5, 0));
  EXPECT_EQ(v[0].gyro, Eigen::Vector3d(0.25, 1e-3, -2));
  EXPECT_EQ(v[1].accel.x(), 9.80);
  // Commas as the delimiter: a comma is never a decimal point then.
  const auto c = read_all(
      "PacketCounter,SampleTimeFine,Acc_X,Acc_Y,Acc_Z,Gyr_X,Gyr_Y,Gyr_Z\n1,10000,1,2,3,4,5,6\n",
      kXsens);
  ASSERT_EQ(c.size(), 1u);
  EXPECT_EQ(c[0].t_s, 1.0);
}

TEST(XsensExport, RowsWithoutDataAreLostPacketsAndSkipped) {
  std::istringstream in(kIpolHead +
                        "1\t0\t0\t9.8\t0\t0\t0\t0\t0\t0\n"
                        "2\t\t\t\t\t\t\t\t\t\n"
                        "3\t0\t0\t9.8\t0\t0\t0\t0\t0\t0\n");
  LabExportReader r(in, "x.txt", kXsens);
  std::vector<double> t;
  for (est::RawSample s; r.next(s);)
    t.push_back(s.t_s);
  EXPECT_EQ(t, (std::vector<double>{0.01, 0.03}));
  EXPECT_EQ(r.rows_skipped(), 1u);
  EXPECT_EQ(r.samples_read(), 2u);
}

TEST(XsensExport, ErrorsNameTheFileLineAndColumn) {
  const std::string row = "1\t0\t0\t9.8\t0\t0\t0\t0\t0\t0\n";
  EXPECT_EQ(error_of("Acquisition frequency: 100 Hz\n"
                     "PacketCounter\tAcc_X\tAcc_Y\tAcc_Z\tGyr_X\tGyr_Y\n",
                     kXsens),
            "rec.txt:2: missing column in the header: Gyr_Z (an Xsens export needs Acc_X, "
            "Acc_Y, Acc_Z, Gyr_X, Gyr_Y, Gyr_Z)");
  EXPECT_EQ(error_of(kIpolHead + row + "2\t0\tfive\t9.8\t0\t0\t0\t0\t0\t0\n", kXsens),
            "rec.txt:4: column Acc_Y: 'five' is not a number");
  EXPECT_EQ(error_of(kIpolHead + "2\t0\t0\t9.8\t\t0\t0\t0\t0\t0\n", kXsens),
            "rec.txt:3: column Gyr_X: empty field");
  EXPECT_EQ(error_of(kIpolHead + "70000\t0\t0\t9.8\t0\t0\t0\t0\t0\t0\n", kXsens),
            "rec.txt:3: column PacketCounter: '70000' is not a 16-bit counter (a whole number "
            "from 0 to 65535)");
  EXPECT_EQ(error_of(kIpolHead + "1.5\t0\t0\t9.8\t0\t0\t0\t0\t0\t0\n", kXsens),
            "rec.txt:3: column PacketCounter: '1.5' is not a 16-bit counter (a whole number "
            "from 0 to 65535)");
  EXPECT_EQ(error_of(kIpolHead + "1,0,0,9.8,0,0,0,0,0,0\n", kXsens),
            "rec.txt:3: expected 10 fields as in the header, found 1");
  EXPECT_EQ(error_of("Acquisition frequency: 100 Hz\n"
                     "Acc_X\tAcc_Y\tAcc_Z\tGyr_X\tGyr_Y\tGyr_Z\n",
                     kXsens),
            "rec.txt:2: no time: the header has neither SampleTimeFine nor PacketCounter; give "
            "--rate HZ to take the rows as samples at a fixed rate (lost packets would then go "
            "unseen)");
  EXPECT_EQ(error_of("Acquisition frequency: 100 Hz\n"
                     "PacketCounter\tAcc_X\tAcc_X\tAcc_Z\tGyr_X\tGyr_Y\tGyr_Z\n",
                     kXsens),
            "rec.txt:2: column Acc_X appears twice in the header");
  EXPECT_EQ(error_of("", kXsens), "rec.txt: empty file: no header line");
  EXPECT_EQ(error_of("Acquisition frequency: 100 Hz\n\n", kXsens),
            "rec.txt:2: no header line: the file has only comments, blank lines and a preamble");
  EXPECT_EQ(error_of("Acquisition frequency: 100 Hz\n1\t2\t3\n", kXsens),
            "rec.txt:2: no header line: the first line must name the columns");
}

TEST(XsensExport, ATrailingTabAndRowsWithoutIt) {
  const auto v = read_all(
      "// Update Rate: 50Hz\n"
      "PacketCounter\tAcc_X\tAcc_Y\tAcc_Z\tGyr_X\tGyr_Y\tGyr_Z\t\n"
      "1\t1\t2\t3\t4\t5\t6\t\n"
      "2\t1\t2\t3\t4\t5\t6\n",
      kXsens);
  ASSERT_EQ(v.size(), 2u);
  EXPECT_EQ(v[1].t_s, 2 / 50.0);
}

TEST(XsensExport, WithoutACounterTheRateFlagGivesTheRows) {
  const auto v =
      read_all("Acc_X\tAcc_Y\tAcc_Z\tGyr_X\tGyr_Y\tGyr_Z\n1\t2\t3\t4\t5\t6\n1\t2\t3\t4\t5\t6\n",
               settings_for(RecordingFormat::kXsens, 50.0));
  ASSERT_EQ(v.size(), 2u);
  EXPECT_EQ(v[1].t_s, 1 / 50.0);
}

// ------------------------------------------------------------------------------------ x-io

const LabExportSettings kXio = settings_for(RecordingFormat::kXio);
const std::string kXioHeader =
    "Time (s),Gyroscope X (deg/s),Gyroscope Y (deg/s),Gyroscope Z (deg/s),Accelerometer X (g),"
    "Accelerometer Y (g),Accelerometer Z (g)\n";

TEST(XioCsv, UnitsFromTheHeader) {
  std::istringstream in(kXioHeader +
                        "0,-0.1428319,-0.7708032,-0.2320606,-0.4937814,0.2420433,0.8312204\n"
                        "0.0075,0.04,-0.71,-0.17,-0.49,0.23,0.83\n"
                        "0.0075,0.04,-0.71,-0.17,-0.49,0.23,0.83\n");
  LabExportReader r(in, "walk.csv", kXio);
  EXPECT_EQ(r.gyro_unit(), GyroUnit::kDegPerS);
  EXPECT_EQ(r.accel_unit(), AccelUnit::kG);
  EXPECT_EQ(r.nominal_rate_hz(), 0.0);  // from the time stamps
  EXPECT_EQ(r.time_source(), "the Time (s) column");
  std::vector<est::RawSample> v;
  for (est::RawSample s; r.next(s);)
    v.push_back(s);
  ASSERT_EQ(v.size(), 3u);
  EXPECT_EQ(v[0].gyro, Eigen::Vector3d(-0.1428319, -0.7708032, -0.2320606));
  EXPECT_EQ(v[0].accel, Eigen::Vector3d(-0.4937814, 0.2420433, 0.8312204));
  EXPECT_EQ(v[1].t_s, 0.0075);
  EXPECT_EQ(v[2].t_s, 0.0075);  // repeated time stamps are passed on
}

TEST(XioCsv, OtherUnitsTimestampsInMicrosecondsAndTheRateFlag) {
  const std::string text =
      "Timestamp (us),Gyroscope X (rad/s),Gyroscope Y (rad/s),Gyroscope Z (rad/s),"
      "Accelerometer X (m/s^2),Accelerometer Y (m/s^2),Accelerometer Z (m/s^2),"
      "Magnetometer X (uT),Temperature (degC)\r\n"
      "2500,1,2,3,4,5,6,40,22.5\r\n";
  std::istringstream in(text);
  LabExportReader r(in, "imu3.csv", kXio);
  EXPECT_EQ(r.gyro_unit(), GyroUnit::kRadPerS);
  EXPECT_EQ(r.accel_unit(), AccelUnit::kMps2);
  EXPECT_TRUE(r.has_temp());
  est::RawSample s;
  ASSERT_TRUE(r.next(s));
  EXPECT_EQ(s.t_s, 2500 / 1e6);
  EXPECT_EQ(s.temp_c, 22.5);
  const auto v = read_all(kXioHeader + "9,1,2,3,4,5,6\n9,1,2,3,4,5,6\n",
                          settings_for(RecordingFormat::kXio, 400.0));
  ASSERT_EQ(v.size(), 2u);
  EXPECT_EQ(v[0].t_s, 0.0);  // --rate: sample k at k / rate, the time column is not read
  EXPECT_EQ(v[1].t_s, 1 / 400.0);
}

TEST(XioCsv, Errors) {
  EXPECT_EQ(error_of("Time (s),Gyroscope X (rpm)\n", kXio),
            "rec.txt:1: column Gyroscope X (rpm): not a gyroscope unit in parentheses (deg/s, "
            "rad/s)");
  EXPECT_EQ(error_of("Time (s),Gyroscope X (deg/s),Gyroscope Y (rad/s)\n", kXio),
            "rec.txt:1: column Gyroscope Y (rad/s): the gyroscope axes are in different units");
  EXPECT_EQ(error_of("Time (s),Gyroscope X (deg/s),Gyroscope Y (deg/s),Gyroscope Z (deg/s),"
                     "Accelerometer X (g),Accelerometer Y (g)\n",
                     kXio),
            "rec.txt:1: missing column in the header: Accelerometer Z (an x-io file needs "
            "Gyroscope X/Y/Z and Accelerometer X/Y/Z, each with its unit in parentheses)");
  const std::string no_time =
      "Gyroscope X (deg/s),Gyroscope Y (deg/s),Gyroscope Z (deg/s),Accelerometer X (g),"
      "Accelerometer Y (g),Accelerometer Z (g)\n";
  EXPECT_EQ(error_of(no_time, kXio),
            "rec.txt:1: missing column in the header: Time (s) (or give --rate HZ)");
  EXPECT_EQ(error_of(kXioHeader + "0,1,2,3,4,5,6\nnan,1,2,3,4,5,6\n", kXio),
            "rec.txt:3: column Time (s): 'nan' is not a finite number");
  EXPECT_EQ(error_of(kXioHeader + "0,1,2,3,4,5\n", kXio),
            "rec.txt:2: expected 7 fields as in the header, found 6");
}

// ------------------------------------------------------------------------------------ gaitmap

const std::string kGaitmap =
    "sensor,left_sensor,right_sensor,left_sensor,right_sensor,left_sensor,right_sensor,"
    "left_sensor,right_sensor,left_sensor,right_sensor,left_sensor,right_sensor\n"
    "axis,acc_x,acc_x,acc_y,acc_y,acc_z,acc_z,gyr_x,gyr_x,gyr_y,gyr_y,gyr_z,gyr_z\n"
    "0,1,-1,2,-2,3,-3,4,-4,5,-5,6,-6\n"
    "1,1.5,-1.5,2,-2,3,-3,4,-4,5,-5,6,-6\n";

TEST(GaitmapCsv, PicksTheSensorAndTakesTimeFromTheIndex) {
  std::istringstream in(kGaitmap);
  LabExportReader r(in, "imu.csv", settings_for(RecordingFormat::kGaitmap, 204.8, "right_sensor"));
  EXPECT_EQ(r.gyro_unit(), GyroUnit::kDegPerS);
  EXPECT_EQ(r.accel_unit(), AccelUnit::kMps2);
  EXPECT_EQ(r.nominal_rate_hz(), 204.8);
  std::vector<est::RawSample> v;
  for (est::RawSample s; r.next(s);)
    v.push_back(s);
  ASSERT_EQ(v.size(), 2u);
  EXPECT_EQ(v[0].t_s, 0.0);
  EXPECT_EQ(v[1].t_s, 1 / 204.8);
  EXPECT_EQ(v[0].accel, Eigen::Vector3d(-1, -2, -3));
  EXPECT_EQ(v[0].gyro, Eigen::Vector3d(-4, -5, -6));
  EXPECT_EQ(v[1].accel.x(), -1.5);
  const auto left =
      read_all(kGaitmap, settings_for(RecordingFormat::kGaitmap, 204.8, "LEFT_SENSOR"));
  ASSERT_EQ(left.size(), 2u);
  EXPECT_EQ(left[1].accel, Eigen::Vector3d(1.5, 2, 3));
}

TEST(GaitmapCsv, WindowsLineEnds) {
  std::string crlf;
  for (const char c : kGaitmap)
    crlf += c == '\n' ? std::string("\r\n") : std::string(1, c);
  const auto v = read_all(crlf, settings_for(RecordingFormat::kGaitmap, 204.8, "left_sensor"));
  ASSERT_EQ(v.size(), 2u);
  EXPECT_EQ(v[1].t_s, 1 / 204.8);
  EXPECT_EQ(v[1].gyro, Eigen::Vector3d(4, 5, 6));
}

TEST(GaitmapCsv, OneSensorNeedsNoName) {
  const auto v = read_all(
      "sensor,foot,foot,foot,foot,foot,foot\naxis,gyr_z,gyr_y,gyr_x,acc_z,acc_y,acc_x\n"
      "10,6,5,4,3,2,1\n",
      settings_for(RecordingFormat::kGaitmap, 100.0));
  ASSERT_EQ(v.size(), 1u);
  EXPECT_EQ(v[0].t_s, 0.1);
  EXPECT_EQ(v[0].gyro, Eigen::Vector3d(4, 5, 6));
  EXPECT_EQ(v[0].accel, Eigen::Vector3d(1, 2, 3));
}

TEST(GaitmapCsv, Errors) {
  EXPECT_EQ(error_of(kGaitmap, settings_for(RecordingFormat::kGaitmap, 204.8)),
            "rec.txt:2: the file holds 2 sensors (left_sensor, right_sensor): give --sensor NAME");
  EXPECT_EQ(error_of(kGaitmap, settings_for(RecordingFormat::kGaitmap, 204.8, "hip")),
            "rec.txt:2: --sensor hip: not in the file (it holds left_sensor, right_sensor)");
  EXPECT_EQ(error_of(kGaitmap, settings_for(RecordingFormat::kGaitmap, 0.0, "left_sensor")),
            "rec.txt:2: a gaitmap file has no time column, only the sample index: give --rate "
            "HZ (gaitmap's example data is sampled at 204.8 Hz)");
  EXPECT_EQ(error_of("sensor,a,a\naxis,acc_x,gyr_x\n", settings_for(RecordingFormat::kGaitmap, 1)),
            "rec.txt:2: sensor a: missing axes gyr_y, gyr_z, acc_y, acc_z in the header "
            "(gaitmap's axes: acc_x, acc_y, acc_z, gyr_x, gyr_y, gyr_z)");
  EXPECT_EQ(error_of("sensor,a,a\n", settings_for(RecordingFormat::kGaitmap, 1)),
            "rec.txt:1: the second header row (the axes: axis,acc_x,...) is missing");
  EXPECT_EQ(error_of(kGaitmap + "2.5,1,-1,2,-2,3,-3,4,-4,5,-5,6,-6\n",
                     settings_for(RecordingFormat::kGaitmap, 204.8, "left_sensor")),
            "rec.txt:5: column index: '2.5' is not a sample count (a whole number >= 0)");
  EXPECT_EQ(error_of(kGaitmap + "2,1,-1,2,-2,3,x,4,-4,5,-5,6,-6\n",
                     settings_for(RecordingFormat::kGaitmap, 204.8, "right_sensor")),
            "rec.txt:5: column right_sensor/acc_z: 'x' is not a number");
}

// ------------------------------------------------------------------------------------ --columns

TEST(ColumnSpec, ParsesKeysNamesAndUnits) {
  const ColumnSpec s = parse_column_spec(
      "time=t_ms:ms, gyro_x=GyrX:deg/s,gyro_y=GyrY,gyro_z=GyrZ:dps,acc_x=\"Acc X\":g,"
      "acc_y=AccY:G,acc_z=a:b:g,temp_c=T:degC");
  EXPECT_EQ(s.name(ColumnKey::kTime), "t_ms");
  EXPECT_EQ(s.time_unit.kind, TimeUnit::Kind::kSeconds);
  EXPECT_EQ(s.time_unit.per_second, 1e3);
  EXPECT_EQ(s.name(ColumnKey::kGy), "GyrY");
  EXPECT_EQ(s.name(ColumnKey::kAx), "Acc X");
  EXPECT_EQ(s.name(ColumnKey::kAz), "a:b");  // the unit follows the last ':'
  EXPECT_EQ(s.name(ColumnKey::kTemp), "T");
  EXPECT_EQ(s.gyro_unit, GyroUnit::kDegPerS);
  EXPECT_EQ(s.accel_unit, AccelUnit::kG);
  const ColumnSpec c =
      parse_column_spec("time=n:count16,gyro_x=a,gyro_y=b,gyro_z=c,acc_x=d,acc_y=e,acc_z=f");
  EXPECT_EQ(c.time_unit.kind, TimeUnit::Kind::kCounter);
  EXPECT_EQ(c.time_unit.counter_bits, 16u);
  EXPECT_FALSE(c.gyro_unit);
  EXPECT_FALSE(c.accel_unit);
}

TEST(ColumnSpec, SaysWhatIsWrong) {
  const std::string six = "gyro_x=a,gyro_y=b,gyro_z=c,acc_x=d,acc_y=e,acc_z=f";
  auto message = [](const std::string& spec) {
    try {
      parse_column_spec(spec);
    } catch (const ConfigError& e) {
      return std::string(e.what());
    }
    return std::string("no error");
  };
  EXPECT_EQ(message(""),
            "--columns: empty: give KEY=NAME[:UNIT] entries separated by commas, e.g. "
            "gyro_x=GyrX:deg/s");
  EXPECT_EQ(message("gyro_x=a,gyro_y=b"),
            "--columns: missing gyro_z, acc_x, acc_y, acc_z "
            "(gyro_x ... acc_z are needed)");
  EXPECT_EQ(message(six + ",gyro=q"),
            "--columns: unknown key 'gyro' (keys: time, gyro_x, gyro_y, gyro_z, acc_x, acc_y, "
            "acc_z, temp_c)");
  EXPECT_EQ(message(six + ",acc_x=z"), "--columns: acc_x is given twice");
  EXPECT_EQ(message(six + ",time=t:min"),
            "--columns: time: unknown unit 'min' (s, ms, us, ns, count, count16, count32)");
  EXPECT_EQ(message("gyro_x=a:deg/s,gyro_y=b:rad/s,gyro_z=c,acc_x=d,acc_y=e,acc_z=f"),
            "--columns: the gyro axes are given in different units: give all three the same");
  EXPECT_EQ(message("gyro_x=a:rpm,gyro_y=b,gyro_z=c,acc_x=d,acc_y=e,acc_z=f"),
            "--columns: gyro_x: unknown unit 'rpm' (deg/s, rad/s)");
  EXPECT_EQ(message(six + ",time"), "--columns: 'time' is not KEY=NAME[:UNIT]");
  EXPECT_EQ(message(six + ",,time=t"),
            "--columns: an empty entry (two commas in a row, or one at the end)");
  EXPECT_EQ(message(six + ",time=:s"), "--columns: time: no column name");
}

TEST(ColumnsCsv, ReadsTheNamedColumns) {
  const LabExportSettings s = columns(
      "time=t_ms:ms,gyro_x=GX:rad/s,gyro_y=GY:rad/s,gyro_z=GZ:rad/s,acc_x=AX:g,"
      "acc_y=AY:g,acc_z=AZ:g,temp_c=Temp");
  std::istringstream in(
      "# logger v2\nlabel\tAZ\tAY\tAX\tGZ\tGY\tGX\tt_ms\tTemp\n"
      "x\t6\t5\t4\t3\t2\t1\t1500\t30\n");
  LabExportReader r(in, "log.tsv", s);
  EXPECT_EQ(r.gyro_unit(), GyroUnit::kRadPerS);
  EXPECT_EQ(r.accel_unit(), AccelUnit::kG);
  est::RawSample x;
  ASSERT_TRUE(r.next(x));
  EXPECT_EQ(x.t_s, 1.5);
  EXPECT_EQ(x.gyro, Eigen::Vector3d(1, 2, 3));
  EXPECT_EQ(x.accel, Eigen::Vector3d(4, 5, 6));
  EXPECT_EQ(x.temp_c, 30.0);
  EXPECT_TRUE(x.has_temp);
}

TEST(ColumnsCsv, CountersAndFixedRates) {
  const std::string six = ",gyro_x=a,gyro_y=b,gyro_z=c,acc_x=d,acc_y=e,acc_z=f";
  const std::string text = "n,a,b,c,d,e,f\n65535,1,2,3,4,5,6\n1,1,2,3,4,5,6\n";
  const auto wrapped = read_all(text, columns("time=n:count16" + six, 100.0));
  ASSERT_EQ(wrapped.size(), 2u);
  EXPECT_EQ(wrapped[1].t_s, 65537 / 100.0);
  const auto plain = read_all(text, columns("time=n:count" + six, 100.0));
  EXPECT_EQ(plain[1].t_s, 1 / 100.0);
  const auto rows = read_all(text, columns(six.substr(1), 50.0));
  EXPECT_EQ(rows[1].t_s, 1 / 50.0);
  const auto seconds_at_rate = read_all(text, columns("time=n:s" + six, 50.0));
  EXPECT_EQ(seconds_at_rate[1].t_s, 1 / 50.0);  // --rate: the time column is not read
  EXPECT_EQ(error_of(text, columns("time=n:count" + six)),
            "rec.txt:1: --columns time=n: a counter needs --rate HZ (the rate it counts at)");
  EXPECT_EQ(error_of(text, columns(six.substr(1))),
            "rec.txt:1: --columns names no time column: give time=NAME[:UNIT] or --rate HZ");
  EXPECT_EQ(error_of(text, columns("time=t" + six)),
            "rec.txt:1: --columns time=t: no such column in the header (it has: n, a, b, c, d, "
            "e, f)");
}

// ------------------------------------------------------------------------------------ detection

TEST(DetectFormat, FromTheFirstLines) {
  using F = RecordingFormat;
  EXPECT_EQ(detect_format("# c\ntime_s,gyro_x,gyro_y,gyro_z,acc_x,acc_y,acc_z\n0,1"), F::kGaitd);
  EXPECT_EQ(detect_format("gyro_x,gyro_y,gyro_z,acc_x,acc_y,acc_z\n"), F::kGaitd);
  EXPECT_EQ(detect_format(kIpolHead), F::kXsens);
  EXPECT_EQ(detect_format("// Update Rate: 100.0Hz\n"), F::kXsens);
  EXPECT_EQ(detect_format("PacketCounter;Acc_X\r\n"), F::kXsens);
  EXPECT_EQ(detect_format("\xEF\xBB\xBFPacketCounter\tSampleTimeFine\tAcc_X\r\n"), F::kXsens);
  EXPECT_EQ(detect_format(kXioHeader + "0,1"), F::kXio);
  EXPECT_EQ(detect_format("Timestamp (us),Gyroscope X (deg/s)\n"), F::kXio);
  EXPECT_EQ(detect_format(kGaitmap), F::kGaitmap);
  EXPECT_EQ(detect_format("sensor,a\n"), std::nullopt);  // the axis row is needed
  EXPECT_EQ(detect_format("t,gx,gy,gz,ax,ay,az\n"), std::nullopt);
  EXPECT_EQ(detect_format(""), std::nullopt);
  EXPECT_EQ(detect_format("# only a comment\n"), std::nullopt);
}

TEST(RecordingHead, ReadsTwoContentLinesAndGivesTheWholeInputAgain) {
  const std::string text = "# c\r\n\nAcquisition frequency: 100 Hz\nPacketCounter\tAcc_X\n1\t2\n" +
                           std::string(100000, 'x') + "\nlast";
  test::PiecesBuf pieces(text, {1, 7, 4096});
  std::istream in(&pieces);
  RecordingHead head(in, "pipe");
  EXPECT_EQ(head.text(), "# c\r\n\nAcquisition frequency: 100 Hz\nPacketCounter\tAcc_X\n1\t2\n");
  std::ostringstream all;
  all << head.stream().rdbuf();
  EXPECT_EQ(all.str(), text);

  // Through the line reader, which reads in blocks and asks what is buffered.
  test::PiecesBuf pieces2(text, {3, 5000});
  std::istream in2(&pieces2);
  RecordingHead head2(in2, "pipe");
  LineReader lines(head2.stream(), "pipe");
  std::string joined;
  for (std::string_view l; lines.next(l);)
    joined += std::string(l) + "\n";
  EXPECT_EQ(joined, text + "\n");

  std::istringstream empty("");
  RecordingHead none(empty, "e");
  EXPECT_EQ(none.text(), "");
}

TEST(RecordingHead, AReadErrorNamesTheLine) {
  test::PiecesBuf failing("a\nb\nc", {1}, 3);
  std::istream in(&failing);
  try {
    RecordingHead head(in, "dev");
    FAIL() << "no InputError";
  } catch (const InputError& e) {
    EXPECT_STREQ(e.what(), "dev:2: read error");
  }
}

TEST(RecordingFormatName, RoundTrips) {
  for (const char* n : {"auto", "gaitd", "xsens", "xio", "gaitmap", "columns"})
    EXPECT_EQ(format_name(*parse_format_name(n)), n);
  EXPECT_FALSE(parse_format_name("csv"));
}

// ------------------------------------------------------------------------------------ real files

// ../shared/data: these tests fail, never skip, when it is not there.
std::filesystem::path shared_data(const std::string& relative) {
  const std::filesystem::path p =
      std::filesystem::path(GAITD_SOURCE_DIR) / ".." / "shared" / "data" / relative;
  EXPECT_TRUE(std::filesystem::is_regular_file(p)) << p << " is missing (../shared/data)";
  return p;
}

struct ReadFile {
  std::vector<est::RawSample> samples;
  double nominal_rate_hz = 0.0;
  GyroUnit gyro{};
  AccelUnit accel{};
  std::uint64_t skipped = 0;
};

ReadFile read_file(const std::filesystem::path& p, const LabExportSettings& s) {
  std::ifstream in(p, std::ios::binary);
  EXPECT_TRUE(in.good()) << p;
  ReadFile out;
  if (!in.good())
    return out;
  LabExportReader r(in, p.string(), s);
  out.nominal_rate_hz = r.nominal_rate_hz();
  out.gyro = r.gyro_unit();
  out.accel = r.accel_unit();
  for (est::RawSample x; r.next(x);)
    out.samples.push_back(x);
  out.skipped = r.rows_skipped();
  return out;
}

TEST(SharedData, GaitmapImuSample) {
  const auto p = shared_data("gaitmap/imu_sample.csv");
  const ReadFile f = read_file(p, settings_for(RecordingFormat::kGaitmap, 204.8, "left_sensor"));
  ASSERT_EQ(f.samples.size(), 7928u);
  EXPECT_EQ(f.nominal_rate_hz, 204.8);
  EXPECT_EQ(f.gyro, GyroUnit::kDegPerS);
  EXPECT_EQ(f.accel, AccelUnit::kMps2);
  const est::RawSample& s = f.samples[0];
  EXPECT_EQ(s.t_s, 0.0);
  EXPECT_EQ(s.accel, Eigen::Vector3d(0.8808107066241624, 2.7622080650315652, 9.408650477990726));
  EXPECT_EQ(s.gyro,
            Eigen::Vector3d(-0.11240170597252427, -0.032157165192030705, -0.06226105420289057));
  EXPECT_EQ(f.samples.back().t_s, 7927 / 204.8);
  std::ifstream in(p);
  EXPECT_EQ(detect_format(RecordingHead(in, p.string()).text()), RecordingFormat::kGaitmap);
}

TEST(SharedData, XioShortWalk) {
  const auto p = shared_data("xio/short_walk.csv");
  const ReadFile f = read_file(p, kXio);
  ASSERT_EQ(f.samples.size(), 16539u);
  EXPECT_EQ(f.nominal_rate_hz, 0.0);  // estimated from the time stamps: about 398 Hz
  const double span = f.samples.back().t_s - f.samples.front().t_s;
  EXPECT_NEAR(static_cast<double>(f.samples.size() - 1) / span, 398.0, 1.0);
  EXPECT_EQ(f.gyro, GyroUnit::kDegPerS);
  EXPECT_EQ(f.accel, AccelUnit::kG);
  const est::RawSample& s = f.samples[0];
  EXPECT_EQ(s.t_s, 0.0);
  EXPECT_EQ(s.gyro, Eigen::Vector3d(-0.1428319, -0.7708032, -0.2320606));
  EXPECT_EQ(s.accel, Eigen::Vector3d(-0.4937814, 0.2420433, 0.8312204));
  EXPECT_EQ(f.samples[1].t_s, 0.007531643);
  std::ifstream in(p);
  EXPECT_EQ(detect_format(RecordingHead(in, p.string()).text()), RecordingFormat::kXio);
}

TEST(SharedData, IpolGaitXsensExport) {
  const auto p = shared_data("ipol-gait/1-1_lf.txt");
  const ReadFile f = read_file(p, kXsens);
  ASSERT_EQ(f.samples.size(), 2913u);  // PacketCounter 0 ... 2998: 86 packets lost
  EXPECT_EQ(f.skipped, 0u);
  EXPECT_EQ(f.nominal_rate_hz, 100.0);
  EXPECT_EQ(f.gyro, GyroUnit::kRadPerS);
  EXPECT_EQ(f.accel, AccelUnit::kMps2);
  const est::RawSample& s = f.samples[0];
  EXPECT_EQ(s.t_s, 0.0);
  EXPECT_EQ(s.accel, Eigen::Vector3d(5.090554, 0.409101, 8.923938));
  EXPECT_EQ(s.gyro, Eigen::Vector3d(-0.002503, 0.008869, -0.017776));
  EXPECT_EQ(f.samples[1].t_s, 0.01);
  EXPECT_EQ(f.samples.back().t_s, 2998 / 100.0);
  int gaps = 0;
  for (std::size_t i = 1; i < f.samples.size(); ++i)
    gaps += f.samples[i].t_s - f.samples[i - 1].t_s > 0.015 ? 1 : 0;
  EXPECT_GT(gaps, 0);  // the lost packets are gaps, not filled in
  std::ifstream in(p);
  EXPECT_EQ(detect_format(RecordingHead(in, p.string()).text()), RecordingFormat::kXsens);
}

}  // namespace
}  // namespace gaitd::proto
