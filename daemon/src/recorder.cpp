#include "recorder.hpp"

#include <fmt/format.h>
#include <cerrno>
#include <cstring>
#include <stdexcept>

namespace gaitd::daemon {

Recorder::Recorder(const std::filesystem::path& file, const std::vector<std::string>& comment_lines)
    : path_(file) {
  std::error_code ec;
  std::filesystem::create_directories(file.parent_path(), ec);
  if (ec) {
    throw std::runtime_error("recording: cannot create " + file.parent_path().string() + ": " +
                             ec.message());
  }
  out_.open(file, std::ios::out | std::ios::trunc);
  if (!out_)
    throw std::runtime_error("recording: cannot create " + file.string() + ": " +
                             std::strerror(errno));
  for (const std::string& c : comment_lines)
    out_ << "# " << c << '\n';
}

void Recorder::write(const est::RawSample& s) {
  if (!header_) {
    // The columns are fixed by the first sample: a sensor reports a temperature or not.
    with_temp_ = s.has_temp;
    out_ << "time_s,gyro_x,gyro_y,gyro_z,acc_x,acc_y,acc_z" << (with_temp_ ? ",temp_c" : "")
         << '\n';
    header_ = true;
  }
  line_.clear();
  // Full precision (17 significant digits round-trip a double): the same samples give the
  // same strides when analysed again.
  fmt::format_to(std::back_inserter(line_), "{},{},{},{},{},{},{}", s.t_s, s.gyro.x(), s.gyro.y(),
                 s.gyro.z(), s.accel.x(), s.accel.y(), s.accel.z());
  if (with_temp_) {
    if (s.has_temp)
      last_temp_c_ = s.temp_c;
    fmt::format_to(std::back_inserter(line_), ",{}", last_temp_c_);
  }
  line_ += '\n';
  out_ << line_;
  ++samples_;
}

void Recorder::flush() {
  out_.flush();
}

}  // namespace gaitd::daemon
