// Xsens Xbus over a UART (the MT Low-Level Communication Protocol) and its MTData2 output
// message, as far as gaitd uses them. Specified in proto/xbus.md:
//
//   FA | BID | MID | LEN | [EXT LEN u16 BE if LEN = 0xFF] | data | CS
//   the sum of all bytes after FA, CS included, is 0 modulo 256.
//
// MTData2 (MID 0x36) data is a sequence of items [data id u16 BE][size u8][size bytes]. gaitd
// reads RateOfTurn (0x8020, rad/s), Acceleration (0x4020, m/s²), Temperature (0x0810, °C),
// PacketCounter (0x1020), SampleTimeFine (0x1060, 10 kHz ticks) and StatusWord (0xE020,
// clipping bits); the number format of the real-valued ones is the low two bits of the id.
//
// XbusDecoder is an incremental parser over a byte stream: bounded memory (one maximum-size
// message), resynchronises after garbage without losing a message that starts inside a
// corrupt one, counts every problem (sensor data never throws). Its samples are already in
// SI units: the calibration file for an MTi is the identity (scale 1, bias 0).
#pragma once

#include <Eigen/Core>
#include <array>
#include <cstddef>
#include <cstdint>
#include <memory>
#include <span>
#include <string>
#include <type_traits>
#include <vector>

#include "gaitd/estimator/types.hpp"

namespace gaitd::proto {

inline constexpr std::uint8_t kXbusPreamble = 0xFA;
inline constexpr std::uint8_t kXbusBusIdMaster = 0xFF;  // messages to and from an MTi
inline constexpr std::uint8_t kXbusExtendedLength = 0xFF;
inline constexpr std::uint8_t kXbusMidMtData2 = 0x36;
inline constexpr std::size_t kXbusMaxShortDataLength = 254;
inline constexpr std::size_t kXbusMaxDataLength = 8192 - 7;  // Xsens XS_MAXDATALEN
inline constexpr std::size_t kXbusMaxMessageSize = 8192;

// MTData2 data identifiers (the number-format and coordinate bits, 0x000F, cleared).
inline constexpr std::uint16_t kXdiTemperature = 0x0810;
inline constexpr std::uint16_t kXdiPacketCounter = 0x1020;
inline constexpr std::uint16_t kXdiSampleTimeFine = 0x1060;
inline constexpr std::uint16_t kXdiAcceleration = 0x4020;
inline constexpr std::uint16_t kXdiRateOfTurn = 0x8020;
inline constexpr std::uint16_t kXdiStatusWord = 0xE020;
inline constexpr std::uint16_t kXdiFormatMask = 0x0003;
inline constexpr std::uint16_t kXdiCoordinateMask = 0x000C;  // ENU / NED / NWU: ignored

// StatusWord clipping bits that gaitd turns into kSaturated.
inline constexpr std::uint32_t kXbusStatusClipAcc = 0x00000700;  // ClipAccX|Y|Z
inline constexpr std::uint32_t kXbusStatusClipGyr = 0x00003800;  // ClipGyrX|Y|Z

inline constexpr double kXbusSampleTimeFineHz = 10000.0;

// The number format of a real-valued MTData2 item: the low two bits of its data id.
enum class XbusNumberFormat : std::uint8_t {
  kFloat32 = 0,    // IEEE 754 binary32, 4 bytes
  kFixed1220 = 1,  // i32, value / 2^20, 4 bytes
  kFixed1632 = 2,  // 6 bytes: u32 fraction then i16 integer part; value / 2^32 of the i48
  kFloat64 = 3,    // IEEE 754 binary64, 8 bytes
};

// Bytes per value of a format (4, 4, 6, 8).
std::size_t xbus_value_size(XbusNumberFormat f);

// One value in a format, big-endian, into out (at least xbus_value_size(f) bytes). Fixed-point
// values are rounded to the nearest step and clamped to the format's range
// ([-2048, 2048 - 2^-20] and [-32768, 32768 - 2^-32]); NaN becomes 0 in fixed point.
void store_xbus_value(std::span<std::uint8_t> out, XbusNumberFormat f, double v);
double load_xbus_value(std::span<const std::uint8_t> in, XbusNumberFormat f);

// A complete Xbus message: FA, bus_id, mid, length (extended when data > 254 bytes), data,
// checksum. Empty when data is longer than kXbusMaxDataLength.
std::vector<std::uint8_t> encode_xbus(std::uint8_t mid, std::span<const std::uint8_t> data,
                                      std::uint8_t bus_id = kXbusBusIdMaster);

// Appends one MTData2 item [id][size][data] to payload. False (nothing appended) when data is
// longer than 255 bytes.
bool append_mtdata2_item(std::vector<std::uint8_t>& payload, std::uint16_t data_id,
                         std::span<const std::uint8_t> data);

// What an MTi sends in one MTData2 message, as far as gaitd reads it.
struct MtData2Sample {
  bool has_packet_counter = true;
  std::uint16_t packet_counter = 0;  // wraps at 2^16
  bool has_sample_time_fine = true;
  std::uint32_t sample_time_fine = 0;  // 10 kHz ticks, wraps at 2^32
  bool has_temp = false;
  double temp_c = 0.0;  // °C
  bool has_accel = true;
  Eigen::Vector3d accel_mps2{0, 0, 0};  // specific force, m/s², sensor axes
  bool has_gyro = true;
  Eigen::Vector3d gyro_rad_s{0, 0, 0};  // angular rate, rad/s, sensor axes
  bool has_status = false;
  std::uint32_t status_word = 0;  // StatusWord (kXbusStatusClip* bits)
};

// The MTData2 data (items in the order: Temperature, PacketCounter, SampleTimeFine,
// Acceleration, RateOfTurn, StatusWord; the absent ones left out) with the real values in
// format f (coordinate bits 0 = ENU).
std::vector<std::uint8_t> mtdata2_payload(const MtData2Sample& s,
                                          XbusNumberFormat f = XbusNumberFormat::kFloat32);

// encode_xbus(kXbusMidMtData2, mtdata2_payload(s, f)).
std::vector<std::uint8_t> encode_mtdata2(const MtData2Sample& s,
                                         XbusNumberFormat f = XbusNumberFormat::kFloat32);

struct XbusDecoderSettings {
  // Time from the PacketCounter when a message has no SampleTimeFine: t = n / rate, with n
  // the unwrapped counter. 0 = not configured (such samples get t_s = 0, counted as no_time).
  double packet_rate_hz = 0.0;
  // false: only bus id 0xFF (an MTi on its own UART) starts a message; true: any bus id
  // (weaker resynchronisation).
  bool accept_any_bus_id = false;

