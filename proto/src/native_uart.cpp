// The native UART frame v1 (proto/native-uart-v1.md).
#include "gaitd/proto/native_uart.hpp"

#include <algorithm>
#include <cstring>

#include "gaitd/proto/byte_order.hpp"

namespace gaitd::proto {
namespace {

constexpr std::array<std::uint16_t, 256> make_crc_table() {
  std::array<std::uint16_t, 256> table{};
  for (unsigned i = 0; i < 256; ++i) {
    auto c = static_cast<std::uint16_t>(i << 8);
    for (int bit = 0; bit < 8; ++bit) {
      c = (c & 0x8000u) != 0 ? static_cast<std::uint16_t>((c << 1) ^ 0x1021u)
                             : static_cast<std::uint16_t>(c << 1);
    }
    table[i] = c;
  }
  return table;
}

constexpr std::array<std::uint16_t, 256> kCrcTable = make_crc_table();

bool at_full_scale(std::int16_t v) {
  return v >= kNativeUartFullScaleCounts || v <= -kNativeUartFullScaleCounts;
}

// Writes a whole frame into out, which holds payload.size() + 12 bytes (checked by callers).
void write_frame(std::span<std::uint8_t> out, std::uint8_t type, std::uint16_t counter,
                 std::uint32_t timestamp_us, std::span<const std::uint8_t> payload) {
  const std::size_t length = kNativeUartHeaderLength + payload.size();
  out[0] = kNativeUartSync0;
  out[1] = kNativeUartSync1;
  out[2] = static_cast<std::uint8_t>(length);
  out[3] = type;
  store_u16_le(out.subspan(4), counter);
  store_u32_le(out.subspan(6), timestamp_us);
  std::copy(payload.begin(), payload.end(), out.begin() + 10);
  const std::uint16_t crc = crc16_ccitt_false(out.subspan(2, length + 1));
  store_u16_le(out.subspan(3 + length), crc);
}

std::array<std::uint8_t, kNativeUartImuV1Payload> imu_payload(const NativeUartSample& s) {
  std::array<std::uint8_t, kNativeUartImuV1Payload> p{};
  const std::span<std::uint8_t> out(p);
  for (std::size_t i = 0; i < 3; ++i) {
    store_i16_le(out.subspan(2 * i), s.gyro[i]);
    store_i16_le(out.subspan(6 + 2 * i), s.accel[i]);
  }
  store_i16_le(out.subspan(12), s.temp_centi_c);
  p[14] = s.status;
  return p;
}

}  // namespace

std::uint16_t crc16_ccitt_false(std::span<const std::uint8_t> bytes, std::uint16_t crc) {
  for (const std::uint8_t b : bytes)
    crc = static_cast<std::uint16_t>((crc << 8) ^ kCrcTable[((crc >> 8) ^ b) & 0xFFu]);
  return crc;
}

std::size_t encode_native_uart(const NativeUartSample& s, std::span<std::uint8_t> out) {
  if (out.size() < kNativeUartImuV1FrameSize)
    return 0;
  const auto payload = imu_payload(s);
  write_frame(out, kNativeUartTypeImuV1, s.counter, s.timestamp_us, payload);
  return kNativeUartImuV1FrameSize;
}

std::vector<std::uint8_t> encode_native_uart(const NativeUartSample& s) {
  std::vector<std::uint8_t> frame(kNativeUartImuV1FrameSize);
  encode_native_uart(s, frame);
  return frame;
}

std::vector<std::uint8_t> encode_native_uart_frame(std::uint8_t type, std::uint16_t counter,
                                                   std::uint32_t timestamp_us,
                                                   std::span<const std::uint8_t> payload) {
  if (payload.size() > kNativeUartMaxPayload)
    return {};
  std::vector<std::uint8_t> frame(payload.size() + kNativeUartHeaderLength + kNativeUartOverhead);
  write_frame(frame, type, counter, timestamp_us, payload);
  return frame;
}

// ---- decoder ----------------------------------------------------------------------------

std::size_t NativeUartDecoder::feed(std::span<const std::uint8_t> bytes,
                                    std::vector<est::RawSample>& out) {
  const std::size_t before = out.size();
  feed(bytes, [&out](const est::RawSample& s) { out.push_back(s); });
  return out.size() - before;
}

void NativeUartDecoder::reset() {
  counters_.bytes_skipped += n_;
  n_ = 0;
}

void NativeUartDecoder::feed_impl(std::span<const std::uint8_t> bytes, void* ctx, Sink sink) {
  counters_.bytes_in += bytes.size();
  while (!bytes.empty()) {
    // parse() always leaves fewer than buf_.size() bytes (an incomplete frame), so k > 0.
    const std::size_t k = std::min(bytes.size(), buf_.size() - n_);
    std::memcpy(buf_.data() + n_, bytes.data(), k);
    n_ += k;
    bytes = bytes.subspan(k);
    parse(ctx, sink);
  }
}

void NativeUartDecoder::parse(void* ctx, Sink sink) {
  std::size_t p = 0;  // start of the candidate frame
  const auto skip = [&](std::size_t k) {
    p += k;
    counters_.bytes_skipped += k;
  };
  while (p < n_) {
    const std::size_t avail = n_ - p;
    if (buf_[p] != kNativeUartSync0) {
      const void* hit =
          avail > 1 ? std::memchr(buf_.data() + p + 1, kNativeUartSync0, avail - 1) : nullptr;
      const std::size_t next =
          hit != nullptr
              ? static_cast<std::size_t>(static_cast<const std::uint8_t*>(hit) - buf_.data())
              : n_;
      skip(next - p);
      continue;
    }
    if (avail < 2)
      break;
    if (buf_[p + 1] != kNativeUartSync1) {
      skip(1);
      continue;
    }
    if (avail < 3)
      break;
    const std::size_t length = buf_[p + 2];
    if (length < kNativeUartMinLength) {
      ++counters_.length_errors;
      skip(1);
      continue;
    }
    const std::size_t total = length + kNativeUartOverhead;
    if (avail < total)
      break;  // wait for the rest (total <= buf_.size(), so it fits)
    const std::span<const std::uint8_t> frame(buf_.data() + p, total);
    if (crc16_ccitt_false(frame.subspan(2, length + 1)) != load_u16_le(frame.subspan(3 + length))) {
      ++counters_.crc_errors;
      skip(1);
      continue;
    }
    if (!accept_frame(p, length, ctx, sink)) {
      skip(1);
      continue;
    }
    p += total;
  }
  if (p > 0) {
    std::memmove(buf_.data(), buf_.data() + p, n_ - p);
    n_ -= p;
  }
}

bool NativeUartDecoder::accept_frame(std::size_t p, std::size_t length, void* ctx, Sink sink) {
  const std::span<const std::uint8_t> f(buf_.data() + p + 3, length);  // type .. payload
  const std::uint8_t type = f[0];
  if (type != kNativeUartTypeImuV1) {
    ++counters_.frames_ok;
    ++counters_.unknown_types;
    return true;
  }
  if (length < kNativeUartImuV1Length) {
    ++counters_.length_errors;
    return false;
  }
  ++counters_.frames_ok;

  const std::uint16_t counter = load_u16_le(f.subspan(1));
  const std::uint32_t timestamp_us = load_u32_le(f.subspan(3));
  const std::span<const std::uint8_t> pl = f.subspan(kNativeUartHeaderLength);

  est::RawSample& s = sample_;
  s = est::RawSample{};
  bool saturated = false;
  for (int i = 0; i < 3; ++i) {
    const auto k = static_cast<std::size_t>(i);
    const std::int16_t g = load_i16_le(pl.subspan(2 * k));
    const std::int16_t a = load_i16_le(pl.subspan(6 + 2 * k));
    saturated = saturated || at_full_scale(g) || at_full_scale(a);
    s.gyro[i] = g;
    s.accel[i] = a;
  }
  const std::int16_t temp = load_i16_le(pl.subspan(12));
  const std::uint8_t status = pl[14];
  if ((status & (kNativeUartGyroSaturated | kNativeUartAccelSaturated)) != 0)
    saturated = true;
  if (temp != kNativeUartNoTemperature) {
    s.has_temp = true;
    s.temp_c = temp / 100.0;
  }
  s.counter = counter;
  s.has_counter = true;

  if (have_prev_) {
    if (counter != static_cast<std::uint16_t>(prev_counter_ + 1u)) {
      s.flags |= est::kCounterGap;
      ++counters_.counter_gaps;
    }
    // The difference modulo 2^32 read as signed: forward steps up to 2^31 µs (35.8 min)
    // unwrap; a step backwards stays a step backwards (the estimator flags it).
    time_us_ += static_cast<std::int32_t>(timestamp_us - prev_timestamp_us_);
  } else {
    time_us_ = timestamp_us;
  }
  have_prev_ = true;
  prev_counter_ = counter;
  prev_timestamp_us_ = timestamp_us;
  s.t_s = static_cast<double>(time_us_) / 1e6;

  if (saturated) {
    s.flags |= est::kSaturated;
    ++counters_.saturated;
  }
  ++counters_.samples;
  sink(ctx, s);
  return true;
}

}  // namespace gaitd::proto
