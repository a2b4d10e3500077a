// The Xsens Xbus / MTData2 decoder (proto/xbus.md): a byte-stream parser, fed the input all
// at once, one byte at a time, and in input-dependent chunks (partial messages at every
// offset). The first byte picks the settings.
//
// Asserts: the three splits give the same samples and counters; buffered bytes stay within
// one message; every byte is counted; samples are finite or flagged non-finite by the
// calibration stage; decode → encode (float64 MTData2) → decode is exact.
#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <span>
#include <vector>

#include "fuzz_support.hpp"
#include "gaitd/proto/xbus.hpp"

using namespace gaitd;
using namespace gaitd::proto;

namespace {

// Bitwise equality (NaN payloads included).
template <class T>
bool bits_equal(const T& a, const T& b) {
  return std::memcmp(&a, &b, sizeof(T)) == 0;
}

bool same(const est::RawSample& a, const est::RawSample& b) {
  return bits_equal(a.t_s, b.t_s) && a.counter == b.counter && a.has_counter == b.has_counter &&
         a.has_temp == b.has_temp && bits_equal(a.temp_c, b.temp_c) && bits_equal(a.gyro, b.gyro) &&
         bits_equal(a.accel, b.accel) && a.flags == b.flags;
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  if (size == 0)
    return 0;
  XbusDecoderSettings settings;
  settings.accept_any_bus_id = (data[0] & 1) != 0;
  settings.packet_rate_hz = (data[0] & 2) != 0 ? 100.0 : 0.0;
  const std::span<const std::uint8_t> bytes(data + 1, size - 1);

  XbusDecoder whole(settings);
  std::vector<est::RawSample> a;
  whole.feed(bytes, a);

  XbusDecoder single(settings);
  std::vector<est::RawSample> b;
  for (std::size_t i = 0; i < bytes.size(); ++i) {
    single.feed(bytes.subspan(i, 1), b);
    FUZZ_CHECK(single.buffered() <= kXbusMaxMessageSize);
  }

  XbusDecoder chunked(settings);
  std::vector<est::RawSample> c;
  std::uint32_t seed = 2166136261u;
  for (std::size_t i = 0; i < std::min<std::size_t>(size, 16); ++i)
    seed = (seed ^ data[i]) * 16777619u;
  for (std::size_t pos = 0; pos < bytes.size();) {
    seed = seed * 1664525u + 1013904223u;
    const std::size_t n = std::min<std::size_t>(1 + (seed >> 8) % 600, bytes.size() - pos);
    chunked.feed(bytes.subspan(pos, n), [&](const est::RawSample& s) { c.push_back(s); });
    pos += n;
  }

  FUZZ_CHECK(a.size() == b.size() && a.size() == c.size());
  for (std::size_t i = 0; i < a.size(); ++i)
    FUZZ_CHECK(same(a[i], b[i]) && same(a[i], c[i]));
  FUZZ_CHECK(whole.counters() == single.counters());
  FUZZ_CHECK(whole.counters() == chunked.counters());
  FUZZ_CHECK(whole.buffered() == single.buffered() && whole.buffered() == chunked.buffered());
  const XbusCounters& k = whole.counters();
  FUZZ_CHECK(k.bytes_in == bytes.size());
  FUZZ_CHECK(k.samples == a.size() && k.samples <= k.messages_ok);
  FUZZ_CHECK(k.bytes_skipped + whole.buffered() <= k.bytes_in);

  for (const est::RawSample& s : a) {
    fuzz::check_sample(s);
    if (!(s.gyro.allFinite() && s.accel.allFinite() && std::isfinite(s.temp_c)))
      continue;
    // decode → encode → decode, in float64 (exact).
    MtData2Sample m;
    m.has_packet_counter = s.has_counter;
    m.packet_counter = static_cast<std::uint16_t>(s.counter);
    m.has_sample_time_fine = true;
    m.sample_time_fine = 1234;
    m.has_temp = s.has_temp;
    m.temp_c = s.temp_c;
    m.gyro_rad_s = s.gyro;
    m.accel_mps2 = s.accel;
    m.has_status = (s.flags & est::kSaturated) != 0;
    m.status_word = m.has_status ? kXbusStatusClipGyr : 0;
    XbusDecoder again;
    std::vector<est::RawSample> r;
    again.feed(encode_mtdata2(m, XbusNumberFormat::kFloat64), r);
    FUZZ_CHECK(r.size() == 1);
    FUZZ_CHECK(bits_equal(r[0].gyro, s.gyro) && bits_equal(r[0].accel, s.accel));
    FUZZ_CHECK(r[0].has_counter == s.has_counter);
    if (s.has_counter)
      FUZZ_CHECK(r[0].counter == s.counter);
    FUZZ_CHECK(r[0].has_temp == s.has_temp);
    if (s.has_temp)
      FUZZ_CHECK(r[0].temp_c == s.temp_c);
    FUZZ_CHECK((r[0].flags & est::kSaturated) == (s.flags & est::kSaturated));
  }
  return 0;
}
