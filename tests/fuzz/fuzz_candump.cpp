// candump -L log lines (proto/candump-log.md): the input split into lines, each parsed, and
// the whole input read through CandumpReader.
//
// Asserts: only InputError escapes, with a one-line message naming file:line; a parsed frame
// has a valid id, length and a finite time stamp; format → parse of a parsed data frame
// gives the same frame (time to the microsecond); CandumpReader reads the same records as
// the line-by-line parse.
#include <algorithm>
#include <cmath>
#include <cstdint>
#include <sstream>
#include <string>
#include <string_view>
#include <vector>

#include "fuzz_support.hpp"
#include "gaitd/proto/candump_log.hpp"
#include "gaitd/proto/errors.hpp"

using namespace gaitd;
using namespace gaitd::proto;

namespace {

bool valid_fd_length(std::size_t n) {
  return n <= 8 || n == 12 || n == 16 || n == 20 || n == 24 || n == 32 || n == 48 || n == 64;
}

void check_record(const CandumpRecord& r) {
  const CanFrame& f = r.frame;
  FUZZ_CHECK(f.extended ? f.id <= 0x1FFFFFFF : f.id <= 0x7FF);
  FUZZ_CHECK(f.fd ? valid_fd_length(f.len) : f.len <= 8);
  FUZZ_CHECK(!r.remote || f.len == 0);
  FUZZ_CHECK(!r.iface.empty());
  FUZZ_CHECK(std::isfinite(f.t_s));
  if (r.remote || r.error_frame)
    return;
  const std::string text = format_candump_line(f, r.iface);
  std::optional<CandumpRecord> back;
  try {
    back = parse_candump_line(text, "formatted.log", 1);
  } catch (const InputError& e) {
    std::fprintf(stderr, "formatted line does not parse: %s\n%s\n", text.c_str(), e.what());
    FUZZ_CHECK(false);
  }
  FUZZ_CHECK(back.has_value());
  const CanFrame& g = back->frame;
  FUZZ_CHECK(back->iface == r.iface && !back->remote && !back->error_frame);
  FUZZ_CHECK(g.id == f.id && g.extended == f.extended && g.fd == f.fd && g.len == f.len);
  FUZZ_CHECK(std::equal(f.data.begin(), f.data.begin() + f.len, g.data.begin()));
  FUZZ_CHECK(std::abs(g.t_s - f.t_s) <= 5.1e-7 + 1e-15 * std::abs(f.t_s));
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string text(reinterpret_cast<const char*>(data), size);
  std::vector<std::size_t> ok_lines;  // line numbers of the records parsed
  std::size_t first_error = 0;        // line of the first malformed line, 0 = none
  std::size_t line_no = 0;
  std::istringstream lines(text);
  for (std::string line; std::getline(lines, line);) {
    ++line_no;
    try {
      if (auto r = parse_candump_line(line, "fuzz.log", line_no)) {
        check_record(*r);
        if (first_error == 0)
          ok_lines.push_back(line_no);
      }
    } catch (const InputError& e) {
      const std::string prefix = "fuzz.log:" + std::to_string(line_no) + ": ";
      FUZZ_CHECK(std::string_view(e.what()).substr(0, prefix.size()) == prefix);
      FUZZ_CHECK(std::string_view(e.what()).find('\n') == std::string_view::npos);
      if (first_error == 0)
        first_error = line_no;
    }
  }

  // The reader: the same records, then the same error.
  std::istringstream in(text);
  CandumpReader reader(in, "fuzz.log");
  std::size_t n = 0;
  CandumpRecord rec;
  try {
    while (reader.next(rec)) {
      FUZZ_CHECK(n < ok_lines.size() && reader.line() == ok_lines[n]);
      ++n;
    }
    FUZZ_CHECK(first_error == 0);
  } catch (const InputError&) {
    FUZZ_CHECK(reader.line() == first_error);
  }
  FUZZ_CHECK(n == ok_lines.size());
  return 0;
}
