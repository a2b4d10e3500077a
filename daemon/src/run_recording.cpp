#include "run_recording.hpp"

#include <optional>
#include <sstream>
#include <vector>

#include "file_streams.hpp"
#include "gaitd/drivers/csv_sample_reader.hpp"
#include "gaitd/proto/calibration_file.hpp"
#include "gaitd/proto/lab_export_reader.hpp"
#include "gaitd/proto/recording_format.hpp"
#include "offline_pipeline.hpp"
#include "rate_estimate.hpp"
#include "settings_check.hpp"

namespace gaitd::offline {
namespace {

// Samples read ahead to estimate the nominal rate before the estimator is built.
constexpr std::size_t kRateWindow = 2048;

// The calibration: the file (loaded before the input is opened), or the unit conversion of the
// units given (the words of --gyro-unit and --accel-unit).
est::CalibrationTable calibration_for(const std::optional<est::CalibrationTable>& file,
                                      const OfflineOptions& o, std::string_view gyro_unit,
                                      std::string_view accel_unit) {
  if (file)
    return *file;
  return est::CalibrationTable::unit_conversion(
      gyro_raw_per_radps(gyro_unit), accel_raw_per_mps2(accel_unit, o.settings.gravity_mps2));
}

// Reads up to kRateWindow samples and estimates the rate from their time stamps (time_what:
// where they come from, for the message).
template <class Reader>
double read_ahead_rate(Reader& reader, std::vector<est::RawSample>& head,
                       const std::string& time_what) {
  est::RawSample s;
  while (head.size() < kRateWindow && reader.next(s))
    head.push_back(s);
  std::vector<double> times;
  times.reserve(head.size());
  for (const est::RawSample& h : head)
    times.push_back(h.t_s);
  const double rate = estimate_rate_hz(times);
  if (rate <= 0.0) {
    throw proto::InputError(reader.source_name(), 0,
                            "cannot estimate the sample rate from " + time_what + " (" +
                                std::to_string(head.size()) +
                                " samples, no positive time step); give --rate");
  }
  return rate;
}

// What run() needs to know about the reader beyond its samples.
struct ReaderInfo {
  double rate_hz = 0.0;     // the nominal rate the options or the file state; 0: estimate
  std::string rate_source;  // for the summary: "--rate", "the file's preamble, line 1"
  std::string time_what;    // for the message when the rate cannot be estimated
  std::string format_note;  // for the summary: "" (gaitd) or "; format xsens ..."
};

template <class Reader>
int run(Reader& reader, InputFile& input, const OfflineOptions& o,
        const est::CalibrationTable& table, const ReaderInfo& info, std::ostream& log) {
  std::vector<est::RawSample> head;
  est::EstimatorSettings settings = o.settings;
  settings.rate_hz =
      info.rate_hz > 0.0 ? info.rate_hz : read_ahead_rate(reader, head, info.time_what);
  check_settings(settings);

  OutputFiles files(o.strides, o.trajectory, o.early);
  PipelineOutputs out = files.outputs();
  out.flush_each_line = input.live();
  OfflinePipeline pipeline(settings, table, out);
  for (const est::RawSample& s : head)
    pipeline.feed(s);
  est::RawSample s;
  while (reader.next(s))
    pipeline.feed(s);
  pipeline.finish();
  files.close();

  std::ostringstream line;
  line << "gaitd-offline: " << input.name() << ": " << pipeline.strides() << " strides, "
       << pipeline.valid_strides() << " valid, from " << reader.samples_read() << " samples at "
       << settings.rate_hz << " Hz ("
       << (info.rate_hz > 0.0 ? info.rate_source : "1/median time step") << ")" << info.format_note;
  if constexpr (requires { reader.rows_skipped(); }) {
    if (reader.rows_skipped() > 0)
      line << ", " << reader.rows_skipped() << " rows without data skipped (lost packets)";
  }
  write_summary(log, line.str(), pipeline.counters());
  return 0;
}

// gaitd's own CSV (drivers::CsvSampleReader), as before the other formats came.
// not_recognised: the format was auto and the head matched no rule; a bad header then says
// which formats there are.
int run_gaitd(std::istream& in, InputFile& input, const OfflineOptions& o,
              const std::optional<est::CalibrationTable>& file_table, bool not_recognised,
              std::ostream& log) {
  std::optional<drivers::CsvSampleReader> reader;
  try {
    reader.emplace(in, input.name(), drivers::CsvReaderSettings{o.rate_hz});
  } catch (const proto::InputError& e) {
    // A header without gaitd's columns (not an empty file, nor one without a header).
    if (!not_recognised || e.detail().rfind("missing column", 0) != 0)
      throw;
    throw proto::InputError(
        e.file(), e.line(),
        e.detail() +
            " (--format auto: the header is none of gaitd's, Xsens', x-io's or gaitmap's; "
            "give --format, or --columns to name the columns)");
  }
  const est::CalibrationTable table = calibration_for(file_table, o, o.gyro_unit, o.accel_unit);
  ReaderInfo info;
  info.rate_hz = o.rate_hz;
  info.rate_source = "--rate";
  info.time_what = "the time_s column";
  return run(*reader, input, o, table, info, log);
}

// The lab exports (proto::LabExportReader).
int run_lab_export(std::istream& in, InputFile& input, const OfflineOptions& o,
                   const std::optional<est::CalibrationTable>& file_table,
                   proto::RecordingFormat format, std::ostream& log) {
  proto::LabExportSettings ls;
  ls.format = format;
  ls.rate_hz = o.rate_hz;
  ls.sensor = o.sensor;
  ls.columns = o.columns;
  proto::LabExportReader reader(in, input.name(), ls);
  const std::string_view gyro_unit =
      o.gyro_unit_given ? std::string_view(o.gyro_unit) : proto::unit_name(reader.gyro_unit());
  const std::string_view accel_unit =
      o.accel_unit_given ? std::string_view(o.accel_unit) : proto::unit_name(reader.accel_unit());
  const est::CalibrationTable table = calibration_for(file_table, o, gyro_unit, accel_unit);
  ReaderInfo info;
  info.rate_hz = reader.nominal_rate_hz();
  info.rate_source = reader.rate_source();
  info.time_what = reader.time_source();
  std::ostringstream note;
  note << "; format " << proto::format_name(format) << ", time from " << reader.time_source();
  if (o.calibration.empty())
    note << ", gyro " << gyro_unit << ", accel " << accel_unit;
  info.format_note = note.str();
  return run(reader, input, o, table, info, log);
}

}  // namespace

int run_recording(const OfflineOptions& o, std::ostream& log) {
  std::optional<est::CalibrationTable> file_table;
  if (!o.calibration.empty())
    file_table = proto::load_calibration_file(o.calibration);
  InputFile input(o.input);
  if (o.format != proto::RecordingFormat::kAuto) {
    if (o.format == proto::RecordingFormat::kGaitd)
      return run_gaitd(input.stream(), input, o, file_table, false, log);
    return run_lab_export(input.stream(), input, o, file_table, o.format, log);
  }
  proto::RecordingHead head(input.stream(), input.name());
  const std::optional<proto::RecordingFormat> found = proto::detect_format(head.text());
  const proto::RecordingFormat format = found.value_or(proto::RecordingFormat::kGaitd);
  if (!o.sensor.empty() && format != proto::RecordingFormat::kGaitmap) {
    throw UsageError("--sensor picks the sensor of a gaitmap file, and " + input.name() +
                     " is read as " + std::string(proto::format_name(format)) + " (--format auto)");
  }
  if (format == proto::RecordingFormat::kGaitd)
    return run_gaitd(head.stream(), input, o, file_table, !found.has_value(), log);
  return run_lab_export(head.stream(), input, o, file_table, format, log);
}

}  // namespace gaitd::offline
