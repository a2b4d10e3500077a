#include "gaitd/drivers/link_state.hpp"

#include <algorithm>

namespace gaitd::drivers {

std::string_view to_string(LinkState s) {
  switch (s) {
    case LinkState::kOpening:
      return "opening";
    case LinkState::kUp:
      return "up";
    case LinkState::kDown:
      return "down";
    case LinkState::kAbsent:
      return "absent";
  }
  return "?";
}

std::string BackoffSettings::validate() const {
  std::string out;
  if (initial.count() <= 0)
    out += "backoff.initial: must be > 0 ms\n";
  if (max < initial)
    out += "backoff.max: must be >= backoff.initial\n";
  return out;
}

std::chrono::milliseconds Backoff::next() {
  next_ = next_.count() <= 0 ? s_.initial : std::min(next_ * 2, s_.max);
  return next_;
}

}  // namespace gaitd::drivers
