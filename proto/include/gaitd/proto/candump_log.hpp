// candump -L log lines (proto/candump-log.md): parse and format.
#pragma once

#include <cstddef>
#include <istream>
#include <optional>
#include <string>
#include <string_view>

#include "gaitd/proto/can_frame.hpp"
#include "gaitd/proto/line_reader.hpp"

namespace gaitd::proto {

inline constexpr std::uint32_t kCanErrFlag = 0x20000000u;  // CAN_ERR_FLAG of linux/can.h

struct CandumpRecord {
  CanFrame frame;  // t_s = the log's time stamp
  std::string iface;
  bool error_frame = false;  // id had CAN_ERR_FLAG: frame.id holds the error class bits
  bool remote = false;       // an RTR frame (no data)
};

// One line. Blank and '#' lines give nullopt; a malformed line throws InputError naming
// file and line.
std::optional<CandumpRecord> parse_candump_line(std::string_view line, const std::string& file,
                                                std::size_t line_no);
// The same into out, whose storage is reused: false for a blank or '#' line (out unchanged).
// After a throw, out holds part of the line.
bool parse_candump_line(std::string_view line, const std::string& file, std::size_t line_no,
                        CandumpRecord& out);

// "(1436509052.249713) vcan0 123#DEADBEEF" for frame (its t_s as the time stamp).
std::string format_candump_line(const CanFrame& frame, std::string_view iface);

// Reads a log line by line (never the whole file), in blocks (proto::LineReader).
class CandumpReader {
 public:
  CandumpReader(std::istream& in, std::string name) : lines_(in, std::move(name)) {}
  // False at the end of the file. Throws InputError on a malformed line, or "read error".
  bool next(CandumpRecord& out);
  std::size_t line() const { return lines_.line_number(); }

 private:
  LineReader lines_;
};

}  // namespace gaitd::proto
