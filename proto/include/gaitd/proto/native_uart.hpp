// The native UART frame, version 1: gaitd's own serial protocol for a foot-mounted IMU. The
// format is specified in proto/native-uart-v1.md:
//
//   A5 5A | len | type | counter u16 LE | timestamp_us u32 LE | payload | CRC-16 LE
//          \_______________ len bytes: type .. payload _____/
//   CRC-16/CCITT-FALSE over len .. payload.
//
// Type 0x01 (IMU sample v1, len = 22): gyro x,y,z i16 LE, accel x,y,z i16 LE (ADC counts),
// temperature i16 LE in 0.01 °C (0x8000 = none), status u8 (bit 0 gyro saturated, bit 1 accel
// saturated). The counts are the sensor's raw output; the calibration file gives them meaning.
//
// NativeUartDecoder is an incremental parser over a byte stream: it holds at most one
// maximum-size frame, resynchronises after garbage without losing a frame that starts inside
// a corrupt one, and reports every problem as a counter (sensor data never throws).
#pragma once

#include <array>
#include <cstddef>
#include <cstdint>
#include <memory>
#include <span>
#include <type_traits>
#include <vector>

#include "gaitd/estimator/types.hpp"

namespace gaitd::proto {

inline constexpr std::uint8_t kNativeUartSync0 = 0xA5;
inline constexpr std::uint8_t kNativeUartSync1 = 0x5A;
inline constexpr std::uint8_t kNativeUartVersion = 1;  // of the framing and of type 0x01

// Frame types.
inline constexpr std::uint8_t kNativeUartTypeImuV1 = 0x01;

// Sizes, bytes. "length" is the value of the len field (type .. payload).
inline constexpr std::size_t kNativeUartHeaderLength = 7;  // type + counter + timestamp
inline constexpr std::size_t kNativeUartMinLength = 7;     // a frame without payload
inline constexpr std::size_t kNativeUartMaxLength = 255;   // u8
inline constexpr std::size_t kNativeUartOverhead = 5;      // sync (2) + len (1) + CRC (2)
inline constexpr std::size_t kNativeUartMaxPayload = kNativeUartMaxLength - kNativeUartHeaderLength;
inline constexpr std::size_t kNativeUartMaxFrameSize = kNativeUartMaxLength + kNativeUartOverhead;
inline constexpr std::size_t kNativeUartImuV1Payload = 15;  // 6 × i16 + i16 + u8
inline constexpr std::size_t kNativeUartImuV1Length =
    kNativeUartHeaderLength + kNativeUartImuV1Payload;
inline constexpr std::size_t kNativeUartImuV1FrameSize =
    kNativeUartImuV1Length + kNativeUartOverhead;

// Type 0x01 status bits (the others are reserved: sent as 0, ignored by the decoder).
inline constexpr std::uint8_t kNativeUartGyroSaturated = 1u << 0;
inline constexpr std::uint8_t kNativeUartAccelSaturated = 1u << 1;

// Temperature value meaning "no temperature".
inline constexpr std::int16_t kNativeUartNoTemperature = INT16_MIN;  // 0x8000

// A count at or beyond this magnitude (+32767, −32767, −32768) is full scale: saturated,
// whatever the status bits say.
inline constexpr int kNativeUartFullScaleCounts = 32767;

// One type-0x01 frame's content, as the sensor sends it.
struct NativeUartSample {
  std::uint16_t counter = 0;                             // sample counter, wraps at 2^16
  std::uint32_t timestamp_us = 0;                        // sensor clock, µs, wraps at 2^32
  std::array<std::int16_t, 3> gyro{0, 0, 0};             // gyroscope x, y, z, ADC counts
  std::array<std::int16_t, 3> accel{0, 0, 0};            // accelerometer x, y, z, ADC counts
  std::int16_t temp_centi_c = kNativeUartNoTemperature;  // 0.01 °C; kNativeUartNoTemperature
  std::uint8_t status = 0;                               // kNativeUart*Saturated bits
};

// CRC-16/CCITT-FALSE (poly 0x1021, init 0xFFFF, not reflected, no final xor). Check value:
// crc16_ccitt_false("123456789") = 0x29B1. `crc` continues a previous computation.
std::uint16_t crc16_ccitt_false(std::span<const std::uint8_t> bytes, std::uint16_t crc = 0xFFFF);

// Writes the type-0x01 frame for s into out; returns the bytes written
// (kNativeUartImuV1FrameSize), or 0 when out is shorter than that (nothing written).
std::size_t encode_native_uart(const NativeUartSample& s, std::span<std::uint8_t> out);

// The type-0x01 frame for s (kNativeUartImuV1FrameSize bytes).
std::vector<std::uint8_t> encode_native_uart(const NativeUartSample& s);

// A frame of any type (for other types, tests and simulators). Empty when payload is longer
// than kNativeUartMaxPayload.
std::vector<std::uint8_t> encode_native_uart_frame(std::uint8_t type, std::uint16_t counter,
                                                   std::uint32_t timestamp_us,
                                                   std::span<const std::uint8_t> payload);

// Counted conditions of a NativeUartDecoder. Every byte fed is, eventually, either part of an
// accepted frame, or skipped, or still buffered:
//   bytes_in = (bytes of accepted frames) + bytes_skipped + buffered().
struct NativeUartCounters {
  std::uint64_t bytes_in = 0;       // bytes fed
  std::uint64_t frames_ok = 0;      // frames accepted (CRC good, length good), of any type
  std::uint64_t samples = 0;        // type-0x01 frames turned into samples
  std::uint64_t crc_errors = 0;     // a sync pair and length, but the CRC did not match
  std::uint64_t bytes_skipped = 0;  // bytes dropped while searching for a frame (garbage,
                                    // and the first byte of each rejected candidate frame)
  std::uint64_t unknown_types = 0;  // accepted frames of a type other than 0x01 (skipped)
  std::uint64_t length_errors = 0;  // len < 7, or a good-CRC type-0x01 frame with len < 22
  std::uint64_t counter_gaps = 0;   // type-0x01 counter not the successor of the previous one
  std::uint64_t saturated = 0;      // samples flagged kSaturated

