// The offline CSV reader (docs/offline-csv.md): columns by name, comments, optional
// temperature and counter, fixed rate, and every error with its exact line number.
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <charconv>
#include <cmath>
#include <cstring>
#include <ios>
#include <limits>
#include <random>
#include <sstream>
#include <streambuf>
#include <string>
#include <vector>

#include "../proto/pieces_buf.hpp"
#include "gaitd/drivers/csv_sample_reader.hpp"

namespace gaitd::drivers {
namespace {

using test::PiecesBuf;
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

struct Read {
  std::vector<est::RawSample> samples;
  std::vector<std::size_t> lines;
};

Read read_stream(std::istream& in) {
  CsvSampleReader r(in, "walk.csv");
  Read out;
  est::RawSample x;
  while (r.next(x)) {
    out.samples.push_back(x);
    out.lines.push_back(r.line_number());
  }
  return out;
}

Read read_pieces(const std::string& text, std::vector<std::size_t> pieces) {
  PiecesBuf buf(text, std::move(pieces));
  std::istream in(&buf);
  return read_stream(in);
}

void expect_same(const Read& a, const Read& b) {
  ASSERT_EQ(a.samples.size(), b.samples.size());
  EXPECT_EQ(a.lines, b.lines);
  for (std::size_t k = 0; k < a.samples.size(); ++k) {
    EXPECT_EQ(a.samples[k].t_s, b.samples[k].t_s) << k;
    EXPECT_EQ(a.samples[k].gyro, b.samples[k].gyro) << k;
    EXPECT_EQ(a.samples[k].accel, b.samples[k].accel) << k;
    EXPECT_EQ(a.samples[k].counter, b.samples[k].counter) << k;
  }
}

// The reader takes what the stream has, in blocks: lines that cross a block, lines longer than
// a block (a 300 kB comment, a 200 kB ignored field), CRLF split between two reads and a last
// line without a newline all come out as with a stream that gives one byte at a time.
TEST(CsvSampleReader, ReadsTheSameLinesWhateverPiecesTheInputComesIn) {
  std::ostringstream text;
  text << "\xEF\xBB\xBF# a "
          "comment\r\ntime_s,gyro_x,gyro_y,gyro_z,note,acc_x,acc_y,acc_z,counter\r\n";
  for (int k = 0; k < 6000; ++k) {
    if (k == 1000)
      text << "# " << std::string(300000, 'c') << "\n";
    if (k % 997 == 0)
      text << "   \t\r\n";
    text << k * 0.005 << "," << 0.001 * k << ",-2.5e-3, +7 ,";
    text << (k == 2000 ? std::string(200000, 'n') : std::string("x")) << ",0.1,9.81," << -0.25 * k
         << "," << k << (k % 3 == 0 ? "\r\n" : "\n");
  }
  text << "30.0,1,2,3,last,4,5,6,6000";  // no newline at the end
  const Read one = read_pieces(text.str(), {1});
  ASSERT_EQ(one.samples.size(), 6001u);
  EXPECT_EQ(one.samples[6000].counter, 6000u);
  EXPECT_EQ(one.samples[2].gyro.z(), 7.0);
  EXPECT_EQ(one.samples[2].gyro.y(), -2.5e-3);
  expect_same(one, read_pieces(text.str(), {4096}));
  expect_same(one, read_pieces(text.str(), {65536}));
  expect_same(one, read_pieces(text.str(), {1000000}));
  expect_same(one, read_pieces(text.str(), {3, 70001, 1, 65535, 2, 131072, 17}));
  std::istringstream in(text.str());
  expect_same(one, read_stream(in));
}

TEST(CsvSampleReader, AReadErrorIsAnInputErrorAtTheLineItStopsIn) {
  const std::string text = kHeader + "0,1,2,3,4,5,6\n0.005,1,2,3,4,5,6\n0.01,1,2,3,4,5,6\n";
  PiecesBuf buf(text, {7}, kHeader.size() + 20);
  std::istream in(&buf);
  CsvSampleReader r(in, "walk.csv");
  est::RawSample x;
  ASSERT_TRUE(r.next(x));
  try {
    r.next(x);
    ADD_FAILURE() << "no error";
  } catch (const proto::InputError& e) {
    EXPECT_STREQ(e.what(), "walk.csv:3: read error");
  }
}

// Numbers are read as std::from_chars reads them (after the blanks around them and a leading
// '+'), to the bit, and what it does not take is an error: 120,000 random fields in the forms
// a logger writes and in forms it does not (many digits, exponents, signs, blanks, inf and
// nan, hexadecimal, stray characters).
TEST(CsvSampleReader, NumbersAreReadExactlyAsFromCharsReadsThem) {
  std::mt19937_64 rng(20261218);
  const auto pick = [&](std::size_t n) { return static_cast<std::size_t>(rng() % n); };
  const auto digits = [&](std::size_t n) {
    std::string d;
    for (std::size_t k = 0; k < n; ++k)
      d += static_cast<char>('0' + pick(10));
    return d;
  };
  const char* const signs[] = {"", "", "", "-", "-", "+", "+-", "--", "-+"};
  const char* const blanks[] = {"", "", "", " ", "\t", "  "};
  const char* const specials[] = {"inf",
                                  "-inf",
                                  "nan",
                                  "-nan",
                                  "infinity",
                                  "NaN",
                                  "0x1p3",
                                  "1e",
                                  "1e+",
                                  ".",
                                  "-.",
                                  "e5",
                                  "1.5.2",
                                  "1,5",
                                  "12a",
                                  "a12",
                                  "9007199254740992",
                                  "9007199254740993",
                                  "-9007199254740993",
                                  "1e22",
                                  "1e23",
                                  "123456789012345678",
                                  "1234567890123456789012",
                                  "0e999",
                                  "1e-400",
                                  "1e400",
                                  "-0",
                                  "-0.0e-5",
                                  "4.9e-324",
                                  "2.5E+3"};
  std::vector<std::string> fields;
  for (const char* s : specials)
    fields.emplace_back(s);
  while (fields.size() < 120000) {
    std::string f = signs[pick(std::size(signs))];
    const std::size_t form = pick(10);
    const std::size_t n_int = form < 7 ? pick(8) : pick(26);
    const std::size_t n_frac = form < 7 ? pick(10) : pick(26);
    f += digits(n_int);
    if (pick(4) != 0)
      f += "." + digits(n_frac);
    if (pick(5) == 0) {
      f += pick(2) == 0 ? "e" : "E";
      f += signs[pick(6)];
      f += digits(pick(4));
    }
    if (pick(40) == 0)
      f.insert(pick(f.size() + 1), 1, "x.e-+ "[pick(6)]);
    fields.push_back(std::string(blanks[pick(std::size(blanks))]) + f +
                     blanks[pick(std::size(blanks))]);
  }
  std::size_t accepted = 0, rejected = 0;
  std::ostringstream good;
  good << kHeader;
  std::vector<double> expected;
  for (const std::string& f : fields) {
    std::string_view t = f;
    while (!t.empty() && (t.front() == ' ' || t.front() == '\t'))
      t.remove_prefix(1);
    while (!t.empty() && (t.back() == ' ' || t.back() == '\t'))
      t.remove_suffix(1);
    const bool empty = t.empty();
    if (!t.empty() && t.front() == '+')
      t.remove_prefix(1);
    double x = 0.0;
    const auto r = std::from_chars(t.data(), t.data() + t.size(), x);
    if (!empty && r.ec == std::errc() && r.ptr == t.data() + t.size()) {
      good << expected.size() * 0.005 << "," << f << ",0,0,0,0,0\n";
      expected.push_back(x);
      ++accepted;
      continue;
    }
    ++rejected;
    if (rejected % 7 != 0 && rejected > 40)
      continue;  // every special, then one in seven: each needs a reader of its own
    std::istringstream in(kHeader + "0," + f + ",0,0,0,0,0\n");
    CsvSampleReader reader(in, "walk.csv");
    est::RawSample s;
    EXPECT_THROW(reader.next(s), proto::InputError) << "'" << f << "'";
  }
  const std::vector<est::RawSample> v = read_all(good.str());
  ASSERT_EQ(v.size(), expected.size());
  std::size_t differ = 0;
  for (std::size_t k = 0; k < v.size(); ++k) {
    const double a = v[k].gyro.x(), b = expected[k];
    if (std::memcmp(&a, &b, sizeof a) != 0 && !(std::isnan(a) && std::isnan(b)) && ++differ < 10)
      ADD_FAILURE() << "field " << k << ": " << a << " read, " << b << " by from_chars";
  }
  EXPECT_EQ(differ, 0u);
  EXPECT_GT(accepted, 60000u);
  EXPECT_GT(rejected, 3000u);
}

}  // namespace
}  // namespace gaitd::drivers
