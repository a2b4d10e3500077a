#include "file_streams.hpp"

#include <sys/stat.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>
#include <iostream>
#include <utility>

#include "gaitd/proto/errors.hpp"

namespace gaitd::offline {
namespace {

std::string reason() {
  return errno != 0 ? std::string(": ") + std::strerror(errno) : "";
}

}  // namespace

InputFile::InputFile(const std::string& path)
    : is_stdin_(path == "-"), name_(is_stdin_ ? "<stdin>" : path), stdin_(std::cin) {
  struct stat st {};
  if (is_stdin_) {
    live_ = ::fstat(STDIN_FILENO, &st) != 0 || !S_ISREG(st.st_mode);
    return;
  }
  errno = 0;
  file_.open(path, std::ios::binary);
  if (!file_)
    throw proto::ConfigError(path, 0, "cannot open the input file" + reason());
  live_ = ::stat(path.c_str(), &st) != 0 || !S_ISREG(st.st_mode);
}

OutputFile::OutputFile(const std::string& path, std::string what)
    : is_stdout_(path == "-"), path_(path), what_(std::move(what)), stdout_(std::cout) {
  if (is_stdout_)
    return;
  errno = 0;
  file_.open(path, std::ios::binary | std::ios::trunc);
  if (!file_)
    throw proto::ConfigError(path, 0, "cannot create the " + what_ + reason());
}

void OutputFile::close() {
  errno = 0;
  stream().flush();
  if (!stream()) {
    throw proto::ConfigError(is_stdout_ ? "<stdout>" : path_, 0,
                             "cannot write the " + what_ + reason());
  }
  if (!is_stdout_)
    file_.close();
}

}  // namespace gaitd::offline
