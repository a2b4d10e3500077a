// Input and output files named on the command line, where "-" means stdin / stdout.
#pragma once

#include <fstream>
#include <istream>
#include <ostream>
#include <string>

namespace gaitd::offline {

// Opens path for reading ("-" = stdin). Throws proto::ConfigError when it cannot.
class InputFile {
 public:
  explicit InputFile(const std::string& path);
  std::istream& stream() { return is_stdin_ ? stdin_ : file_; }
  const std::string& name() const { return name_; }  // for messages: the path or "<stdin>"
  // Not a regular file (a pipe, a FIFO, a terminal): its samples may come as they are made.
  bool live() const { return live_; }

 private:
  bool is_stdin_;
  bool live_ = false;
  std::string name_;
  std::ifstream file_;
  std::istream& stdin_;
};

// Creates path for writing ("-" = stdout). Throws proto::ConfigError when it cannot.
class OutputFile {
 public:
  // what: what the file is for, in messages ("strides file").
  OutputFile(const std::string& path, std::string what);
  std::ostream& stream() { return is_stdout_ ? stdout_ : file_; }
  // Flushes and checks that everything was written; throws proto::ConfigError if not.
  void close();

 private:
  bool is_stdout_;
  std::string path_;
  std::string what_;
  std::ofstream file_;
  std::ostream& stdout_;
};

}  // namespace gaitd::offline
