#include "run_recording.hpp"

#include <sstream>
#include <vector>

#include "file_streams.hpp"
#include "gaitd/drivers/csv_sample_reader.hpp"
#include "gaitd/proto/calibration_file.hpp"
#include "offline_pipeline.hpp"
#include "rate_estimate.hpp"
#include "settings_check.hpp"

namespace gaitd::offline {
namespace {

// Samples read ahead to estimate the nominal rate before the estimator is built.
constexpr std::size_t kRateWindow = 2048;

est::CalibrationTable calibration_for(const OfflineOptions& o) {
  if (!o.calibration.empty())
    return proto::load_calibration_file(o.calibration);
  return est::CalibrationTable::unit_conversion(o.gyro_raw_per_radps, o.accel_raw_per_mps2);
}

// Reads up to kRateWindow samples and estimates the rate from their time stamps.
double read_ahead_rate(drivers::CsvSampleReader& reader, std::vector<est::RawSample>& head) {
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
                            "cannot estimate the sample rate from the time_s column (" +
                                std::to_string(head.size()) +
                                " samples, no positive time step); give --rate");
  }
  return rate;
}

}  // namespace

int run_recording(const OfflineOptions& o, std::ostream& log) {
  const est::CalibrationTable table = calibration_for(o);
  InputFile input(o.input);
  drivers::CsvSampleReader reader(input.stream(), input.name(), {o.rate_hz});

  std::vector<est::RawSample> head;
  est::EstimatorSettings settings = o.settings;
  settings.rate_hz = o.rate_hz > 0.0 ? o.rate_hz : read_ahead_rate(reader, head);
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
       << settings.rate_hz << " Hz" << (o.rate_hz > 0.0 ? " (--rate)" : " (1/median time step)");
  write_summary(log, line.str(), pipeline.counters());
  return 0;
}

}  // namespace gaitd::offline
