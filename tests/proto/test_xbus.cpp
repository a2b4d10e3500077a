// Xsens Xbus / MTData2 (proto/xbus.md): messages written out by hand, the four number formats
// (fixed point with negative values), extended lengths, time and counter unwrapping, and a
// decoder that survives garbage, corruption at every byte, truncation at every offset,
// random bytes and any split of its input, with exact counters.
#include <gtest/gtest.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <limits>
#include <random>
#include <span>
#include <stdexcept>
#include <vector>

#include "gaitd/proto/byte_order.hpp"
#include "gaitd/proto/xbus.hpp"

namespace gaitd::proto {
namespace {

using Bytes = std::vector<std::uint8_t>;
using Samples = std::vector<est::RawSample>;
using F = XbusNumberFormat;

constexpr F kFormats[] = {F::kFloat32, F::kFixed1220, F::kFixed1632, F::kFloat64};

void append(Bytes& to, std::span<const std::uint8_t> more) {
  to.insert(to.end(), more.begin(), more.end());
}

bool has_preamble_inside(std::span<const std::uint8_t> msg) {
  return std::find(msg.begin() + 1, msg.end(), kXbusPreamble) != msg.end();
}

// Sample number i of a 100 Hz stream.
MtData2Sample mt_sample(int i) {
  MtData2Sample s;
  s.packet_counter = static_cast<std::uint16_t>(i);
  s.sample_time_fine = static_cast<std::uint32_t>(100 * i);
  s.has_temp = true;
  s.temp_c = 31.5;
  s.gyro_rad_s = {0.125 * (i % 8), -0.5, 1.0};
  s.accel_mps2 = {0.25, -1.0 * (i % 4), 9.75};
  return s;
}

// The value v after a trip through format f.
double through(F f, double v) {
  std::array<std::uint8_t, 8> b{};
  store_xbus_value(b, f, v);
  return load_xbus_value(b, f);
}

est::RawSample expected(const MtData2Sample& s, F f, double t_s, std::uint32_t flags = 0) {
  est::RawSample r;
  r.t_s = t_s;
  if (s.has_packet_counter) {
    r.has_counter = true;
    r.counter = s.packet_counter;
  }
  if (s.has_temp) {
    r.has_temp = true;
    r.temp_c = through(f, s.temp_c);
  }
  for (int k = 0; k < 3; ++k) {
    if (s.has_gyro)
      r.gyro[k] = through(f, s.gyro_rad_s[k]);
    if (s.has_accel)
      r.accel[k] = through(f, s.accel_mps2[k]);
  }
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
             << b[i].flags << ", gyro.x " << a[i].gyro.x() << " vs " << b[i].gyro.x();
    }
  }
  return ::testing::AssertionSuccess();
}

Samples decode_all(XbusDecoder& d, std::span<const std::uint8_t> bytes) {
  Samples out;
  d.feed(bytes, out);
  return out;
}

Samples decode_bytewise(XbusDecoder& d, std::span<const std::uint8_t> bytes) {
  Samples out;
  for (std::size_t i = 0; i < bytes.size(); ++i)
    d.feed(bytes.subspan(i, 1), out);
  return out;
}

Samples decode_chunks(XbusDecoder& d, std::span<const std::uint8_t> bytes, std::uint32_t seed) {
  std::mt19937 rng(seed);
  std::uniform_int_distribution<std::size_t> len(0, 3000);
  Samples out;
  for (std::size_t i = 0; i < bytes.size();) {
    const std::size_t k = std::min(len(rng), bytes.size() - i);
    d.feed(bytes.subspan(i, k), out);
    i += k;
  }
  return out;
}

// ---- fixed byte vectors -----------------------------------------------------------------

// From the Xsens MT Low-Level Communication Protocol document: GoToConfig and
// GoToMeasurement, the two commands every MTi host sends.
const Bytes kGoToConfig = {0xFA, 0xFF, 0x30, 0x00, 0xD1};
const Bytes kGoToMeasurement = {0xFA, 0xFF, 0x10, 0x00, 0xF1};

// An MTData2 message written out by hand (float32, ENU); checksum computed independently.
const Bytes kExampleMtData2 = {
    0xFA, 0xFF, 0x36, 0x2A,                          // preamble, bus id, MTData2, 42 bytes
    0x10, 0x20, 0x02, 0x01, 0x02,                    // PacketCounter 258
    0x10, 0x60, 0x04, 0x00, 0x00, 0x27, 0x10,        // SampleTimeFine 10000 (1 s)
    0x40, 0x20, 0x0C, 0x00, 0x00, 0x00, 0x00,        // Acceleration x 0.0f
    0x00, 0x00, 0x00, 0x00, 0x41, 0x1C, 0xF5, 0xC3,  //   y 0.0f, z 9.81f
    0x80, 0x20, 0x0C, 0x3F, 0x80, 0x00, 0x00,        // RateOfTurn x 1.0f
    0xBF, 0x00, 0x00, 0x00, 0x3E, 0x80, 0x00, 0x00,  //   y -0.5f, z 0.25f
    0x58,                                            // checksum
};

