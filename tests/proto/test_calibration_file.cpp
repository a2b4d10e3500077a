// The calibration file (proto/calibration-file.md): round trip, the two scale forms, and one
// error message per kind of mistake, each naming the key path or the line.
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <stdexcept>
#include <string>

#include "gaitd/proto/calibration_file.hpp"

namespace gaitd::proto {
namespace {

using ::testing::AllOf;
using ::testing::HasSubstr;
using ::testing::Not;
using ::testing::StartsWith;

// A minimal valid document with `points` spliced in.
std::string doc(const std::string& points) {
  return R"({"format": "gaitd-calibration", "version": 1, "points": )" + points + "}";
}

const std::string kPoint =
    R"({"temp_c": 25, "gyro": {"scale": [1, 2, 3], "bias": [0.1, 0.2, 0.3]},
        "accel": {"scale": [1, 1, 1], "bias": [0, 0, 0]}})";

// The message of the ConfigError that parsing `text` throws (fails the test if none).
std::string error_of(const std::string& text, const std::string& source = "cal.json") {
  try {
    parse_calibration_json(text, source);
  } catch (const ConfigError& e) {
    return e.what();
  }
  ADD_FAILURE() << "no ConfigError for: " << text;
  return {};
}

est::CalibrationTable awkward_table() {
  est::CalibrationPoint cold;
  cold.temp_c = -5.125;
  cold.gyro_scale << 0.2291831180523293, 1e-3, -2e-4, 1.0 / 3.0, 0.23, 5e-300, 0, 0, 0.229;
  cold.gyro_bias = {-0.0123, 1.0 / 7.0, 2.5e-9};
  cold.accel_scale = Eigen::Vector3d(0.0101, 0.0102, 0.0103).asDiagonal();
  cold.accel_bias = {0.15, -0.15, 1e17};
  est::CalibrationPoint warm = cold;
  warm.temp_c = 35.0;
  warm.gyro_scale(2, 2) = 0.25;
  warm.accel_bias.x() = 0.1 + 0.2;
  est::CalibrationTable t;
  EXPECT_EQ(t.set_points({warm, cold}), "");
  return t;
}

TEST(CalibrationFile, RoundTripIsExact) {
  const est::CalibrationTable table = awkward_table();
  CalibrationMeta meta;
  meta.sensor = "left foot";
  meta.description = "bench, 2024-05-02";
  meta.gyro_unit_note = "V";
  meta.accel_unit_note = "V \"raw\"";
  const std::string text = write_calibration_json(table, meta);
  CalibrationMeta back_meta;
  const est::CalibrationTable back = parse_calibration_json(text, "rt.json", &back_meta);
  ASSERT_EQ(back.points().size(), 2u);
  for (std::size_t i = 0; i < 2; ++i) {
    const auto& a = table.points()[i];
    const auto& b = back.points()[i];
    EXPECT_EQ(a.temp_c, b.temp_c);
    EXPECT_EQ(a.gyro_scale, b.gyro_scale) << i;  // bit for bit
    EXPECT_EQ(a.gyro_bias, b.gyro_bias);
    EXPECT_EQ(a.accel_scale, b.accel_scale);
    EXPECT_EQ(a.accel_bias, b.accel_bias);
  }
  EXPECT_EQ(back_meta.sensor, "left foot");
  EXPECT_EQ(back_meta.description, "bench, 2024-05-02");
  EXPECT_EQ(back_meta.gyro_unit_note, "V");
  EXPECT_EQ(back_meta.accel_unit_note, "V \"raw\"");
  EXPECT_EQ(write_calibration_json(back, back_meta), text);
}

TEST(CalibrationFile, WriterUsesTheDiagonalFormWhenItCan) {
  const std::string text = write_calibration_json(awkward_table());
  EXPECT_THAT(text, HasSubstr("\"accel\": {\"scale\": [0.0101, 0.0102, 0.0103]"));
  EXPECT_THAT(text, HasSubstr("\"gyro\": {\"scale\": [[0.2291831180523293, 0.001, -0.0002]"));
  EXPECT_THAT(text, Not(HasSubstr("sensor")));  // empty free text is left out
}

