#include "gaitd/proto/errors.hpp"

#include <utility>

namespace gaitd::proto {
namespace {

std::string compose(const std::string& file, std::size_t line, const std::string& detail) {
  std::string s = file;
  if (line > 0)
    s += ":" + std::to_string(line);
  return s + ": " + detail;
}

}  // namespace

FileError::FileError(std::string file, std::size_t line, std::string detail)
    : std::runtime_error(compose(file, line, detail)),
      file_(std::move(file)),
      line_(line),
      detail_(std::move(detail)) {}

}  // namespace gaitd::proto