TEST(Xbus, EncodesKnownControlMessages) {
  EXPECT_EQ(encode_xbus(0x30, {}), kGoToConfig);
  EXPECT_EQ(encode_xbus(0x10, {}), kGoToMeasurement);
}

TEST(Xbus, ChecksumMakesTheSumZero) {
  for (const Bytes& m : {kGoToConfig, kGoToMeasurement, kExampleMtData2}) {
    unsigned sum = 0;
    for (std::size_t i = 1; i < m.size(); ++i)
      sum += m[i];
    EXPECT_EQ(sum % 256, 0u);
  }
}

TEST(Xbus, EncodesTheExampleMtData2) {
  MtData2Sample s;
  s.packet_counter = 258;
  s.sample_time_fine = 10000;
  s.accel_mps2 = {0.0, 0.0, 9.81};
  s.gyro_rad_s = {1.0, -0.5, 0.25};
  EXPECT_EQ(encode_mtdata2(s, F::kFloat32), kExampleMtData2);
}

TEST(Xbus, DecodesTheExampleMtData2AndSkipsControlMessages) {
  Bytes stream = kGoToConfig;
  append(stream, kExampleMtData2);
  append(stream, kGoToMeasurement);
  XbusDecoder d;
  const Samples out = decode_all(d, stream);
  ASSERT_EQ(out.size(), 1u);
  const est::RawSample& s = out[0];
  EXPECT_EQ(s.t_s, 1.0);
  EXPECT_TRUE(s.has_counter);
  EXPECT_EQ(s.counter, 258u);
  EXPECT_FALSE(s.has_temp);
  EXPECT_EQ(s.accel, Eigen::Vector3d(0.0, 0.0, double(9.81f)));
  EXPECT_EQ(s.gyro, Eigen::Vector3d(1.0, -0.5, 0.25));
  EXPECT_EQ(s.flags, 0u);
  XbusCounters want;
  want.bytes_in = stream.size();
  want.messages_ok = 3;
  want.samples = 1;
  want.unknown_mids = 2;
  EXPECT_EQ(d.counters(), want);
  EXPECT_EQ(d.buffered(), 0u);
}

TEST(Xbus, NumberFormatsByHand) {
  struct Case {
    F f;
    double v;
    Bytes bytes;
  };
  const std::vector<Case> cases = {
      {F::kFloat32, 1.0, {0x3F, 0x80, 0x00, 0x00}},
      {F::kFloat32, -0.5, {0xBF, 0x00, 0x00, 0x00}},
      {F::kFloat64, -2.0, {0xC0, 0, 0, 0, 0, 0, 0, 0}},
      {F::kFloat64, 1.0, {0x3F, 0xF0, 0, 0, 0, 0, 0, 0}},
      {F::kFixed1220, 1.5, {0x00, 0x18, 0x00, 0x00}},
      {F::kFixed1220, -1.5, {0xFF, 0xE8, 0x00, 0x00}},
      {F::kFixed1220, std::ldexp(1.0, -20), {0x00, 0x00, 0x00, 0x01}},
      {F::kFixed1220, -std::ldexp(1.0, -20), {0xFF, 0xFF, 0xFF, 0xFF}},
      {F::kFixed1220, -2048.0, {0x80, 0x00, 0x00, 0x00}},
      // 16.32: the 32-bit fraction first, then the signed 16-bit integer part (floor).
      {F::kFixed1632, 1.5, {0x80, 0x00, 0x00, 0x00, 0x00, 0x01}},
      {F::kFixed1632, -1.5, {0x80, 0x00, 0x00, 0x00, 0xFF, 0xFE}},
      {F::kFixed1632, -0.25, {0xC0, 0x00, 0x00, 0x00, 0xFF, 0xFF}},
      {F::kFixed1632, -300.75, {0x40, 0x00, 0x00, 0x00, 0xFE, 0xD3}},
      {F::kFixed1632, std::ldexp(1.0, -32), {0x00, 0x00, 0x00, 0x01, 0x00, 0x00}},
      {F::kFixed1632, -std::ldexp(1.0, -32), {0xFF, 0xFF, 0xFF, 0xFF, 0xFF, 0xFF}},
      {F::kFixed1632, -32768.0, {0x00, 0x00, 0x00, 0x00, 0x80, 0x00}},
  };
  for (const Case& c : cases) {
    ASSERT_EQ(xbus_value_size(c.f), c.bytes.size());
    Bytes b(c.bytes.size(), 0xEE);
    store_xbus_value(b, c.f, c.v);
    EXPECT_EQ(b, c.bytes) << "format " << int(c.f) << " value " << c.v;
    EXPECT_EQ(load_xbus_value(c.bytes, c.f), c.v) << "format " << int(c.f);
  }
}