TEST(CalibrationFile, DiagonalAndMatrixFormsAgree) {
  const est::CalibrationTable diag = parse_calibration_json(doc("[" + kPoint + "]"), "d.json");
  const est::CalibrationTable full = parse_calibration_json(
      doc(R"([{"temp_c": 25, "gyro": {"scale": [[1, 0, 0], [0, 2, 0], [0, 0, 3]],
                                     "bias": [0.1, 0.2, 0.3]},
               "accel": {"scale": [[1, 0, 0], [0, 1, 0], [0, 0, 1]], "bias": [0, 0, 0]}}])"),
      "m.json");
  EXPECT_EQ(diag.points()[0].gyro_scale, full.points()[0].gyro_scale);
  EXPECT_EQ(diag.points()[0].gyro_scale, Eigen::Vector3d(1, 2, 3).asDiagonal().toDenseMatrix());
  EXPECT_EQ(diag.points()[0].gyro_bias, Eigen::Vector3d(0.1, 0.2, 0.3));
}

TEST(CalibrationFile, MatrixRowsAreRows) {
  const est::CalibrationTable t = parse_calibration_json(
      doc(R"([{"temp_c": 20, "gyro": {"scale": [[1, 2, 0], [0, 1, 0], [0, 0, 1]], "bias": [0, 0, 0]},
               "accel": {"scale": [1, 1, 1], "bias": [0, 0, 0]}}])"),
      "r.json");
  EXPECT_EQ(t.points()[0].gyro_scale(0, 1), 2.0);
  EXPECT_EQ(t.points()[0].gyro_scale(1, 0), 0.0);
}

TEST(CalibrationFile, PointsAreSortedByTemperature) {
  std::string p30 = kPoint;
  p30.replace(p30.find("25"), 2, "30");
  const est::CalibrationTable t = parse_calibration_json(doc("[" + p30 + "," + kPoint + "]"), "s");
  EXPECT_EQ(t.min_temp_c(), 25.0);
  EXPECT_EQ(t.max_temp_c(), 30.0);
}

TEST(CalibrationFile, ErrorsNameTheKeyPath) {
  const std::string bad_scale =
      R"({"temp_c": 30, "gyro": {"scale": [1, 2], "bias": [0, 0, 0]},
          "accel": {"scale": [1, 1, 1], "bias": [0, 0, 0]}})";
  std::string p30 = kPoint, p35 = kPoint;
  p30.replace(p30.find("25"), 2, "30");
  p35.replace(p35.find("25"), 2, "35");
  EXPECT_EQ(error_of(doc("[" + kPoint + "," + p35 + "," + bad_scale + "]")),
            "cal.json: points[2].gyro.scale: expected 3 numbers or a 3×3 array");
  EXPECT_EQ(
      error_of(doc(R"([{"temp_c": 25, "gyro": {"scale": [[1,0,0],[0,1,0],[0,1]], "bias": [0,0,0]},
                              "accel": {"scale": [1,1,1], "bias": [0,0,0]}}])")),
      "cal.json: points[0].gyro.scale: expected 3 numbers or a 3×3 array");
  EXPECT_EQ(error_of(doc(R"([{"temp_c": 25, "gyro": {"scale": [1,1,1], "bias": [0,0,0]},
                              "accel": {"scale": [1,1,1], "bias": [0,"x",0]}}])")),
            R"(cal.json: points[0].accel.bias: expected 3 numbers, found [0,"x",0])");
  EXPECT_EQ(error_of(doc(R"([{"temp_c": "warm", "gyro": {"scale": [1,1,1], "bias": [0,0,0]},
                              "accel": {"scale": [1,1,1], "bias": [0,0,0]}}])")),
            R"(cal.json: points[0].temp_c: expected a number, found "warm")");
  EXPECT_EQ(error_of(doc(R"([{"temp_c": 25, "accel": {"scale": [1,1,1], "bias": [0,0,0]}}])")),
            "cal.json: points[0].gyro: missing");
  EXPECT_EQ(error_of(doc(R"([{"temp_c": 25, "gyro": {"scale": [1,1,1]},
                              "accel": {"scale": [1,1,1], "bias": [0,0,0]}}])")),
            "cal.json: points[0].gyro.bias: missing");
  EXPECT_THAT(
      error_of(doc(R"([{"temp_c": 25, "gyro": {"scale": [1,1,1], "bias": [0,0,0], "biass": 1},
                                "accel": {"scale": [1,1,1], "bias": [0,0,0]}}])")),
      StartsWith("cal.json: points[0].gyro.biass: unknown key"));
  EXPECT_EQ(error_of(doc("[" + kPoint + ", 7]")),
            "cal.json: points[1]: expected an object with temp_c, gyro and accel");
  EXPECT_EQ(error_of(doc("[]")), "cal.json: points: expected at least one temperature point");
  EXPECT_EQ(error_of(doc("{}")), "cal.json: points: expected an array of temperature points");
}

