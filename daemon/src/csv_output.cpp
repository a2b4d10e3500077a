#include "csv_output.hpp"

#include "number_format.hpp"

namespace gaitd::offline {
namespace {

void write_comment(std::ostream& out, std::string_view comment) {
  while (!comment.empty()) {
    const std::size_t nl = comment.find('\n');
    out << "# " << comment.substr(0, nl) << '\n';
    if (nl == std::string_view::npos)
      break;
    comment.remove_prefix(nl + 1);
  }
}

void add(std::string& row, double x) {
  if (!row.empty())
    row += ',';
  append_number(row, x);
}

void add_pose(std::string& row, double t_s, const est::Quaternion& q, const Eigen::Vector3d& p) {
  add(row, t_s);
  add(row, q.q0);
  add(row, q.e.x());
  add(row, q.e.y());
  add(row, q.e.z());
  add(row, p.x());
  add(row, p.y());
  add(row, p.z());
}

}  // namespace

TrajectoryCsvWriter::TrajectoryCsvWriter(std::ostream& out) : out_(out) {
  out_ << "time_s,qw,qx,qy,qz,px,py,pz\n";
}

void TrajectoryCsvWriter::write(const est::TrajectoryPoint& p) {
  row_.clear();
  add_pose(row_, p.t_s, p.q, p.p_r);
  row_ += '\n';
  out_ << row_;
}

SensorCsvWriter::SensorCsvWriter(std::ostream& out, std::string_view comment) : out_(out) {
  write_comment(out_, comment);
  out_ << "time_s,gyro_x,gyro_y,gyro_z,acc_x,acc_y,acc_z,temp_c,counter\n";
}

void SensorCsvWriter::write(const est::RawSample& s) {
  row_.clear();
  add(row_, s.t_s);
  for (int i = 0; i < 3; ++i)
    add(row_, s.gyro[i]);
  for (int i = 0; i < 3; ++i)
    add(row_, s.accel[i]);
  add(row_, s.temp_c);
  row_ += ',' + std::to_string(s.counter) + '\n';
  out_ << row_;
}

TruthCsvWriter::TruthCsvWriter(std::ostream& out, std::string_view comment) : out_(out) {
  write_comment(out_, comment);
  out_ << "time_s,qw,qx,qy,qz,px,py,pz,phase\n";
}

void TruthCsvWriter::write(const est::sim::TruthSample& s) {
  row_.clear();
  add_pose(row_, s.t_s, s.q, s.p_r);
  row_ += ',' + std::to_string(static_cast<int>(s.phase)) + '\n';
  out_ << row_;
}

}  // namespace gaitd::offline
