// The native UART frame decoder (proto/native-uart-v1.md): a byte-stream parser, fed the
// input all at once, one byte at a time, and in chunks of input-dependent sizes, so that
// frames split at every offset are exercised.
//
// Asserts: the three splits give the same samples and the same counters (the documented
// "any split gives the same result"); buffered bytes stay within one frame; every byte is
// counted; samples have int16 counts; decode → encode → decode of every sample is exact.
#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <span>
#include <vector>

#include "fuzz_support.hpp"
#include "gaitd/proto/native_uart.hpp"

using namespace gaitd;
using namespace gaitd::proto;

namespace {

bool same(const est::RawSample& a, const est::RawSample& b) {
  return std::memcmp(&a.t_s, &b.t_s, sizeof(double)) == 0 && a.counter == b.counter &&
         a.has_counter == b.has_counter && a.has_temp == b.has_temp &&
         (!a.has_temp || a.temp_c == b.temp_c) && a.gyro == b.gyro && a.accel == b.accel &&
         a.flags == b.flags;
}

std::int16_t to_i16(double v) {
  return static_cast<std::int16_t>(v);
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::span<const std::uint8_t> bytes(data, size);

  NativeUartDecoder whole;
  std::vector<est::RawSample> a;
  whole.feed(bytes, a);

  NativeUartDecoder single;
  std::vector<est::RawSample> b;
  for (std::size_t i = 0; i < size; ++i) {
    single.feed(bytes.subspan(i, 1), b);
    FUZZ_CHECK(single.buffered() <= kNativeUartMaxFrameSize);
  }

  // Chunk sizes 1..300 from a small generator seeded by the input, so that each input also
  // picks its own split points.
  NativeUartDecoder chunked;
  std::vector<est::RawSample> c;
  std::uint32_t seed = 2166136261u;
  for (std::size_t i = 0; i < std::min<std::size_t>(size, 16); ++i)
    seed = (seed ^ data[i]) * 16777619u;
  for (std::size_t pos = 0; pos < size;) {
    seed = seed * 1664525u + 1013904223u;
    const std::size_t n = std::min<std::size_t>(1 + (seed >> 8) % 300, size - pos);
    chunked.feed(bytes.subspan(pos, n), [&](const est::RawSample& s) { c.push_back(s); });
    pos += n;
  }

  FUZZ_CHECK(a.size() == b.size() && a.size() == c.size());
  for (std::size_t i = 0; i < a.size(); ++i)
    FUZZ_CHECK(same(a[i], b[i]) && same(a[i], c[i]));
  FUZZ_CHECK(whole.counters() == single.counters());
  FUZZ_CHECK(whole.counters() == chunked.counters());
  FUZZ_CHECK(whole.buffered() == single.buffered() && whole.buffered() == chunked.buffered());

  const NativeUartCounters& k = whole.counters();
  FUZZ_CHECK(k.bytes_in == size);
  FUZZ_CHECK(k.samples == a.size());
  FUZZ_CHECK(k.samples <= k.frames_ok);
  FUZZ_CHECK(k.bytes_skipped + whole.buffered() + k.samples * kNativeUartImuV1FrameSize <=
             k.bytes_in);

  for (const est::RawSample& s : a) {
    FUZZ_CHECK(std::isfinite(s.t_s));
    FUZZ_CHECK(s.has_counter);
    for (int i = 0; i < 3; ++i) {
      FUZZ_CHECK(s.gyro[i] == std::trunc(s.gyro[i]) && std::abs(s.gyro[i]) <= 32768);
      FUZZ_CHECK(s.accel[i] == std::trunc(s.accel[i]) && std::abs(s.accel[i]) <= 32768);
    }
    // decode → encode → decode.
    NativeUartSample u;
    u.counter = static_cast<std::uint16_t>(s.counter);
    u.timestamp_us = 1000;
    for (int i = 0; i < 3; ++i) {
      u.gyro[static_cast<std::size_t>(i)] = to_i16(s.gyro[i]);
      u.accel[static_cast<std::size_t>(i)] = to_i16(s.accel[i]);
    }
    u.temp_centi_c = s.has_temp ? static_cast<std::int16_t>(std::lround(s.temp_c * 100.0))
                                : kNativeUartNoTemperature;
    u.status = (s.flags & est::kSaturated) != 0 ? kNativeUartGyroSaturated : 0;
    NativeUartDecoder again;
    std::vector<est::RawSample> r;
    again.feed(encode_native_uart(u), r);
    FUZZ_CHECK(r.size() == 1);
    FUZZ_CHECK(r[0].counter == s.counter && r[0].gyro == s.gyro && r[0].accel == s.accel);
    FUZZ_CHECK(r[0].has_temp == s.has_temp);
    if (s.has_temp)
      FUZZ_CHECK(r[0].temp_c == s.temp_c);
    FUZZ_CHECK((r[0].flags & est::kSaturated) == (s.flags & est::kSaturated));
  }
  return 0;
}
