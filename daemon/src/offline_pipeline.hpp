// The offline pipeline: raw samples → calibration → stride estimator → outputs.
#pragma once

#include <cmath>
#include <cstdint>
#include <memory>
#include <ostream>
#include <string>
#include <vector>

#include "csv_output.hpp"
#include "file_streams.hpp"
#include "gaitd/estimator/calibration.hpp"
#include "gaitd/estimator/stride_estimator.hpp"

namespace gaitd::offline {

// Where the results go; every member is optional.
struct PipelineOutputs {
  std::ostream* strides = nullptr;                       // one JSON line per stride, flushed
  TrajectoryCsvWriter* trajectory = nullptr;             // one CSV row per sample
  std::vector<est::TrajectoryPoint>* collect = nullptr;  // kept in memory (for metrics)
  std::ostream* early = nullptr;                         // one JSON line per early estimate
  // Flush strides and early estimates line by line, for a live input (InputFile::live): each
  // is seen as soon as it is made. Otherwise the streams write in blocks.
  bool flush_each_line = false;
};

// The files a run writes: the strides (always; "-" = stdout), the trajectory and the early
// estimates (when a path is given). close() flushes and checks them; throws
// proto::ConfigError like OutputFile.
class OutputFiles {
 public:
  OutputFiles(const std::string& strides_path, const std::string& trajectory_path,
              const std::string& early_path = {});
  PipelineOutputs outputs(std::vector<est::TrajectoryPoint>* collect = nullptr);
  void close();

 private:
  OutputFile strides_;
  std::unique_ptr<OutputFile> trajectory_file_;
  std::unique_ptr<TrajectoryCsvWriter> trajectory_;
  std::unique_ptr<OutputFile> early_file_;
};

// The estimator's counters and how the run ended, for its summary (write_summary): whether the
// estimator was aligned at the end and, when it was not, since when the unit had moved without
// a foot-flat (foot_flat_notice.hpp).
struct RunCounters : est::EstimatorCounters {
  double rate_hz = 0.0;                   // the estimator's nominal rate, Hz
  double last_sample_t_s = std::nan("");  // the time of the last sample, s; NaN: none
  bool aligned_at_end = false;            // StrideEstimator::aligned() at the end
  // Not aligned at the end, after a foot-flat: the heel-off of the too_long motion from which
  // no foot-flat was found, s. NaN otherwise.
  double no_foot_flat_since_t_s = std::nan("");
};

class OfflinePipeline {
 public:
  // settings.emit_trajectory is switched on when a trajectory output is given. Throws
  // std::invalid_argument when the settings are invalid (validate() them first).
  OfflinePipeline(est::EstimatorSettings settings, est::CalibrationTable table,
                  PipelineOutputs out);

  void feed(const est::RawSample& raw);
  void finish();  // end of the recording

  // The counters so far (after finish(): of the whole run), and how it ended.
  RunCounters counters() const;
  std::uint64_t strides() const { return strides_; }
  std::uint64_t valid_strides() const { return valid_; }
  std::uint64_t early_estimates() const { return early_; }

 private:
  void deliver(const est::StrideEstimator::Output& out);
  // deliver(estimator_.output()), out of line: feed() forms the spans only when there is
  // something in them.
  [[gnu::noinline]] void deliver_output();
  void write_line(std::ostream& o, const std::string& json) const;

  est::Calibrator calibrator_;
  est::StrideEstimator estimator_;
  PipelineOutputs out_;
  std::uint64_t strides_ = 0;
  std::uint64_t valid_ = 0;
  std::uint64_t early_ = 0;
  double too_long_heel_off_t_ = std::nan("");  // of the last too_long stride, s
};

// The non-zero conditions among the counters, as "name=value" words separated by spaces
// (samples and stride counts left out); empty when there are none.
std::string counters_summary(const est::EstimatorCounters& c);

// When the detector's missing foot-flats kept a run's strides from being measured, what
// happened, in words; "" otherwise (foot_flat_notice.hpp). Three cases:
// - samples but no foot-flat at all: no stride could be measured;
// - not aligned at the end, for at least foot_flat::kNoticeAfterS since the heel-off of a
//   too_long motion: no foot-flat found while the unit kept moving to the end;
// - no stride, though a foot-flat was found: the unit kept still, or no motion ended in one.
std::string foot_flat_note(const RunCounters& c);

// The summary of a run on log: the note "gaitd-offline: note: " + foot_flat_note(c) when there
// is one, then the one summary line: head, then "; " and counters_summary(c) when there are
// conditions to report. The summary line stays the last line (scripts/accuracy.py reads it).
void write_summary(std::ostream& log, const std::string& head, const RunCounters& c);

}  // namespace gaitd::offline
