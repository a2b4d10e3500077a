// The native UART frame v1 (proto/native-uart-v1.md): CRC check value, a frame written out by
// hand, round trips, and a decoder that survives garbage, corruption at every byte,
// truncation at every offset, random bytes and any split of its input, with exact counters.
#include <gtest/gtest.h>

#include <algorithm>
#include <array>
#include <cstdint>
#include <cstdlib>
#include <random>
#include <span>
#include <string_view>
#include <vector>

#include "gaitd/proto/byte_order.hpp"
#include "gaitd/proto/native_uart.hpp"

namespace gaitd::proto {
namespace {

using Bytes = std::vector<std::uint8_t>;
using Samples = std::vector<est::RawSample>;

void append(Bytes& to, std::span<const std::uint8_t> more) {
  to.insert(to.end(), more.begin(), more.end());
}

// A sample whose frame has no 0xA5 or 0x5A after its sync pair (checked by the tests that
// count skipped bytes exactly), numbered i.
NativeUartSample sample_no(int i) {
  NativeUartSample s;
  s.counter = static_cast<std::uint16_t>(i);
  s.timestamp_us = static_cast<std::uint32_t>(10000 * i);
  s.gyro = {static_cast<std::int16_t>(i), static_cast<std::int16_t>(-2 * i), 300};
  s.accel = {-4096, static_cast<std::int16_t>(3 * i), 4096};
  s.temp_centi_c = static_cast<std::int16_t>(2000 + i);
  return s;
}

bool has_sync_byte_inside(std::span<const std::uint8_t> frame) {
  return std::any_of(frame.begin() + 2, frame.end(),
                     [](std::uint8_t b) { return b == kNativeUartSync0 || b == kNativeUartSync1; });
}

// The sample the decoder should make of s (the first sample has no predecessor).
est::RawSample expected(const NativeUartSample& s, double t_s, std::uint32_t flags = 0) {
  est::RawSample r;
  r.t_s = t_s;
  r.counter = s.counter;
  r.has_counter = true;
  if (s.temp_centi_c != kNativeUartNoTemperature) {
    r.has_temp = true;
    r.temp_c = s.temp_centi_c / 100.0;
  }
  r.gyro = {double(s.gyro[0]), double(s.gyro[1]), double(s.gyro[2])};
  r.accel = {double(s.accel[0]), double(s.accel[1]), double(s.accel[2])};
  r.flags = flags;
  return r;
}

bool same(const est::RawSample& a, const est::RawSample& b) {
  return a.t_s == b.t_s && a.counter == b.counter && a.has_counter == b.has_counter &&
         a.temp_c == b.temp_c && a.has_temp == b.has_temp && a.gyro == b.gyro &&
         a.accel == b.accel && a.flags == b.flags;
}

::testing::AssertionResult same_samples(const Samples& a, const Samples& b) {
  if (a.size() != b.size())
    return ::testing::AssertionFailure() << a.size() << " samples vs " << b.size();
  for (std::size_t i = 0; i < a.size(); ++i) {
    if (!same(a[i], b[i])) {
      return ::testing::AssertionFailure()
             << "sample " << i << " differs: t " << a[i].t_s << " vs " << b[i].t_s << ", counter "
             << a[i].counter << " vs " << b[i].counter << ", flags " << a[i].flags << " vs "
             << b[i].flags;
    }
  }
  return ::testing::AssertionSuccess();
}

// Every byte fed is part of an accepted frame, skipped, or buffered.
void expect_accounted(const NativeUartDecoder& d, std::uint64_t accepted_bytes) {
  const NativeUartCounters& c = d.counters();
  EXPECT_EQ(c.bytes_in, accepted_bytes + c.bytes_skipped + d.buffered());
}

Samples decode_all(NativeUartDecoder& d, std::span<const std::uint8_t> bytes) {
  Samples out;
  d.feed(bytes, out);
  return out;
}

Samples decode_bytewise(NativeUartDecoder& d, std::span<const std::uint8_t> bytes) {
  Samples out;
  for (std::size_t i = 0; i < bytes.size(); ++i)
    d.feed(bytes.subspan(i, 1), out);
  return out;
}

Samples decode_chunks(NativeUartDecoder& d, std::span<const std::uint8_t> bytes,
                      std::uint32_t seed) {
  std::mt19937 rng(seed);
  std::uniform_int_distribution<std::size_t> len(0, 700);
  Samples out;
  for (std::size_t i = 0; i < bytes.size();) {
    const std::size_t k = std::min(len(rng), bytes.size() - i);
    d.feed(bytes.subspan(i, k), out);
    i += k;
  }
  return out;
}

// ---- byte order -------------------------------------------------------------------------

TEST(ByteOrder, LoadsAndStoresBothOrders) {
  const Bytes b = {0x01, 0x02, 0x03, 0x04, 0x05, 0x06, 0x07, 0x88};
  EXPECT_EQ(load_u16_le(b), 0x0201);
  EXPECT_EQ(load_u16_be(b), 0x0102);
  EXPECT_EQ(load_u32_le(b), 0x04030201u);
  EXPECT_EQ(load_u32_be(b), 0x01020304u);
  EXPECT_EQ(load_u64_le(b), 0x8807060504030201ull);
  EXPECT_EQ(load_u64_be(b), 0x0102030405060788ull);
  const Bytes neg = {0xFE, 0xFF, 0xFF, 0xFF, 0xFF, 0xFF, 0xFF, 0xFF};
  EXPECT_EQ(load_i16_le(neg), -2);
  EXPECT_EQ(load_i16_be(neg), -257);
  EXPECT_EQ(load_i32_le(neg), -2);
  EXPECT_EQ(load_i64_le(neg), -2);
  EXPECT_EQ(load_i64_be(neg), -72057594037927937ll);
  const Bytes one_f = {0x3F, 0x80, 0x00, 0x00}, minus2_d = {0xC0, 0, 0, 0, 0, 0, 0, 0};
  EXPECT_EQ(load_f32_be(one_f), 1.0f);
  EXPECT_EQ(load_f64_be(minus2_d), -2.0);
  const Bytes one_f_le(one_f.rbegin(), one_f.rend()), minus2_le(minus2_d.rbegin(), minus2_d.rend());
  EXPECT_EQ(load_f32_le(one_f_le), 1.0f);
  EXPECT_EQ(load_f64_le(minus2_le), -2.0);

  Bytes out(8, 0xEE);
  store_u16_le(out, 0xA55A);
  EXPECT_EQ(out, (Bytes{0x5A, 0xA5, 0xEE, 0xEE, 0xEE, 0xEE, 0xEE, 0xEE}));  // 2 bytes only
  store_i16_be(out, -2);
  EXPECT_EQ(out[0], 0xFF);
  EXPECT_EQ(out[1], 0xFE);
  store_u32_be(out, 0x01020304u);
  EXPECT_EQ(Bytes(out.begin(), out.begin() + 4), (Bytes{1, 2, 3, 4}));
  store_i32_le(out, -2);
  EXPECT_EQ(Bytes(out.begin(), out.begin() + 4), (Bytes{0xFE, 0xFF, 0xFF, 0xFF}));
  store_u64_be(out, 0x0102030405060788ull);
  EXPECT_EQ(out, b);
  store_i64_le(out, -2);
  EXPECT_EQ(out, neg);
  store_f64_be(out, -2.0);
  EXPECT_EQ(out, minus2_d);
  store_f32_le(out, 1.0f);
  EXPECT_EQ(Bytes(out.begin(), out.begin() + 4), one_f_le);
  store_f64_le(out, 0.1);
  EXPECT_EQ(load_f64_le(out), 0.1);
  store_u64_le(out, 0x1122334455667788ull);
  EXPECT_EQ(load_u64_le(out), 0x1122334455667788ull);
  store_i16_le(out, -32768);
  EXPECT_EQ(load_i16_le(out), -32768);
  store_u16_be(out, 0xBEEF);
  EXPECT_EQ(load_u16_be(out), 0xBEEF);
  store_i32_be(out, -123456789);
  EXPECT_EQ(load_i32_be(out), -123456789);
  store_i64_be(out, -1234567890123ll);
  EXPECT_EQ(load_i64_be(out), -1234567890123ll);
  store_f32_be(out, -0.375f);
  EXPECT_EQ(load_f32_be(out), -0.375f);
}

constexpr std::uint32_t constexpr_round_trip() {
  std::array<std::uint8_t, 4> a{};
  store_u32_be(a, 0xCAFEF00Du);
  return load_u32_le(a);
}
static_assert(constexpr_round_trip() == 0x0DF0FECAu, "byte order helpers are constexpr");

// ---- CRC and fixed byte vectors ---------------------------------------------------------

TEST(NativeUartCrc, StandardCheckValue) {
  constexpr std::string_view kCheck = "123456789";
  const Bytes ascii(kCheck.begin(), kCheck.end());
  EXPECT_EQ(crc16_ccitt_false(ascii), 0x29B1);
  EXPECT_EQ(crc16_ccitt_false({}), 0xFFFF);
  // Continuing a computation gives the same CRC as one pass.
  const std::span<const std::uint8_t> all(ascii);
  EXPECT_EQ(crc16_ccitt_false(all.subspan(4), crc16_ccitt_false(all.first(4))), 0x29B1);
}

// The frame of the spec's example, written out by hand; its CRC (0x0F8D, sent 8D 0F) was
// computed independently with a bitwise CRC-16/CCITT-FALSE.
const Bytes kExampleFrame = {
    0xA5, 0x5A,              // sync
    0x16,                    // length 22
    0x01,                    // type: IMU sample v1
    0x34, 0x12,              // counter 0x1234
    0x40, 0x42, 0x0F, 0x00,  // timestamp 1 000 000 µs
    0x01, 0x00, 0xFE, 0xFF,  // gyro x 1, y -2
    0x2C, 0x01,              //      z 300
    0x00, 0xF0, 0x00, 0x00,  // accel x -4096, y 0
    0x00, 0x10,              //       z 4096
    0x29, 0x09,              // temperature 2345 = 23.45 °C
    0x00,                    // status
    0x8D, 0x0F,              // CRC-16 0x0F8D, little-endian
};

NativeUartSample example_sample() {
  NativeUartSample s;
  s.counter = 0x1234;
  s.timestamp_us = 1000000;
  s.gyro = {1, -2, 300};
  s.accel = {-4096, 0, 4096};
  s.temp_centi_c = 2345;
  s.status = 0;
  return s;
}

TEST(NativeUart, EncodesTheExampleFrame) {
  EXPECT_EQ(encode_native_uart(example_sample()), kExampleFrame);
  EXPECT_EQ(kExampleFrame.size(), kNativeUartImuV1FrameSize);
  EXPECT_EQ(kNativeUartImuV1FrameSize, 27u);
  EXPECT_EQ(kNativeUartMaxFrameSize, 260u);
  // The CRC over length .. payload, little-endian at the end.
  const std::span<const std::uint8_t> f(kExampleFrame);
  EXPECT_EQ(crc16_ccitt_false(f.subspan(2, 23)), load_u16_le(f.subspan(25)));
}

TEST(NativeUart, EncodeIntoCallerBuffer) {
  std::array<std::uint8_t, 40> buf{};
  EXPECT_EQ(encode_native_uart(example_sample(), buf), 27u);
  EXPECT_TRUE(std::equal(kExampleFrame.begin(), kExampleFrame.end(), buf.begin()));
  EXPECT_EQ(buf[27], 0);
  std::array<std::uint8_t, 26> small{};
  EXPECT_EQ(encode_native_uart(example_sample(), small), 0u);
  EXPECT_TRUE(std::all_of(small.begin(), small.end(), [](std::uint8_t b) { return b == 0; }));
}

TEST(NativeUart, DecodesTheExampleFrame) {
  NativeUartDecoder d;
  const Samples out = decode_all(d, kExampleFrame);
  ASSERT_EQ(out.size(), 1u);
  const est::RawSample& s = out[0];
  EXPECT_EQ(s.t_s, 1.0);
  EXPECT_EQ(s.counter, 0x1234u);
  EXPECT_TRUE(s.has_counter);
  EXPECT_TRUE(s.has_temp);
  EXPECT_DOUBLE_EQ(s.temp_c, 23.45);
  EXPECT_EQ(s.gyro, Eigen::Vector3d(1, -2, 300));
  EXPECT_EQ(s.accel, Eigen::Vector3d(-4096, 0, 4096));
  EXPECT_EQ(s.flags, 0u);
  const NativeUartCounters& c = d.counters();
  EXPECT_EQ(c.bytes_in, 27u);
  EXPECT_EQ(c.frames_ok, 1u);
  EXPECT_EQ(c.samples, 1u);
  EXPECT_EQ(c.bytes_skipped, 0u);
  EXPECT_EQ(c.crc_errors + c.length_errors + c.unknown_types + c.counter_gaps, 0u);
  EXPECT_EQ(d.buffered(), 0u);
}

TEST(NativeUart, GenericFrameLayout) {
  const Bytes payload = {0xDE, 0xAD};
  const Bytes f = encode_native_uart_frame(0x7E, 0xBEEF, 0x01020304, payload);
  ASSERT_EQ(f.size(), 14u);
  const Bytes head = {0xA5, 0x5A, 9, 0x7E, 0xEF, 0xBE, 0x04, 0x03, 0x02, 0x01, 0xDE, 0xAD};
  EXPECT_TRUE(std::equal(head.begin(), head.end(), f.begin()));
  EXPECT_EQ(load_u16_le(std::span<const std::uint8_t>(f).subspan(12)),
            crc16_ccitt_false(std::span<const std::uint8_t>(f).subspan(2, 10)));
  EXPECT_EQ(encode_native_uart_frame(1, 0, 0, Bytes(248)).size(), 260u);
  EXPECT_TRUE(encode_native_uart_frame(1, 0, 0, Bytes(249)).empty());
}

// ---- round trips ------------------------------------------------------------------------

TEST(NativeUart, RoundTripRandomSamples) {
  std::mt19937 rng(1234);
  std::uniform_int_distribution<int> i16(-32768, 32767);
  std::uniform_int_distribution<int> u8(0, 255);
  NativeUartDecoder d;
  Bytes stream;
  std::vector<NativeUartSample> sent;
  std::uint32_t ts = 4294000000u;  // wraps after 387 samples
  for (int i = 0; i < 2000; ++i) {
    NativeUartSample s;
    s.counter = static_cast<std::uint16_t>(65000 + i);  // wraps at 65536
    ts += 2500;                                         // wraps at 2^32 on the way
    s.timestamp_us = ts;
    for (int k = 0; k < 3; ++k) {
      s.gyro[static_cast<std::size_t>(k)] = static_cast<std::int16_t>(i16(rng));
      s.accel[static_cast<std::size_t>(k)] = static_cast<std::int16_t>(i16(rng));
    }
    s.temp_centi_c = static_cast<std::int16_t>(i16(rng));
    s.status = static_cast<std::uint8_t>(u8(rng));
    sent.push_back(s);
    append(stream, encode_native_uart(s));
  }
  const Samples out = decode_all(d, stream);
  ASSERT_EQ(out.size(), sent.size());
  std::uint64_t saturated = 0;
  for (std::size_t i = 0; i < sent.size(); ++i) {
    const NativeUartSample& s = sent[i];
    bool sat = (s.status & 3) != 0;
    for (std::size_t k = 0; k < 3; ++k) {
      sat = sat || std::abs(int(s.gyro[k])) >= 32767 || std::abs(int(s.accel[k])) >= 32767;
    }
    saturated += sat ? 1 : 0;
    const double t = (4294000000.0 + 2500.0 * double(i + 1)) / 1e6;
    EXPECT_TRUE(same(out[i], expected(s, t, sat ? est::kSaturated : 0u))) << "sample " << i;
  }
  EXPECT_EQ(d.counters().counter_gaps, 0u);
  EXPECT_EQ(d.counters().saturated, saturated);
  EXPECT_EQ(d.counters().frames_ok, 2000u);
  expect_accounted(d, stream.size());
}

TEST(NativeUart, TemperatureAbsentAndNegative) {
  NativeUartSample s = sample_no(1);
  s.temp_centi_c = kNativeUartNoTemperature;
  NativeUartDecoder d;
  Samples out = decode_all(d, encode_native_uart(s));
  ASSERT_EQ(out.size(), 1u);
  EXPECT_FALSE(out[0].has_temp);
  EXPECT_EQ(out[0].temp_c, 0.0);
  EXPECT_EQ(out[0].flags, 0u);  // kTempUnknown is the calibration's business
  s.counter = 2;
  s.temp_centi_c = -4000;
  out = decode_all(d, encode_native_uart(s));
  ASSERT_EQ(out.size(), 1u);
  EXPECT_TRUE(out[0].has_temp);
  EXPECT_EQ(out[0].temp_c, -40.0);
}

TEST(NativeUart, SaturationFromStatusBitsAndFullScaleCounts) {
  struct Case {
    std::uint8_t status;
    std::int16_t gx;
    std::int16_t az;
    bool saturated;
  };
  const Case cases[] = {
      {0x00, 100, 100, false},      {0x01, 100, 100, true},    {0x02, 100, 100, true},
      {0x03, 100, 100, true},       {0xFC, 100, 100, false},  // reserved bits are ignored
      {0x00, 32767, 100, true},     {0x00, -32767, 100, true}, {0x00, -32768, 100, true},
      {0x00, 32766, -32766, false}, {0x00, 0, 32767, true},    {0x00, 0, -32768, true},
  };
  NativeUartDecoder d;
  int n_sat = 0;
  std::uint16_t counter = 0;
  for (const Case& c : cases) {
    NativeUartSample s = sample_no(1);
    s.counter = counter++;
    s.status = c.status;
    s.gyro[0] = c.gx;
    s.accel[2] = c.az;
    const Samples out = decode_all(d, encode_native_uart(s));
    ASSERT_EQ(out.size(), 1u);
    EXPECT_EQ(out[0].flags, c.saturated ? est::kSaturated : 0u)
        << "status " << int(c.status) << " gx " << c.gx << " az " << c.az;
    EXPECT_EQ(out[0].gyro.x(), c.gx);
    EXPECT_EQ(out[0].accel.z(), c.az);
    n_sat += c.saturated ? 1 : 0;
  }
  EXPECT_EQ(d.counters().saturated, static_cast<std::uint64_t>(n_sat));
}

// ---- time and counter -------------------------------------------------------------------

TEST(NativeUart, TimestampAndCounterWrapAround) {
  NativeUartDecoder d;
  Bytes stream;
  const std::uint32_t t0 = 0xFFFFFFFFu - 12000u;  // wraps after the third step
  for (std::uint32_t k = 0; k < 10; ++k) {
    NativeUartSample s = sample_no(1);
    s.counter = static_cast<std::uint16_t>(65533u + k);  // 65533, 65534, 65535, 0, 1, ...
    s.timestamp_us = t0 + 5000u * k;                     // modulo 2^32
    append(stream, encode_native_uart(s));
  }
  const Samples out = decode_all(d, stream);
  ASSERT_EQ(out.size(), 10u);
  for (std::size_t k = 0; k < out.size(); ++k) {
    EXPECT_EQ(out[k].t_s, (double(t0) + 5000.0 * double(k)) / 1e6) << k;
    EXPECT_EQ(out[k].flags, 0u) << k;
    EXPECT_EQ(out[k].counter, (65533u + k) % 65536u);
    if (k > 0) {
      EXPECT_GT(out[k].t_s, out[k - 1].t_s);
    }
  }
  EXPECT_EQ(d.counters().counter_gaps, 0u);
}

TEST(NativeUart, TimestampStepBackwardsStaysBackwards) {
  // A sensor clock that steps back 1 ms is not read as a 71-minute jump forward.
  NativeUartDecoder d;
  NativeUartSample a = sample_no(1), b = sample_no(2);
  a.timestamp_us = 500;
  b.timestamp_us = 0xFFFFFFFFu - 499u;  // 1000 µs before a, modulo 2^32
  Bytes stream = encode_native_uart(a);
  append(stream, encode_native_uart(b));
  const Samples out = decode_all(d, stream);
  ASSERT_EQ(out.size(), 2u);
  EXPECT_EQ(out[0].t_s, 500e-6);
  EXPECT_DOUBLE_EQ(out[1].t_s, -500e-6);
}

TEST(NativeUart, CounterGapsAndRepeats) {
  NativeUartDecoder d;
  const std::uint16_t counters[] = {10, 11, 13, 14, 14, 15, 65535, 0};
  Bytes stream;
  for (std::uint16_t c : counters) {
    NativeUartSample s = sample_no(1);
    s.counter = c;
    append(stream, encode_native_uart(s));
  }
  const Samples out = decode_all(d, stream);
  ASSERT_EQ(out.size(), 8u);
  const std::uint32_t want[] = {0, 0, est::kCounterGap, 0, est::kCounterGap, 0, est::kCounterGap,
                                0};
  for (std::size_t i = 0; i < 8; ++i)
    EXPECT_EQ(out[i].flags, want[i]) << i;
  EXPECT_EQ(d.counters().counter_gaps, 3u);
}

// ---- frames of other types and lengths --------------------------------------------------

TEST(NativeUart, UnknownTypesAreSkippedWhole) {
  // The unknown frame's payload holds a sync pair and even a whole sample frame: it is
  // skipped by its length, not searched.
  Bytes inner = encode_native_uart(sample_no(9));
  const Bytes unknown = encode_native_uart_frame(0x7E, 0, 0, inner);
  Bytes stream = encode_native_uart(sample_no(1));
  append(stream, unknown);
  append(stream, encode_native_uart(sample_no(2)));
  append(stream, encode_native_uart_frame(0x00, 0, 0, {}));  // an empty frame, len = 7
  append(stream, encode_native_uart(sample_no(3)));
  NativeUartDecoder d;
  const Samples out = decode_all(d, stream);
  ASSERT_EQ(out.size(), 3u);
  EXPECT_EQ(out[0].counter, 1u);
  EXPECT_EQ(out[1].counter, 2u);
  EXPECT_EQ(out[2].counter, 3u);
  EXPECT_EQ(out[1].flags, 0u);  // no gap: other types do not count
  const NativeUartCounters& c = d.counters();
  EXPECT_EQ(c.frames_ok, 5u);
  EXPECT_EQ(c.unknown_types, 2u);
  EXPECT_EQ(c.samples, 3u);
  EXPECT_EQ(c.bytes_skipped, 0u);
  expect_accounted(d, stream.size());
}

TEST(NativeUart, LongerImuFramesAreReadAndTheRestIgnored) {
  // A later minor revision may append fields: a v1 decoder reads the first 15 bytes.
  Bytes payload = encode_native_uart(sample_no(4));
  payload = Bytes(payload.begin() + 10, payload.begin() + 25);
  payload.insert(payload.end(), {1, 2, 3, 4, 5, 6, 7, 8});
  const Bytes f = encode_native_uart_frame(kNativeUartTypeImuV1, 4, 40000, payload);
  NativeUartDecoder d;
  const Samples out = decode_all(d, f);
  ASSERT_EQ(out.size(), 1u);
  EXPECT_TRUE(same(out[0], expected(sample_no(4), 0.04)));
}

TEST(NativeUart, ShortImuFrameIsALengthError) {
  // CRC good, type 0x01, but only 3 payload bytes: rejected, and the search goes on.
  const Bytes bad = encode_native_uart_frame(kNativeUartTypeImuV1, 1, 0, Bytes{1, 2, 3});
  Bytes stream = bad;
  append(stream, encode_native_uart(sample_no(5)));
  NativeUartDecoder d;
  const Samples out = decode_all(d, stream);
  ASSERT_EQ(out.size(), 1u);
  EXPECT_EQ(out[0].counter, 5u);
  EXPECT_EQ(d.counters().length_errors, 1u);
  EXPECT_EQ(d.counters().crc_errors, 0u);
  EXPECT_EQ(d.counters().frames_ok, 1u);
  EXPECT_EQ(d.counters().bytes_skipped, bad.size());
  expect_accounted(d, 27);
}

TEST(NativeUart, LengthBelowTheHeaderIsALengthError) {
  for (std::uint8_t len = 0; len < 7; ++len) {
    Bytes stream = {0xA5, 0x5A, len, 0x01, 0x00};
    append(stream, encode_native_uart(sample_no(6)));
    NativeUartDecoder d;
    const Samples out = decode_all(d, stream);
    ASSERT_EQ(out.size(), 1u) << int(len);
    EXPECT_EQ(d.counters().length_errors, 1u);
    EXPECT_EQ(d.counters().crc_errors, 0u);
    EXPECT_EQ(d.counters().bytes_skipped, 5u);
  }
}

TEST(NativeUart, MaximumLengthFalseSyncHoldsThenReleasesTheFrames) {
  // Garbage that looks like the start of a 255-byte frame: the decoder waits for 260 bytes,
  // the CRC fails, and every real frame in those bytes is still found.
  Bytes stream = {0xA5, 0x5A, 0xFF, 0x42};
  std::vector<Bytes> frames;
  for (int i = 1; i <= 12; ++i) {
    frames.push_back(encode_native_uart(sample_no(i)));
    ASSERT_FALSE(has_sync_byte_inside(frames.back())) << i;
  }
  NativeUartDecoder d;
  Samples out = decode_all(d, stream);
  for (int i = 0; i < 9; ++i)
    d.feed(frames[static_cast<std::size_t>(i)], out);
  EXPECT_TRUE(out.empty());  // 4 + 9 × 27 = 247 < 260 bytes: still waiting
  EXPECT_EQ(d.buffered(), 247u);
  for (int i = 9; i < 12; ++i)
    d.feed(frames[static_cast<std::size_t>(i)], out);
  ASSERT_EQ(out.size(), 12u);
  for (int i = 0; i < 12; ++i)
    EXPECT_EQ(out[static_cast<std::size_t>(i)].counter, static_cast<std::uint32_t>(i + 1));
  EXPECT_EQ(d.counters().crc_errors, 1u);
  EXPECT_EQ(d.counters().bytes_skipped, 4u);
  EXPECT_EQ(d.buffered(), 0u);
  expect_accounted(d, 12 * 27);
}

// ---- garbage, corruption, truncation ----------------------------------------------------

TEST(NativeUart, GarbageAroundFramesIsSkippedAndCounted) {
  const Bytes garbage1 = {0x00, 0xFF, 0x5A, 0x13, 0x37};
  const Bytes garbage2 = {0xA5, 0x00, 0xA5, 0xA5, 0x11};  // lone sync bytes
  const Bytes garbage3 = {0x5A, 0xA5};                    // a final lone 0xA5 stays buffered
  Bytes stream = garbage1;
  append(stream, encode_native_uart(sample_no(1)));
  append(stream, garbage2);
  append(stream, encode_native_uart(sample_no(2)));
  append(stream, garbage3);
  NativeUartDecoder d;
  const Samples out = decode_all(d, stream);
  ASSERT_EQ(out.size(), 2u);
  EXPECT_EQ(d.counters().bytes_skipped, 5u + 5u + 1u);
  EXPECT_EQ(d.buffered(), 1u);
  EXPECT_EQ(d.counters().crc_errors + d.counters().length_errors, 0u);
  expect_accounted(d, 54);
  d.reset();
  EXPECT_EQ(d.buffered(), 0u);
  EXPECT_EQ(d.counters().bytes_skipped, 12u);
  expect_accounted(d, 54);
}

TEST(NativeUart, CorruptionAtEveryByteAndValueIsCaught) {
  const Bytes good = encode_native_uart(sample_no(7));
  ASSERT_FALSE(has_sync_byte_inside(good));
  Bytes tail;
  Samples want;
  for (int i = 8; i < 18; ++i) {
    append(tail, encode_native_uart(sample_no(i)));
    // The first sample after the corrupt frame is the decoder's first: no gap to report.
    want.push_back(expected(sample_no(i), 10000.0 * i / 1e6));
  }
  for (std::size_t pos = 0; pos < good.size(); ++pos) {
    for (int mask = 1; mask < 256; ++mask) {
      Bytes stream = good;
      stream[pos] = static_cast<std::uint8_t>(stream[pos] ^ mask);
      append(stream, tail);
      NativeUartDecoder d;
      const Samples out = decode_all(d, stream);
      ASSERT_TRUE(same_samples(out, want)) << "pos " << pos << " mask " << mask;
      const NativeUartCounters& c = d.counters();
      ASSERT_EQ(c.frames_ok, 10u);
      ASSERT_EQ(c.bytes_skipped, 27u) << "pos " << pos << " mask " << mask;
      ASSERT_EQ(d.buffered(), 0u);
      const bool new_sync = stream[pos] == kNativeUartSync0 || stream[pos] == kNativeUartSync1;
      if (pos <= 1) {
        // No frame starts there (a 0xA5 written at byte 1 is a sync byte without its pair).
        ASSERT_EQ(c.crc_errors + c.length_errors, 0u) << "pos " << pos << " mask " << mask;
      } else if (pos == 2) {
        const bool short_len = stream[2] < kNativeUartMinLength;
        ASSERT_EQ(c.length_errors, short_len ? 1u : 0u) << mask;
        ASSERT_EQ(c.crc_errors, short_len ? 0u : 1u) << mask;
      } else if (!new_sync) {
        ASSERT_EQ(c.crc_errors, 1u) << "pos " << pos << " mask " << mask;
        ASSERT_EQ(c.length_errors, 0u) << "pos " << pos << " mask " << mask;
      }
    }
  }
}

TEST(NativeUart, ValidFrameInsideACorruptOneIsFound) {
  // A long frame of another type carries a whole sample frame in its payload; its own CRC is
  // broken, so the decoder must look again from the byte after its sync pair.
  const Bytes inner = encode_native_uart(sample_no(3));
  Bytes payload = {0x10, 0x20, 0x30};
  append(payload, inner);
  payload.insert(payload.end(), 200, 0x00);
  Bytes outer = encode_native_uart_frame(0x42, 0, 0, payload);
  ASSERT_EQ(outer.size(), 5u + 7u + 230u);
  {
    NativeUartDecoder d;  // intact: one unknown frame, nothing else
    EXPECT_TRUE(decode_all(d, outer).empty());
    EXPECT_EQ(d.counters().unknown_types, 1u);
  }
  outer.back() ^= 0x01;  // break the CRC
  NativeUartDecoder d;
  const Samples out = decode_all(d, outer);
  ASSERT_EQ(out.size(), 1u);
  EXPECT_TRUE(same(out[0], expected(sample_no(3), 0.03)));
  EXPECT_EQ(d.counters().crc_errors, 1u);
  EXPECT_EQ(d.counters().unknown_types, 0u);
  EXPECT_EQ(d.counters().bytes_skipped, outer.size() - inner.size());
  expect_accounted(d, inner.size());
}

TEST(NativeUart, TruncatedFrameAtEveryOffsetLosesNothingAfterIt) {
  const Bytes cut = encode_native_uart(sample_no(1));
  ASSERT_FALSE(has_sync_byte_inside(cut));
  Bytes tail;
  for (int i = 2; i < 14; ++i) {
    const Bytes f = encode_native_uart(sample_no(i));
    ASSERT_FALSE(has_sync_byte_inside(f));
    append(tail, f);
  }
  for (std::size_t k = 0; k < cut.size(); ++k) {
    Bytes stream(cut.begin(), cut.begin() + static_cast<std::ptrdiff_t>(k));
    append(stream, tail);
    NativeUartDecoder d;
    const Samples out = decode_all(d, stream);
    ASSERT_EQ(out.size(), 12u) << k;
    for (std::size_t i = 0; i < 12; ++i) {
      EXPECT_EQ(out[i].counter, i + 2) << k;
      EXPECT_EQ(out[i].flags, 0u) << k;
    }
    const NativeUartCounters& c = d.counters();
    EXPECT_EQ(c.bytes_skipped, k);
    EXPECT_EQ(c.crc_errors, k >= 2 ? 1u : 0u) << k;  // k = 2: the next sync is read as length
    EXPECT_EQ(c.length_errors, 0u) << k;
    EXPECT_EQ(d.buffered(), 0u) << k;
  }
}

TEST(NativeUart, TruncatedFrameAtTheEndStaysBuffered) {
  const Bytes f = encode_native_uart(sample_no(1));
  for (std::size_t k = 0; k < f.size(); ++k) {
    NativeUartDecoder d;
    EXPECT_TRUE(decode_all(d, std::span<const std::uint8_t>(f).first(k)).empty());
    EXPECT_EQ(d.buffered(), k);
    EXPECT_EQ(d.counters().bytes_skipped, 0u);
    // The rest arrives later: the frame is complete.
    EXPECT_EQ(decode_all(d, std::span<const std::uint8_t>(f).subspan(k)).size(), 1u);
  }
}

// ---- split delivery and random input ----------------------------------------------------

// A stream with a bit of everything, built from a fixed seed.
Bytes messy_stream(std::uint32_t seed, int n_items) {
  std::mt19937 rng(seed);
  std::uniform_int_distribution<int> byte(0, 255), kind(0, 9), small(1, 40);
  Bytes s;
  std::uint16_t counter = 0;
  std::uint32_t ts = 0xFFF00000u;
  for (int i = 0; i < n_items; ++i) {
    NativeUartSample smp;
    smp.counter = counter++;
    ts += 5000;
    smp.timestamp_us = ts;
    smp.gyro = {static_cast<std::int16_t>(byte(rng) * 100 - 12800), 0,
                static_cast<std::int16_t>(i)};
    smp.status = static_cast<std::uint8_t>(byte(rng) & 3);
    Bytes f = encode_native_uart(smp);
    switch (kind(rng)) {
      case 0:  // garbage first
        for (int k = small(rng); k > 0; --k)
          s.push_back(static_cast<std::uint8_t>(byte(rng)));
        break;
      case 1:  // corrupted
        f[static_cast<std::size_t>(small(rng)) % f.size()] ^= 0x5A;
        break;
      case 2:  // truncated
        f.resize(static_cast<std::size_t>(small(rng)) % f.size());
        break;
      case 3:  // lost
        f.clear();
        break;
      case 4:  // something else
        append(s, encode_native_uart_frame(0x20, 0, ts,
                                           Bytes(static_cast<std::size_t>(small(rng)), 0xA5)));
        break;
      case 5:  // a false sync
        s.insert(s.end(), {0xA5, 0x5A, static_cast<std::uint8_t>(byte(rng))});
        break;
      default:
        break;
    }
    append(s, f);
  }
  return s;
}

TEST(NativeUart, SplitDeliveryGivesIdenticalResults) {
  const Bytes stream = messy_stream(42, 3000);
  NativeUartDecoder whole, bytewise, chunked;
  const Samples a = decode_all(whole, stream);
  const Samples b = decode_bytewise(bytewise, stream);
  const Samples c = decode_chunks(chunked, stream, 7);
  EXPECT_GT(a.size(), 1500u);
  EXPECT_TRUE(same_samples(a, b));
  EXPECT_TRUE(same_samples(a, c));
  EXPECT_EQ(whole.counters(), bytewise.counters());
  EXPECT_EQ(whole.counters(), chunked.counters());
  EXPECT_EQ(whole.buffered(), bytewise.buffered());
  const NativeUartCounters& k = whole.counters();
  EXPECT_GT(k.crc_errors, 0u);
  EXPECT_GT(k.counter_gaps, 0u);
  EXPECT_GT(k.unknown_types, 0u);
  EXPECT_GT(k.bytes_skipped, 0u);
  // The accepted frames: samples (27 bytes each) and the unknown ones (their own sizes).
  EXPECT_EQ(k.frames_ok, k.samples + k.unknown_types);
  // Callback and vector APIs agree.
  NativeUartDecoder cb;
  Samples d;
  cb.feed(stream, [&d](const est::RawSample& s) { d.push_back(s); });
  EXPECT_TRUE(same_samples(a, d));
}

TEST(NativeUart, RandomBytesNeverCrashAndEveryByteIsAccounted) {
  std::mt19937 rng(20240502);
  std::uniform_int_distribution<int> byte(0, 255);
  Bytes noise(1 << 20);
  for (auto& b : noise)
    b = static_cast<std::uint8_t>(byte(rng));
  NativeUartDecoder whole, bytewise, chunked;
  const Samples a = decode_all(whole, noise);
  const Samples b = decode_bytewise(bytewise, noise);
  const Samples c = decode_chunks(chunked, noise, 99);
  EXPECT_TRUE(same_samples(a, b));
  EXPECT_TRUE(same_samples(a, c));
  EXPECT_EQ(whole.counters(), bytewise.counters());
  EXPECT_EQ(whole.counters(), chunked.counters());
  const NativeUartCounters& k = whole.counters();
  EXPECT_EQ(k.bytes_in, noise.size());
  EXPECT_EQ(k.frames_ok, 0u);  // a 16-bit CRC: random bytes do not pass
  EXPECT_GT(k.crc_errors + k.length_errors, 0u);
  expect_accounted(whole, 0);
  EXPECT_LT(whole.buffered(), kNativeUartMaxFrameSize);
}

TEST(NativeUart, FramesBetweenRandomGarbageAreAllRecovered) {
  // Garbage with every byte value (sync bytes included): every frame is found, each exactly
  // once, in order; nothing is made up.
  std::mt19937 rng(5);
  std::uniform_int_distribution<int> byte(0, 255), len(0, 300);
  Bytes stream;
  std::uint64_t frame_bytes = 0;
  const int n = 2000;
  for (int i = 0; i < n; ++i) {
    for (int k = len(rng); k > 0; --k)
      stream.push_back(static_cast<std::uint8_t>(byte(rng)));
    if (i % 7 == 0)  // a false sync right before the frame
      stream.insert(stream.end(), {0xA5, 0x5A, 0xF0});
    NativeUartSample s = sample_no(i % 1000);
    s.counter = static_cast<std::uint16_t>(i);
    const Bytes f = encode_native_uart(s);
    frame_bytes += f.size();
    append(stream, f);
  }
  append(stream, Bytes(300, 0x00));  // flush a false sync still waiting at the end
  NativeUartDecoder d;
  const Samples out = decode_all(d, stream);
  ASSERT_EQ(out.size(), static_cast<std::size_t>(n));
  for (int i = 0; i < n; ++i)
    ASSERT_EQ(out[static_cast<std::size_t>(i)].counter, static_cast<std::uint32_t>(i));
  EXPECT_EQ(d.counters().counter_gaps, 0u);
  EXPECT_EQ(d.counters().frames_ok, static_cast<std::uint64_t>(n));
  expect_accounted(d, frame_bytes);
}

TEST(NativeUart, AdversarialSyncFloodIsBounded) {
  Bytes flood;
  for (int i = 0; i < 32768; ++i)
    flood.insert(flood.end(), {0xA5, 0x5A});
  append(flood, Bytes(260, 0x00));
  append(flood, encode_native_uart(sample_no(1)));
  NativeUartDecoder d;
  const Samples out = decode_all(d, flood);
  ASSERT_EQ(out.size(), 1u);
  // Every 0xA5 reads the next 0xA5 as a length of 165 and fails its CRC, except the last,
  // whose length byte is 0x00.
  EXPECT_EQ(d.counters().crc_errors, 32767u);
  EXPECT_EQ(d.counters().length_errors, 1u);
  expect_accounted(d, 27);
}

}  // namespace
}  // namespace gaitd::proto
