// gaitd-calibrate as a process: a simulated calibration session (the paper's thermal sensor
// model) as CSV files and candump logs in, a calibration file out, read back with proto's
// loader and compared with the model's true bias and scale at each temperature; then the
// estimator (gaitd-offline) on a simulated walk between the points, with the recovered table
// and with the true one. And the exit code and message for bad input.
#include <gmock/gmock.h>
#include <gtest/gtest.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <sstream>
#include <string>
#include <vector>

#include "gaitd/estimator/simulation.hpp"
#include "gaitd/proto/calibration_file.hpp"
#include "tool_test.hpp"

namespace {

namespace fs = std::filesystem;
namespace sim = gaitd::est::sim;
using ::testing::HasSubstr;

constexpr double kVoltsPerCount = 1e-4;  // drivers::kVoltsPerCount: the simulated ADC step

using Result = gaitd::test::ToolResult;
using gaitd::test::lines_of;
using gaitd::test::slurp;

class GaitdCalibrate : public gaitd::test::ToolTest {
 protected:
  GaitdCalibrate() : ToolTest("gaitd_calibrate") {}

  std::string q(const std::string& name) const { return "'" + file(name).string() + "'"; }

  Result run(const char* exe, const std::string& args) const {
    return run_shell(std::string("cd '") + dir_.string() + "' && '" + exe + "' " + args);
  }
  Result calibrate(const std::string& args) const { return run(GAITD_CALIBRATE_EXE, args); }
  Result offline(const std::string& args) const { return run(GAITD_OFFLINE_EXE, args); }
};

constexpr const char* kRotations = "--rotation z:360 --rotation x:360 --rotation y:360";

// Recovered against true at every point, printed as a table; tolerances from the noise of
// the IMU class and the samples used (as tests/estimator/test_calibration_fit.cpp states them):
// gyro bias 5 k_g σ_g / √N; accel bias 6 k_a σ_a / √(N / n_o) and accel scale the same
// relative to the gain; gyro scale 5 σ_θ / 360° with σ_θ = σ_g √(3 s · 5 ms + (3 s)² / 500).
// unit: raw units per volt (1 for the CSV's volts, 1 / kVoltsPerCount for counts).
void compare_with_truth(const fs::path& cal_file, sim::ImuQuality quality, double unit,
                        const std::string& label) {
  gaitd::proto::CalibrationMeta meta;
  const auto table = gaitd::proto::load_calibration_file(cal_file, &meta);
  const sim::SensorModel model(sim::SensorModelSettings::quality(quality));
  const auto& ms = model.settings();
  ASSERT_EQ(meta.fit.size(), table.points().size());
  std::printf("%s (%s IMU): recovered against true, per temperature\n", label.c_str(),
              sim::quality_name(quality));
  std::printf(
      "  T degC | gyro bias deg/s    | gyro scale mV/(deg/s) | accel bias mg      | "
      "accel scale mV/g    | worst error: gyro bias, gyro scale, accel bias, accel scale\n");
  std::printf(
      "         | recovered   true   | recovered   true      | recovered   true   | "
      "recovered  true     |\n");
  for (std::size_t i = 0; i < table.points().size(); ++i) {
    const auto& p = table.points()[i];
    const auto& fit = meta.fit[i];
    const double t = p.temp_c;
    const auto truth = model.true_point(t);
    const double kg = model.gyro_scale_v_per_dps(t), ka = model.accel_scale_v_per_g(t);
    // In the model's units: °/s, V per °/s, g, V per g (axis x shown; the errors are the worst
    // over every element).
    const double gb = p.gyro_bias.x() / unit / kg, gb_t = truth.gyro_bias.x() / kg;
    const double gs = p.gyro_scale(0, 0) / unit * sim::kDeg, gs_t = kg;
    const double ab = p.accel_bias.x() / unit / ka, ab_t = truth.accel_bias.x() / ka;
    const double as = p.accel_scale(0, 0) / unit * 9.81, as_t = ka;
    const double e_gb = (p.gyro_bias / unit - truth.gyro_bias).cwiseAbs().maxCoeff() / kg;
    const double e_gs =
        (p.gyro_scale / unit - truth.gyro_scale).cwiseAbs().maxCoeff() / truth.gyro_scale(0, 0);
    const double e_ab = (p.accel_bias / unit - truth.accel_bias).cwiseAbs().maxCoeff() / ka;
    const double e_as =
        (p.accel_scale / unit - truth.accel_scale).cwiseAbs().maxCoeff() / truth.accel_scale(0, 0);
    std::printf(
        "  %6.2f | %+8.4f %+8.4f | %8.5f %8.5f     | %+7.3f %+7.3f    | %7.4f %7.4f    | "
        "%.4f deg/s, %.3f %%, %.3f mg, %.3f %%\n",
        t, gb, gb_t, gs * 1e3, gs_t * 1e3, ab * 1e3, ab_t * 1e3, as * 1e3, as_t * 1e3, e_gb,
        e_gs * 100, e_ab * 1e3, e_as * 100);
    const double n = static_cast<double>(fit.still_samples);
    const double n_o = n / static_cast<double>(fit.orientations);
    const double sigma_theta = ms.sigma_g_dps * std::sqrt(3.0 * 0.005 + 9.0 / 500.0);
    EXPECT_EQ(fit.orientations, 10u);
    EXPECT_EQ(fit.rotations, 3u);
    EXPECT_LT(e_gb, 5 * ms.sigma_g_dps / std::sqrt(n)) << t;
    EXPECT_LT(e_ab, 6 * 1e-3 * ms.sigma_a_mg / std::sqrt(n_o)) << t;
    EXPECT_LT(e_as, 6 * 1e-3 * ms.sigma_a_mg / std::sqrt(n_o)) << t;
    EXPECT_LT(e_gs, 5 * sigma_theta / 360.0) << t;
  }
}

struct StrideStats {
  std::size_t strides = 0, valid = 0;
  double mean_abs_err_m = 0.0;  // mean |length − 1.10 m| over the valid strides
  double max_abs_err_m = 0.0;
};

StrideStats stride_stats(const std::string& jsonl) {
  StrideStats s;
  for (const std::string& l : lines_of(jsonl)) {
    const auto j = nlohmann::json::parse(l);
    ++s.strides;
    if (!j["valid"].get<bool>())
      continue;
    ++s.valid;
    const double e = std::abs(j["length_m"].get<double>() - 1.10);
    s.mean_abs_err_m += e;
    s.max_abs_err_m = std::max(s.max_abs_err_m, e);
  }
  if (s.valid > 0)
    s.mean_abs_err_m /= static_cast<double>(s.valid);
  return s;
}

TEST_F(GaitdCalibrate, RecoversTheModelAndTheEstimatorReachesTheTrueTablesAccuracy) {
  // The session: five temperatures, fair IMU (2.5 °/s, 5 mg), CSV and candump logs.
  const Result s = calibrate("--simulate sim --sim-quality fair --seed 5 --sim-candump");
  ASSERT_EQ(s.exit_code, 0) << s.err;
  EXPECT_THAT(s.out, HasSubstr("--rotation z:360 --rotation x:360 --rotation y:360"));
  std::string csvs;
  for (const char* t : {"15", "20", "25", "30", "35"})
    csvs += " sim/calibration-" + std::string(t) + "C.csv";
  const Result c = calibrate(csvs + " " + kRotations +
                             " -o cal.json --plot cal.svg --sensor 'sim unit' "
                             "--ranges-gyro-dps 819 --ranges-accel-g 32");
  ASSERT_EQ(c.exit_code, 0) << c.err;
  std::printf("%s", c.out.c_str());
  EXPECT_THAT(c.out, HasSubstr("5 temperature points from 5 recordings (65 still periods, 15 "
                               "known rotations, 15 used)"));
  EXPECT_EQ(lines_of(c.out).size(), 7u);
  gaitd::proto::CalibrationMeta meta;
  gaitd::proto::load_calibration_file(file("cal.json"), &meta);
  EXPECT_EQ(meta.sensor, "sim unit");
  ASSERT_TRUE(meta.ranges);
  EXPECT_EQ(meta.ranges->gyro_dps, 819.0);
  EXPECT_EQ(meta.ranges->accel_g, 32.0);
  compare_with_truth(file("cal.json"), sim::ImuQuality::kFair, 1.0, "gaitd-calibrate on CSV");
  const std::string svg = slurp(file("cal.svg"));
  EXPECT_THAT(svg, HasSubstr("<svg xmlns='http://www.w3.org/2000/svg'"));
  EXPECT_EQ(std::count(svg.begin(), svg.end(), '\n') > 20, true);
  EXPECT_EQ(lines_of(svg).back(), "</svg>");

  // The same session through gaitd's native CAN protocol (counts), three temperatures.
  const Result can = calibrate(
      "--candump sim/calibration-15C.log --candump sim/calibration-25C.log --candump "
      "sim/calibration-35C.log --node 0 --rotation z:360,x:360,y:360 -o cal-can.json");
  ASSERT_EQ(can.exit_code, 0) << can.err;
  compare_with_truth(file("cal-can.json"), sim::ImuQuality::kFair, 1.0 / kVoltsPerCount,
                     "gaitd-calibrate on candump logs (counts)");

  // The estimator on a walk at 27.5 °C (between the points), with both tables.
  const Result walk = offline(
      "--simulate --sim-quality fair --seed 3 --sim-temp 27.5 --sim-calibration-temps "
      "15,20,25,30,35 --sim-write-sensor walk.csv --sim-write-calibration true.json");
  ASSERT_EQ(walk.exit_code, 0) << walk.err;
  const Result with_true = offline("--input walk.csv --calibration true.json");
  const Result with_fit = offline("--input walk.csv --calibration cal.json");
  ASSERT_EQ(with_true.exit_code, 0) << with_true.err;
  ASSERT_EQ(with_fit.exit_code, 0) << with_fit.err;
  const StrideStats st = stride_stats(with_true.out);
  const StrideStats sf = stride_stats(with_fit.out);
  std::printf(
      "estimator, fair IMU walk at 27.5 degC (true stride 1.10 m):\n"
      "  table      strides valid  mean |L - 1.10| cm  max cm\n"
      "  true       %7zu %5zu  %18.3f  %6.3f\n"
      "  recovered  %7zu %5zu  %18.3f  %6.3f\n",
      st.strides, st.valid, st.mean_abs_err_m * 100, st.max_abs_err_m * 100, sf.strides, sf.valid,
      sf.mean_abs_err_m * 100, sf.max_abs_err_m * 100);
  ASSERT_GE(st.valid, 20u);
  EXPECT_EQ(sf.valid, st.valid);
  EXPECT_EQ(sf.strides, st.strides);
  // The recovered table is as good as the true one: within 0.5 cm on the mean, 1 cm worst.
  EXPECT_LT(sf.mean_abs_err_m, st.mean_abs_err_m + 0.005);
  EXPECT_LT(sf.max_abs_err_m, st.max_abs_err_m + 0.01);
}

TEST_F(GaitdCalibrate, SlowlyWarmingRecording) {
  const Result s =
      calibrate("--simulate sim --sim-warming --sim-temps 20,25 --sim-rate 100 --seed 2");
  ASSERT_EQ(s.exit_code, 0) << s.err;
  EXPECT_THAT(s.out, HasSubstr("--temps 20,25 --temp-tolerance 0.25"));
  const Result c = calibrate(
      "sim/calibration-warming.csv --rotation z:360,x:360,y:360 --temps "
      "20,22.5,25 --temp-tolerance 0.25 -o cal.json");
  ASSERT_EQ(c.exit_code, 0) << c.err;
  std::printf("%s", c.out.c_str());
  EXPECT_THAT(c.out, HasSubstr("3 temperature points from 1 recordings"));
  EXPECT_THAT(c.err, HasSubstr("note: "));
}

TEST_F(GaitdCalibrate, BadInputSaysWhatIsMissing) {
  ASSERT_EQ(calibrate("--simulate sim --sim-temps 25 --seed 4").exit_code, 0);
  const std::string rec = "sim/calibration-25C.csv";
  // A copy cut after the first two orientations (z up, x up: 17.5 s at 200 Hz + 3 comment and
  // header lines); one without temp_c.
  {
    const auto lines = lines_of(slurp(file(rec)));
    std::ofstream cut(file("cut.csv"));
    std::ofstream no_temp(file("no-temp.csv"));
    for (std::size_t i = 0; i < lines.size(); ++i) {
      if (i < 3 + 3500)
        cut << lines[i] << '\n';
      if (i >= 2)
        no_temp << lines[i].substr(0, lines[i].rfind(',', lines[i].rfind(',') - 1)) << '\n';
    }
  }
  ASSERT_EQ(offline("--simulate --sim-duration 10 --sim-write-sensor walk.csv").exit_code, 0);

  struct Case {
    std::string args;
    std::string message;
  };
  const std::vector<Case> cases = {
      {"-o cal.json", "no recordings: give CSV files (with a temp_c column) or --candump LOG"},
      {rec + " " + kRotations, "no output file: give -o FILE for the calibration file"},
      {rec + " -o cal.json",
       "no known rotations: give --rotation AXIS:DEG for each rotation of the procedure"},
      {rec + " --rotation q:90 -o cal.json", "--rotation 'q:90': expected AXIS:DEG"},
      {"cut.csv --rotation z:360,x:360 -o cal.json",
       "point at 25.0 °C: found 2 distinct orientations, need at least 6 (the unit held still "
       "with each axis up and with each axis down: ±x, ±y, ±z)"},
      {"walk.csv --gyro-scale 0.004 -o cal.json",
       "no still periods: the unit is never held still for 1.00 s (the longest still stretch "
       "is 0."},
      {rec + " " + kRotations + " --temps 25,40 -o cal.json",
       "requested temperature 40.0 °C: no still periods within ±1.00 °C (the still periods "
       "cover 25.0 to 25.0 °C)"},
      {rec + " --rotation z:360,x:360 -o cal.json",
       "found 3 known rotations (motions that start and end in the same orientation), which is "
       "not a multiple of the 2 rotations given"},
      {rec + " --rotation x:360,y:360,z:360 -o cal.json",
       "known rotation 1 (sim/calibration-25C.csv at "},
      {"no-temp.csv " + std::string(kRotations) + " -o cal.json",
       "no-temp.csv: no temp_c column: the calibration needs the temperature"},
      {"missing.csv " + std::string(kRotations) + " -o cal.json", "missing.csv"},
      {"--candump " + rec + " --rotation z:360 -o cal.json", rec + ":"},
      {"--simulate x " + rec, "--simulate writes recordings: give no input files with it"},
  };
  for (const Case& k : cases) {
    const Result r = calibrate(k.args);
    EXPECT_EQ(r.exit_code, 2) << k.args;
    EXPECT_THAT(r.err, HasSubstr("gaitd-calibrate: error: " + k.message)) << k.args;
    EXPECT_EQ(lines_of(r.err).size(), 1u) << k.args << '\n' << r.err;
    EXPECT_FALSE(fs::exists(file("cal.json"))) << k.args;
  }
}

}  // namespace