TEST(Xbus, FixedPointRoundsAndClamps) {
  const double step20 = std::ldexp(1.0, -20), step32 = std::ldexp(1.0, -32);
  EXPECT_EQ(through(F::kFixed1220, 5000.0), 2048.0 - step20);
  EXPECT_EQ(through(F::kFixed1220, -5000.0), -2048.0);
  EXPECT_EQ(through(F::kFixed1220, std::numeric_limits<double>::quiet_NaN()), 0.0);
  EXPECT_EQ(through(F::kFixed1220, std::numeric_limits<double>::infinity()), 2048.0 - step20);
  EXPECT_EQ(through(F::kFixed1220, 0.4 * step20), 0.0);
  EXPECT_EQ(through(F::kFixed1220, -0.6 * step20), -step20);
  EXPECT_EQ(through(F::kFixed1632, 1e6), 32768.0 - step32);
  EXPECT_EQ(through(F::kFixed1632, -1e6), -32768.0);
  EXPECT_EQ(through(F::kFixed1632, -std::numeric_limits<double>::infinity()), -32768.0);
  EXPECT_EQ(through(F::kFixed1632, std::numeric_limits<double>::quiet_NaN()), 0.0);
  const Bytes max1632 = {0xFF, 0xFF, 0xFF, 0xFF, 0x7F, 0xFF};
  Bytes b(6);
  store_xbus_value(b, F::kFixed1632, 1e6);
  EXPECT_EQ(b, max1632);
}

TEST(Xbus, ValuesRoundTripInEveryFormat) {
  std::mt19937 rng(77);
  std::uniform_real_distribution<double> u(-2000.0, 2000.0);
  for (const F f : kFormats) {
    for (int i = 0; i < 20000; ++i) {
      const double v = i < 10000 ? u(rng) : u(rng) * 1e-3;
      const double back = through(f, v);
      double want = 0;
      switch (f) {
        case F::kFloat32:
          want = static_cast<double>(static_cast<float>(v));
          break;
        case F::kFixed1220:
          want = std::ldexp(static_cast<double>(std::llround(std::ldexp(v, 20))), -20);
          break;
        case F::kFixed1632:
          want = std::ldexp(static_cast<double>(std::llround(std::ldexp(v, 32))), -32);
          break;
        case F::kFloat64:
          want = v;
          break;
      }
      ASSERT_EQ(back, want) << "format " << int(f) << " value " << v;
    }
  }
}

// ---- MTData2 content --------------------------------------------------------------------

TEST(Xbus, SamplesRoundTripInEveryFormat) {
  for (const F f : kFormats) {
    XbusDecoder d;
    Bytes stream;
    Samples want;
    for (int i = 0; i < 50; ++i) {
      MtData2Sample s = mt_sample(i);
      s.gyro_rad_s = {-1.5 - 0.01 * i, 0.3, -33.25};  // negative values for fixed point
      s.accel_mps2 = {-150.5, 9.81, -0.001 * i};
      s.temp_c = -12.34 + i;
      append(stream, encode_mtdata2(s, f));
      want.push_back(expected(s, f, (100.0 * i) / 10000.0));  // SampleTimeFine 100·i
    }
    const Samples out = decode_all(d, stream);
    EXPECT_TRUE(same_samples(out, want)) << "format " << int(f);
    EXPECT_EQ(d.counters().messages_ok, 50u);
    EXPECT_EQ(d.counters().samples, 50u);
    EXPECT_EQ(d.counters().counter_gaps + d.counters().length_errors, 0u);
  }
}

TEST(Xbus, ItemIdsCarryTheFormatBits) {
  MtData2Sample s;
  s.has_packet_counter = false;
  s.has_sample_time_fine = false;
  s.has_accel = false;
  s.has_temp = true;
  const Bytes p = mtdata2_payload(s, F::kFixed1632);
  // Temperature 0x0812, 6 bytes; RateOfTurn 0x8022, 18 bytes.
  ASSERT_EQ(p.size(), 3u + 6u + 3u + 18u);
  EXPECT_EQ(load_u16_be(p), 0x0812);
  EXPECT_EQ(p[2], 6);
  EXPECT_EQ(load_u16_be(std::span<const std::uint8_t>(p).subspan(9)), 0x8022);
  EXPECT_EQ(p[11], 18);
}

TEST(Xbus, CoordinateBitsAreIgnored) {
  for (const std::uint16_t coord : {0x0, 0x4, 0x8, 0xC}) {
    Bytes p;
    std::array<std::uint8_t, 12> v{};
    for (std::size_t k = 0; k < 3; ++k)
      store_f32_be(std::span<std::uint8_t>(v).subspan(4 * k), 1.0f + float(k));
    append_mtdata2_item(p, static_cast<std::uint16_t>(kXdiRateOfTurn | coord), v);
    append_mtdata2_item(p, static_cast<std::uint16_t>(kXdiAcceleration | coord), v);
    XbusDecoder d;
    const Samples out = decode_all(d, encode_xbus(kXbusMidMtData2, p));
    ASSERT_EQ(out.size(), 1u);
    EXPECT_EQ(out[0].gyro, Eigen::Vector3d(1, 2, 3));
    EXPECT_EQ(out[0].accel, Eigen::Vector3d(1, 2, 3));
    EXPECT_EQ(d.counters().no_time, 1u);  // neither SampleTimeFine nor a packet rate
    EXPECT_EQ(out[0].t_s, 0.0);
    EXPECT_FALSE(out[0].has_counter);
  }
}