TEST(CalibrationFile, ErrorsInTheHeader) {
  const std::string points = R"(, "points": [)" + kPoint + "]}";
  EXPECT_EQ(error_of("[1, 2]"), "cal.json: expected a JSON object at the top level");
  EXPECT_THAT(error_of(R"({"version": 1)" + points), StartsWith("cal.json: format: missing"));
  EXPECT_EQ(error_of(R"({"format": "gaitd-cal", "version": 1)" + points),
            R"(cal.json: format: expected "gaitd-calibration", found "gaitd-cal")");
  EXPECT_EQ(error_of(R"({"format": "gaitd-calibration", "version": 3)" + points),
            "cal.json: version: version 3 is not supported (this gaitd reads versions 1 to 2)");
  EXPECT_EQ(error_of(R"({"format": "gaitd-calibration", "version": 0)" + points),
            "cal.json: version: version 0 is not supported (this gaitd reads versions 1 to 2)");
  EXPECT_EQ(error_of(R"({"format": "gaitd-calibration", "version": -1)" + points),
            "cal.json: version: version -1 is not supported (this gaitd reads versions 1 to 2)");
  EXPECT_EQ(error_of(R"({"format": "gaitd-calibration", "version": "1")" + points),
            R"(cal.json: version: expected an integer, found "1")");
  EXPECT_EQ(error_of(R"({"format": "gaitd-calibration", "version": 1, "sensor": 3)" + points),
            "cal.json: sensor: expected a string, found 3");
  EXPECT_THAT(error_of(R"({"format": "gaitd-calibration", "version": 1, "sensors": "a")" + points),
              StartsWith("cal.json: sensors: unknown key (expected format, version, sensor"));
}

TEST(CalibrationFile, SemanticErrorsUseTheTablesWords) {
  EXPECT_THAT(error_of(doc("[" + kPoint + "," + kPoint + "]")),
              StartsWith("cal.json: points: two points at the same temperature 25"));
  EXPECT_THAT(error_of(doc(R"([{"temp_c": 25, "gyro": {"scale": [1, 0, 1], "bias": [0,0,0]},
                                "accel": {"scale": [1,1,1], "bias": [0,0,0]}}])")),
              AllOf(StartsWith("cal.json: points: "), HasSubstr("gyro scale matrix is singular")));
}

TEST(CalibrationFile, SyntaxErrorNamesTheLine) {
  const std::string text =
      "{\n"
      "  \"format\": \"gaitd-calibration\",\n"
      "  \"version\": 1,\n"
      "  \"points\": [1, 2,, 3]\n"
      "}\n";
  try {
    parse_calibration_json(text, "cal.json");
    FAIL() << "no error";
  } catch (const ConfigError& e) {
    EXPECT_EQ(e.line(), 4u);
    EXPECT_EQ(e.file(), "cal.json");
    EXPECT_THAT(e.what(), StartsWith("cal.json:4: JSON syntax error: syntax error"));
  }
  EXPECT_THAT(error_of("{\n\"format\": \"gaitd-calibration\",\n"),
              StartsWith("cal.json:3: JSON syntax error"));
  EXPECT_THAT(error_of(""), StartsWith("cal.json:1: JSON syntax error"));
}

// The file's own text quoted in a message stays on one line: a key with a "\n" escape.
TEST(CalibrationFile, MessagesStayOnOneLine) {
  try {
    (void)parse_calibration_json(
        "{\"format\": \"gaitd-calibration\", \"version\": 1, "
        "\"a\\nb\": 1, \"points\": []}",
        "cal.json");
    ADD_FAILURE();
  } catch (const ConfigError& e) {
    const std::string what = e.what();
    EXPECT_EQ(what.find('\n'), std::string::npos) << what;
    EXPECT_NE(what.find("a\\nb"), std::string::npos) << what;
  }
}