  // Empty when the settings can be used; otherwise what is wrong, in words.
  std::string validate() const;
};

// Counted conditions of an XbusDecoder. Every byte fed is, eventually, either part of an
// accepted message, or skipped, or still buffered:
//   bytes_in = (bytes of accepted messages) + bytes_skipped + buffered().
struct XbusCounters {
  std::uint64_t bytes_in = 0;         // bytes fed
  std::uint64_t messages_ok = 0;      // messages accepted (checksum and structure good)
  std::uint64_t samples = 0;          // samples produced
  std::uint64_t checksum_errors = 0;  // a header, but the checksum did not match
  std::uint64_t bytes_skipped = 0;    // bytes dropped while searching for a message (garbage,
                                      // and the preamble of each rejected candidate)
  std::uint64_t length_errors = 0;    // extended length > kXbusMaxDataLength; MTData2 items
                                      // that do not fill the data exactly; a known item of
                                      // the wrong size (that item is ignored)
  std::uint64_t unknown_mids = 0;     // accepted messages other than MTData2 (skipped)
  std::uint64_t unknown_items = 0;    // MTData2 items gaitd does not read (skipped)
  std::uint64_t missing_channel = 0;  // MTData2 messages without RateOfTurn or without
                                      // Acceleration (a sample only if one of them is there)
  std::uint64_t no_time = 0;          // samples without a time source (t_s = 0)
  std::uint64_t counter_gaps = 0;     // PacketCounter not the successor of the previous one
  std::uint64_t saturated = 0;        // samples flagged kSaturated (StatusWord clipping)

  bool operator==(const XbusCounters&) const = default;
};

class XbusDecoder {
 public:
  // Precondition: settings.validate() is empty (checked: throws std::invalid_argument).
  explicit XbusDecoder(const XbusDecoderSettings& settings = {});

  // Feeds bytes (any split gives the same result) and calls on_sample(const est::RawSample&)
  // for each MTData2 message with RateOfTurn or Acceleration, in order. The reference is
  // valid during the call only; on_sample must not call feed(). No allocation.
  //
  // The sample: gyro in rad/s and accel in m/s² (SI already); a missing one of the two is
  // left 0 and flagged kMissingChannel. temp_c / has_temp from Temperature; counter /
  // has_counter from PacketCounter (kCounterGap when it skips or repeats); t_s from the
  // unwrapped SampleTimeFine, else from the unwrapped PacketCounter and packet_rate_hz, else
  // 0; kSaturated from the StatusWord clipping bits.
  template <class F>
  void feed(std::span<const std::uint8_t> bytes, F&& on_sample) {
    using Fn = std::remove_reference_t<F>;
    feed_impl(bytes, const_cast<void*>(static_cast<const void*>(std::addressof(on_sample))),
              [](void* ctx, const est::RawSample& s) { (*static_cast<Fn*>(ctx))(s); });
  }

  // Appends the decoded samples to out (not cleared); returns the number appended.
  std::size_t feed(std::span<const std::uint8_t> bytes, std::vector<est::RawSample>& out);

  // Drops the buffered bytes (counted as skipped). Time base and counter continuity are kept.
  void reset();

  const XbusCounters& counters() const { return counters_; }
  const XbusDecoderSettings& settings() const { return settings_; }
  std::size_t buffered() const { return n_; }  // bytes held for an incomplete message

 private:
  using Sink = void (*)(void* ctx, const est::RawSample& s);
  void feed_impl(std::span<const std::uint8_t> bytes, void* ctx, Sink sink);
  void parse(void* ctx, Sink sink);
  // true: accepted and consumed; false: rejected, the search resumes one byte later.
  bool accept_message(std::uint8_t mid, std::span<const std::uint8_t> data, void* ctx, Sink sink);
  bool decode_mtdata2(std::span<const std::uint8_t> data, void* ctx, Sink sink);

  XbusDecoderSettings settings_;
  std::array<std::uint8_t, kXbusMaxMessageSize> buf_{};
  std::size_t n_ = 0;  // valid bytes in buf_

  XbusCounters counters_;
  bool have_counter_ = false;
  std::uint16_t prev_counter_ = 0;
  std::int64_t counter_ext_ = 0;  // unwrapped packet counter
  bool pending_gap_ = false;      // a gap seen in a message that produced no sample
  bool have_stf_ = false;
  std::uint32_t prev_stf_ = 0;
  std::int64_t stf_ext_ = 0;  // unwrapped SampleTimeFine, ticks
  est::RawSample sample_;     // reused
};

}  // namespace gaitd::proto
