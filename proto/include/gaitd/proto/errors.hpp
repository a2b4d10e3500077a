// Errors of configuration and input files. Their message is one line that names the file
// and, where known, the line: "cal.json:3: ..." or "walk.csv:17: ...".
//
// Sensor data never throws (bad samples are counted by the estimator); these exceptions are
// for files a person wrote or chose: a calibration file that cannot be used, a CSV recording
// that cannot be read.
#pragma once

#include <cstddef>
#include <filesystem>
#include <stdexcept>
#include <string>
#include <string_view>

namespace gaitd::proto {

// Base of ConfigError and InputError: a problem in a named file, at an optional line.
class FileError : public std::runtime_error {
 public:
  // line = 0: the problem is not at a particular line (for example, an empty file).
  FileError(std::string file, std::size_t line, std::string detail);

  const std::string& file() const { return file_; }
  std::size_t line() const { return line_; }
  const std::string& detail() const { return detail_; }  // the message without "file:line: "

 private:
  std::string file_;
  std::size_t line_;
  std::string detail_;
};

// A configuration problem: a calibration file, or settings that do not fit together.
class ConfigError : public FileError {
 public:
  using FileError::FileError;
};

// A recording that cannot be read: a CSV file with a bad header or a bad line.
class InputError : public FileError {
 public:
  using FileError::FileError;
};

// Throws ConfigError naming the path when it exists but is not a regular file: a device such
// as /dev/zero or a FIFO given as a configuration file would never end, or block. `what`
// names the file's role in the message ("calibration").
void require_regular_file(const std::filesystem::path& path, std::string_view what);

// The whole text of a configuration file (a calibration, a mapping, a DBC). Throws
// ConfigError naming the path when it is not a regular file, cannot be opened or cannot be
// read.
std::string read_config_file(const std::filesystem::path& path, std::string_view what);

}  // namespace gaitd::proto
