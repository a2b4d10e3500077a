// What every transport shares: the state of its link to the device, as reported to the
// daemon and its clients, and the schedule of reopen attempts after a failure.
#pragma once

#include <chrono>
#include <cstdint>
#include <string>
#include <string_view>

namespace gaitd::drivers {

enum class LinkState : std::uint8_t {
  kOpening,  // start() was called; the first open is being tried
  kUp,       // open (socket bound and interface up, device open): data flows
  kDown,     // closed after an error (interface down, read failed); retrying
  kAbsent,   // no such device or interface (ENODEV, ENXIO, ENOENT), or no SocketCAN in
             // this kernel (EAFNOSUPPORT); retrying
};
std::string_view to_string(LinkState s);

// Reopen schedule: initial, 2·initial, 4·initial, ... capped at max.
struct BackoffSettings {
  std::chrono::milliseconds initial{100};
  std::chrono::milliseconds max{5000};
  std::string validate() const;  // empty when valid, else what is wrong
};

class Backoff {
 public:
  explicit Backoff(BackoffSettings s = {}) : s_(s) {}
  std::chrono::milliseconds next();  // initial, then doubling, capped at max
  void reset() { next_ = {}; }

 private:
  BackoffSettings s_;
  std::chrono::milliseconds next_{0};
};

}  // namespace gaitd::drivers
