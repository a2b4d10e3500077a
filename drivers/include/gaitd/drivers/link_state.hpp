// The state of a transport's link to its device, as reported to the daemon and its clients.
#pragma once

#include <algorithm>
#include <string_view>

namespace gaitd::drivers {

enum class LinkState {
  kOpening,  // not opened yet, or trying again
  kUp,       // open and reading
  kDown,     // closed after an error (device absent, interface down); retrying with backoff
};

constexpr std::string_view to_string(LinkState s) {
  switch (s) {
    case LinkState::kOpening:
      return "opening";
    case LinkState::kUp:
      return "up";
    case LinkState::kDown:
      return "down";
  }
  return "?";
}

// Exponential backoff between reopen attempts: initial, ×2 each failure, capped; reset once
// the link is up.
class Backoff {
 public:
  Backoff(double initial_s = 0.1, double max_s = 5.0) : initial_s_(initial_s), max_s_(max_s) {}
  double next() {
    const double d = current_s_ > 0.0 ? current_s_ : initial_s_;
    current_s_ = std::min(max_s_, d * 2.0);
    return d;
  }
  void reset() { current_s_ = 0.0; }

 private:
  double initial_s_, max_s_;
  double current_s_ = 0.0;
};

}  // namespace gaitd::drivers