  bool operator==(const NativeUartCounters&) const = default;
};

class NativeUartDecoder {
 public:
  // Feeds bytes (any split: one byte at a time gives the same result as all at once) and
  // calls on_sample(const est::RawSample&) for each decoded type-0x01 frame, in order. The
  // reference is valid during the call only; on_sample must not call feed(). No allocation.
  //
  // The sample: t_s from the unwrapped timestamp (s), counter, has_counter = true,
  // temp_c / has_temp, gyro and accel in counts, flags kSaturated (status bits or a count at
  // full scale) and kCounterGap (counter skipped, or repeated).
  template <class F>
  void feed(std::span<const std::uint8_t> bytes, F&& on_sample) {
    using Fn = std::remove_reference_t<F>;
    feed_impl(bytes, const_cast<void*>(static_cast<const void*>(std::addressof(on_sample))),
              [](void* ctx, const est::RawSample& s) { (*static_cast<Fn*>(ctx))(s); });
  }

  // Appends the decoded samples to out (not cleared: reuse it to avoid allocation); returns
  // the number appended.
  std::size_t feed(std::span<const std::uint8_t> bytes, std::vector<est::RawSample>& out);

  // Drops the buffered bytes (counted as skipped), e.g. after the port was reopened. The
  // time base and the counter continuity are kept; counters are not reset.
  void reset();

  const NativeUartCounters& counters() const { return counters_; }
  std::size_t buffered() const { return n_; }  // bytes held for an incomplete frame

 private:
  using Sink = void (*)(void* ctx, const est::RawSample& s);
  void feed_impl(std::span<const std::uint8_t> bytes, void* ctx, Sink sink);
  void parse(void* ctx, Sink sink);
  // true: the candidate frame at buf_[p] (CRC already good) is accepted and consumed; false:
  // it is rejected and the search resumes one byte after its first sync byte.
  bool accept_frame(std::size_t p, std::size_t length, void* ctx, Sink sink);

  std::array<std::uint8_t, kNativeUartMaxFrameSize> buf_{};
  std::size_t n_ = 0;  // valid bytes in buf_

  NativeUartCounters counters_;
  bool have_prev_ = false;
  std::uint16_t prev_counter_ = 0;
  std::uint32_t prev_timestamp_us_ = 0;
  std::int64_t time_us_ = 0;  // unwrapped sensor time of the previous sample, µs
  est::RawSample sample_;     // reused
};

}  // namespace gaitd::proto