// A device or a directory named as a calibration file is refused before it is read (reading
// /dev/zero would never end).
TEST(CalibrationFile, ANonRegularFileIsRefused) {
  for (const char* path : {"/dev/zero", "/tmp"}) {
    try {
      (void)load_calibration_file(path);
      ADD_FAILURE() << path;
    } catch (const ConfigError& e) {
      EXPECT_EQ(std::string(e.what()),
                std::string(path) + ": not a regular file: cannot be the calibration file");
    }
  }
}

TEST(CalibrationFile, LoadAndSaveFiles) {
  const auto dir =
      std::filesystem::temp_directory_path() /
      ("gaitd_test_cal_" + std::to_string(::testing::UnitTest::GetInstance()->random_seed()));
  std::filesystem::create_directories(dir);
  const auto path = dir / "imu.json";
  CalibrationMeta imu;
  imu.sensor = "imu";
  save_calibration_file(path, awkward_table(), imu);
  CalibrationMeta meta;
  const est::CalibrationTable t = load_calibration_file(path, &meta);
  EXPECT_EQ(meta.sensor, "imu");
  EXPECT_EQ(t.points().size(), 2u);

  std::ofstream(path) << doc("[]");
  try {
    load_calibration_file(path);
    FAIL() << "no error";
  } catch (const ConfigError& e) {
    EXPECT_EQ(std::string(e.what()),
              path.string() + ": points: expected at least one temperature point");
  }
  try {
    load_calibration_file(dir / "missing.json");
    FAIL() << "no error";
  } catch (const ConfigError& e) {
    EXPECT_THAT(e.what(), HasSubstr("missing.json: cannot open"));
  }
  std::filesystem::remove_all(dir);
}

// ---- version 2: ranges and per-point fit ----

std::string doc2(const std::string& extra, const std::string& points) {
  return R"({"format": "gaitd-calibration", "version": 2)" + extra + R"(, "points": )" + points +
         "}";
}

const std::string kFit =
    R"({"orientations": 6, "still_samples": 1200, "rotations": 3, "accel_rms_mps2": 0.002,
        "gyro_still_rms_radps": 0.0004, "gyro_rotation_rms_rad": 0.003, "temp_spread_c": 0.5})";

// kPoint at temperature t, with `fit` (a JSON object) when not empty.
std::string point_at(const std::string& t, const std::string& fit = "") {
  std::string p = kPoint;
  p.replace(p.find("25"), 2, t);
  if (!fit.empty())
    p.insert(p.rfind('}'), ", \"fit\": " + fit);
  return p;
}

CalibrationPointFit fit_of(std::size_t n, double x) {
  CalibrationPointFit f;
  f.orientations = n;
  f.still_samples = 100 * n + 7;
  f.rotations = n % 4;
  f.accel_rms_mps2 = x;
  f.gyro_still_rms_radps = x / 3.0;
  f.gyro_rotation_rms_rad = 0.0;
  f.temp_spread_c = 0.1 + 0.2;
  return f;
}

// A file without ranges and fit is written exactly as version-1 writers wrote it.
TEST(CalibrationFileV2, WithoutNewKeysTheWriterWritesVersion1Unchanged) {
  const est::CalibrationTable t = parse_calibration_json(doc("[" + kPoint + "]"), "v1.json");
  CalibrationMeta meta;
  meta.sensor = "imu";
  EXPECT_EQ(write_calibration_json(t, meta),
            "{\n"
            "  \"format\": \"gaitd-calibration\",\n"
            "  \"version\": 1,\n"
            "  \"sensor\": \"imu\",\n"
            "  \"points\": [\n"
            "    {\n"
            "      \"temp_c\": 25.0,\n"
            "      \"gyro\": {\"scale\": [1.0, 2.0, 3.0], \"bias\": [0.1, 0.2, 0.3]},\n"
            "      \"accel\": {\"scale\": [1.0, 1.0, 1.0], \"bias\": [0.0, 0.0, 0.0]}\n"
            "    }\n"
            "  ]\n"
            "}\n");
  // A version-1 file reads with no ranges and no fit.
  CalibrationMeta back;
  back.ranges = CalibrationRanges{1.0, 1.0};
  back.fit.resize(1);
  (void)parse_calibration_json(doc("[" + kPoint + "]"), "v1.json", &back);
  EXPECT_FALSE(back.ranges.has_value());
  EXPECT_TRUE(back.fit.empty());
}

