#include "offline_options.hpp"

#include <CLI/CLI.hpp>
#include <algorithm>
#include <cctype>
#include <cmath>
#include <cstdio>
#include <cstdlib>

#include "gaitd/proto/errors.hpp"

namespace gaitd::offline {
namespace {

constexpr double kPi = 3.14159265358979323846;
constexpr double kDeg = kPi / 180.0;

// A default for a help text: 4 significant digits.
std::string g(double x) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.4g", x);
  return buf;
}

// A validator without its own words in the help (the type name and text say it all).
CLI::Validator quiet(CLI::Validator v) {
  v.description("");
  return v;
}

// A number in [lo, hi] (lo_open: lo itself excluded), with a short message.
CLI::Validator number_in(double lo, bool lo_open, double hi, std::string words) {
  return CLI::Validator(
      [=](std::string& text) -> std::string {
        char* end = nullptr;
        const double x = std::strtod(text.c_str(), &end);
        const bool ok = end != text.c_str() && *end == '\0' && std::isfinite(x) &&
                        (lo_open ? x > lo : x >= lo) && x <= hi;
        return ok ? std::string() : "'" + text + "' is not " + words;
      },
      "");
}

const CLI::Validator kUnsigned(
    [](std::string& text) -> std::string {
      const bool ok = !text.empty() && text.size() <= 19 &&
                      text.find_first_not_of("0123456789") == std::string::npos;
      return ok ? std::string() : "'" + text + "' is not a whole number >= 0";
    },
    "");
const CLI::Validator kPositive = number_in(0.0, true, HUGE_VAL, "a positive number");
const CLI::Validator kNonNegative = number_in(0.0, false, HUGE_VAL, "a number >= 0");
const CLI::Validator kTemperature =
    number_in(-60.0, false, 150.0, "a temperature from -60 to 150 deg C");

constexpr const char* kDescription =
    "gaitd-offline: stride length and foot orientation from a recorded foot-mounted IMU\n"
    "(gaitd's CSV, an Xsens MT Manager, x-io or gaitmap export, any CSV through --columns,\n"
    "or a candump log of CAN frames; docs/offline-csv.md), or from the simulated walk\n"
    "of Sabatini (2005).\n"
    "Strap-down quaternion integration per stride with SLERP drift correction; one JSON\n"
    "object per stride on --strides, a summary line on stderr.";

constexpr const char* kFooter =
    "Examples:\n"
    "  gaitd-offline --input walk.csv --gyro-unit deg/s --accel-unit g\n"
    "  gaitd-offline --input walk.csv --calibration imu42.json --trajectory traj.csv\n"
    "  gaitd-offline --input 1-1_lf.txt                       (Xsens export, auto-detected)\n"
    "  gaitd-offline --input imu_sample.csv --sensor left_sensor --rate 204.8   (gaitmap)\n"
    "  gaitd-offline --input log.csv --columns \"time=t_ms:ms,gyro_x=GX:deg/s,gyro_y=GY:deg/s,\n"
    "      gyro_z=GZ:deg/s,acc_x=AX:g,acc_y=AY:g,acc_z=AZ:g\"\n"
    "  gaitd-offline --candump walk.log --node 1 --calibration cal-right_foot.json\n"
    "  gaitd-offline --candump x.log --mapping proto/can/xsens-mti600.toml\n"
    "  gaitd-offline --simulate --sim-quality high --sim-temp 35 --sim-calibration-temps 25\n"
    "Exit status: 0 success, 2 a problem with the command line, a configuration file or\n"
    "the input (one line on stderr names the file and line), 1 an internal error.";

constexpr const char* kInput = "Input (a recording: CSV, a lab's export, or a candump log)";
constexpr const char* kOutput = "Output";
constexpr const char* kEstimator = "Estimator";
constexpr const char* kSim = "Simulation (--simulate)";

// Holds the CLI11 application and the values that need converting after the parse.
class Parser {
 public:
  Parser() : app_(kDescription, "gaitd-offline") {
    app_.footer(kFooter);
    app_.get_formatter()->column_width(36);
    add_input();
    add_output();
    add_estimator();
    add_simulation();
  }

  CLI::App& app() { return app_; }
  OfflineOptions& options() { return o_; }

