// gaitd-calibrate: builds a temperature-indexed calibration file (proto/calibration-file.md)
// from recordings of the unit held still in six or more orientations at several
// temperatures, with known-angle rotations; or writes a simulated session to try it.
// See docs/calibration.md and `gaitd-calibrate --help`.
#include <CLI/CLI.hpp>
#include <algorithm>
#include <boost/asio/io_context.hpp>
#include <cctype>
#include <cmath>
#include <cstdio>
#include <exception>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <optional>
#include <sstream>
#include <string>
#include <vector>

#include "csv_output.hpp"
#include "file_streams.hpp"
#include "gaitd/drivers/can_source.hpp"
#include "gaitd/drivers/csv_sample_reader.hpp"
#include "gaitd/drivers/sim_unit.hpp"
#include "gaitd/estimator/calibration_fit.hpp"
#include "gaitd/estimator/calibration_sim.hpp"
#include "gaitd/proto/calibration_file.hpp"
#include "gaitd/proto/candump_log.hpp"
#include "gaitd/proto/errors.hpp"
#include "gaitd/proto/native_can.hpp"

namespace {

namespace fs = std::filesystem;
namespace est = gaitd::est;
namespace cal = gaitd::est::cal;
namespace sim = gaitd::est::sim;
namespace proto = gaitd::proto;

constexpr double kDeg = sim::kDeg;

// A problem with the command line or the input: one line, exit status 2.
struct UsageError : std::runtime_error {
  using std::runtime_error::runtime_error;
};

struct Options {
  std::vector<std::string> inputs;   // offline CSV files
  std::vector<std::string> candump;  // candump -L logs (native protocol, --node)
  int node = 0;
  std::vector<std::string> rotations;
  std::vector<double> temps;
  double temp_tolerance = 1.0;
  double gyro_scale_per_dps = 0.0;  // nominal, raw per °/s; 0 = not given
  double ranges_gyro_dps = 0.0;
  double ranges_accel_g = 0.0;
  std::string sensor, description, gyro_note, accel_note;
  double gravity = 9.81;
  double still_window = 0.5;
  double min_still = 1.0;
  std::string output;
  std::string plot;
  // --simulate
  std::string simulate;
  std::string sim_quality = "high";
  std::vector<double> sim_temps{15, 20, 25, 30, 35};
  bool sim_warming = false;
  bool sim_candump = false;
  double sim_rate = 200.0;
  std::uint64_t seed = 1;
};

std::string g(double x) {
  std::ostringstream s;
  s << x;
  return s.str();
}

// ── Reading ──────────────────────────────────────────────────────────────────────────────

std::vector<est::RawSample> read_csv(const std::string& path) {
  gaitd::offline::InputFile in(path);
  gaitd::drivers::CsvSampleReader reader(in.stream(), in.name());
  if (!reader.has_temp())
    throw UsageError(in.name() + ": no temp_c column: the calibration needs the temperature");
  std::vector<est::RawSample> out;
  est::RawSample s;
  while (reader.next(s))
    out.push_back(s);
  return out;
}

// A native node of a candump log, decoded as gaitd decodes the bus (counts).
std::vector<est::RawSample> read_candump(const std::string& path, int node) {
  boost::asio::io_context io;
  std::vector<est::RawSample> out;
  std::exception_ptr error;
  auto source = gaitd::drivers::make_candump_replay_source(
      io, path, gaitd::drivers::ReplaySettings{.speed = 0},
      {gaitd::drivers::CanSensorSpec{"node " + std::to_string(node), node, {}}},
      [&](std::size_t, const est::RawSample& s) { out.push_back(s); },
      [&](std::exception_ptr e) { error = e; });
  source->start();
  io.run();
  if (error)
    std::rethrow_exception(error);
  if (out.empty())
    throw UsageError(path + ": no samples of native node " + std::to_string(node) + " in the log");
  return out;
}

// ── The SVG plot (Fig. 3 of the paper: bias and scale against temperature) ──────────────

class Svg {
 public:
  void panel(double x0, double y0, double w, double h, const std::string& title,
             const std::vector<double>& temps, const std::vector<Eigen::Vector3d>& values,
             const std::string& unit) {
    const double l = x0 + 70, r = x0 + w - 15, t = y0 + 30, b = y0 + h - 40;
    double tmin = temps.front(), tmax = temps.back();
    if (tmax - tmin < 1e-9) {
      tmin -= 1;
      tmax += 1;
    }
    double vmin = values[0].minCoeff(), vmax = values[0].maxCoeff();
    for (const auto& v : values) {
      vmin = std::min(vmin, v.minCoeff());
      vmax = std::max(vmax, v.maxCoeff());
    }
    const double pad = std::max(0.05 * (vmax - vmin), 1e-12 + 1e-6 * std::abs(vmax));
    vmin -= pad;
    vmax += pad;
    auto px = [&](double x) { return l + (x - tmin) / (tmax - tmin) * (r - l); };
    auto py = [&](double y) { return b - (y - vmin) / (vmax - vmin) * (b - t); };
    s_ << "<text x='" << (l + r) / 2 << "' y='" << y0 + 18
       << "' text-anchor='middle' font-weight='bold'>" << title << "</text>\n";
    s_ << "<rect x='" << l << "' y='" << t << "' width='" << r - l << "' height='" << b - t
       << "' fill='none' stroke='black'/>\n";
    for (int i = 0; i <= 4; ++i) {
      const double v = vmin + (vmax - vmin) * i / 4.0;
      const double tt = tmin + (tmax - tmin) * i / 4.0;
      s_ << "<line x1='" << l - 4 << "' y1='" << py(v) << "' x2='" << l << "' y2='" << py(v)
         << "' stroke='black'/><text x='" << l - 6 << "' y='" << py(v) + 4
         << "' text-anchor='end' font-size='10'>" << g(std::round(v * 1e6) / 1e6) << "</text>\n";
      s_ << "<line x1='" << px(tt) << "' y1='" << b << "' x2='" << px(tt) << "' y2='" << b + 4
         << "' stroke='black'/><text x='" << px(tt) << "' y='" << b + 16
         << "' text-anchor='middle' font-size='10'>" << g(std::round(tt * 100) / 100)
         << "</text>\n";
    }
    s_ << "<text x='" << (l + r) / 2 << "' y='" << b + 32
       << "' text-anchor='middle' font-size='11'>temperature (°C)</text>\n";
    s_ << "<text x='" << x0 + 12 << "' y='" << (t + b) / 2
       << "' font-size='11' transform='rotate(-90 " << x0 + 12 << ' ' << (t + b) / 2
       << ")' text-anchor='middle'>" << unit << "</text>\n";
    const char* colours[3] = {"#d62728", "#2ca02c", "#1f77b4"};
    for (int a = 0; a < 3; ++a) {
      s_ << "<polyline fill='none' stroke='" << colours[a] << "' stroke-width='1.5' points='";
      for (std::size_t i = 0; i < temps.size(); ++i)
        s_ << px(temps[i]) << ',' << py(values[i](a)) << ' ';
      s_ << "'/>\n";
      for (std::size_t i = 0; i < temps.size(); ++i) {
        s_ << "<circle cx='" << px(temps[i]) << "' cy='" << py(values[i](a)) << "' r='3' fill='"
           << colours[a] << "'/>\n";
      }
      s_ << "<text x='" << r - 40 + 12 * a << "' y='" << t + 14 << "' fill='" << colours[a]
         << "' font-size='11'>"
         << "xyz"[a] << "</text>\n";
    }
  }
  std::string str(double w, double h) const {
    std::ostringstream o;
    o << "<?xml version='1.0' encoding='UTF-8'?>\n<svg xmlns='http://www.w3.org/2000/svg' width='"
      << w << "' height='" << h << "' font-family='sans-serif' font-size='12'>\n"
      << "<rect width='100%' height='100%' fill='white'/>\n"
      << s_.str() << "</svg>\n";
    return o.str();
  }

