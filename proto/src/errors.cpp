#include "gaitd/proto/errors.hpp"

#include <fstream>
#include <sstream>
#include <utility>

namespace gaitd::proto {
namespace {

// Control characters escaped: a file's own text quoted in a message (a key or a name with a
// "\n" escape in it, found by fuzzing) must not break the message's one line.
std::string one_line(const std::string& text) {
  std::string out;
  for (const char ch : text) {
    const auto c = static_cast<unsigned char>(ch);
    if (c == '\n') {
      out += "\\n";
    } else if (c == '\r') {
      out += "\\r";
    } else if (c < 0x20 || c == 0x7f) {
      static constexpr char kHex[] = "0123456789abcdef";
      out += "\\x";
      out += kHex[c >> 4];
      out += kHex[c & 0xF];
    } else {
      out += ch;
    }
  }
  return out;
}

std::string compose(const std::string& file, std::size_t line, const std::string& detail) {
  std::string s = one_line(file);
  if (line > 0)
    s += ":" + std::to_string(line);
  return s + ": " + one_line(detail);
}

}  // namespace

FileError::FileError(std::string file, std::size_t line, std::string detail)
    : std::runtime_error(compose(file, line, detail)),
      file_(std::move(file)),
      line_(line),
      detail_(std::move(detail)) {}

void require_regular_file(const std::filesystem::path& path, std::string_view what) {
  std::error_code ec;
  if (std::filesystem::exists(path, ec) && !std::filesystem::is_regular_file(path, ec)) {
    throw ConfigError(path.string(), 0,
                      "not a regular file: cannot be the " + std::string(what) + " file");
  }
}

std::string read_config_file(const std::filesystem::path& path, std::string_view what) {
  require_regular_file(path, what);
  const std::string w(what);
  std::ifstream in(path, std::ios::binary);
  if (!in)
    throw ConfigError(path.string(), 0, "cannot open the " + w + " file");
  std::ostringstream buf;
  buf << in.rdbuf();
  if (in.bad())
    throw ConfigError(path.string(), 0, "cannot read the " + w + " file");
  return buf.str();
}

}  // namespace gaitd::proto
