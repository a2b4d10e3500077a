// The DBC-driven CAN decoder (proto/can/mappings.md) with the shipped mappings and DBCs of
// proto/can/ (loaded once), fed arbitrary frames; and, for one input in four, a mapping
// document from the input checked against the shipped native DBC.
//
// Asserts: feed() / flush() never throw; samples are finite or flagged non-finite; the
// counters add up; re-encoding a decoded sample is stable: decode(encode(s)) gives one
// sample, and a second encode → decode pass reproduces it exactly (the first pass may clamp
// to the DBC's [min|max]). Mapping errors are ConfigError only.
#include <fuzzer/FuzzedDataProvider.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "fuzz_support.hpp"
#include "gaitd/proto/can_signal_decoder.hpp"
#include "gaitd/proto/dbc.hpp"

using namespace gaitd;
using namespace gaitd::proto;

namespace {

struct Shipped {
  std::unique_ptr<CanSignalDecoder> decoder;
  std::vector<DbcMessage> messages;
  bool j1939 = false;
};

std::vector<Shipped>& shipped() {
  static std::vector<Shipped> all = [] {
    std::vector<Shipped> v;
    for (const char* name : {"proto/can/native-v1-node0.toml", "proto/can/xsens-mti600.toml",
                             "proto/can/j1939-ari-accs.toml"}) {
      const auto path = fuzz::source_path(name);
      Shipped s;
      const CanMapping m = load_can_mapping(path);
      s.decoder = std::make_unique<CanSignalDecoder>(CanSignalDecoder::load(path));
      s.messages = load_dbc_file(m.dbc).messages;
      s.j1939 = m.j1939;
      v.push_back(std::move(s));
    }
    return v;
  }();
  return all;
}

const Dbc& native_dbc() {
  static const Dbc dbc = load_dbc_file(fuzz::source_path("proto/can/gaitd-native-v1.dbc"));
  return dbc;
}

// decode(encode(s)) with a fresh copy of the decoder `proto`: exactly one sample.
est::RawSample pass(const CanSignalDecoder& proto, const est::RawSample& s) {
  CanSignalDecoder dec = proto;
  std::vector<CanFrame> frames;
  proto.encode(s, frames);
  std::vector<est::RawSample> out;
  for (const CanFrame& f : frames)
    dec.feed(f, out);
  dec.flush(out);
  FUZZ_CHECK(out.size() == 1);
  return out[0];
}

void frames_mode(FuzzedDataProvider& in) {
  const Shipped& sh = shipped()[in.ConsumeIntegralInRange<std::size_t>(0, shipped().size() - 1)];
  CanSignalDecoder dec = *sh.decoder;
  std::vector<est::RawSample> out;
  double t = 0.0;
  std::uint64_t fed = 0;
  while (in.remaining_bytes() > 0) {
    CanFrame f;
    const auto pick = in.ConsumeIntegral<std::uint8_t>();
    if (pick < 224 && !sh.messages.empty()) {
      const DbcMessage& m = sh.messages[pick % sh.messages.size()];
      f.id = m.id;
      f.extended = m.extended;
      if (sh.j1939 && (pick & 0x10) != 0)  // another source address, priority, data page
        f.id ^= in.ConsumeIntegral<std::uint32_t>() & 0x1D0000FF;
    } else {
      f.extended = (pick & 1) != 0;
      f.id = in.ConsumeIntegral<std::uint32_t>() & (f.extended ? 0x1FFFFFFF : 0x7FF);
    }
    f.fd = in.ConsumeBool();
    f.len = in.ConsumeIntegralInRange<std::uint8_t>(0, f.fd ? 64 : 8);
    const std::vector<std::uint8_t> bytes = in.ConsumeBytes<std::uint8_t>(f.len);
    std::copy(bytes.begin(), bytes.end(), f.data.begin());
    f.len = static_cast<std::uint8_t>(bytes.size());
    const auto dt = in.ConsumeIntegral<std::int8_t>();
    t += dt >= -100 ? (dt + 100) * 1e-4 : dt * 1.0;
    f.t_s = t;
    dec.feed(f, out);
    ++fed;
  }
  dec.flush(out);
  const CanSignalDecoderCounters& c = dec.counters();
  FUZZ_CHECK(c.frames == fed);
  FUZZ_CHECK(c.matched + c.unknown_ids == fed);
  FUZZ_CHECK(c.samples == out.size());
  for (const est::RawSample& s : out) {
    fuzz::check_sample(s);
    if (!(s.gyro.allFinite() && s.accel.allFinite() && std::isfinite(s.t_s)))
      continue;
    est::RawSample clean = s;
    clean.flags = 0;
    const est::RawSample a = pass(*sh.decoder, clean);
    if (!(a.gyro.allFinite() && a.accel.allFinite()))
      continue;
    const est::RawSample b = pass(*sh.decoder, a);
    FUZZ_CHECK(b.gyro == a.gyro);
    FUZZ_CHECK(b.accel == a.accel);
    FUZZ_CHECK(b.has_counter == a.has_counter);
    if (a.has_counter)
      FUZZ_CHECK(b.counter == a.counter);
    FUZZ_CHECK(b.has_temp == a.has_temp);
  }
}

void mapping_mode(FuzzedDataProvider& in) {
  const std::string text = in.ConsumeRemainingBytesAsString();
  CanMapping m;
  try {
    m = parse_can_mapping(text, "fuzz.toml", "/nonexistent");
  } catch (const ConfigError& e) {
    FUZZ_CHECK(std::string_view(e.what()).substr(0, 9) == "fuzz.toml");
    FUZZ_CHECK(std::string_view(e.what()).find('\n') == std::string_view::npos);
    return;
  }
  try {
    CanSignalDecoder dec(native_dbc(), m);
    std::vector<CanFrame> frames;
    est::RawSample s;
    s.has_counter = true;
    s.counter = 7;
    dec.encode(s, frames);
    std::vector<est::RawSample> out;
    for (const CanFrame& f : frames)
      dec.feed(f, out);
    dec.flush(out);
    for (const est::RawSample& r : out)
      fuzz::check_sample(r);
  } catch (const ConfigError& e) {
    FUZZ_CHECK(std::string_view(e.what()).substr(0, 9) == "fuzz.toml");
  }
}

}  // namespace

extern "C" int LLVMFuzzerInitialize(int*, char***) {
  (void)shipped();
  (void)native_dbc();
  return 0;
}

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  FuzzedDataProvider in(data, size);
  if ((in.ConsumeIntegral<std::uint8_t>() & 3) == 3)
    mapping_mode(in);
  else
    frames_mode(in);
  return 0;
}