TEST(Xbus, UnknownItemsAreSkippedBySize) {
  Bytes p;
  const Bytes quat(16, 0xFA);  // Quaternion: not read; its bytes look like preambles
  append_mtdata2_item(p, 0x2010, quat);
  append(p, mtdata2_payload(mt_sample(3)));
  append_mtdata2_item(p, 0xE010, Bytes{0, 0, 0, 1});  // StatusByte
  append_mtdata2_item(p, 0x8040, Bytes{});            // RateOfTurnHR with no data
  XbusDecoder d;
  const Samples out = decode_all(d, encode_xbus(kXbusMidMtData2, p));
  ASSERT_EQ(out.size(), 1u);
  EXPECT_TRUE(same(out[0], expected(mt_sample(3), F::kFloat32, 0.03)));
  EXPECT_EQ(d.counters().unknown_items, 3u);
}

TEST(Xbus, ExtendedLengthMessages) {
  Bytes p = mtdata2_payload(mt_sample(5), F::kFloat64);
  const Bytes filler(200, 0x11);
  append_mtdata2_item(p, 0x7777, filler);
  append_mtdata2_item(p, 0x7778, filler);  // 2 × 203 + the sample: > 254
  const Bytes m = encode_xbus(kXbusMidMtData2, p);
  ASSERT_GT(p.size(), 254u);
  ASSERT_EQ(m.size(), p.size() + 7);
  EXPECT_EQ(m[3], 0xFF);
  EXPECT_EQ(load_u16_be(std::span<const std::uint8_t>(m).subspan(4)), p.size());
  XbusDecoder d;
  const Samples out = decode_all(d, m);
  ASSERT_EQ(out.size(), 1u);
  EXPECT_TRUE(same(out[0], expected(mt_sample(5), F::kFloat64, 0.05)));
  EXPECT_EQ(d.counters().unknown_items, 2u);

  // 254 bytes: the short form; 255: the extended one.
  EXPECT_EQ(encode_xbus(0x42, Bytes(254)).size(), 254u + 5u);
  const Bytes m255 = encode_xbus(0x42, Bytes(255));
  ASSERT_EQ(m255.size(), 255u + 7u);
  EXPECT_EQ(Bytes(m255.begin(), m255.begin() + 6), (Bytes{0xFA, 0xFF, 0x42, 0xFF, 0x00, 0xFF}));
  EXPECT_EQ(encode_xbus(0x42, Bytes(kXbusMaxDataLength)).size(), kXbusMaxMessageSize);
  EXPECT_TRUE(encode_xbus(0x42, Bytes(kXbusMaxDataLength + 1)).empty());
}

TEST(Xbus, LargestMessageDecodes) {
  Bytes p = mtdata2_payload(mt_sample(1), F::kFixed1632);
  while (p.size() + 3 + 255 <= kXbusMaxDataLength)
    append_mtdata2_item(p, 0x7000, Bytes(255, 0x22));
  append_mtdata2_item(p, 0x7001, Bytes(kXbusMaxDataLength - p.size() - 3, 0x33));
  ASSERT_EQ(p.size(), kXbusMaxDataLength);
  const Bytes m = encode_xbus(kXbusMidMtData2, p);
  ASSERT_EQ(m.size(), kXbusMaxMessageSize);
  XbusDecoder whole, bytewise;
  const Samples a = decode_all(whole, m);
  ASSERT_EQ(a.size(), 1u);
  EXPECT_TRUE(same(a[0], expected(mt_sample(1), F::kFixed1632, 0.01)));
  EXPECT_TRUE(same_samples(a, decode_bytewise(bytewise, m)));
}

TEST(Xbus, ExtendedLengthFieldForAShortMessageIsAccepted) {
  // GoToConfig with its (zero) length in the extended form; checksum by hand:
  // 0xFF + 0x30 + 0xFF + 0x00 + 0x00 = 0x22E, 0x100 - 0x2E = 0xD2.
  const Bytes m = {0xFA, 0xFF, 0x30, 0xFF, 0x00, 0x00, 0xD2};
  XbusDecoder d;
  decode_all(d, m);
  EXPECT_EQ(d.counters().messages_ok, 1u);
  EXPECT_EQ(d.counters().unknown_mids, 1u);
}

TEST(Xbus, OversizedExtendedLengthIsALengthError) {
  for (const std::uint16_t len : {std::uint16_t(8186), std::uint16_t(0xFFFF)}) {
    Bytes stream = {0xFA,
                    0xFF,
                    0x36,
                    0xFF,
                    static_cast<std::uint8_t>(len >> 8),
                    static_cast<std::uint8_t>(len & 0xFF)};
    append(stream, encode_mtdata2(mt_sample(2)));
    XbusDecoder d;
    const Samples out = decode_all(d, stream);
    ASSERT_EQ(out.size(), 1u) << len;
    EXPECT_EQ(d.counters().length_errors, 1u);
    EXPECT_EQ(d.counters().checksum_errors, 0u);
    EXPECT_EQ(d.counters().bytes_skipped, 6u);
  }
}

