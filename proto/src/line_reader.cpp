#include "gaitd/proto/line_reader.hpp"

#include <algorithm>
#include <cstring>
#include <exception>

#include "gaitd/proto/errors.hpp"

namespace gaitd::proto {

// Appends what the stream has buffered (or, when it has nothing buffered, the next byte,
// which waits for the input as std::getline would) to buf_[0, end_), after moving the unread
// part to the front.
bool LineReader::fill() {
  if (eof_)
    return false;
  if (pos_ > 0) {
    std::copy(buf_.begin() + static_cast<std::ptrdiff_t>(pos_),
              buf_.begin() + static_cast<std::ptrdiff_t>(end_), buf_.begin());
    end_ -= pos_;
    pos_ = 0;
  }
  if (buf_.size() - end_ < 4096)
    buf_.resize(std::max<std::size_t>(2 * buf_.size(), 64 * 1024));
  std::streambuf* const sb = in_.rdbuf();
  try {
    const std::streamsize room = static_cast<std::streamsize>(buf_.size() - end_);
    const std::streamsize avail = sb == nullptr ? -1 : sb->in_avail();
    if (avail > 0) {
      end_ += static_cast<std::size_t>(sb->sgetn(buf_.data() + end_, std::min(avail, room)));
      return true;
    }
    const int c = sb == nullptr ? std::char_traits<char>::eof() : sb->sbumpc();
    if (std::char_traits<char>::eq_int_type(c, std::char_traits<char>::eof())) {
      eof_ = true;
      return false;
    }
    buf_[end_++] = std::char_traits<char>::to_char_type(c);
    return true;
  } catch (const std::exception&) {  // the stream buffer's read failed
    ++line_no_;
    throw InputError(name_, line_no_, "read error");
  }
}

bool LineReader::next(std::string_view& line) {
  std::size_t searched = pos_;
  for (;;) {
    // (Not memchr on an empty range: buf_ has no storage before the first fill.)
    const void* nl =
        searched < end_ ? std::memchr(buf_.data() + searched, '\n', end_ - searched) : nullptr;
    if (nl != nullptr) {
      const std::size_t at = static_cast<std::size_t>(static_cast<const char*>(nl) - buf_.data());
      line = std::string_view(buf_.data() + pos_, at - pos_);
      pos_ = at + 1;
      ++line_no_;
      return true;
    }
    const std::size_t done = end_ - pos_;  // searched already, and kept by fill()
    if (!fill()) {
      if (pos_ == end_)
        return false;
      line = std::string_view(buf_.data() + pos_, end_ - pos_);
      pos_ = end_;
      ++line_no_;
      return true;
    }
    searched = pos_ + done;
  }
}

}  // namespace gaitd::proto
