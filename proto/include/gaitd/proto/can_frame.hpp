// A CAN frame as gaitd's decoders see it: independent of the Linux headers, so that the
// codecs build and test anywhere. drivers/ converts to and from struct can_frame /
// struct canfd_frame.
#pragma once

#include <array>
#include <cstdint>
#include <span>

namespace gaitd::proto {

struct CanFrame {
  std::uint32_t id = 0;          // 11-bit (standard) or 29-bit (extended) identifier
  bool extended = false;         // 29-bit identifier
  bool fd = false;               // CAN FD frame (up to 64 data bytes)
  std::uint8_t len = 0;          // data length in bytes: 0..8 classic, 0..64 FD
  std::array<std::uint8_t, 64> data{};
  double t_s = 0.0;              // receive time stamp, s (kernel time stamp when known)

  std::span<const std::uint8_t> payload() const { return {data.data(), len}; }
};

}  // namespace gaitd::proto
