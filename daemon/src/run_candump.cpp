#include "run_candump.hpp"

#include <boost/asio/io_context.hpp>
#include <exception>
#include <fstream>
#include <memory>
#include <optional>
#include <sstream>
#include <vector>

#include "file_streams.hpp"
#include "gaitd/drivers/can_source.hpp"
#include "gaitd/proto/calibration_file.hpp"
#include "gaitd/proto/can_signal_decoder.hpp"
#include "gaitd/proto/candump_log.hpp"
#include "gaitd/proto/errors.hpp"
#include "gaitd/proto/native_can.hpp"
#include "offline_pipeline.hpp"
#include "rate_estimate.hpp"
#include "settings_check.hpp"

namespace gaitd::offline {
namespace {

// Samples held back to estimate the nominal rate when nothing states it (as the CSV path).
constexpr std::size_t kRateWindow = 2048;
// The rate when neither the log, the mapping nor the samples tell it, Hz.
constexpr double kFallbackRateHz = 200.0;

std::uint16_t u16_le(const proto::CanFrame& f, std::size_t at) {
  return static_cast<std::uint16_t>(f.data[at] | (f.data[at + 1] << 8));
}

std::string node_list(std::uint16_t nodes) {
  std::string out;
  for (unsigned n = 0; n < proto::kNativeCanNodes; ++n) {
    if ((nodes & (1u << n)) != 0)
      out += (out.empty() ? "" : ", ") + std::to_string(n);
  }
  return out.empty() ? "none" : out;
}

// The pipeline, built once the nominal rate is known; samples before that are held back.
class LazyPipeline {
 public:
  LazyPipeline(const OfflineOptions& o, est::CalibrationTable table, PipelineOutputs out)
      : o_(o), table_(std::move(table)), out_(out) {}

  void start(double rate_hz, std::string how) {
    est::EstimatorSettings settings = o_.settings;
    settings.rate_hz = rate_hz;
    check_settings(settings);
    how_ = std::move(how);
    rate_hz_ = rate_hz;
    pipeline_.emplace(settings, table_, out_);
    for (const est::RawSample& s : head_)
      pipeline_->feed(s);
    head_.clear();
  }

  void feed(const est::RawSample& s) {
    if (pipeline_) {
      pipeline_->feed(s);
      return;
    }
    head_.push_back(s);
    if (head_.size() >= kRateWindow)
      start_from_times();
  }

  // The end of the log: a rate from what was held back (or the fallback), then finish.
  void finish(std::vector<std::string>& notes) {
    if (!pipeline_ && !start_from_times()) {
      std::ostringstream n;
      if (!head_.empty()) {  // no samples at all is noted by the caller
        n << "no sample rate stated and too few samples to estimate it: " << kFallbackRateHz
          << " Hz assumed (give --rate)";
        notes.push_back(n.str());
      }
      start(kFallbackRateHz, "(assumed)");
    }
    pipeline_->finish();
  }

  bool started() const { return pipeline_.has_value(); }
  const OfflinePipeline& pipeline() const { return *pipeline_; }
  double rate_hz() const { return rate_hz_; }
  const std::string& how() const { return how_; }

 private:
  bool start_from_times() {
    std::vector<double> times;
    times.reserve(head_.size());
    for (const est::RawSample& h : head_)
      times.push_back(h.t_s);
    const double rate = estimate_rate_hz(times);
    if (rate <= 0.0)
      return false;
    start(rate, "(1/median time step)");
    return true;
  }

