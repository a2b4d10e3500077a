// Text input line by line, for the readers of recordings (the offline CSV, candump logs):
// std::getline's lines, read in blocks instead of a character at a time and without a copy
// of each line.
#pragma once

#include <cstddef>
#include <istream>
#include <string>
#include <string_view>
#include <vector>

namespace gaitd::proto {

class LineReader {
 public:
  // name names the input in messages.
  LineReader(std::istream& in, std::string name) : in_(in), name_(std::move(name)) {}

  // The next line, as std::getline gives it: the text up to the next '\n' (not included), or
  // the rest of the input when it does not end in one. False at the end of the input. The
  // line stays valid until the next call. Reads what the stream has buffered, never waiting
  // for more than one byte, so that a pipe's lines come as they are written. A read that
  // fails (the stream buffer throws) is an InputError "read error" at the line it stops in.
  bool next(std::string_view& line);

  std::size_t line_number() const { return line_no_; }  // of the last line read, 1-based
  const std::string& name() const { return name_; }

 private:
  bool fill();  // more of the input into buf_; false at its end

  std::istream& in_;
  std::string name_;
  std::vector<char> buf_;  // buf_[pos_, end_) is unread
  std::size_t pos_ = 0, end_ = 0;
  bool eof_ = false;
  std::size_t line_no_ = 0;
};

}  // namespace gaitd::proto