  // Cross-option checks and conversions after a successful parse; throws UsageError.
  void finish() {
    check_mode();
    check_format();
    check_outputs();
    o_.gyro_unit_given = given("--gyro-unit");
    o_.accel_unit_given = given("--accel-unit");
    o_.gyro_raw_per_radps = gyro_raw_per_radps(o_.gyro_unit);
    o_.accel_raw_per_mps2 = accel_raw_per_mps2(o_.accel_unit, o_.settings.gravity_mps2);
    o_.settings.detector =
        detector_ == "gyro" ? est::DetectorKind::kGyro : est::DetectorKind::kShoe;
    o_.settings.end_reference = end_reference_ == "start" ? est::EndReference::kStartAttitude
                                                          : est::EndReference::kMeasuredTilt;
    o_.settings.gyro_detector.axis = gyro_axis_ == "x" ? 0 : gyro_axis_ == "y" ? 1 : 2;
    o_.settings.slerp = !no_slerp_;
    o_.settings.midpoint_rate = !no_midpoint_rate_;
    o_.settings.rest_bias = !no_rest_bias_;
    if (shoe_fixed_)
      o_.settings.shoe_detector.adaptive = false;
    o_.settings.gap_fill = gap_fill_ == "line" ? est::GapFill::kLine : est::GapFill::kCycle;
    o_.settings.stance_alignment =
        stance_alignment_ == "mean" ? est::StanceAlignment::kMean : est::StanceAlignment::kTracked;
    o_.sim.quality = *est::sim::parse_quality(o_.sim.quality_name);  // checked by IsMember
  }

 private:
  bool given(const char* name) const { return app_.count(name) > 0; }

  void check_outputs() const {
    int to_stdout = 0;
    for (const std::string* path : {&o_.strides, &o_.trajectory, &o_.early, &o_.sim.write_sensor,
                                    &o_.sim.write_truth, &o_.sim.write_calibration}) {
      if (*path == "-")
        ++to_stdout;
    }
    if (to_stdout > 1)
      throw UsageError("only one output can go to stdout (-)");
  }

  void check_mode() {
    const bool csv = given("--input");
    const bool can = given("--candump");
    if (csv && can)
      throw UsageError("--input and --candump cannot be used together: give one recording");
    if (o_.simulate && (csv || can)) {
      throw UsageError(std::string(csv ? "--input" : "--candump") +
                       " cannot be used with --simulate");
    }
    if (!o_.simulate && !csv && !can) {
      throw UsageError(
          "give --input FILE (a CSV recording, - for stdin), --candump FILE (a candump log of "
          "CAN frames) or --simulate");
    }
    check_candump(can);
    if (o_.simulate) {
      for (const char* name : {"--gyro-unit", "--accel-unit", "--rate", "--calibration"}) {
        if (given(name)) {
          throw UsageError(std::string(name) +
                           " cannot be used with --simulate (see the --sim-* options)");
        }
      }
    } else {
      for (const CLI::Option* opt : app_.get_options()) {
        if (opt->get_group() == kSim && opt->count() > 0 && opt->get_name() != "--simulate") {
          throw UsageError(opt->get_name() + " needs --simulate");
        }
      }
    }
    for (const char* name : {"--gyro-unit", "--accel-unit"}) {
      if (given(name) && given("--calibration")) {
        throw UsageError(std::string(name) +
                         " cannot be used with --calibration: the calibration file converts the "
                         "raw values to SI units");
      }
    }
  }

  // --format, --sensor and --columns: how --input is read.
  void check_format() {
    for (const char* name : {"--format", "--sensor", "--columns"}) {
      if (given(name) && !given("--input"))
        throw UsageError(std::string(name) + " needs --input (a recording to read)");
    }
    o_.format = *proto::parse_format_name(format_name_);  // checked by IsMember
    using proto::RecordingFormat;
    if (given("--columns")) {
      if (o_.format != RecordingFormat::kAuto && o_.format != RecordingFormat::kColumns) {
        throw UsageError("--columns cannot be used with --format " + format_name_ +
                         ": it maps the columns of any CSV (--format columns)");
      }
      o_.format = RecordingFormat::kColumns;
      try {
        o_.columns = proto::parse_column_spec(columns_text_);
      } catch (const proto::ConfigError& e) {
        throw UsageError(e.what());
      }
    } else if (o_.format == RecordingFormat::kColumns) {
      throw UsageError("--format columns needs --columns SPEC (see docs/offline-csv.md)");
    }
    if (given("--sensor") && o_.format != RecordingFormat::kAuto &&
        o_.format != RecordingFormat::kGaitmap) {
      throw UsageError("--sensor picks the sensor of a gaitmap file; not with --format " +
                       format_name_);
    }
  }