TEST(Xbus, MissingChannels) {
  MtData2Sample gyro_only = mt_sample(1), accel_only = mt_sample(2), neither = mt_sample(3);
  gyro_only.has_accel = false;
  accel_only.has_gyro = false;
  neither.has_gyro = neither.has_accel = false;
  Bytes stream = encode_mtdata2(gyro_only);
  append(stream, encode_mtdata2(accel_only));
  append(stream, encode_mtdata2(neither));
  append(stream, encode_mtdata2(mt_sample(4)));
  XbusDecoder d;
  const Samples out = decode_all(d, stream);
  ASSERT_EQ(out.size(), 3u);
  EXPECT_TRUE(same(out[0], expected(gyro_only, F::kFloat32, 0.01, est::kMissingChannel)));
  EXPECT_EQ(out[0].accel, Eigen::Vector3d::Zero());
  EXPECT_TRUE(same(out[1], expected(accel_only, F::kFloat32, 0.02, est::kMissingChannel)));
  EXPECT_EQ(out[1].gyro, Eigen::Vector3d::Zero());
  EXPECT_TRUE(same(out[2], expected(mt_sample(4), F::kFloat32, 0.04)));  // no gap: 3 was seen
  EXPECT_EQ(d.counters().missing_channel, 3u);
  EXPECT_EQ(d.counters().messages_ok, 4u);
  EXPECT_EQ(d.counters().samples, 3u);
  EXPECT_EQ(d.counters().counter_gaps, 0u);
}

TEST(Xbus, KnownItemOfTheWrongSizeIsIgnored) {
  Bytes p;
  append_mtdata2_item(p, kXdiRateOfTurn, Bytes(8, 0));     // float32 × 3 needs 12
  append_mtdata2_item(p, kXdiPacketCounter, Bytes(4, 0));  // needs 2
  std::array<std::uint8_t, 12> acc{};
  store_f32_be(std::span<std::uint8_t>(acc).subspan(8), 9.75f);
  append_mtdata2_item(p, kXdiAcceleration, acc);
  XbusDecoder d;
  const Samples out = decode_all(d, encode_xbus(kXbusMidMtData2, p));
  ASSERT_EQ(out.size(), 1u);
  EXPECT_EQ(out[0].flags, est::kMissingChannel);
  EXPECT_FALSE(out[0].has_counter);
  EXPECT_EQ(out[0].accel, Eigen::Vector3d(0, 0, 9.75));
  EXPECT_EQ(d.counters().length_errors, 2u);
  EXPECT_EQ(d.counters().messages_ok, 1u);
}

TEST(Xbus, ItemsThatDoNotFillTheMessageRejectIt) {
  // Checksum good, but the last item claims more bytes than there are: not a message. The
  // search resumes after its preamble and finds the message hidden inside it.
  const Bytes inner = encode_mtdata2(mt_sample(6));
  ASSERT_FALSE(has_preamble_inside(inner));
  Bytes p = {0x20, 0x10, 0x02, 0x00, 0x00};  // one item of 2 bytes
  append(p, inner);                          // then bytes that do not form items
  const Bytes outer = encode_xbus(kXbusMidMtData2, p);
  ASSERT_FALSE(has_preamble_inside(std::span<const std::uint8_t>(outer).first(9)));
  XbusDecoder d;
  const Samples out = decode_all(d, outer);
  ASSERT_EQ(out.size(), 1u);
  EXPECT_TRUE(same(out[0], expected(mt_sample(6), F::kFloat32, 0.06)));
  EXPECT_EQ(d.counters().length_errors, 1u);
  EXPECT_EQ(d.counters().messages_ok, 1u);
  EXPECT_EQ(d.counters().bytes_skipped, outer.size() - inner.size());
}

TEST(Xbus, StatusWordClippingSetsSaturated) {
  struct Case {
    std::uint32_t status;
    bool saturated;
  };
  const Case cases[] = {{0x00000000, false}, {0x00000001, false}, {0x00000100, true},
                        {0x00000400, true},  {0x00000800, true},  {0x00002000, true},
                        {0x00004000, false},  // magnetometer clipping: not gaitd's
                        {0x00080000, false}};
  XbusDecoder d;
  int n = 0, n_sat = 0;
  for (const Case& c : cases) {
    MtData2Sample s = mt_sample(n++);
    s.has_status = true;
    s.status_word = c.status;
    const Samples out = decode_all(d, encode_mtdata2(s));
    ASSERT_EQ(out.size(), 1u);
    EXPECT_EQ(out[0].flags, c.saturated ? est::kSaturated : 0u) << c.status;
    n_sat += c.saturated ? 1 : 0;
  }
  EXPECT_EQ(d.counters().saturated, static_cast<std::uint64_t>(n_sat));
}

TEST(Xbus, BusIdFilter) {
  MtData2Sample s = mt_sample(1);
  const Bytes m = encode_xbus(kXbusMidMtData2, mtdata2_payload(s), 0x01);
  XbusDecoder strict;
  EXPECT_TRUE(decode_all(strict, m).empty());
  EXPECT_EQ(strict.counters().bytes_skipped, m.size());
  XbusDecoderSettings any;
  any.accept_any_bus_id = true;
  XbusDecoder loose(any);
  EXPECT_EQ(decode_all(loose, m).size(), 1u);
}

TEST(Xbus, SettingsAreValidated) {
  XbusDecoderSettings s;
  EXPECT_EQ(s.validate(), "");
  s.packet_rate_hz = -1.0;
  EXPECT_NE(s.validate(), "");
  EXPECT_THROW(XbusDecoder{s}, std::invalid_argument);
  s.packet_rate_hz = std::numeric_limits<double>::quiet_NaN();
  EXPECT_THROW(XbusDecoder{s}, std::invalid_argument);
}