TEST(CalibrationFileV2, RoundTripIsExact) {
  const est::CalibrationTable table = awkward_table();
  CalibrationMeta meta;
  meta.sensor = "left foot";
  meta.ranges = CalibrationRanges{2000.0, 1.0 / 3.0};
  meta.fit = {fit_of(6, 0.0123456789), fit_of(9, 1e-17)};
  const std::string text = write_calibration_json(table, meta);
  EXPECT_THAT(text, HasSubstr("\"version\": 2,"));
  EXPECT_THAT(text,
              HasSubstr("\"ranges\": {\"gyro_dps\": 2000.0, \"accel_g\": 0.3333333333333333}"));
  EXPECT_THAT(text, HasSubstr("\"orientations\": 6, \"still_samples\": 607, \"rotations\": 2"));
  CalibrationMeta back;
  const est::CalibrationTable t = parse_calibration_json(text, "v2.json", &back);
  EXPECT_EQ(back, meta);  // bit for bit, fit in temperature order
  ASSERT_EQ(t.points().size(), 2u);
  EXPECT_EQ(t.points()[1].gyro_scale, table.points()[1].gyro_scale);
  EXPECT_EQ(write_calibration_json(t, back), text);
}

TEST(CalibrationFileV2, RangesAloneOrFitAloneMakeVersion2) {
  const est::CalibrationTable t = parse_calibration_json(doc("[" + kPoint + "]"), "v1.json");
  CalibrationMeta ranges_only;
  ranges_only.ranges = CalibrationRanges{0.0, 16.0};  // gyro not stated: left out
  const std::string a = write_calibration_json(t, ranges_only);
  EXPECT_THAT(a, HasSubstr("\"version\": 2,\n  \"ranges\": {\"accel_g\": 16.0},\n  \"points\""));
  CalibrationMeta back;
  (void)parse_calibration_json(a, "a.json", &back);
  EXPECT_EQ(back, ranges_only);

  CalibrationMeta empty_ranges;
  empty_ranges.ranges = CalibrationRanges{};
  const std::string b = write_calibration_json(t, empty_ranges);
  EXPECT_THAT(b, HasSubstr("\"ranges\": {},"));
  (void)parse_calibration_json(b, "b.json", &back);
  EXPECT_EQ(back, empty_ranges);

  CalibrationMeta fit_only;
  fit_only.fit = {fit_of(7, 0.5)};
  const std::string c = write_calibration_json(t, fit_only);
  EXPECT_THAT(c, AllOf(HasSubstr("\"version\": 2,"), Not(HasSubstr("ranges"))));
  (void)parse_calibration_json(c, "c.json", &back);
  EXPECT_EQ(back, fit_only);
}

TEST(CalibrationFileV2, FitFollowsItsPointWhenPointsAreSorted) {
  CalibrationMeta meta;
  const est::CalibrationTable t = parse_calibration_json(
      doc2("", "[" + point_at("35", R"({"orientations": 35, "still_samples": 1, "rotations": 0,
          "accel_rms_mps2": 0, "gyro_still_rms_radps": 0, "gyro_rotation_rms_rad": 0,
          "temp_spread_c": 0})") +
                   "," + point_at("15", kFit) + "]"),
      "s.json", &meta);
  ASSERT_EQ(meta.fit.size(), 2u);
  EXPECT_EQ(t.points()[0].temp_c, 15.0);
  EXPECT_EQ(meta.fit[0].orientations, 6u);
  EXPECT_EQ(meta.fit[0].still_samples, 1200u);
  EXPECT_EQ(meta.fit[0].temp_spread_c, 0.5);
  EXPECT_EQ(meta.fit[1].orientations, 35u);
  EXPECT_FALSE(meta.ranges.has_value());
}

TEST(CalibrationFileV2, Version2KeysInAVersion1FileAreErrors) {
  EXPECT_EQ(error_of(R"({"format": "gaitd-calibration", "version": 1, "ranges": {},
                        "points": [)" +
                     kPoint + "]}"),
            "cal.json: ranges: unknown key (expected format, version, sensor, description, "
            "gyro_unit_note, accel_unit_note, points); ranges needs \"version\": 2");
  EXPECT_EQ(error_of(doc("[" + point_at("25", kFit) + "]")),
            "cal.json: points[0].fit: unknown key (expected temp_c, gyro, accel); fit needs "
            "\"version\": 2");
  EXPECT_THAT(error_of(doc2(R"(, "rangez": {})", "[" + kPoint + "]")),
              StartsWith("cal.json: rangez: unknown key (expected format, version, sensor, "
                         "description, gyro_unit_note, accel_unit_note, ranges, points)"));
}