  // --candump needs a decoder: --node (counts, so a calibration) or --mapping.
  void check_candump(bool can) {
    const bool node = given("--node");
    const bool mapping = given("--mapping");
    if (!can) {
      if (node || mapping)
        throw UsageError(std::string(node ? "--node" : "--mapping") + " needs --candump");
      return;
    }
    if (o_.candump == "-")
      throw UsageError("--candump needs a file (a candump log is not read from stdin)");
    if (node == mapping) {
      throw UsageError(node ? "--node and --mapping cannot be used together: a --candump run "
                              "analyses one sensor"
                            : "--candump needs --node N (gaitd's native CAN protocol, node id "
                              "0..15) or --mapping FILE.toml (a DBC mapping)");
    }
    for (const char* name : {"--gyro-unit", "--accel-unit"}) {
      if (given(name)) {
        throw UsageError(std::string(name) +
                         " cannot be used with --candump: the CAN decoders give counts (--node: "
                         "give --calibration) or the units of the mapping");
      }
    }
    if (node && !given("--calibration")) {
      throw UsageError(
          "--node needs --calibration FILE: gaitd's native CAN protocol carries raw ADC counts "
          "(gaitd-sim --calibration-out writes the simulated units' calibration)");
    }
  }

  void add_input() {
    app_.add_option("-i,--input", o_.input,
                    "Recording to read, or - for stdin: gaitd's CSV or a lab's export (see "
                    "--format; docs/offline-csv.md)")
        ->type_name("FILE")
        ->group(kInput);
    app_.add_option("--format", format_name_,
                    "Format of --input [default: auto]. auto: told from the first lines: a "
                    "header row \"sensor,...\" over \"axis,...\" is gaitmap; a '//' or "
                    "'Acquisition frequency:' preamble, or a PacketCounter, SampleTimeFine or "
                    "Gyr_X column, xsens; a comma-separated header with gyro_x or time_s, gaitd; "
                    "a column 'Time (s)' or 'Gyroscope X (...)', xio; anything else is read as "
                    "gaitd. gaitd = time_s,gyro_x,...,acc_z[,temp_c]; xsens = MT Manager text "
                    "export (rad/s, m/s2; time from SampleTimeFine, else PacketCounter / rate); "
                    "xio = x-io CSV (units from the header); gaitmap = two header rows, "
                    "deg/s and m/s2, needs --rate; columns = any CSV through --columns")
        ->check(quiet(CLI::IsMember({"auto", "gaitd", "xsens", "xio", "gaitmap", "columns"})))
        ->type_name("auto|gaitd|xsens|xio|gaitmap|columns")
        ->group(kInput);
    app_.add_option("--sensor", o_.sensor,
                    "gaitmap: the sensor to read, by its name in the first header row (e.g. "
                    "left_sensor); needed when the file holds several")
        ->type_name("NAME")
        ->group(kInput);
    app_.add_option("--columns", columns_text_,
                    "Read any CSV: KEY=NAME[:UNIT] entries, comma-separated, mapping header names "
                    "onto gyro_x, gyro_y, gyro_z (deg/s|rad/s), acc_x, acc_y, acc_z (m/s2|g), "
                    "time (s|ms|us|ns, or count|count16|count32: a counter at --rate) and "
                    "temp_c (degC); gyro_* and acc_* needed; without time, --rate. E.g. "
                    "\"time=t_ms:ms,gyro_x=GyrX:deg/s,...,acc_z=AccZ:g\". Sets --format columns")
        ->type_name("SPEC")
        ->group(kInput);
    app_.add_option("--candump", o_.candump,
                    "candump -L log of CAN frames to read instead of --input (proto/candump-log.md;"
                    " docs/offline-csv.md, \"candump logs\"); needs --node or --mapping")
        ->type_name("FILE")
        ->group(kInput);
    app_.add_option("--node", o_.node,
                    "--candump: the sensor, by its node id in gaitd's native CAN protocol "
                    "(proto/can/native-can-v1.md); raw counts, so --calibration is needed")
        ->check(quiet(CLI::Range(0, 15)))
        ->type_name("0..15")
        ->group(kInput);
    app_.add_option("--mapping", o_.mapping,
                    "--candump: the sensor, by a DBC mapping (proto/can/mappings.md, e.g. "
                    "proto/can/xsens-mti600.toml); SI samples need no --calibration")
        ->type_name("FILE.toml")
        ->group(kInput);
    app_.add_option("--gyro-unit", o_.gyro_unit,
                    "Unit of the gyro_* columns [default: deg/s]; for the other formats it "
                    "overrides the file's (xsens rad/s, gaitmap deg/s, xio and --columns as they "
                    "say). Not with --calibration")
        ->check(quiet(CLI::IsMember({"deg/s", "rad/s"})))
        ->type_name("deg/s|rad/s")
        ->group(kInput);
    app_.add_option("--accel-unit", o_.accel_unit,
                    "Unit of the acc_* columns [default: m/s2]; g is taken as --gravity. For "
                    "the other formats it overrides the file's (xsens and gaitmap m/s2, xio and "
                    "--columns as they say). Not with --calibration")
        ->check(quiet(CLI::IsMember({"m/s2", "g"})))
        ->type_name("m/s2|g")
        ->group(kInput);
    app_.add_option("--rate", o_.rate_hz,
                    "Sample rate, Hz: sample k is at k/HZ s and the time column is not needed "
                    "(time_s; xio's, and --columns' in s). Default: time from the time column, "
                    "nominal rate = 1/median time step. "
                    "xsens: the rate of PacketCounter (default: the preamble's; SampleTimeFine, "
                    "when present, still gives the time); gaitmap (needed; its data is 204.8 "
                    "Hz) and --columns counters: time = index or count / HZ. "
                    "--candump: the nominal rate only (times come from the decoder); default: "
                    "the rate the node's status frames or the mapping state, else 1/median "
                    "time step")
        ->check(kPositive)
        ->type_name("HZ")
        ->group(kInput);
    app_.add_option("--calibration", o_.calibration,
                    "Calibration file (JSON, proto/calibration-file.md): raw values to SI, "
                    "temperature-indexed. Replaces --gyro-unit and --accel-unit")
        ->type_name("FILE")
        ->group(kInput);
  }

