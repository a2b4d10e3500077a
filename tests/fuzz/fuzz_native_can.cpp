// Native CAN protocol v1 (proto/can/native-can-v1.md): arbitrary frames into the decoder,
// then an encode → decode round trip of a sample taken from the input.
//
// Asserts: feed() never throws; every sample comes from a configured node, has counts
// within int16 (finite) and a finite time; the frame counters add up; the gyro + accel and
// the FD encodings of any sample decode back to exactly that sample.
#include <fuzzer/FuzzedDataProvider.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <vector>

#include "fuzz_support.hpp"
#include "gaitd/proto/native_can.hpp"

using namespace gaitd;
using namespace gaitd::proto;

namespace {

void check_counts(const est::RawSample& s) {
  FUZZ_CHECK(std::isfinite(s.t_s));
  for (int i = 0; i < 3; ++i) {
    FUZZ_CHECK(s.gyro[i] >= -32768.0 && s.gyro[i] <= 32767.0);
    FUZZ_CHECK(s.accel[i] >= -32768.0 && s.accel[i] <= 32767.0);
  }
}

NativeSample take_sample(FuzzedDataProvider& in) {
  NativeSample s;
  s.counter = in.ConsumeIntegral<std::uint16_t>();
  for (auto& v : s.gyro)
    v = in.ConsumeIntegral<std::int16_t>();
  for (auto& v : s.accel)
    v = in.ConsumeIntegral<std::int16_t>();
  return s;
}

void expect_same(const NodeSample& got, std::uint8_t node, const NativeSample& s) {
  FUZZ_CHECK(got.node == node);
  FUZZ_CHECK(got.sample.has_counter && got.sample.counter == s.counter);
  for (int i = 0; i < 3; ++i) {
    FUZZ_CHECK(got.sample.gyro[i] == s.gyro[i]);
    FUZZ_CHECK(got.sample.accel[i] == s.accel[i]);
  }
  FUZZ_CHECK((got.sample.flags & est::kMissingChannel) == 0);
}

void round_trip(FuzzedDataProvider& in) {
  const auto node = in.ConsumeIntegralInRange<std::uint8_t>(0, kNativeCanNodes - 1);
  const NativeSample s = take_sample(in);
  NativeCanDecoderSettings ds;
  ds.nodes = {node};
  ds.time_source = NativeTimeSource::kReceiveTime;
  {
    NativeCanDecoder dec(ds);
    std::vector<NodeSample> out;
    dec.feed(encode_native_gyro(node, s, 1.0), out);
    dec.feed(encode_native_accel(node, s, 1.001), out);
    dec.flush(out);
    FUZZ_CHECK(out.size() == 1);
    expect_same(out[0], node, s);
    FUZZ_CHECK(out[0].sample.t_s == 1.001);
  }
  {
    NativeStatus st;
    st.temp_centi_c = in.ConsumeIntegral<std::int16_t>();
    st.bits = in.ConsumeIntegral<std::uint8_t>() & 0x03;
    st.rate_hz = in.ConsumeIntegralInRange<std::uint16_t>(100, 1000);
    NativeCanDecoder dec(ds);
    std::vector<NodeSample> out;
    dec.feed(encode_native_fd(node, s, st, 2.0), out);
    dec.flush(out);
    FUZZ_CHECK(out.size() == 1);
    expect_same(out[0], node, s);
    const bool has_temp = st.temp_centi_c != kNativeNoTemperature;
    FUZZ_CHECK(out[0].sample.has_temp == has_temp);
    if (has_temp)
      FUZZ_CHECK(std::abs(out[0].sample.temp_c - st.temp_centi_c / 100.0) < 1e-9);
    if (st.bits != 0)
      FUZZ_CHECK((out[0].sample.flags & est::kSaturated) != 0);
  }
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  FuzzedDataProvider in(data, size);
  NativeCanDecoderSettings ds;
  ds.nodes = {0};
  if (in.ConsumeBool())
    ds.nodes.push_back(in.ConsumeIntegralInRange<std::uint8_t>(1, kNativeCanNodes - 1));
  ds.time_source =
      in.ConsumeBool() ? NativeTimeSource::kSampleClock : NativeTimeSource::kReceiveTime;
  ds.max_pending = in.ConsumeIntegralInRange<std::size_t>(1, 64);
  NativeCanDecoder dec(ds);

  std::vector<NodeSample> out;
  double t = 0.0;
  std::uint64_t fed = 0;
  // Frames until the input runs low; the tail is kept for the round trip.
  while (in.remaining_bytes() > 24) {
    CanFrame f;
    const auto pick = in.ConsumeIntegral<std::uint8_t>();
    if (pick < 240) {  // mostly inside the native id range (nodes 0, 1 and a few others)
      f.id = kNativeCanBaseId + in.ConsumeIntegralInRange<std::uint32_t>(0, 0x2F);
    } else {
      f.id = in.ConsumeIntegral<std::uint32_t>() & 0x1FFFFFFF;
      f.extended = (pick & 1) != 0;
    }
    f.fd = in.ConsumeBool();
    f.len = in.ConsumeIntegralInRange<std::uint8_t>(0, f.fd ? 64 : 8);
    const std::vector<std::uint8_t> bytes = in.ConsumeBytes<std::uint8_t>(f.len);
    std::copy(bytes.begin(), bytes.end(), f.data.begin());
    f.len = static_cast<std::uint8_t>(bytes.size());
    // Receive times mostly increase; sometimes they jump or go back (bus outage, clock step).
    const auto dt = in.ConsumeIntegral<std::int8_t>();
    t += dt >= -100 ? (dt + 100) * 1e-4 : dt * 1.0;
    f.t_s = t;
    dec.feed(f, out);
    ++fed;
  }
  dec.flush(out);

  std::uint64_t node_frames = 0;
  std::uint64_t samples = 0;
  for (std::uint8_t n : ds.nodes) {
    node_frames += dec.counters(n).frames;
    samples += dec.counters(n).samples;
  }
  FUZZ_CHECK(dec.frames() == fed);
  FUZZ_CHECK(node_frames + dec.unknown_ids() == fed);
  FUZZ_CHECK(samples == out.size());
  for (const NodeSample& s : out) {
    FUZZ_CHECK(std::find(ds.nodes.begin(), ds.nodes.end(), s.node) != ds.nodes.end());
    check_counts(s.sample);
  }
  round_trip(in);
  return 0;
}