  const OfflineOptions& o_;
  est::CalibrationTable table_;
  PipelineOutputs out_;
  std::vector<est::RawSample> head_;
  std::optional<OfflinePipeline> pipeline_;
  double rate_hz_ = 0.0;
  std::string how_;
};

}  // namespace

NativeLogScan scan_native_log(const std::string& path, int node) {
  std::ifstream in(path, std::ios::binary);
  if (!in)
    throw proto::InputError(path, 0, "cannot open the file for reading");
  proto::CandumpReader reader(in, path);
  NativeLogScan scan;
  proto::CandumpRecord rec;
  const std::uint32_t end =
      proto::kNativeCanBaseId + proto::kNativeCanNodeStride * proto::kNativeCanNodes;
  while (reader.next(rec)) {
    ++scan.frames;
    const proto::CanFrame& f = rec.frame;
    if (rec.error_frame || rec.remote || f.extended || f.id < proto::kNativeCanBaseId ||
        f.id >= end) {
      continue;
    }
    const unsigned n = (f.id - proto::kNativeCanBaseId) / proto::kNativeCanNodeStride;
    const unsigned k = (f.id - proto::kNativeCanBaseId) % proto::kNativeCanNodeStride;
    scan.nodes = static_cast<std::uint16_t>(scan.nodes | (1u << n));
    if (static_cast<int>(n) != node)
      continue;
    // The rate field of the status frame (bytes 4..5) and of the FD sample frame (18..19),
    // as the decoder reads them (native-can-v1.md); frames of another version are dropped.
    std::uint16_t rate = 0;
    if (k == static_cast<unsigned>(proto::NativeFrameKind::kStatus) &&
        f.len >= proto::kNativeClassicLength && f.data[3] == proto::kNativeCanVersion) {
      rate = u16_le(f, 4);
    } else if (k == static_cast<unsigned>(proto::NativeFrameKind::kFdSample) &&
               f.len >= proto::kNativeFdLength && f.data[17] == proto::kNativeCanVersion) {
      rate = u16_le(f, 18);
    }
    if (rate > 0) {
      scan.rate_hz = rate;
      break;
    }
  }
  return scan;
}

int run_candump(const OfflineOptions& o, std::ostream& log) {
  const bool native = o.mapping.empty();
  const std::string sensor = native ? "node " + std::to_string(o.node) : "mapping " + o.mapping;

  // The calibration: a file, or none for a mapping that gives SI values.
  est::CalibrationTable table;
  double stated_rate = 0.0;
  std::string stated_how;
  if (!native) {
    const auto decoder = proto::CanSignalDecoder::load(o.mapping);  // ConfigError
    if (!decoder.physical_units() && o.calibration.empty()) {
      throw UsageError(o.mapping +
                       ": the mapping gives raw counts: give --calibration FILE to convert them");
    }
    stated_rate = proto::load_can_mapping(o.mapping).rate_hz;
    stated_how = "(the mapping's time.rate_hz)";
  }
  if (!o.calibration.empty())
    table = proto::load_calibration_file(o.calibration);

  boost::asio::io_context io;
  LazyPipeline* lazy = nullptr;
  std::exception_ptr handler_error;
  std::exception_ptr replay_error;
  bool done = false;
  auto source = drivers::make_candump_replay_source(
      io, o.candump, drivers::ReplaySettings{.speed = 0},
      {drivers::CanSensorSpec{sensor, native ? o.node : -1, o.mapping}},
      [&](std::size_t, const est::RawSample& s) {
        if (handler_error)
          return;
        try {
          lazy->feed(s);
        } catch (...) {
          handler_error = std::current_exception();
        }
      },
      [&](std::exception_ptr e) {
        replay_error = e;
        done = true;
      });

  NativeLogScan scan;
  if (native) {
    scan = scan_native_log(o.candump, o.node);
    stated_rate = scan.rate_hz;
    stated_how = "(the node's status frames)";
  }

  OutputFiles files(o.strides, o.trajectory, o.early);
  LazyPipeline pipeline(o, std::move(table), files.outputs());
  lazy = &pipeline;
  if (o.rate_hz > 0.0)
    pipeline.start(o.rate_hz, "(--rate)");
  else if (stated_rate > 0.0)
    pipeline.start(stated_rate, stated_how);

  source->start();
  io.run();
  if (replay_error)
    std::rethrow_exception(replay_error);  // InputError: file:line
  if (handler_error)
    std::rethrow_exception(handler_error);
  if (!done)
    throw std::logic_error("the candump replay stopped before the end of the log");

  std::vector<std::string> notes;
  const drivers::SourceCounters c = source->counters();
  if (c.samples == 0) {
    notes.push_back(native ? "no samples in the log (native nodes in it: " + node_list(scan.nodes) +
                                 ")"
                           : "no samples decoded: the mapping's messages are not in the log");
  }
  pipeline.finish(notes);
  files.close();

  for (const std::string& n : notes)
    log << "gaitd-offline: note: " << o.candump << ": " << sensor << ": " << n << '\n';
  const OfflinePipeline& p = pipeline.pipeline();
  std::ostringstream line;
  line << "gaitd-offline: " << o.candump << " (" << sensor << "): " << p.strides() << " strides, "
       << p.valid_strides() << " valid, from " << c.samples << " samples (" << c.frames
       << " frames, " << c.decode_errors << " decode errors) at " << pipeline.rate_hz() << " Hz "
       << pipeline.how();
  write_summary(log, line.str(), p.counters());
  return 0;
}

}  // namespace gaitd::offline
