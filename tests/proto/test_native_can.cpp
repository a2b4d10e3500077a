// The native CAN protocol v1 (proto/can/native-can-v1.md): frame layouts against bytes
// written out by hand, encode → decode round trips, pairing in both orders, missing frames,
// counter gaps and wrap, several nodes, unknown ids, the FD variant, the sample clock, and
// garbage.
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <random>
#include <stdexcept>
#include <vector>

#include "gaitd/proto/native_can.hpp"

namespace gaitd::proto {
namespace {

using Bytes = std::vector<std::uint8_t>;

Bytes bytes_of(const CanFrame& f) {
  return Bytes(f.data.begin(), f.data.begin() + f.len);
}

CanFrame raw_frame(std::uint32_t id, const Bytes& b, double t_s = 0.0) {
  CanFrame f;
  f.id = id;
  f.len = static_cast<std::uint8_t>(b.size());
  f.fd = b.size() > 8;
  std::copy(b.begin(), b.end(), f.data.begin());
  f.t_s = t_s;
  return f;
}

NativeSample sample(std::uint16_t counter, std::int16_t base) {
  NativeSample s;
  s.counter = counter;
  s.gyro = {base, static_cast<std::int16_t>(base + 1), static_cast<std::int16_t>(base + 2)};
  s.accel = {static_cast<std::int16_t>(-base), static_cast<std::int16_t>(-base - 1),
             static_cast<std::int16_t>(-base - 2)};
  return s;
}

// Decoder settings for tests that look at pairing only: receive time stamps.
NativeCanDecoderSettings receive_time(std::vector<std::uint8_t> nodes = {0}) {
  NativeCanDecoderSettings s;
  s.nodes = std::move(nodes);
  s.time_source = NativeTimeSource::kReceiveTime;
  return s;
}

std::vector<NodeSample> feed_all(NativeCanDecoder& d, const std::vector<CanFrame>& frames) {
  std::vector<NodeSample> out;
  for (const CanFrame& f : frames)
    d.feed(f, out);
  return out;
}

TEST(NativeCan, IdsFollowTheNodeBlocks) {
  EXPECT_EQ(native_can_id(0, NativeFrameKind::kGyro), 0x100u);
  EXPECT_EQ(native_can_id(0, NativeFrameKind::kAccel), 0x101u);
  EXPECT_EQ(native_can_id(0, NativeFrameKind::kStatus), 0x102u);
  EXPECT_EQ(native_can_id(0, NativeFrameKind::kFdSample), 0x103u);
  EXPECT_EQ(native_can_id(3, NativeFrameKind::kAccel), 0x131u);
  EXPECT_EQ(native_can_id(15, NativeFrameKind::kFdSample), 0x1F3u);
}

TEST(NativeCan, FramesMatchBytesWrittenByHand) {
  NativeSample s;
  s.counter = 0x1234;
  s.gyro = {1, -2, 32767};
  s.accel = {-32768, 256, 0x0102};
  const CanFrame g = encode_native_gyro(2, s, 1.5);
  EXPECT_EQ(g.id, 0x120u);
  EXPECT_FALSE(g.extended);
  EXPECT_FALSE(g.fd);
  EXPECT_DOUBLE_EQ(g.t_s, 1.5);
  EXPECT_EQ(bytes_of(g), (Bytes{0x01, 0x00, 0xFE, 0xFF, 0xFF, 0x7F, 0x34, 0x12}));
  const CanFrame a = encode_native_accel(2, s);
  EXPECT_EQ(a.id, 0x121u);
  EXPECT_EQ(bytes_of(a), (Bytes{0x00, 0x80, 0x00, 0x01, 0x02, 0x01, 0x34, 0x12}));

  NativeStatus st;
  st.temp_centi_c = 2512;  // 25.12 °C = 0x09D0
  st.bits = kNativeGyroSaturated;
  st.rate_hz = 200;
  st.counter = 0x0102;
  const CanFrame t = encode_native_status(2, st);
  EXPECT_EQ(t.id, 0x122u);
  EXPECT_EQ(bytes_of(t), (Bytes{0xD0, 0x09, 0x01, 0x01, 0xC8, 0x00, 0x02, 0x01}));

  st.temp_centi_c = kNativeNoTemperature;
  st.bits = kNativeAccelSaturated;
  st.rate_hz = 1000;
  const CanFrame fd = encode_native_fd(2, s, st);
  EXPECT_EQ(fd.id, 0x123u);
  EXPECT_TRUE(fd.fd);
  EXPECT_EQ(bytes_of(fd), (Bytes{0x01, 0x00, 0xFE, 0xFF, 0xFF, 0x7F,  // gyro
                                 0x00, 0x80, 0x00, 0x01, 0x02, 0x01,  // accel
                                 0x34, 0x12,                          // counter
                                 0x00, 0x80,                          // no temperature
                                 0x02, 0x01,                          // bits, version
                                 0xE8, 0x03}));                       // 1000 Hz
}

TEST(NativeCan, DecodesBytesWrittenByHand) {
  NativeCanDecoder d(receive_time({5}));
  std::vector<NodeSample> out;
  // Status: 36.50 °C (0x0E42), rate 100 Hz; then accel and gyro of counter 7.
  d.feed(raw_frame(0x152, {0x42, 0x0E, 0x00, 0x01, 0x64, 0x00, 0x07, 0x00}, 0.0), out);
  d.feed(raw_frame(0x151, {0x10, 0x00, 0xF0, 0xFF, 0x00, 0x40, 0x07, 0x00}, 0.010), out);
  EXPECT_TRUE(out.empty());
  d.feed(raw_frame(0x150, {0xFF, 0xFF, 0x02, 0x00, 0x00, 0xC0, 0x07, 0x00}, 0.011), out);
  ASSERT_EQ(out.size(), 1u);
  EXPECT_EQ(out[0].node, 5);
  const est::RawSample& r = out[0].sample;
  EXPECT_EQ(r.gyro, Eigen::Vector3d(-1, 2, -16384));
  EXPECT_EQ(r.accel, Eigen::Vector3d(16, -16, 16384));
  EXPECT_TRUE(r.has_counter);
  EXPECT_EQ(r.counter, 7u);
  EXPECT_TRUE(r.has_temp);
  EXPECT_DOUBLE_EQ(r.temp_c, 36.5);
  EXPECT_EQ(r.flags, est::kSampleOk);
  EXPECT_DOUBLE_EQ(r.t_s, 0.011);  // the later frame's receive time
}

TEST(NativeCan, EncoderDecoderRoundTrip) {
  std::mt19937_64 rng(42);
  std::uniform_int_distribution<int> count(-30000, 30000);
  NativeCanEncoderSettings es;
  es.node = 9;
  es.rate_hz = 250.0;
  NativeCanEncoder enc(es);
  NativeCanDecoderSettings ds;
  ds.nodes = {9};
  NativeCanDecoder dec(ds);
  std::vector<est::RawSample> in;
  std::vector<NodeSample> out;
  std::vector<CanFrame> frames;
  for (std::uint32_t k = 0; k < 600; ++k) {
    est::RawSample s;
    s.t_s = 10.0 + k / 250.0;
    s.counter = 65000 + k;  // wraps at 65536
    s.has_counter = true;
    s.temp_c = 20.0 + 0.01 * k;
    s.has_temp = true;
    for (int i = 0; i < 3; ++i) {
      s.gyro[i] = count(rng);
      s.accel[i] = count(rng);
    }
    in.push_back(s);
    frames.clear();
    enc.encode(s, frames);
    for (CanFrame& f : frames) {
      f.t_s += 0.0005;  // bus latency
      dec.feed(f, out);
    }
  }
  ASSERT_EQ(out.size(), in.size());
  for (std::size_t k = 0; k < in.size(); ++k) {
    const est::RawSample& r = out[k].sample;
    EXPECT_EQ(out[k].node, 9);
    EXPECT_EQ(r.gyro, in[k].gyro);
    EXPECT_EQ(r.accel, in[k].accel);
    EXPECT_EQ(r.counter, in[k].counter & 0xFFFFu);
    EXPECT_EQ(r.flags, est::kSampleOk) << k;
    // The status frame (every 25 samples) carries the temperature of the sample it precedes.
    EXPECT_NEAR(r.temp_c, in[k - k % 25].temp_c, 1e-9);
    EXPECT_NEAR(r.t_s, in[k].t_s + 0.0005, 1e-9);
  }
  const NativeCanNodeCounters& c = dec.counters(9);
  EXPECT_EQ(c.samples, 600u);
  EXPECT_EQ(c.frames, 600u * 2 + 24);
  EXPECT_EQ(c.status_frames, 24u);
  EXPECT_EQ(c.counter_gaps + c.missing_gyro + c.missing_accel + c.unknown_ids + c.bad_length, 0u);
}

TEST(NativeCan, PairsInEitherFrameOrder) {
  NativeCanDecoder d(receive_time());
  std::vector<NodeSample> out;
  d.feed(encode_native_gyro(0, sample(1, 10), 1.0), out);
  d.feed(encode_native_accel(0, sample(1, 10), 1.1), out);
  d.feed(encode_native_accel(0, sample(2, 20), 2.0), out);
  d.feed(encode_native_gyro(0, sample(2, 20), 2.1), out);
  ASSERT_EQ(out.size(), 2u);
  EXPECT_EQ(out[0].sample.gyro.x(), 10);
  EXPECT_EQ(out[0].sample.accel.x(), -10);
  EXPECT_DOUBLE_EQ(out[0].sample.t_s, 1.1);
  EXPECT_EQ(out[1].sample.gyro.x(), 20);
  EXPECT_EQ(out[1].sample.accel.x(), -20);
  EXPECT_DOUBLE_EQ(out[1].sample.t_s, 2.1);
  EXPECT_EQ(out[1].sample.flags, est::kSampleOk);
}

TEST(NativeCan, PairsWhenOneChannelRunsAhead) {
  // gyro 1, gyro 2, accel 1, accel 2: the accel frames lag by one sample.
  NativeCanDecoder d(receive_time());
  const std::vector<NodeSample> out =
      feed_all(d, {encode_native_gyro(0, sample(1, 10)), encode_native_gyro(0, sample(2, 20)),
                   encode_native_accel(0, sample(1, 10)), encode_native_accel(0, sample(2, 20))});
  ASSERT_EQ(out.size(), 2u);
  EXPECT_EQ(out[0].sample.counter, 1u);
  EXPECT_EQ(out[0].sample.accel.x(), -10);
  EXPECT_EQ(out[1].sample.counter, 2u);
  EXPECT_EQ(out[1].sample.flags, est::kSampleOk);
}

TEST(NativeCan, MissingGyroHoldsTheLastGyro) {
  NativeCanDecoder d(receive_time());
  const std::vector<NodeSample> out =
      feed_all(d, {encode_native_gyro(0, sample(1, 10)), encode_native_accel(0, sample(1, 10)),
                   encode_native_accel(0, sample(2, 20)),  // gyro 2 lost
                   encode_native_gyro(0, sample(3, 30)), encode_native_accel(0, sample(3, 30))});
  ASSERT_EQ(out.size(), 3u);
  const est::RawSample& r = out[1].sample;
  EXPECT_EQ(r.counter, 2u);
  EXPECT_EQ(r.flags, est::kMissingChannel);
  EXPECT_EQ(r.gyro, Eigen::Vector3d(10, 11, 12));  // held
  EXPECT_EQ(r.accel, Eigen::Vector3d(-20, -21, -22));
  EXPECT_EQ(out[2].sample.flags, est::kSampleOk);
  EXPECT_EQ(d.counters(0).missing_gyro, 1u);
  EXPECT_EQ(d.counters(0).missing_accel, 0u);
  EXPECT_EQ(d.counters(0).counter_gaps, 0u);
}

TEST(NativeCan, MissingAccelHoldsTheLastAccel) {
  NativeCanDecoder d(receive_time());
  const std::vector<NodeSample> out =
      feed_all(d, {encode_native_gyro(0, sample(1, 10)), encode_native_accel(0, sample(1, 10)),
                   encode_native_gyro(0, sample(2, 20)),  // accel 2 lost
                   encode_native_accel(0, sample(3, 30)), encode_native_gyro(0, sample(3, 30))});
  ASSERT_EQ(out.size(), 3u);
  EXPECT_EQ(out[1].sample.flags, est::kMissingChannel);
  EXPECT_EQ(out[1].sample.gyro, Eigen::Vector3d(20, 21, 22));
  EXPECT_EQ(out[1].sample.accel, Eigen::Vector3d(-10, -11, -12));
  EXPECT_EQ(d.counters(0).missing_accel, 1u);
}

TEST(NativeCan, ADeadChannelStillLetsSamplesThroughWithBoundedMemory) {
  NativeCanDecoderSettings s = receive_time();
  s.max_pending = 3;
  NativeCanDecoder d(s);
  std::vector<NodeSample> out;
  for (std::uint16_t k = 0; k < 20; ++k)
    d.feed(encode_native_gyro(0, sample(k, 1)), out);
  EXPECT_EQ(out.size(), 17u);  // three are waiting
  EXPECT_EQ(d.counters(0).missing_accel, 17u);
  for (const NodeSample& n : out)
    EXPECT_EQ(n.sample.flags, est::kMissingChannel);
  EXPECT_EQ(d.flush(out), 3u);
  EXPECT_EQ(out.size(), 20u);
  EXPECT_EQ(out.back().sample.counter, 19u);
  EXPECT_EQ(d.flush(out), 0u);
}

TEST(NativeCan, CounterGapsAreFlaggedAndCounted) {
  NativeCanDecoder d(receive_time());
  std::vector<CanFrame> frames;
  for (const std::uint16_t k : {1, 2, 5, 6}) {
    frames.push_back(encode_native_gyro(0, sample(k, 1)));
    frames.push_back(encode_native_accel(0, sample(k, 1)));
  }
  const std::vector<NodeSample> out = feed_all(d, frames);
  ASSERT_EQ(out.size(), 4u);
  EXPECT_EQ(out[1].sample.flags, est::kSampleOk);
  EXPECT_EQ(out[2].sample.counter, 5u);
  EXPECT_EQ(out[2].sample.flags, est::kCounterGap);
  EXPECT_EQ(out[3].sample.flags, est::kSampleOk);
  EXPECT_EQ(d.counters(0).counter_gaps, 1u);
  EXPECT_EQ(d.counters(0).skipped, 2u);
}

TEST(NativeCan, CounterWrapsAt65535) {
  NativeCanDecoder d(receive_time());
  std::vector<CanFrame> frames;
  for (const std::uint16_t k : {65534, 65535, 0, 1, 3}) {
    frames.push_back(encode_native_accel(0, sample(k, 1)));
    frames.push_back(encode_native_gyro(0, sample(k, 1)));
  }
  const std::vector<NodeSample> out = feed_all(d, frames);
  ASSERT_EQ(out.size(), 5u);
  EXPECT_EQ(out[2].sample.counter, 0u);
  EXPECT_EQ(out[2].sample.flags, est::kSampleOk);
  EXPECT_EQ(out[3].sample.flags, est::kSampleOk);
  EXPECT_EQ(out[4].sample.flags, est::kCounterGap);
  EXPECT_EQ(d.counters(0).skipped, 1u);

  // A gap across the wrap: 65534 → 1 skips 65535 and 0.
  NativeCanDecoder d2(receive_time());
  const std::vector<NodeSample> out2 = feed_all(
      d2, {encode_native_gyro(0, sample(65534, 1)), encode_native_accel(0, sample(65534, 1)),
           encode_native_gyro(0, sample(1, 1)), encode_native_accel(0, sample(1, 1))});
  ASSERT_EQ(out2.size(), 2u);
  EXPECT_EQ(out2[1].sample.flags, est::kCounterGap);
  EXPECT_EQ(d2.counters(0).skipped, 2u);
}

TEST(NativeCan, SeveralNodesInterleaved) {
  NativeCanDecoder d(receive_time({2, 7}));
  std::vector<CanFrame> frames;
  for (std::uint16_t k = 0; k < 50; ++k) {
    // Node 7 runs 100 counts ahead and sends its accel first.
    frames.push_back(encode_native_gyro(2, sample(k, static_cast<std::int16_t>(k))));
    frames.push_back(encode_native_accel(7, sample(k + 100, static_cast<std::int16_t>(-k))));
    frames.push_back(encode_native_accel(2, sample(k, static_cast<std::int16_t>(k))));
    frames.push_back(encode_native_gyro(7, sample(k + 100, static_cast<std::int16_t>(-k))));
  }
  const std::vector<NodeSample> out = feed_all(d, frames);
  ASSERT_EQ(out.size(), 100u);
  std::uint16_t next2 = 0;
  std::uint16_t next7 = 100;
  for (const NodeSample& n : out) {
    ASSERT_TRUE(n.node == 2 || n.node == 7);
    EXPECT_EQ(n.sample.flags, est::kSampleOk);
    if (n.node == 2) {
      EXPECT_EQ(n.sample.counter, next2);
      EXPECT_EQ(n.sample.gyro.x(), next2);
      ++next2;
    } else {
      EXPECT_EQ(n.sample.counter, next7);
      EXPECT_EQ(n.sample.gyro.x(), -(next7 - 100));
      ++next7;
    }
  }
  EXPECT_EQ(d.counters(2).samples, 50u);
  EXPECT_EQ(d.counters(7).samples, 50u);
  EXPECT_THROW(d.counters(3), std::out_of_range);
}

TEST(NativeCan, UnknownIdsAreIgnoredAndCounted) {
  NativeCanDecoder d(receive_time({0}));
  std::vector<NodeSample> out;
  CanFrame ext = encode_native_gyro(0, sample(1, 1));
  ext.extended = true;  // 29-bit 0x100 is not ours
  d.feed(ext, out);
  d.feed(raw_frame(0x0FF, {1, 2, 3, 4, 5, 6, 7, 8}), out);
  d.feed(raw_frame(0x200, {1, 2, 3, 4, 5, 6, 7, 8}), out);
  d.feed(encode_native_gyro(1, sample(1, 1)), out);         // node 1 is not configured
  d.feed(raw_frame(0x105, {1, 2, 3, 4, 5, 6, 7, 8}), out);  // reserved kind in node 0's block
  d.feed(raw_frame(0x10F, {}), out);
  EXPECT_TRUE(out.empty());
  EXPECT_EQ(d.frames(), 6u);
  EXPECT_EQ(d.unknown_ids(), 4u);
  EXPECT_EQ(d.counters(0).unknown_ids, 2u);
  EXPECT_EQ(d.counters(0).frames, 2u);
}

TEST(NativeCan, ShortFramesAreCounted) {
  NativeCanDecoder d(receive_time());
  std::vector<NodeSample> out;
  d.feed(raw_frame(0x100, {1, 2, 3, 4, 5, 6, 7}), out);
  d.feed(raw_frame(0x102, {}), out);
  d.feed(raw_frame(0x103, Bytes(16, 0)), out);
  EXPECT_TRUE(out.empty());
  EXPECT_EQ(d.counters(0).bad_length, 3u);
}

TEST(NativeCan, FdVariantCarriesEverythingInOneFrame) {
  NativeCanEncoderSettings es;
  es.node = 4;
  es.fd = true;
  es.rate_hz = 500;
  NativeCanEncoder enc(es);
  NativeCanDecoder dec(receive_time({4}));
  std::vector<CanFrame> frames;
  std::vector<NodeSample> out;
  for (std::uint32_t k = 0; k < 10; ++k) {
    est::RawSample s;
    s.t_s = k * 0.002;
    s.counter = k;
    s.gyro = {100.0 * k, -3.4, 40000.0};  // z clamps: saturated
    s.accel = {1.0, 2.0, 3.0};
    s.has_temp = k != 3;
    s.temp_c = 30.0 + k;
    frames.clear();
    EXPECT_EQ(enc.encode(s, frames), 1u);
    ASSERT_EQ(frames.size(), 1u);
    EXPECT_EQ(frames[0].len, kNativeFdLength);
    EXPECT_EQ(frames[0].id, 0x143u);
    EXPECT_EQ(frames[0].data[16], kNativeGyroSaturated);
    dec.feed(frames[0], out);
  }
  ASSERT_EQ(out.size(), 10u);
  for (std::uint32_t k = 0; k < 10; ++k) {
    const est::RawSample& r = out[k].sample;
    EXPECT_EQ(r.gyro, Eigen::Vector3d(100.0 * k, -3, 32767));
    EXPECT_EQ(r.accel, Eigen::Vector3d(1, 2, 3));
    EXPECT_EQ(r.flags, est::kSaturated);
    EXPECT_EQ(r.has_temp, k != 3);
    if (k != 3) {
      EXPECT_DOUBLE_EQ(r.temp_c, 30.0 + k);
    }
  }
  EXPECT_EQ(dec.counters(4).saturated, 10u);
  EXPECT_EQ(dec.counters(4).status_frames, 0u);
}

TEST(NativeCan, FullScaleCountsReadAsSaturated) {
  NativeCanDecoder d(receive_time());
  std::vector<NodeSample> out;
  for (const std::int16_t v : {32766, 32767, -32767, -32768}) {
    NativeSample s = sample(static_cast<std::uint16_t>(out.size()), 0);
    s.accel[1] = v;
    d.feed(encode_native_gyro(0, s), out);
    d.feed(encode_native_accel(0, s), out);
  }
  ASSERT_EQ(out.size(), 4u);
  EXPECT_EQ(out[0].sample.flags, est::kSampleOk);
  EXPECT_EQ(out[1].sample.flags, est::kSaturated);
  EXPECT_EQ(out[2].sample.flags, est::kSaturated);
  EXPECT_EQ(out[3].sample.flags, est::kSaturated);
}

TEST(NativeCan, TemperatureFromTheLatestStatusFrame) {
  NativeCanDecoderSettings s = receive_time();
  s.status_timeout_s = 1.0;
  NativeCanDecoder d(s);
  NativeStatus st;
  st.rate_hz = 100;
  std::vector<NodeSample> out;
  const auto pair = [&](std::uint16_t k, double t) {
    d.feed(encode_native_gyro(0, sample(k, 1), t), out);
    d.feed(encode_native_accel(0, sample(k, 1), t), out);
  };
  pair(0, 0.0);  // no status yet
  st.temp_centi_c = -512;
  d.feed(encode_native_status(0, st, 0.05), out);
  pair(1, 0.1);
  st.temp_centi_c = kNativeNoTemperature;
  d.feed(encode_native_status(0, st, 0.15), out);
  pair(2, 0.2);
  st.temp_centi_c = 100;
  d.feed(encode_native_status(0, st, 0.25), out);
  pair(3, 0.3);
  pair(4, 1.5);  // status older than 1 s
  st.version = 2;
  st.temp_centi_c = 9999;
  d.feed(encode_native_status(0, st, 1.55), out);  // another protocol version: ignored
  pair(5, 1.6);
  ASSERT_EQ(out.size(), 6u);
  EXPECT_FALSE(out[0].sample.has_temp);
  EXPECT_TRUE(out[1].sample.has_temp);
  EXPECT_DOUBLE_EQ(out[1].sample.temp_c, -5.12);
  EXPECT_FALSE(out[2].sample.has_temp);
  EXPECT_DOUBLE_EQ(out[3].sample.temp_c, 1.0);
  EXPECT_FALSE(out[4].sample.has_temp);
  EXPECT_FALSE(out[5].sample.has_temp);
  EXPECT_EQ(d.counters(0).status_frames, 3u);
  EXPECT_EQ(d.counters(0).bad_version, 1u);
}

TEST(NativeCan, DuplicatesAndLateFramesAreCounted) {
  NativeCanDecoder d(receive_time());
  const std::vector<NodeSample> out = feed_all(
      d, {encode_native_gyro(0, sample(1, 1)), encode_native_gyro(0, sample(1, 1)),    // duplicate
          encode_native_accel(0, sample(1, 1)), encode_native_accel(0, sample(1, 1)),  // late
          encode_native_gyro(0, sample(2, 2)), encode_native_accel(0, sample(2, 2))});
  ASSERT_EQ(out.size(), 2u);
  EXPECT_EQ(out[1].sample.flags, est::kSampleOk);
  EXPECT_EQ(d.counters(0).duplicates, 1u);
  EXPECT_EQ(d.counters(0).stale, 1u);
}

TEST(NativeCan, ASensorRestartKeepsSamplesInOrder) {
  NativeCanDecoder d(receive_time());
  std::vector<CanFrame> frames;
  for (const std::uint16_t k : {5000, 5001, 5002, 0, 1}) {
    frames.push_back(encode_native_gyro(0, sample(k, 1)));
    frames.push_back(encode_native_accel(0, sample(k, 1)));
  }
  const std::vector<NodeSample> out = feed_all(d, frames);
  ASSERT_EQ(out.size(), 5u);
  EXPECT_EQ(out[3].sample.counter, 0u);
  EXPECT_EQ(out[3].sample.flags, est::kCounterGap);
  EXPECT_EQ(out[4].sample.counter, 1u);
  EXPECT_EQ(out[4].sample.flags, est::kSampleOk);
  EXPECT_EQ(d.counters(0).restarts, 1u);
  EXPECT_EQ(d.counters(0).skipped, 0u);
}

// Receive times with bus jitter: the clock gives evenly spaced, increasing times.
TEST(NativeCan, SampleClockRemovesJitterAndStaysMonotonic) {
  std::mt19937_64 rng(3);
  std::uniform_real_distribution<double> jitter(0.0, 0.003);
  NativeCanEncoderSettings es;
  es.rate_hz = 200;
  NativeCanEncoder enc(es);
  NativeCanDecoder dec;  // node 0, sample clock, rate from the status frames
  std::vector<CanFrame> frames;
  std::vector<NodeSample> out;
  const double true_period = 1.0 / 202.0;  // the sensor runs 1 % fast
  for (std::uint32_t k = 0; k < 20000; ++k) {
    est::RawSample s;
    s.t_s = 100.0 + k * true_period;
    s.counter = k;
    frames.clear();
    enc.encode(s, frames);
    const double t_rx = s.t_s + 0.001 + jitter(rng);
    for (CanFrame& f : frames) {
      f.t_s = t_rx;
      dec.feed(f, out);
    }
  }
  ASSERT_EQ(out.size(), 20000u);
  double worst_step = 0.0;
  for (std::size_t k = 1; k < out.size(); ++k) {
    const double dt = out[k].sample.t_s - out[k - 1].sample.t_s;
    ASSERT_GT(dt, 0.0) << k;
    if (k > 8000)  // the 1 % rate error is followed after a few time constants (2048)
      worst_step = std::max(worst_step, std::fabs(dt - true_period));
  }
  EXPECT_LT(worst_step, 0.002 * true_period);  // raw receive times jitter by 60 % of a period
  // Once settled, the time stays a steady latency after the true send time: 1 ms bus
  // latency, 1.5 ms mean jitter, and the filter's lag behind a 1 % rate error
  // (0.01 · T / smoothing = 101 ms).
  double lo = 1.0;
  double hi = -1.0;
  for (std::size_t k = 15000; k < out.size(); ++k) {
    const double lag = out[k].sample.t_s - (100.0 + k * true_period);
    lo = std::min(lo, lag);
    hi = std::max(hi, lag);
  }
  EXPECT_GT(lo, 0.09);
  EXPECT_LT(hi, 0.11);
  EXPECT_LT(hi - lo, 0.002);  // raw receive times spread over 3 ms
  EXPECT_EQ(dec.counters(0).time_resyncs, 0u);
}

TEST(NativeCan, SampleClockReanchorsAfterAnOutage) {
  SampleClock clock;
  const double T = 0.01;
  for (int k = 0; k < 100; ++k)
    EXPECT_NEAR(clock.time(k, 5.0 + k * T, T), 5.0 + k * T, 1e-12);
  // The counter says one sample later, the receive time says 2 s later (bus outage with a
  // sensor that stopped): the clock follows the receive time.
  EXPECT_DOUBLE_EQ(clock.time(100, 7.0, T), 7.0);
  EXPECT_EQ(clock.resyncs(), 1u);
  EXPECT_NEAR(clock.time(101, 7.0 + T, T), 7.0 + T, 1e-12);
  // A new period anchors again, without counting a resync.
  EXPECT_DOUBLE_EQ(clock.time(102, 7.5, 0.005), 7.5);
  EXPECT_EQ(clock.resyncs(), 1u);
}

TEST(NativeCan, ReceiveTimeSourceUsesTheLaterFrame) {
  NativeCanDecoderSettings s;
  s.time_source = NativeTimeSource::kReceiveTime;
  s.rate_hz = 100;
  NativeCanDecoder d(s);
  const std::vector<NodeSample> out = feed_all(
      d, {encode_native_gyro(0, sample(1, 1), 3.0), encode_native_accel(0, sample(1, 1), 3.004)});
  ASSERT_EQ(out.size(), 1u);
  EXPECT_DOUBLE_EQ(out[0].sample.t_s, 3.004);
}

TEST(NativeCan, EncoderSendsStatusFirstAndThenAtTenHertz) {
  NativeCanEncoderSettings es;
  es.rate_hz = 100;
  es.node = 1;
  NativeCanEncoder enc(es);
  std::vector<CanFrame> frames;
  for (std::uint32_t k = 0; k < 25; ++k) {
    est::RawSample s;
    s.counter = k;
    s.gyro = {k == 12 ? 1e9 : 0.0, 0, 0};
    enc.encode(s, frames);
  }
  std::vector<std::size_t> status_at;
  for (std::size_t i = 0; i < frames.size(); ++i) {
    if (frames[i].id == 0x112)
      status_at.push_back(i);
  }
  ASSERT_EQ(status_at, (std::vector<std::size_t>{0, 21, 42}));
  EXPECT_EQ(frames[0].data[2], 0u);
  EXPECT_EQ(frames[21].data[2], 0u);
  EXPECT_EQ(frames[21].data[6], 10u);                   // the counter of the next sample
  EXPECT_EQ(frames[42].data[2], kNativeGyroSaturated);  // sample 12 (of 10..19) was clamped
  EXPECT_EQ(frames[0].data[4], 100u);
  EXPECT_EQ(frames[0].data[0], 0x00);  // no temperature: 0x8000
  EXPECT_EQ(frames[0].data[1], 0x80);
}

TEST(NativeCan, CountsAreRoundedAndClamped) {
  bool clipped = true;
  EXPECT_EQ(native_counts(1.5, &clipped), 2);
  EXPECT_FALSE(clipped);
  EXPECT_EQ(native_counts(-2.5, &clipped), -2);
  EXPECT_EQ(native_counts(40000.0, &clipped), 32767);
  EXPECT_TRUE(clipped);
  EXPECT_EQ(native_counts(-40000.0, &clipped), -32768);
  EXPECT_TRUE(clipped);
  EXPECT_EQ(native_counts(std::nan(""), &clipped), 0);
  EXPECT_TRUE(clipped);
}

TEST(NativeCan, SettingsSayWhatIsWrong) {
  NativeCanDecoderSettings s;
  s.nodes = {3, 16, 3};
  s.max_pending = 0;
  const std::string err = s.validate();
  EXPECT_THAT(err, ::testing::HasSubstr("node id 16 out of range 0..15"));
  EXPECT_THAT(err, ::testing::HasSubstr("node id 3 given twice"));
  EXPECT_THAT(err, ::testing::HasSubstr("max_pending 0 out of range 1..64"));
  EXPECT_THROW(NativeCanDecoder{s}, std::invalid_argument);
  NativeCanEncoderSettings e;
  e.rate_hz = 50;
  EXPECT_THAT(e.validate(), ::testing::HasSubstr("rate_hz"));
  EXPECT_EQ(NativeCanDecoderSettings{}.validate(), "");
}

// Random frames, many of them in the decoder's id range: nothing crashes, every frame is
// accounted for, and memory stays bounded.
TEST(NativeCan, GarbageNeverCrashesAndIsCounted) {
  std::mt19937_64 rng(1234);
  NativeCanDecoderSettings s;
  s.nodes = {0, 1, 15};
  NativeCanDecoder d(s);
  std::vector<NodeSample> out;
  std::uint64_t in_blocks = 0;
  for (int i = 0; i < 20000; ++i) {
    CanFrame f;
    f.extended = (rng() % 8) == 0;
    f.id = static_cast<std::uint32_t>((rng() % 2) != 0 ? 0x100 + rng() % 0x100 : rng() % 0x800);
    f.fd = (rng() % 4) == 0;
    f.len = static_cast<std::uint8_t>(f.fd ? rng() % 65 : rng() % 9);
    if (rng() % 50 == 0)
      f.len = 255;  // a corrupt length must not be trusted
    for (auto& b : f.data)
      b = static_cast<std::uint8_t>(rng());
    f.t_s = i * 1e-3 + (rng() % 1000) * 1e-6;
    d.feed(f, out);
    const std::uint32_t node = (f.id - 0x100) / 16;
    if (!f.extended && f.id >= 0x100 && f.id <= 0x1FF && (node == 0 || node == 1 || node == 15))
      ++in_blocks;
    ASSERT_LT(out.size(), 20000u);
  }
  d.flush(out);
  std::uint64_t counted = 0;
  std::uint64_t samples = 0;
  for (const std::uint8_t n : s.nodes) {
    counted += d.counters(n).frames;
    samples += d.counters(n).samples;
  }
  EXPECT_EQ(d.frames(), 20000u);
  EXPECT_EQ(counted, in_blocks);
  EXPECT_EQ(d.unknown_ids(), 20000u - in_blocks);
  EXPECT_EQ(samples, out.size());
  for (const NodeSample& n : out) {
    EXPECT_TRUE(std::isfinite(n.sample.t_s));
    EXPECT_TRUE(n.sample.gyro.allFinite());
  }
}

}  // namespace
}  // namespace gaitd::proto