// ---- time and counter -------------------------------------------------------------------

TEST(Xbus, SampleTimeFineWrapsAround) {
  XbusDecoder d;
  Bytes stream;
  const std::uint32_t t0 = 0xFFFFFFFFu - 150u;  // wraps between the second and third
  for (std::uint32_t k = 0; k < 8; ++k) {
    MtData2Sample s = mt_sample(int(k));
    s.sample_time_fine = t0 + 100u * k;
    append(stream, encode_mtdata2(s));
  }
  const Samples out = decode_all(d, stream);
  ASSERT_EQ(out.size(), 8u);
  for (std::size_t k = 0; k < out.size(); ++k) {
    EXPECT_EQ(out[k].t_s, (double(t0) + 100.0 * double(k)) / 10000.0) << k;
    if (k > 0) {
      EXPECT_GT(out[k].t_s, out[k - 1].t_s);
    }
  }
}

TEST(Xbus, TimeFromPacketCounterAndRate) {
  XbusDecoderSettings settings;
  settings.packet_rate_hz = 400.0;
  XbusDecoder d(settings);
  Bytes stream;
  for (std::uint32_t k = 0; k < 6; ++k) {
    MtData2Sample s = mt_sample(0);
    s.has_sample_time_fine = false;
    s.packet_counter = static_cast<std::uint16_t>(65533u + k);  // 65533 .. 65535, 0, 1, 2
    append(stream, encode_mtdata2(s));
  }
  const Samples out = decode_all(d, stream);
  ASSERT_EQ(out.size(), 6u);
  for (std::size_t k = 0; k < out.size(); ++k) {
    EXPECT_EQ(out[k].t_s, (65533.0 + double(k)) / 400.0) << k;
    EXPECT_EQ(out[k].counter, (65533u + k) % 65536u);
    EXPECT_EQ(out[k].flags, 0u);
  }
  EXPECT_EQ(d.counters().counter_gaps, 0u);
  EXPECT_EQ(d.counters().no_time, 0u);
}

TEST(Xbus, NoTimeSourceGivesZeroAndIsCounted) {
  XbusDecoder d;  // no packet rate configured
  MtData2Sample s = mt_sample(1);
  s.has_sample_time_fine = false;
  const Samples out = decode_all(d, encode_mtdata2(s));
  ASSERT_EQ(out.size(), 1u);
  EXPECT_EQ(out[0].t_s, 0.0);
  EXPECT_EQ(out[0].counter, 1u);
  EXPECT_EQ(d.counters().no_time, 1u);
}

TEST(Xbus, CounterGapsIncludingOneInAMessageWithoutSample) {
  const std::uint16_t counters[] = {1, 2, 3, 5, 6, 8, 9, 9};
  const bool channels[] = {true, true, false, false, true, false, true, true};
  const std::uint32_t want[] = {0, 0, est::kCounterGap, est::kCounterGap, est::kCounterGap};
  XbusDecoder d;
  Bytes stream;
  for (std::size_t i = 0; i < 8; ++i) {
    MtData2Sample s = mt_sample(1);
    s.packet_counter = counters[i];
    s.has_gyro = s.has_accel = channels[i];
    append(stream, encode_mtdata2(s));
  }
  const Samples out = decode_all(d, stream);
  // Samples from counters 1, 2, 6 (gap 3 → 5 in a message without sample), 9 (gap 6 → 8,
  // again without sample), 9 (repeat).
  ASSERT_EQ(out.size(), 5u);
  for (std::size_t i = 0; i < out.size(); ++i)
    EXPECT_EQ(out[i].flags, want[i]) << i;
  EXPECT_EQ(d.counters().counter_gaps, 3u);
  EXPECT_EQ(d.counters().missing_channel, 3u);
}

// ---- garbage, corruption, truncation ----------------------------------------------------

TEST(Xbus, CorruptionAtEveryByteAndValueIsCaught) {
  const Bytes good = encode_mtdata2(mt_sample(7));
  ASSERT_FALSE(has_preamble_inside(good));
  Bytes tail;
  Samples want;
  for (int i = 8; i < 18; ++i) {
    const Bytes m = encode_mtdata2(mt_sample(i));
    ASSERT_FALSE(has_preamble_inside(m));
    append(tail, m);
    want.push_back(expected(mt_sample(i), F::kFloat32, (100.0 * i) / 10000.0));
  }
  int rejected_by_structure = 0;
  for (std::size_t pos = 0; pos < good.size(); ++pos) {
    for (int mask = 1; mask < 256; ++mask) {
      Bytes stream = good;
      stream[pos] = static_cast<std::uint8_t>(stream[pos] ^ mask);
      append(stream, tail);
      append(stream, Bytes(70, 0x00));  // releases a corrupted length still waiting
      if (stream[3] == kXbusExtendedLength)
        append(stream, Bytes(kXbusMaxMessageSize, 0x00));
      XbusDecoder d;
      const Samples out = decode_all(d, stream);
      const XbusCounters& c = d.counters();
      if (pos == 3) {
        // The length byte: a wrong length moves the checksum position, and an 8-bit checksum
        // then matches by chance 1 time in 256. Such a message is rejected by its item
        // structure, so no real message is lost.
        ASSERT_TRUE(same_samples(out, want)) << "mask " << mask;
        rejected_by_structure += c.length_errors > 0 ? 1 : 0;
        continue;
      }
      ASSERT_TRUE(same_samples(out, want)) << "pos " << pos << " mask " << mask;
      ASSERT_EQ(c.messages_ok, 10u);
      ASSERT_EQ(c.length_errors, 0u) << "pos " << pos << " mask " << mask;
      ASSERT_EQ(c.bytes_skipped, good.size() + 70) << "pos " << pos << " mask " << mask;
      // A single changed byte after the bus id always changes the sum.
      ASSERT_EQ(c.checksum_errors, pos >= 2 ? 1u : 0u) << "pos " << pos << " mask " << mask;
    }
  }
  EXPECT_LT(rejected_by_structure, 10);  // 0 for this message; about 1 in 256 expected
}