  void add_output() {
    app_.add_option("--strides", o_.strides,
                    "Where the strides go: one JSON object per line [default: - = stdout]")
        ->type_name("FILE")
        ->group(kOutput);
    app_.add_option("--trajectory", o_.trajectory,
                    "Write the corrected trajectory, one CSV row per sample: "
                    "time_s,qw,qx,qy,qz,px,py,pz (attitude from R onto B; position in R, m)")
        ->type_name("FILE")
        ->group(kOutput);
    app_.add_option("--early", o_.early,
                    "Write the early estimate of each stride (--early-still into the new "
                    "foot-flat, before the stride itself), one JSON object per line")
        ->type_name("FILE")
        ->group(kOutput);
  }

  // An option that sets a settings field only when given, so that the estimator's own
  // defaults (quoted in the help from a default-constructed EstimatorSettings) stay exact.
  // unit: as shown in the help ("s", "deg/s", "m/s2", or "" for a pure number).
  void setting(const std::string& name, double* field, double to_field, const std::string& unit,
               const std::string& help, bool positive = true) {
    auto* opt = app_.add_option_function<double>(
        name, [field, to_field](const double& v) { *field = v * to_field; },
        help + " [default: " + g(*field / to_field) + (unit.empty() ? "" : " " + unit) + "]");
    std::string type = unit.empty() ? "X" : unit;
    std::transform(type.begin(), type.end(), type.begin(),
                   [](unsigned char c) { return static_cast<char>(std::toupper(c)); });
    opt->type_name(type)->group(kEstimator);
    opt->check(positive ? kPositive : kNonNegative);
  }

