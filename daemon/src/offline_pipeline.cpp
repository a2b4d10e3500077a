#include "offline_pipeline.hpp"

#include <utility>

#include "foot_flat_notice.hpp"
#include "stride_json.hpp"

namespace gaitd::offline {
namespace {

est::EstimatorSettings with_trajectory(est::EstimatorSettings s, const PipelineOutputs& out) {
  if (out.trajectory != nullptr || out.collect != nullptr)
    s.emit_trajectory = true;
  return s;
}

}  // namespace

OutputFiles::OutputFiles(const std::string& strides_path, const std::string& trajectory_path,
                         const std::string& early_path)
    : strides_(strides_path, "strides file") {
  if (!trajectory_path.empty()) {
    trajectory_file_ = std::make_unique<OutputFile>(trajectory_path, "trajectory file");
    trajectory_ = std::make_unique<TrajectoryCsvWriter>(trajectory_file_->stream());
  }
  if (!early_path.empty())
    early_file_ = std::make_unique<OutputFile>(early_path, "early estimates file");
}

PipelineOutputs OutputFiles::outputs(std::vector<est::TrajectoryPoint>* collect) {
  return {&strides_.stream(), trajectory_.get(), collect,
          early_file_ ? &early_file_->stream() : nullptr};
}

void OutputFiles::close() {
  strides_.close();
  if (trajectory_file_)
    trajectory_file_->close();
  if (early_file_)
    early_file_->close();
}

OfflinePipeline::OfflinePipeline(est::EstimatorSettings settings, est::CalibrationTable table,
                                 PipelineOutputs out)
    : calibrator_(std::move(table)),
      estimator_(with_trajectory(std::move(settings), out)),
      out_(out) {
  estimator_.set_early(out.early != nullptr);  // the strides are the same without them
}

void OfflinePipeline::feed(const est::RawSample& raw) {
  estimator_.feed_with([&](est::ImuSample& s) { calibrator_.apply(raw, s); });
  // Most samples complete nothing.
  if (estimator_.produced())
    deliver_output();
}

void OfflinePipeline::deliver_output() {
  deliver(estimator_.output());
}

void OfflinePipeline::finish() {
  deliver(estimator_.finish());
}

void OfflinePipeline::write_line(std::ostream& o, const std::string& json) const {
  o << json << '\n';
  if (out_.flush_each_line)
    o.flush();
}

void OfflinePipeline::deliver(const est::StrideEstimator::Output& out) {
  for (const est::EarlyStride& e : out.early) {
    ++early_;
    if (out_.early != nullptr)
      write_line(*out_.early, early_json(e));
  }
  for (const est::StrideResult& s : out.strides) {
    ++strides_;
    if (s.valid())
      ++valid_;
    if ((s.reasons & est::kTooLong) != 0)
      too_long_heel_off_t_ = s.t_heel_off_s;  // the estimator waits for a foot-flat from here
    if (out_.strides != nullptr)
      write_line(*out_.strides, stride_json(s));
  }
  for (const est::TrajectoryPoint& p : out.trajectory) {
    if (out_.trajectory != nullptr)
      out_.trajectory->write(p);
    if (out_.collect != nullptr)
      out_.collect->push_back(p);
  }
}

RunCounters OfflinePipeline::counters() const {
  RunCounters c;
  static_cast<est::EstimatorCounters&>(c) = estimator_.counters();
  c.rate_hz = estimator_.settings().rate_hz;
  c.last_sample_t_s = estimator_.last_sample_t_s();
  c.aligned_at_end = estimator_.aligned();
  // Not aligned after a foot-flat: only a too_long motion does that (its heel-off recorded).
  if (!c.aligned_at_end && c.foot_flats > 0)
    c.no_foot_flat_since_t_s = too_long_heel_off_t_;
  return c;
}

std::string counters_summary(const est::EstimatorCounters& c) {
  const std::pair<const char*, std::uint64_t> items[] = {
      {"saturated", c.saturated},
      {"counter_gaps", c.counter_gaps},
      {"temp_out_of_range", c.temp_out_of_range},
      {"temp_unknown", c.temp_unknown},
      {"non_finite", c.non_finite},
      {"implausible", c.implausible},
      {"time_backwards", c.time_backwards},
      {"time_jumps", c.time_jumps},
      {"gaps_bridged", c.gaps_bridged},
      {"samples_lost", c.samples_lost},
      {"missing_channel", c.missing_channel},
      {"too_long", c.too_long},
      {"ignored_motions", c.ignored_motions},
      {"shuffles", c.shuffles},
      {"rest_bias_updates", c.rest_bias_updates},
      {"rest_windows", c.rest_windows},
      {"rest_windows_rejected", c.rest_windows_rejected},
  };
  std::string out;
  for (const auto& [name, value] : items) {
    if (value == 0)
      continue;
    if (!out.empty())
      out += ' ';
    out += std::string(name) + "=" + std::to_string(value);
  }
  return out;
}

std::string foot_flat_note(const RunCounters& c) {
  namespace ff = foot_flat;
  if (c.samples == 0)
    return {};
  if (c.foot_flats == 0) {
    const std::string length =
        c.rate_hz > 0.0 ? ", about " + ff::seconds(static_cast<double>(c.samples) / c.rate_hz)
                        : std::string();
    return "no foot-flat found in the whole recording (" + std::to_string(c.samples) + " samples" +
           length + "): " + ff::kCause + "; no stride could be measured";
  }
  const double moving_s = c.last_sample_t_s - c.no_foot_flat_since_t_s;  // NaN when aligned
  if (!c.aligned_at_end && moving_s >= ff::kNoticeAfterS) {
    return "no foot-flat found in the last " + ff::seconds(moving_s) + " of the recording (from " +
           ff::seconds(c.no_foot_flat_since_t_s) +
           " to its end) while the unit moved: " + ff::kCause +
           "; strides cannot be measured there";
  }
  if (c.strides == 0) {
    const std::string flats = c.foot_flats == 1 ? std::string("one foot-flat")
                                                : std::to_string(c.foot_flats) + " foot-flats";
    return "no strides: " + flats +
           " found, but no motion from one to the next (the unit kept still, its motions were "
           "too short or shuffles, or the recording ended in a motion)";
  }
  return {};
}

void write_summary(std::ostream& log, const std::string& head, const RunCounters& c) {
  if (const std::string note = foot_flat_note(c); !note.empty())
    log << "gaitd-offline: note: " << note << '\n';
  const std::string counters = counters_summary(c);
  log << head << (counters.empty() ? "" : "; ") << counters << '\n';
}

}  // namespace gaitd::offline