 private:
  std::ostringstream s_;
};

void write_plot(const std::string& path, const cal::FitResult& r, const std::string& gyro_unit,
                const std::string& accel_unit) {
  std::vector<double> temps;
  std::vector<Eigen::Vector3d> gb, gs, ab, as;
  for (const auto& p : r.points) {
    temps.push_back(p.point.temp_c);
    gb.push_back(p.point.gyro_bias);
    gs.push_back(p.point.gyro_scale.diagonal());
    ab.push_back(p.point.accel_bias);
    as.push_back(p.point.accel_scale.diagonal());
  }
  Svg svg;
  const double w = 420, h = 300;
  svg.panel(0, 0, w, h, "(a) gyroscope bias", temps, gb, gyro_unit);
  svg.panel(w, 0, w, h, "(b) gyroscope scale (diagonal)", temps, gs, gyro_unit + " per rad/s");
  svg.panel(0, h, w, h, "(c) accelerometer bias", temps, ab, accel_unit);
  svg.panel(w, h, w, h, "(d) accelerometer scale (diagonal)", temps, as, accel_unit + " per m/s²");
  gaitd::offline::OutputFile f(path, "plot file");
  f.stream() << svg.str(2 * w, 2 * h);
  f.close();
}

// ── Modes ────────────────────────────────────────────────────────────────────────────────

// The message with "recording N" replaced by the file's name.
std::string with_names(std::string msg, const std::vector<std::string>& names) {
  for (std::size_t i = names.size(); i-- > 0;) {
    const std::string key = "recording " + std::to_string(i + 1);
    for (auto at = msg.find(key); at != std::string::npos; at = msg.find(key, at + 1)) {
      const std::size_t end = at + key.size();
      if (end < msg.size() && std::isdigit(static_cast<unsigned char>(msg[end])))
        continue;
      msg.replace(at, key.size(), names[i]);
    }
  }
  return msg;
}

int run_calibrate(const Options& o) {
  if (o.inputs.empty() && o.candump.empty())
    throw UsageError("no recordings: give CSV files (with a temp_c column) or --candump LOG");
  if (o.output.empty())
    throw UsageError("no output file: give -o FILE for the calibration file");
  cal::FitSettings fs;
  fs.g_mps2 = o.gravity;
  fs.temps_c = o.temps;
  fs.temp_tolerance_c = o.temp_tolerance;
  fs.still.window_s = o.still_window;
  fs.still.min_duration_s = o.min_still;
  fs.rotation_margin_s = o.still_window;
  for (const std::string& r : o.rotations) {
    const auto kr = cal::parse_rotation(r);
    if (!kr) {
      throw UsageError("--rotation '" + r +
                       "': expected AXIS:DEG, AXIS one of x, y, z, -x, -y, -z and DEG a non-zero "
                       "angle in degrees, e.g. z:360");
    }
    fs.rotations.push_back(*kr);
  }
  if (fs.rotations.empty() && o.gyro_scale_per_dps <= 0.0) {
    throw UsageError(
        "no known rotations: give --rotation AXIS:DEG for each rotation of the procedure (the "
        "gyroscope scale is fitted from them), or --gyro-scale RAW_PER_DPS for a nominal scale");
  }
  if (o.gyro_scale_per_dps > 0.0)
    fs.nominal_gyro_scale = (o.gyro_scale_per_dps / kDeg) * Eigen::Matrix3d::Identity();

  std::vector<std::vector<est::RawSample>> recs;
  std::vector<std::string> names;
  for (const std::string& p : o.inputs) {
    recs.push_back(read_csv(p));
    names.push_back(p);
  }
  for (const std::string& p : o.candump) {
    recs.push_back(read_candump(p, o.node));
    names.push_back(p + " (node " + std::to_string(o.node) + ")");
  }
  const cal::FitResult r = cal::fit_calibration(recs, fs);
  for (const std::string& n : r.notes)
    std::cerr << "gaitd-calibrate: note: " << with_names(n, names) << '\n';
  if (!r.ok())
    throw UsageError(with_names(r.error, names));

  proto::CalibrationMeta meta;
  meta.sensor = o.sensor;
  meta.description = o.description;
  meta.gyro_unit_note = o.gyro_note.empty() && !o.candump.empty() ? "counts" : o.gyro_note;
  meta.accel_unit_note = o.accel_note.empty() && !o.candump.empty() ? "counts" : o.accel_note;
  if (o.ranges_gyro_dps > 0.0 || o.ranges_accel_g > 0.0)
    meta.ranges = proto::CalibrationRanges{o.ranges_gyro_dps, o.ranges_accel_g};
  for (const cal::PointResult& p : r.points) {
    meta.fit.push_back(proto::CalibrationPointFit{p.orientations, p.still_samples, p.rotations,
                                                  p.accel_rms_mps2, p.gyro_still_rms_radps,
                                                  p.gyro_rotation_rms_rad, p.temp_spread_c});
  }
  proto::save_calibration_file(o.output, r.table(), meta);
  if (!o.plot.empty()) {
    write_plot(o.plot, r, meta.gyro_unit_note.empty() ? "raw" : meta.gyro_unit_note,
               meta.accel_unit_note.empty() ? "raw" : meta.accel_unit_note);
  }

  std::size_t used_rot = 0;
  for (const auto& p : r.points)
    used_rot += p.rotations;
  std::cout << "gaitd-calibrate: " << r.points.size() << " temperature points from " << recs.size()
            << " recordings (" << r.still.size() << " still periods, " << r.rotations_found
            << " known rotations, " << used_rot << " used) -> " << o.output << '\n';
  std::cout << "  temp_c  spread_c  orient  still_n  rot  accel_rms_mg  gyro_still_rms_dps  "
               "rot_rms_deg  accel_K   gyro_K\n";
  for (const auto& p : r.points) {
    char line[256];
    std::snprintf(
        line, sizeof line, "  %6.2f  %8.2f  %6zu  %7zu  %3zu  %12.3f  %18.3f  %11.3f  %-8s  %s\n",
        p.point.temp_c, p.temp_spread_c, p.orientations, p.still_samples, p.rotations,
        p.accel_rms_mps2 / o.gravity * 1e3, p.gyro_still_rms_radps / kDeg,
        p.gyro_rotation_rms_rad / kDeg, p.accel_full ? "full" : "diagonal",
        p.gyro_full                                                                 ? "full"
        : (p.gyro_axis_fitted[0] || p.gyro_axis_fitted[1] || p.gyro_axis_fitted[2]) ? "per-axis"
                                                                                    : "nominal");
    std::cout << line;
  }
  return 0;
}

int run_simulate(const Options& o) {
  sim::CalibrationSessionSettings ss;
  ss.quality = *sim::parse_quality(o.sim_quality);
  ss.temps_c = o.sim_temps;
  std::sort(ss.temps_c.begin(), ss.temps_c.end());
  ss.warming = o.sim_warming;
  ss.rate_hz = o.sim_rate;
  ss.seed = o.seed;
  if (const std::string err = ss.validate(); !err.empty())
    throw UsageError("--simulate: " + err.substr(0, err.find('\n')));
  const sim::CalibrationSession s = sim::simulate_calibration(ss);
  const fs::path dir(o.simulate);
  std::error_code ec;
  fs::create_directories(dir, ec);
  if (ec)
    throw UsageError(o.simulate + ": cannot create the directory: " + ec.message());

  std::vector<std::string> files;
  for (std::size_t i = 0; i < s.recordings.size(); ++i) {
    const std::string stem =
        ss.warming ? "calibration-warming" : "calibration-" + g(s.recording_temps_c[i]) + "C";
    const fs::path csv = dir / (stem + ".csv");
    std::ostringstream comment;
    comment << "gaitd-calibrate --simulate: quality " << o.sim_quality << ", seed " << o.seed
            << ", " << ss.rate_hz << " Hz, "
            << (ss.warming
                    ? "warming " + g(ss.temps_c.front()) + " to " + g(ss.temps_c.back()) + " degC"
                    : g(s.recording_temps_c[i]) + " degC")
            << "\nraw outputs of eq. (10) in volts; rotations in order:";
    for (const auto& a : s.rotation_args)
      comment << ' ' << a;
    gaitd::offline::OutputFile f(csv.string(), "recording");
    gaitd::offline::SensorCsvWriter w(f.stream(), comment.str());
    for (const est::RawSample& r : s.recordings[i])
      w.write(r);
    f.close();
    files.push_back(csv.string());
    if (o.sim_candump) {
      // The same samples as gaitd's native CAN protocol carries them: counts of the
      // simulated unit's ADC (drivers::kVoltsPerCount), node 0.
      const fs::path log = dir / (stem + ".log");
      std::ofstream out(log);
      proto::NativeCanEncoder enc(proto::NativeCanEncoderSettings{
          .node = 0, .fd = false, .rate_hz = ss.rate_hz, .status_every = 0});
      std::vector<proto::CanFrame> frames;
      for (est::RawSample r : s.recordings[i]) {
        r.gyro /= gaitd::drivers::kVoltsPerCount;
        r.accel /= gaitd::drivers::kVoltsPerCount;
        frames.clear();
        enc.encode(r, frames);
        for (const auto& fr : frames)
          out << proto::format_candump_line(fr, "can0") << '\n';
      }
      out.flush();
      if (!out)
        throw UsageError(log.string() + ": cannot write the candump log");
    }
  }
  // The model's true table at the session's temperatures, for comparison.
  const sim::SensorModel model(sim::SensorModelSettings::quality(ss.quality));
  proto::CalibrationMeta meta;
  meta.sensor = "gaitd-calibrate simulated IMU";
  meta.description = "true calibration points of the simulated sensor model";
  meta.gyro_unit_note = "V";
  meta.accel_unit_note = "V";
  const fs::path truth = dir / "true-calibration.json";
  proto::save_calibration_file(truth, model.table(ss.temps_c), meta);

  std::cout << "gaitd-calibrate: wrote " << files.size() << " simulated recording"
            << (files.size() == 1 ? "" : "s") << " (" << o.sim_quality << ", " << s.procedures
            << " procedures of " << s.orientations_per_procedure
            << " orientations and 3 known rotations) and " << truth.string()
            << "\ncalibrate them with:\n  gaitd-calibrate";
  for (const auto& f : files)
    std::cout << ' ' << f;
  for (const auto& a : s.rotation_args)
    std::cout << " --rotation " << a;
  if (ss.warming) {
    std::cout << " --temps ";
    for (std::size_t i = 0; i < ss.temps_c.size(); ++i)
      std::cout << (i ? "," : "") << ss.temps_c[i];
    std::cout << " --temp-tolerance " << ss.warming_step_c / 2;
  }
  std::cout << " -o cal.json --plot cal.svg\n";
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  std::ios::sync_with_stdio(false);
  Options o;
  CLI::App app{
      "gaitd-calibrate: builds a temperature-indexed calibration file (proto/calibration-file.md) "
      "from recordings of the unit held still in at least six orientations (each axis up and "
      "down) at several temperatures, with known-angle rotations for the gyroscope scale. "
      "Still periods are found automatically. See docs/calibration.md.\n\n"
      "  gaitd-calibrate --simulate sim/\n"
      "  gaitd-calibrate sim/calibration-*.csv --rotation z:360 --rotation x:360 --rotation "
      "y:360 -o cal.json --plot cal.svg\n"};
  app.add_option("inputs,-i,--input", o.inputs,
                 "Offline CSV recordings (docs/offline-csv.md) with raw values and temp_c")
      ->type_name("FILE");
  app.add_option("--candump", o.candump,
                 "candump -L logs of gaitd's native CAN protocol (raw counts), node --node")
      ->type_name("LOG");
  app.add_option("--node", o.node, "Native CAN node of the --candump logs [default: 0]")
      ->check(CLI::Range(0, 15));
  app.add_option("--rotation", o.rotations,
                 "The known rotations of one procedure, in the order they occur (repeat the "
                 "option or separate by commas); the list repeats for every procedure. AXIS is "
                 "x, y, z, -x, -y or -z (the sensor's axes, right-handed), DEG the angle, e.g. "
                 "z:360")
      ->delimiter(',')
      ->type_name("AXIS:DEG");
  app.add_option("--temps", o.temps,
                 "Temperatures of the points, deg C [default: clusters of the still periods' "
                 "temperatures]")
      ->delimiter(',')
      ->type_name("DEGC[,DEGC...]");
  app.add_option("--temp-tolerance", o.temp_tolerance,
                 "--temps: still periods within this of a temperature belong to it, deg C "
                 "[default: 1]")
      ->check(CLI::PositiveNumber);
  app.add_option("--gyro-scale", o.gyro_scale_per_dps,
                 "Nominal gyroscope scale, raw units per deg/s, for axes no rotation measures")
      ->check(CLI::PositiveNumber)
      ->type_name("RAW_PER_DPS");
  app.add_option("--ranges-gyro-dps", o.ranges_gyro_dps,
                 "The unit's gyroscope full scale, +- deg/s, recorded in the file")
      ->check(CLI::PositiveNumber);
  app.add_option("--ranges-accel-g", o.ranges_accel_g,
                 "The unit's accelerometer full scale, +- g, recorded in the file")
      ->check(CLI::PositiveNumber);
  app.add_option("--sensor", o.sensor, "Which unit the file belongs to (free text)");
  app.add_option("--description", o.description, "How and when it was calibrated (free text)");
  app.add_option("--gyro-unit-note", o.gyro_note, "The raw gyroscope unit, e.g. V or LSB");
  app.add_option("--accel-unit-note", o.accel_note, "The raw accelerometer unit");
  app.add_option("--gravity", o.gravity, "Local gravity, m/s2 [default: 9.81]")
      ->check(CLI::PositiveNumber);
  app.add_option("--still-window", o.still_window,
                 "Window of the still detector's moving variance, s [default: 0.5]")
      ->check(CLI::PositiveNumber);
  app.add_option("--min-still", o.min_still, "Shortest still period, s [default: 1]")
      ->check(CLI::PositiveNumber);
  app.add_option("-o,--output", o.output, "The calibration file to write (JSON)")
      ->type_name("FILE");
  app.add_option("--plot", o.plot, "Also write bias and scale against temperature as SVG")
      ->type_name("FILE.svg");
  app.add_option("--simulate", o.simulate,
                 "Write a simulated calibration session (the paper's thermal sensor model) "
                 "as CSV recordings into DIR, with the model's true table, instead of "
                 "calibrating")
      ->type_name("DIR")
      ->group("Simulation");
  app.add_option("--sim-quality", o.sim_quality, "noiseless, high or fair [default: high]")
      ->check(CLI::IsMember({"noiseless", "high", "fair"}))
      ->group("Simulation");
  app.add_option("--sim-temps", o.sim_temps,
                 "Temperatures of the session, deg C [default: 15,20,25,30,35]")
      ->delimiter(',')
      ->group("Simulation");
  app.add_flag("--sim-warming", o.sim_warming,
               "One recording warming slowly (0.5 deg C per procedure) from the first to the "
               "last temperature")
      ->group("Simulation");
  app.add_flag("--sim-candump", o.sim_candump,
               "Also write each recording as a candump log (native CAN, node 0, counts)")
      ->group("Simulation");
  app.add_option("--sim-rate", o.sim_rate, "Sample rate, Hz [default: 200]")
      ->check(CLI::Range(10.0, 10000.0))
      ->group("Simulation");
  app.add_option("--seed", o.seed, "Seed of the sensor noise [default: 1]")->group("Simulation");
  try {
    app.parse(argc, argv);
  } catch (const CLI::CallForHelp&) {
    std::cout << app.help();
    return 0;
  } catch (const CLI::ParseError& e) {
    std::cerr << "gaitd-calibrate: error: " << e.what() << " (see --help)\n";
    return 2;
  }
  try {
    if (!o.simulate.empty()) {
      if (!o.inputs.empty() || !o.candump.empty())
        throw UsageError("--simulate writes recordings: give no input files with it");
      return run_simulate(o);
    }
    return run_calibrate(o);
  } catch (const UsageError& e) {
    std::cerr << "gaitd-calibrate: error: " << e.what() << '\n';
    return 2;
  } catch (const proto::FileError& e) {
    std::cerr << "gaitd-calibrate: error: " << e.what() << '\n';
    return 2;
  } catch (const std::exception& e) {
    std::cerr << "gaitd-calibrate: internal error: " << e.what() << '\n';
    return 1;
  }
}