  void add_estimator() {
    est::EstimatorSettings& s = o_.settings;
    app_.add_option("--detector", detector_,
                    "Foot-flat detector: shoe = SHOE, gyro and accelerometer norms (any mounting); "
                    "gyro = the paper's, one gyro axis against thresholds [default: shoe]")
        ->check(quiet(CLI::IsMember({"shoe", "gyro"})))
        ->type_name("shoe|gyro")
        ->group(kEstimator);
    app_.add_option("--cycles", s.cycles_per_update,
                    "Gait cycles per integration interval: 1 = single-cycle, 2 = double-cycle "
                    "update [default: 1]")
        ->check(quiet(CLI::IsMember({1, 2})))
        ->type_name("1|2")
        ->group(kEstimator);
    app_.add_flag("--no-slerp", no_slerp_, "Do not apply the SLERP drift correction (eq. 8, 9)")
        ->group(kEstimator);
    app_.add_option(
            "--end-reference", end_reference_,
            "Attitude the SLERP correction aims at, at the end of a stride: tilt = measured "
            "at the new foot-flat with the propagated heading (turns); start = the start "
            "attitude (the paper's straight walk) [default: tilt]")
        ->check(quiet(CLI::IsMember({"tilt", "start"})))
        ->type_name("tilt|start")
        ->group(kEstimator);
    auto* gravity = app_.add_option_function<double>(
        "--gravity",
        [&s](const double& v) {
          s.gravity_mps2 = v;
          s.shoe_detector.gravity_mps2 = v;
        },
        "Magnitude of gravity, m/s2 (also the value of 1 g for --accel-unit g) [default: " +
            g(s.gravity_mps2) + "]");
    gravity->type_name("M/S2")->check(kPositive)->group(kEstimator);
    app_.add_option(
            "--gyro-axis", gyro_axis_,
            "--detector gyro: the gyro axis it watches (the medio-lateral one) [default: y]")
        ->check(quiet(CLI::IsMember({"x", "y", "z"})))
        ->type_name("x|y|z")
        ->group(kEstimator);
    setting("--gyro-still-threshold", &s.gyro_detector.still_threshold_radps, kDeg, "deg/s",
            "--detector gyro: still below this rate");
    setting("--gyro-motion-threshold", &s.gyro_detector.motion_threshold_radps, kDeg, "deg/s",
            "--detector gyro: moving above this rate");
    setting("--shoe-window", &s.shoe_detector.window_s, 1.0, "s",
            "--detector shoe: window W, s (rounded to an odd number of samples >= 3)");
    setting("--shoe-sigma-accel", &s.shoe_detector.sigma_accel_mps2, 1.0, "m/s2",
            "--detector shoe: accelerometer deviation tolerated, m/s2");
    setting("--shoe-sigma-gyro", &s.shoe_detector.sigma_gyro_radps, kDeg, "deg/s",
            "--detector shoe: rate tolerated, deg/s");
    setting("--shoe-gamma", &s.shoe_detector.gamma, 1.0, "",
            "--detector shoe: threshold on the test statistic (the floor of the adaptive one)");
    app_.add_flag("--shoe-fixed", shoe_fixed_,
                  "--detector shoe: the fixed threshold --shoe-gamma of Skog et al. (2010) "
                  "instead of the one that adapts to the recording's foot-flat level")
        ->group(kEstimator);
    setting("--shoe-adaptive-factor", &s.shoe_detector.adaptive_factor, 1.0, "",
            "--detector shoe: the adaptive threshold over the foot-flat floor");
    setting("--shoe-adaptive-horizon", &s.shoe_detector.adaptive_horizon_s, 1.0, "s",
            "--detector shoe: memory of the adaptive threshold's levels, s");
    setting("--min-still", &s.min_still_s, 1.0, "s", "Shortest foot-flat, s");
    setting("--preroll", &s.preroll_s, 1.0, "s",
            "The integration starts this long before the detected heel-off (not before the "
            "end of the previous interval), s",
            false);
    setting("--end-still", &s.end_still_s, 1.0, "s",
            "The interval ends this long into the new foot-flat (at least --min-still), or at "
            "its last still sample if it ends sooner",
            false);
    setting("--early-still", &s.early_still_s, 1.0, "s",
            "The early estimate of each stride is made this long into the new foot-flat "
            "(0 = none; at least --min-still; written with --early)",
            false);
    setting("--min-motion", &s.min_motion_s, 1.0, "s", "Shorter motions are ignored (noise), s");
    setting("--min-swing", &s.min_swing_s, 1.0, "s",
            "A stride with a shorter motion is invalid, s");
    setting("--max-swing", &s.max_swing_s, 1.0, "s",
            "A longer motion is dropped as invalid and the estimator re-aligns, s");
    setting("--max-gap", &s.max_sample_gap_s, 1.0, "s",
            "Lost samples up to this long are bridged (the stride kept, noted \"gap\"); a larger "
            "step between time stamps is a time jump (the stride is invalid), s");
    app_.add_option("--gap-fill", gap_fill_,
                    "What stands in for the samples lost in a bridged gap: cycle = inside a "
                    "motion the foot's previous cycle fitted to the gap, elsewhere the straight "
                    "line; line = the straight line between the samples around the gap "
                    "[default: cycle]")
        ->check(quiet(CLI::IsMember({"cycle", "line"})))
        ->type_name("cycle|line")
        ->group(kEstimator);
    setting(
        "--min-stride", &s.min_stride_m, 1.0, "m",
        "A motion that moves the foot less than this and lifts it less than --shuffle-lift is a "
        "shuffle, not a stride (counted, not reported), m");
    setting("--shuffle-lift", &s.shuffle_max_lift_m, 1.0, "m",
            "See --min-stride: a motion that lifts the foot this high is a stride, m");
    setting("--settle", &s.settle_s, 1.0, "s",
            "Foot-flat time after a detected onset left out of the accelerometer means (the foot "
            "may still settle); shorter than --min-still, s",
            false);
    app_.add_option("--stance-alignment", stance_alignment_,
                    "Attitude at heel-off: tracked = carried through the foot-flat by the gyro, "
                    "with the gravity direction averaged in the sensor frame (real feet roll and "
                    "turn on the ground); mean = tilt of the foot-flat's mean specific force, "
                    "heading carried over (the paper) [default: tracked]")
        ->check(quiet(CLI::IsMember({"tracked", "mean"})))
        ->type_name("tracked|mean")
        ->group(kEstimator);
    setting("--gyro-bias-sd", &s.gyro_bias_sd_radps, kDeg, "deg/s",
            "Gyro bias expected after calibration: with --end-tilt-sd it sets how much of the "
            "end correction SLERP applies, w = sd_d^2 / (sd_d^2 + sd_m^2), sd_d = this times "
            "the interval's length",
            false);
    setting("--end-tilt-sd", &s.end_tilt_sd_rad, kDeg, "deg",
            "Error of the end reference (the tilt measured at the new foot-flat); 0 = exact, "
            "the paper's full SLERP",
            false);
    setting("--stance-gravity-tau", &s.stance_gravity_tau_s, 1.0, "s",
            "--stance-alignment tracked: forgetting time of the gravity average, s");
    app_.add_flag("--stance-bias", s.stance_bias,
                  "Re-estimate the gyro bias at every foot-flat and subtract it through the next "
                  "motion")
        ->group(kEstimator);
    setting("--stance-bias-min", &s.stance_bias_min_s, 1.0, "s",
            "--stance-bias: settled foot-flat time needed for an estimate, s", false);
    setting("--stance-bias-max-sd", &s.stance_bias_max_sd_radps, kDeg, "deg/s",
            "--stance-bias: a foot-flat whose rate spreads more than this per axis gives no "
            "estimate");
    setting("--stance-bias-gain", &s.stance_bias_gain, 1.0, "",
            "--stance-bias, --stance-accel-gain: weight of a new foot-flat's estimate, (0, 1]");
    app_.add_flag("--no-rest-bias", no_rest_bias_,
                  "Do not take the gyro bias from rest (windows of still foot-flat with no "
                  "tilt change)")
        ->group(kEstimator);
    setting("--rest-bias-window", &s.rest_bias_window_s, 1.0, "s",
            "Rest windows for the gyro bias: their length, s");
    setting("--rest-bias-max-sd", &s.rest_bias_max_sd_radps, kDeg, "deg/s",
            "A rest window's rate spreads by at most this per axis");
    setting("--rest-bias-max-rate", &s.rest_bias_max_radps, kDeg, "deg/s",
            "A rest window's mean rate is at most this per axis (larger is motion, not bias)");
    setting("--rest-bias-max-tilt", &s.rest_bias_max_tilt_rad, kDeg, "deg",
            "A rest window's tilt between its halves, from the accelerometer, is at most this");
    app_.add_flag("--stance-accel-gain", s.stance_accel_gain,
                  "At every foot-flat, scale the specific force by g / |mean f| (a scale error "
                  "common to the accelerometer's axes)")
        ->group(kEstimator);
    app_.add_flag("--no-midpoint-rate", no_midpoint_rate_,
                  "Propagate with the rate of the first sample of each step held over it (eq. 3 "
                  "as the paper writes it) instead of the mean rate of the two samples")
        ->group(kEstimator);
  }