TEST(CalibrationFileV2, RangesErrors) {
  const std::string pts = "[" + kPoint + "]";
  EXPECT_EQ(error_of(doc2(R"(, "ranges": [2000, 16])", pts)),
            "cal.json: ranges: expected an object with gyro_dps and/or accel_g, found [2000,16]");
  EXPECT_EQ(error_of(doc2(R"(, "ranges": {"gyro_dps": 0})", pts)),
            "cal.json: ranges.gyro_dps: expected the full scale in °/s (a number > 0; leave the "
            "key out if not known), found 0");
  EXPECT_EQ(error_of(doc2(R"(, "ranges": {"accel_g": -16})", pts)),
            "cal.json: ranges.accel_g: expected the full scale in g (a number > 0; leave the "
            "key out if not known), found -16");
  EXPECT_EQ(error_of(doc2(R"(, "ranges": {"accel_g": "16g"})", pts)),
            R"(cal.json: ranges.accel_g: expected a number, found "16g")");
  EXPECT_EQ(error_of(doc2(R"(, "ranges": {"gyro": 2000})", pts)),
            "cal.json: ranges.gyro: unknown key (expected gyro_dps, accel_g)");
}

TEST(CalibrationFileV2, FitErrors) {
  const auto fit_error = [](const std::string& fit) {
    return error_of(doc2("", "[" + point_at("25", fit) + "]"));
  };
  const auto with = [](const std::string& key, const std::string& value) {
    std::string f = kFit;
    const std::size_t at = f.find("\"" + key + "\": ") + key.size() + 4;
    f.replace(at, f.find_first_of(",}", at) - at, value);
    return f;
  };
  EXPECT_EQ(fit_error(with("orientations", "-1")),
            "cal.json: points[0].fit.orientations: expected an integer >= 0, found -1");
  EXPECT_EQ(fit_error(with("still_samples", "12.5")),
            "cal.json: points[0].fit.still_samples: expected an integer >= 0, found 12.5");
  EXPECT_EQ(fit_error(with("rotations", "\"3\"")),
            R"(cal.json: points[0].fit.rotations: expected an integer >= 0, found "3")");
  EXPECT_EQ(fit_error(with("accel_rms_mps2", "-0.001")),
            "cal.json: points[0].fit.accel_rms_mps2: expected a number >= 0, found -0.001");
  EXPECT_EQ(fit_error(with("temp_spread_c", "null")),
            "cal.json: points[0].fit.temp_spread_c: expected a number, found null");
  EXPECT_EQ(fit_error(R"({"orientations": 6})"), "cal.json: points[0].fit.still_samples: missing");
  EXPECT_THAT(fit_error("[6]"), StartsWith("cal.json: points[0].fit: expected an object with "
                                           "orientations, still_samples, rotations,"));
  EXPECT_THAT(fit_error(with("rotations", "3, \"rms\": 1")),
              StartsWith("cal.json: points[0].fit.rms: unknown key (expected orientations, "));
  CalibrationMeta meta;  // zero counts and zero residuals are valid
  EXPECT_NO_THROW((void)parse_calibration_json(
      doc2("", "[" + point_at("25", with("still_samples", "0")) + "]"), "z.json", &meta));
  EXPECT_EQ(meta.fit.at(0).still_samples, 0u);
}

TEST(CalibrationFileV2, FitOnEveryPointOrOnNone) {
  EXPECT_EQ(error_of(doc2("", "[" + point_at("15", kFit) + "," + point_at("25") + "]")),
            "cal.json: points[1].fit: missing (points[0] has fit; give fit on every point or on "
            "none)");
  EXPECT_EQ(error_of(doc2("", "[" + point_at("15") + "," + point_at("20") + "," +
                                  point_at("25", kFit) + "]")),
            "cal.json: points[2].fit: given here but not on points[0] (give fit on every point "
            "or on none)");
}

TEST(CalibrationFileV2, WriterRefusesAFitListOfTheWrongLength) {
  CalibrationMeta meta;
  meta.fit = {fit_of(6, 0.1)};
  EXPECT_THROW((void)write_calibration_json(awkward_table(), meta), std::invalid_argument);
}

}  // namespace
}  // namespace gaitd::proto