TEST(Xbus, TruncatedMessageAtEveryOffsetLosesNothingAfterIt) {
  const Bytes cut = encode_mtdata2(mt_sample(1), F::kFixed1220);
  ASSERT_FALSE(has_preamble_inside(cut));
  Bytes tail;
  for (int i = 2; i < 12; ++i) {
    const Bytes m = encode_mtdata2(mt_sample(i), F::kFixed1220);
    ASSERT_FALSE(has_preamble_inside(m));
    append(tail, m);
  }
  for (std::size_t k = 0; k < cut.size(); ++k) {
    Bytes stream(cut.begin(), cut.begin() + static_cast<std::ptrdiff_t>(k));
    append(stream, tail);
    append(stream, Bytes(300, 0x00));  // releases a length read from the next header
    XbusDecoder d;
    const Samples out = decode_all(d, stream);
    ASSERT_EQ(out.size(), 10u) << k;
    for (std::size_t i = 0; i < out.size(); ++i)
      EXPECT_EQ(out[i].counter, i + 2) << k;
    const XbusCounters& c = d.counters();
    EXPECT_EQ(c.bytes_skipped, k + 300) << k;
    EXPECT_EQ(c.messages_ok, 10u) << k;
    // k = 2: the next header's FA FF is read as MID and extended length (too long); k = 3:
    // its FA as a length of 250; k >= 4: the real length. The candidate then fails its
    // checksum or, when that matches by chance (1 in 256: k = 15 here), its item structure.
    EXPECT_EQ(c.checksum_errors + c.length_errors, k >= 2 ? 1u : 0u) << k;
    if (k == 2 || k == 15) {
      EXPECT_EQ(c.length_errors, 1u) << k;
    }
    EXPECT_EQ(d.buffered(), 0u) << k;
  }
}

TEST(Xbus, TruncatedMessageAtTheEndStaysBuffered) {
  const Bytes m = encode_mtdata2(mt_sample(1), F::kFloat64);
  for (std::size_t k = 0; k < m.size(); ++k) {
    XbusDecoder d;
    EXPECT_TRUE(decode_all(d, std::span<const std::uint8_t>(m).first(k)).empty());
    EXPECT_EQ(d.buffered(), k);
    EXPECT_EQ(decode_all(d, std::span<const std::uint8_t>(m).subspan(k)).size(), 1u);
  }
}

TEST(Xbus, GarbageIsSkippedAndCounted) {
  const Bytes g1 = {0x00, 0xFF, 0x36, 0x12};
  const Bytes g2 = {0xFA, 0x00, 0xFA, 0xFA, 0x01};  // preambles without the bus id
  Bytes stream = g1;
  append(stream, encode_mtdata2(mt_sample(1)));
  append(stream, g2);
  append(stream, encode_mtdata2(mt_sample(2)));
  append(stream, Bytes{0xFA, 0xFF, 0x36});  // the start of a header: waits
  XbusDecoder d;
  const Samples out = decode_all(d, stream);
  ASSERT_EQ(out.size(), 2u);
  EXPECT_EQ(d.counters().bytes_skipped, 9u);
  EXPECT_EQ(d.buffered(), 3u);
  d.reset();
  EXPECT_EQ(d.counters().bytes_skipped, 12u);
  EXPECT_EQ(d.buffered(), 0u);
}

// ---- split delivery and random input ----------------------------------------------------

