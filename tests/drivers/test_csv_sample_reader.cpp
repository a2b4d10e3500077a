// The offline CSV reader (docs/offline-csv.md): columns by name, comments, optional
// temperature and counter, fixed rate, and every error with its exact line number.
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <sstream>
#include <string>
#include <vector>

#include "gaitd/drivers/csv_sample_reader.hpp"

namespace gaitd::drivers {
namespace {

using ::testing::HasSubstr;

std::vector<est::RawSample> read_all(const std::string& text, CsvReaderSettings s = {}) {
  std::istringstream in(text);
  CsvSampleReader r(in, "walk.csv", s);
  std::vector<est::RawSample> out;
  est::RawSample x;
  while (r.next(x))
    out.push_back(x);
  return out;
}

// The InputError that reading `text` throws.
proto::InputError error_of(const std::string& text, CsvReaderSettings s = {}) {
  try {
    read_all(text, s);
  } catch (const proto::InputError& e) {
    return e;
  }
  ADD_FAILURE() << "no InputError for:\n" << text;
  return proto::InputError("", 0, "");
}

const std::string kHeader = "time_s,gyro_x,gyro_y,gyro_z,acc_x,acc_y,acc_z\n";

TEST(CsvSampleReader, ReadsTheStandardColumns) {
  const auto v = read_all(kHeader + "0.0,1,2,3,4,5,6\n0.005,-1.5,2e-3,+3,0.25,9.81,-0\n");
  ASSERT_EQ(v.size(), 2u);
  EXPECT_EQ(v[0].t_s, 0.0);
  EXPECT_EQ(v[0].gyro, Eigen::Vector3d(1, 2, 3));
  EXPECT_EQ(v[0].accel, Eigen::Vector3d(4, 5, 6));
  EXPECT_EQ(v[1].t_s, 0.005);
  EXPECT_EQ(v[1].gyro, Eigen::Vector3d(-1.5, 0.002, 3));
  EXPECT_EQ(v[1].accel, Eigen::Vector3d(0.25, 9.81, 0));
  EXPECT_FALSE(v[0].has_temp);
  EXPECT_FALSE(v[0].has_counter);
  EXPECT_EQ(v[1].flags, est::kSampleOk);
}

TEST(CsvSampleReader, FindsColumnsByNameInAnyOrderAndIgnoresOthers) {
  const auto v = read_all(
      "label, ACC_Z ,acc_y,acc_x,\"gyro_z\",gyro_y,gyro_x,Time_s,extra\n"
      "step one,6,5,4,3,2,1,0.5,not a number\n");
  ASSERT_EQ(v.size(), 1u);
  EXPECT_EQ(v[0].t_s, 0.5);
  EXPECT_EQ(v[0].gyro, Eigen::Vector3d(1, 2, 3));
  EXPECT_EQ(v[0].accel, Eigen::Vector3d(4, 5, 6));
}

TEST(CsvSampleReader, SkipsCommentsAndBlankLinesAnywhere) {
  std::istringstream in("\xEF\xBB\xBF# recorded 2024-05-02\r\n\r\n   \n" +
                        std::string("  # note\n") + kHeader +
                        "# after the header\n0,1,2,3,4,5,6\r\n\n\t\n# x\n0.01,1,2,3,4,5,6\n");
  CsvSampleReader r(in, "c.csv");
  est::RawSample s;
  ASSERT_TRUE(r.next(s));
  EXPECT_EQ(r.line_number(), 7u);
  EXPECT_EQ(s.accel.z(), 6.0);  // "6\r": the CR of CRLF is removed
  ASSERT_TRUE(r.next(s));
  EXPECT_EQ(r.line_number(), 11u);
  EXPECT_EQ(s.t_s, 0.01);
  EXPECT_FALSE(r.next(s));
  EXPECT_EQ(r.samples_read(), 2u);
}

TEST(CsvSampleReader, TemperatureIsOptional) {
  const auto v =
      read_all("temp_c,time_s,gyro_x,gyro_y,gyro_z,acc_x,acc_y,acc_z\n31.5,0,1,2,3,4,5,6\n");
  ASSERT_EQ(v.size(), 1u);
  EXPECT_TRUE(v[0].has_temp);
  EXPECT_EQ(v[0].temp_c, 31.5);
}

TEST(CsvSampleReader, CounterColumnAndGaps) {
  const std::string h = "time_s,counter,gyro_x,gyro_y,gyro_z,acc_x,acc_y,acc_z\n";
  const auto v = read_all(h +
                          "0,4294967294,0,0,0,0,0,0\n0.1,4294967295,0,0,0,0,0,0\n"
                          "0.2,0,0,0,0,0,0,0\n0.3,2,0,0,0,0,0,0\n0.4,3,0,0,0,0,0,0\n");
  ASSERT_EQ(v.size(), 5u);
  EXPECT_TRUE(v[0].has_counter);
  EXPECT_EQ(v[1].counter, 4294967295u);
  EXPECT_EQ(v[0].flags, est::kSampleOk);
  EXPECT_EQ(v[2].flags, est::kSampleOk);  // wraps at 2^32
  EXPECT_EQ(v[3].flags, est::kCounterGap);
  EXPECT_EQ(v[4].flags, est::kSampleOk);
  EXPECT_EQ(error_of(h + "0,-1,0,0,0,0,0,0\n").line(), 2u);
  EXPECT_THAT(error_of(h + "0,1.5,0,0,0,0,0,0\n").what(),
              HasSubstr("walk.csv:2: column counter: '1.5' is not a sample counter"));
  EXPECT_THAT(error_of(h + "0,4294967296,0,0,0,0,0,0\n").what(), HasSubstr("not a sample counter"));
}

TEST(CsvSampleReader, FixedRateMakesTheTimeColumnOptional) {
  const auto v = read_all(
      "gyro_x,gyro_y,gyro_z,acc_x,acc_y,acc_z\n1,2,3,4,5,6\n# c\n1,2,3,4,5,6\n"
      "1,2,3,4,5,6\n",
      {204.8});
  ASSERT_EQ(v.size(), 3u);
  EXPECT_EQ(v[0].t_s, 0.0);
  EXPECT_EQ(v[1].t_s, 1.0 / 204.8);
  EXPECT_EQ(v[2].t_s, 2.0 / 204.8);
  // With a fixed rate a time column is not read at all (it may even go backwards).
  const auto w = read_all(kHeader + "5,1,2,3,4,5,6\nsoon,1,2,3,4,5,6\n", {100.0});
  ASSERT_EQ(w.size(), 2u);
  EXPECT_EQ(w[1].t_s, 0.01);
}

TEST(CsvSampleReader, EqualTimeStampsAreAllowed) {
  const auto v = read_all(kHeader + "0.0025,0,0,0,0,0,0\n0.0025,0,0,0,0,0,0\n0.005,0,0,0,0,0,0\n");
  EXPECT_EQ(v.size(), 3u);
}

TEST(CsvSampleReader, EmptyFileHasNoHeader) {
  const proto::InputError e = error_of("");
  EXPECT_EQ(e.line(), 0u);
  EXPECT_STREQ(e.what(), "walk.csv: empty file: no header line");
  const proto::InputError c = error_of("# only\n\n# comments\n");
  EXPECT_EQ(c.line(), 3u);
  EXPECT_STREQ(c.what(), "walk.csv:3: no header line: the file has only comments and blank lines");
}

TEST(CsvSampleReader, DataWithoutHeader) {
  const proto::InputError e = error_of("# c\n0.0,1,2,3,4,5,6\n");
  EXPECT_EQ(e.line(), 2u);
  EXPECT_THAT(e.what(),
              HasSubstr("walk.csv:2: no header line: the first line must name the columns"));
}

TEST(CsvSampleReader, MissingColumnsAreNamed) {
  EXPECT_STREQ(error_of("time_s,gyro_x,gyro_y,gyro_z,acc_x,acc_z\n").what(),
               "walk.csv:1: missing column in the header: acc_y");
  EXPECT_STREQ(error_of("\ntime,gyro_x,gyro_y,gyro_z,acc_x,acc_y\n").what(),
               "walk.csv:2: missing columns in the header: time_s, acc_z");
  EXPECT_STREQ(error_of("gyro_x,gyro_y,gyro_z,acc_x,acc_y,acc_z\n").what(),
               "walk.csv:1: missing column in the header: time_s");
  EXPECT_STREQ(error_of(kHeader.substr(0, kHeader.size() - 1) + ",gyro_x\n").what(),
               "walk.csv:1: column gyro_x appears twice in the header");
}

TEST(CsvSampleReader, NonNumericFieldNamesColumnAndText) {
  const proto::InputError e = error_of(kHeader + "0,1,2,3,4,5,6\n# c\n0.01,1,2,3,4,five,6\n");
  EXPECT_EQ(e.line(), 4u);
  EXPECT_STREQ(e.what(), "walk.csv:4: column acc_y: 'five' is not a number");
  EXPECT_STREQ(error_of(kHeader + "0,1,2,3,4,5,6abc\n").what(),
               "walk.csv:2: column acc_z: '6abc' is not a number");
  EXPECT_STREQ(error_of(kHeader + "0,1,,3,4,5,6\n").what(),
               "walk.csv:2: column gyro_y: empty field");
  EXPECT_STREQ(error_of(kHeader + "0,1,2,3,4,5,1e999\n").what(),
               "walk.csv:2: column acc_z: '1e999' is out of range");
  EXPECT_STREQ(error_of(kHeader + "0,0x10,2,3,4,5,6\n").what(),
               "walk.csv:2: column gyro_x: '0x10' is not a number");
}

// NaN and infinity in a sensor or temperature column are sensor data, wrong but well formed:
// passed on for the calibration to flag (non_finite) and the stride to be invalid. In the
// time column they are an error: the sample cannot be placed.
TEST(CsvSampleReader, NonFiniteSensorValuesArePassedOnNonFiniteTimeIsAnError) {
  const auto v = read_all(
      "time_s,gyro_x,gyro_y,gyro_z,acc_x,acc_y,acc_z,temp_c\n"
      "0,nan,2,3,4,5,-inf,25\n0.005,1,Infinity,3,4,5,6,NaN\n");
  ASSERT_EQ(v.size(), 2u);
  EXPECT_TRUE(std::isnan(v[0].gyro.x()));
  EXPECT_EQ(v[0].accel.z(), -std::numeric_limits<double>::infinity());
  EXPECT_EQ(v[1].gyro.y(), std::numeric_limits<double>::infinity());
  EXPECT_TRUE(std::isnan(v[1].temp_c));
  EXPECT_EQ(v[1].accel.z(), 6.0);
  EXPECT_STREQ(error_of(kHeader + "0,1,2,3,4,5,6\nnan,1,2,3,4,5,6\n").what(),
               "walk.csv:3: column time_s: 'nan' is not a finite number");
  EXPECT_STREQ(error_of(kHeader + "Infinity,1,2,3,4,5,6\n").what(),
               "walk.csv:2: column time_s: 'Infinity' is not a finite number");
}

TEST(CsvSampleReader, WrongFieldCount) {
  EXPECT_STREQ(error_of(kHeader + "0,1,2,3,4,5,6\n0.1,1,2,3,4,5\n").what(),
               "walk.csv:3: expected 7 fields as in the header, found 6");
  EXPECT_STREQ(error_of(kHeader + "0,1,2,3,4,5,6,\n").what(),
               "walk.csv:2: expected 7 fields as in the header, found 8");
}

// Time going backwards is passed on too: the estimator counts it (time_backwards) and the
// stride it falls in is invalid.
TEST(CsvSampleReader, TimeGoingBackwardsIsPassedOn) {
  const auto v = read_all(kHeader + "0.010,0,0,0,0,0,0\n0.015,0,0,0,0,0,0\n\n0.0125,0,0,0,0,0,0\n");
  ASSERT_EQ(v.size(), 3u);
  EXPECT_EQ(v[2].t_s, 0.0125);
}

TEST(CsvSampleReader, BadRateIsAConfigError) {
  std::istringstream in(kHeader);
  EXPECT_THROW(CsvSampleReader(in, "x.csv", {-1.0}), proto::ConfigError);
}

TEST(CsvSampleReader, StreamsLineByLine) {
  // A long recording, read one sample at a time: the line number follows the reads.
  std::ostringstream text;
  text << kHeader;
  for (int k = 0; k < 20000; ++k)
    text << k * 0.005 << ",0.1,0.2,0.3,0,0,9.81\n";
  std::istringstream in(text.str());
  CsvSampleReader r(in, "long.csv");
  est::RawSample s;
  std::size_t n = 0;
  while (r.next(s)) {
    ++n;
    ASSERT_EQ(r.line_number(), n + 1);
  }
  EXPECT_EQ(n, 20000u);
}

}  // namespace
}  // namespace gaitd::drivers