  void add_simulation() {
    SimulationOptions& m = o_.sim;
    app_.add_flag("--simulate", o_.simulate,
                  "Run the simulated walk of Sabatini (2005) instead of --input: 1.10 m strides "
                  "of 1.32 s; prints the strides, then RMSE_theta and RMSE_d on stderr")
        ->group(kSim);
    auto num = [this](const std::string& name, double* v, const std::string& type,
                      const std::string& help) {
      return app_.add_option(name, *v, help + " [default: " + g(*v) + "]")
          ->type_name(type)
          ->group(kSim);
    };
    num("--sim-duration", &m.duration_s, "S", "Length of the walk, s")->check(kPositive);
    num("--sim-rate", &m.rate_hz, "HZ", "Sample rate, Hz")->check(kPositive);
    num("--sim-temp", &m.temp_c, "DEGC", "Sensor temperature during the walk, deg C")
        ->check(kTemperature);
    num("--sim-heading-change", &m.heading_change_deg, "DEG",
        "Change of heading per stride (turning), deg");
    app_.add_option("--sim-quality", m.quality_name,
                    "Sensor noise (paper, 2.4): noiseless; high = 0.5 deg/s, 1 mg; "
                    "fair = 2.5 deg/s, 5 mg [default: noiseless]")
        ->check(quiet(CLI::IsMember({"noiseless", "high", "fair"})))
        ->type_name("noiseless|high|fair")
        ->group(kSim);
    app_.add_option("--seed", m.seed, "Seed of the sensor noise [default: 1]")
        ->check(kUnsigned)
        ->type_name("N")
        ->group(kSim);
    app_.add_option("--sim-calibration-temps", m.calibration_temps_c,
                    "Temperatures, deg C, whose true calibration points form the table used: 25 "
                    "= calibrated at T_ref only (the paper); 15,20,25,30,35 = temperature-indexed "
                    "[default: 25]")
        ->delimiter(',')
        ->type_name("DEGC[,DEGC...]")
        ->check(kTemperature)
        ->group(kSim);
    app_.add_option("--sim-write-sensor", m.write_sensor,
                    "Write the raw recording (volts) as an offline CSV with temp_c and counter")
        ->type_name("FILE")
        ->group(kSim);
    app_.add_option("--sim-write-truth", m.write_truth,
                    "Write the true trajectory: time_s,qw,qx,qy,qz,px,py,pz,phase "
                    "(phase 0 = foot-flat, 1 = motion)")
        ->type_name("FILE")
        ->group(kSim);
    app_.add_option("--sim-write-calibration", m.write_calibration,
                    "Write the calibration table used (JSON): with --sim-write-sensor, "
                    "--input SENSOR --calibration THIS reproduces the run")
        ->type_name("FILE")
        ->group(kSim);
  }

