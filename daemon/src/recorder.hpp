// The raw recording of one sensor: every sample as the decoder delivered it (sensor units,
// before calibration), in the offline CSV format (docs/offline-csv.md), so that a session
// can be analysed again with gaitd-offline and the same calibration file. Written through a
// buffer and flushed by the daemon once a second and at every stride, so that a crash loses
// at most the last second of raw data (strides themselves are in the store).
#pragma once

#include <cstdint>
#include <filesystem>
#include <fstream>
#include <string>
#include <vector>

#include "gaitd/estimator/types.hpp"

namespace gaitd::daemon {

class Recorder {
 public:
  // Creates the file (and the directory). Throws std::runtime_error naming the path.
  // comment_lines are written first, each after "# ".
  Recorder(const std::filesystem::path& file, const std::vector<std::string>& comment_lines);

  void write(const est::RawSample& s);
  void flush();
  const std::filesystem::path& path() const { return path_; }
  std::uint64_t samples() const { return samples_; }

 private:
  std::filesystem::path path_;
  std::ofstream out_;
  bool header_ = false;
  bool with_temp_ = false;
  double last_temp_c_ = 25.0;  // a sample without temperature repeats the last one
  std::uint64_t samples_ = 0;
  std::string line_;
};

}  // namespace gaitd::daemon
