// A stream buffer for the readers' tests: its text in pieces of given sizes, as a pipe or a
// terminal gives it, and optionally a read that fails.
#pragma once

#include <algorithm>
#include <cstddef>
#include <ios>
#include <streambuf>
#include <string>
#include <utility>
#include <vector>

namespace gaitd::test {

// A stream buffer that hands out its text in pieces of the given sizes (cycled), like a pipe
// or a terminal: in_avail() tells only what the current piece holds. With fail_at, reading
// past that many bytes throws, as std::filebuf does when read() fails.
class PiecesBuf : public std::streambuf {
 public:
  PiecesBuf(std::string text, std::vector<std::size_t> pieces,
            std::size_t fail_at = std::string::npos)
      : text_(std::move(text)), pieces_(std::move(pieces)), fail_at_(fail_at) {}

 protected:
  int_type underflow() override {
    if (pos_ >= text_.size())
      return traits_type::eof();
    if (pos_ >= fail_at_)
      throw std::ios_base::failure("read failed");
    std::size_t n = std::min(pieces_[next_++ % pieces_.size()], text_.size() - pos_);
    if (fail_at_ != std::string::npos)
      n = std::min(n, fail_at_ - pos_);
    char* b = text_.data() + pos_;
    setg(b, b, b + n);
    pos_ += n;
    return traits_type::to_int_type(*b);
  }

 private:
  std::string text_;
  std::vector<std::size_t> pieces_;
  std::size_t fail_at_;
  std::size_t pos_ = 0, next_ = 0;
};

}  // namespace gaitd::test