Bytes messy_stream(std::uint32_t seed, int n_items) {
  std::mt19937 rng(seed);
  std::uniform_int_distribution<int> byte(0, 255), kind(0, 11), small(1, 60);
  Bytes s;
  for (int i = 0; i < n_items; ++i) {
    MtData2Sample smp = mt_sample(i);
    smp.packet_counter = static_cast<std::uint16_t>(i);
    smp.sample_time_fine = 0xFFFF0000u + 100u * static_cast<std::uint32_t>(i);
    smp.has_status = (i % 5) == 0;
    smp.status_word = 0x800;
    Bytes m = encode_mtdata2(smp, kFormats[i % 4]);
    switch (kind(rng)) {
      case 0:
        for (int k = small(rng); k > 0; --k)
          s.push_back(static_cast<std::uint8_t>(byte(rng)));
        break;
      case 1:
        m[static_cast<std::size_t>(small(rng)) % m.size()] ^= 0x24;
        break;
      case 2:
        m.resize(static_cast<std::size_t>(small(rng)) % m.size());
        break;
      case 3:
        m.clear();
        break;
      case 4:
        append(s, encode_xbus(0x42, Bytes(static_cast<std::size_t>(small(rng)), 0xFA)));
        break;
      case 5:
        s.insert(s.end(), {0xFA, 0xFF, 0x36, static_cast<std::uint8_t>(byte(rng))});
        break;
      case 6:
        smp.has_gyro = false;
        m = encode_mtdata2(smp, kFormats[i % 4]);
        break;
      case 7: {
        Bytes p = mtdata2_payload(smp, F::kFloat64);
        append_mtdata2_item(p, 0x7000, Bytes(250, 0xFA));
        m = encode_xbus(kXbusMidMtData2, p);  // extended length
        break;
      }
      default:
        break;
    }
    append(s, m);
  }
  return s;
}

TEST(Xbus, SplitDeliveryGivesIdenticalResults) {
  const Bytes stream = messy_stream(43, 3000);
  XbusDecoder whole, bytewise, chunked;
  const Samples a = decode_all(whole, stream);
  const Samples b = decode_bytewise(bytewise, stream);
  const Samples c = decode_chunks(chunked, stream, 8);
  EXPECT_GT(a.size(), 1500u);
  EXPECT_TRUE(same_samples(a, b));
  EXPECT_TRUE(same_samples(a, c));
  EXPECT_EQ(whole.counters(), bytewise.counters());
  EXPECT_EQ(whole.counters(), chunked.counters());
  EXPECT_EQ(whole.buffered(), bytewise.buffered());
  const XbusCounters& k = whole.counters();
  EXPECT_GT(k.checksum_errors, 0u);
  EXPECT_GT(k.counter_gaps, 0u);
  EXPECT_GT(k.unknown_mids, 0u);
  EXPECT_GT(k.unknown_items, 0u);
  EXPECT_GT(k.missing_channel, 0u);
  EXPECT_GT(k.saturated, 0u);
  XbusDecoder cb;
  Samples d;
  cb.feed(stream, [&d](const est::RawSample& s) { d.push_back(s); });
  EXPECT_TRUE(same_samples(a, d));
}

TEST(Xbus, RandomBytesNeverCrash) {
  std::mt19937 rng(20240503);
  std::uniform_int_distribution<int> byte(0, 255);
  Bytes noise(1 << 20);
  for (auto& b : noise)
    b = static_cast<std::uint8_t>(byte(rng));
  for (const bool any_bus : {false, true}) {
    XbusDecoderSettings settings;
    settings.accept_any_bus_id = any_bus;
    XbusDecoder whole(settings), bytewise(settings), chunked(settings);
    const Samples a = decode_all(whole, noise);
    const Samples b = decode_bytewise(bytewise, noise);
    const Samples c = decode_chunks(chunked, noise, 3);
    EXPECT_TRUE(same_samples(a, b));
    EXPECT_TRUE(same_samples(a, c));
    EXPECT_EQ(whole.counters(), bytewise.counters());
    EXPECT_EQ(whole.counters(), chunked.counters());
    EXPECT_EQ(whole.counters().bytes_in, noise.size());
    EXPECT_LT(whole.buffered(), kXbusMaxMessageSize);
    EXPECT_GT(whole.counters().bytes_skipped, noise.size() / 2);
  }
}

TEST(Xbus, MessagesBetweenRandomGarbageAreAllRecovered) {
  std::mt19937 rng(6);
  std::uniform_int_distribution<int> byte(0, 255), len(0, 300);
  Bytes stream;
  std::uint64_t message_bytes = 0;
  const int n = 2000;
  for (int i = 0; i < n; ++i) {
    for (int k = len(rng); k > 0; --k)
      stream.push_back(static_cast<std::uint8_t>(byte(rng)));
    if (i % 7 == 0)  // a false header right before the message
      stream.insert(stream.end(), {0xFA, 0xFF, 0x36, 0xF0});
    MtData2Sample s = mt_sample(i);
    const Bytes m = encode_mtdata2(s, kFormats[i % 4]);
    message_bytes += m.size();
    append(stream, m);
  }
  append(stream, Bytes(300, 0x00));
  XbusDecoder d;
  const Samples out = decode_all(d, stream);
  ASSERT_EQ(out.size(), static_cast<std::size_t>(n));
  for (int i = 0; i < n; ++i)
    ASSERT_EQ(out[static_cast<std::size_t>(i)].counter, static_cast<std::uint32_t>(i));
  EXPECT_EQ(d.counters().counter_gaps, 0u);
  // Every accepted message is a real one: bytes add up.
  const XbusCounters& c = d.counters();
  EXPECT_EQ(c.messages_ok, static_cast<std::uint64_t>(n));
  EXPECT_EQ(c.bytes_in, message_bytes + c.bytes_skipped + d.buffered());
}

}  // namespace
}  // namespace gaitd::proto