  CLI::App app_;
  OfflineOptions o_;
  std::string detector_ = "shoe";
  std::string end_reference_ = "tilt";
  std::string gyro_axis_ = "y";
  bool no_slerp_ = false;
  bool no_midpoint_rate_ = false;
  bool no_rest_bias_ = false;
  bool shoe_fixed_ = false;
  std::string gap_fill_ = "cycle";
  std::string stance_alignment_ = "tracked";
  // The input options converted by finish().
  std::string format_name_ = "auto";
  std::string columns_text_;
};

}  // namespace

double gyro_raw_per_radps(std::string_view unit) {
  return unit == "deg/s" ? 180.0 / kPi : 1.0;
}

double accel_raw_per_mps2(std::string_view unit, double gravity_mps2) {
  return unit == "g" ? 1.0 / gravity_mps2 : 1.0;
}

std::optional<OfflineOptions> parse_command_line(int argc, const char* const* argv,
                                                 std::ostream& out, std::ostream& err,
                                                 int* exit_code) {
  Parser p;
  try {
    p.app().parse(argc, argv);
    p.finish();
  } catch (const CLI::CallForHelp&) {
    out << p.app().help();
    *exit_code = 0;
    return std::nullopt;
  } catch (const CLI::CallForAllHelp&) {
    out << p.app().help("", CLI::AppFormatMode::All);
    *exit_code = 0;
    return std::nullopt;
  } catch (const CLI::ParseError& e) {
    err << "gaitd-offline: error: " << e.what() << " (see --help)\n";
    *exit_code = 2;
    return std::nullopt;
  } catch (const UsageError& e) {
    err << "gaitd-offline: error: " << e.what() << " (see --help)\n";
    *exit_code = 2;
    return std::nullopt;
  }
  *exit_code = 0;
  return p.options();
}

}  // namespace gaitd::offline
