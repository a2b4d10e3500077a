// The CSV files gaitd-offline writes: the corrected trajectory, and for --simulate the raw
// sensor recording (in the offline input format) and the truth. Numbers are written in their
// shortest exact form, so that a written recording replays bit for bit.
#pragma once

#include <ostream>
#include <string>
#include <string_view>

#include "gaitd/estimator/simulation.hpp"
#include "gaitd/estimator/types.hpp"

namespace gaitd::offline {

// time_s,qw,qx,qy,qz,px,py,pz: the attitude (from R onto B) and the position in R (m).
class TrajectoryCsvWriter {
 public:
  explicit TrajectoryCsvWriter(std::ostream& out);  // writes the header
  void write(const est::TrajectoryPoint& p);

 private:
  std::ostream& out_;
  std::string row_;
};

// The offline input format with temp_c and counter: time_s,gyro_x,...,acc_z,temp_c,counter.
// comment: written first as "# " lines (may hold several lines).
class SensorCsvWriter {
 public:
  SensorCsvWriter(std::ostream& out, std::string_view comment);
  void write(const est::RawSample& s);

 private:
  std::ostream& out_;
  std::string row_;
};

// time_s,qw,qx,qy,qz,px,py,pz,phase with phase 0 = foot-flat, 1 = motion.
class TruthCsvWriter {
 public:
  TruthCsvWriter(std::ostream& out, std::string_view comment);
  void write(const est::sim::TruthSample& s);

 private:
  std::ostream& out_;
  std::string row_;
};

}  // namespace gaitd::offline
