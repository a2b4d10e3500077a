// Decoding cost of the wire formats and encoding cost of the client's STRIDE line. The frames
// and byte streams are the simulated unit's 60 s walk at 200 Hz (drivers::SimUnit, fair IMU,
// fixed seed) as gaitd-sim puts it on the wire, built once by the project's own encoders;
// each iteration decodes the whole stream with a fresh decoder, the way the daemon feeds it
// (one frame at a time for CAN, read-sized chunks for a UART). Items are frames / messages.
#include <benchmark/benchmark.h>

#include <algorithm>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <filesystem>
#include <span>
#include <string>
#include <vector>

#include "gaitd/drivers/sim_unit.hpp"
#include "gaitd/estimator/stride_estimator.hpp"
#include "gaitd/proto/can_signal_decoder.hpp"
#include "gaitd/proto/client_protocol.hpp"
#include "gaitd/proto/native_can.hpp"
#include "gaitd/proto/native_uart.hpp"
#include "gaitd/proto/xbus.hpp"

namespace {

using namespace gaitd;
using proto::CanFrame;

const std::filesystem::path kCanDir = std::filesystem::path(GAITD_SOURCE_DIR) / "proto" / "can";

const drivers::SimUnit& unit() {
  static const drivers::SimUnit u = [] {
    drivers::SimUnitSettings s;
    s.trajectory.duration_s = 60.0;
    s.quality = est::sim::ImuQuality::kFair;
    s.temp_c = 27.3;
    s.seed = 1;
    return drivers::SimUnit(s);
  }();
  return u;
}

void set_frames(benchmark::State& state, const std::vector<CanFrame>& frames, std::size_t samples) {
  std::int64_t bytes = 0;
  for (const CanFrame& f : frames)
    bytes += f.len;
  state.SetItemsProcessed(state.iterations() * static_cast<std::int64_t>(frames.size()));
  state.SetBytesProcessed(state.iterations() * bytes);
  state.counters["frames_per_sample"] =
      static_cast<double>(frames.size()) / static_cast<double>(samples);
}

// ── Native CAN ──────────────────────────────────────────────────────────────────────────

std::vector<CanFrame> native_can_frames(bool fd) {
  proto::NativeCanEncoderSettings es;
  es.fd = fd;
  proto::NativeCanEncoder enc(es);
  std::vector<CanFrame> frames;
  for (std::size_t k = 0; k < unit().size(); ++k)
    enc.encode(unit().counts(k), frames);
  return frames;
}

// One native CAN frame decoded (gyro + accel frames per sample, a status frame at 10 Hz;
// fd: one FD sample frame per sample), time from the sample clock (the default).
// Decodes every frame with a copy of fresh per iteration (Out: what the decoder's feed()
// appends to); fails the benchmark when samples were lost.
template <class Decoder, class Out>
void decode_frames(benchmark::State& state, const std::vector<CanFrame>& frames,
                   const Decoder& fresh, const char* what) {
  std::vector<Out> out;
  out.reserve(8);
  std::uint64_t samples = 0;
  for (auto _ : state) {
    Decoder dec = fresh;
    samples = 0;
    for (const CanFrame& f : frames) {
      out.clear();
      samples += dec.feed(f, out);
      benchmark::DoNotOptimize(out.data());
    }
    benchmark::ClobberMemory();
  }
  if (samples + 2 < unit().size())
    state.SkipWithError(what);
  set_frames(state, frames, unit().size());
}

void BM_DecodeNativeCanFrame(benchmark::State& state, bool fd) {
  decode_frames<proto::NativeCanDecoder, proto::NodeSample>(
      state, native_can_frames(fd), proto::NativeCanDecoder{proto::NativeCanDecoderSettings{}},
      "native CAN: samples lost");
}
BENCHMARK_CAPTURE(BM_DecodeNativeCanFrame, classic, false)->Unit(benchmark::kMicrosecond);
BENCHMARK_CAPTURE(BM_DecodeNativeCanFrame, fd, true)->Unit(benchmark::kMicrosecond);

// ── DBC-mapped CAN (proto/can/*.toml) ───────────────────────────────────────────────────

// The frames of a shipped mapping, as gaitd-sim sends them: an internally calibrated unit
// (Xsens, J1939) sends SI values; the native protocol through its DBC gets the native
// encoder's frames (counts).
std::vector<CanFrame> mapped_frames(const std::string& mapping) {
  std::vector<CanFrame> frames;
  if (mapping == "native-v1-node0.toml") {
    frames = native_can_frames(false);
    return frames;
  }
  const proto::CanSignalDecoder enc = proto::CanSignalDecoder::load(kCanDir / mapping);
  for (std::size_t k = 0; k < unit().size(); ++k) {
    est::RawSample phys = unit().physical(k);
    phys.counter = unit().counts(k).counter;
    enc.encode(phys, frames);
  }
  return frames;
}

// One DBC-mapped frame decoded by the DBC-driven decoder (the signals extracted, scaled and
// assembled into samples as the mapping says).
void BM_DecodeDbcFrame(benchmark::State& state, const char* mapping) {
  decode_frames<proto::CanSignalDecoder, est::RawSample>(
      state, mapped_frames(mapping), proto::CanSignalDecoder::load(kCanDir / mapping),
      "DBC: samples lost");
}
BENCHMARK_CAPTURE(BM_DecodeDbcFrame, xsens_mti600, "xsens-mti600.toml")
    ->Unit(benchmark::kMicrosecond);
BENCHMARK_CAPTURE(BM_DecodeDbcFrame, j1939_ari_accs, "j1939-ari-accs.toml")
    ->Unit(benchmark::kMicrosecond);
BENCHMARK_CAPTURE(BM_DecodeDbcFrame, native_v1_node0, "native-v1-node0.toml")
    ->Unit(benchmark::kMicrosecond);

// ── UART byte streams ───────────────────────────────────────────────────────────────────

// Feeds `bytes` in chunks of `chunk` bytes (one serial read each); returns the samples.
template <class Decoder>
std::uint64_t feed_stream(Decoder& dec, const std::vector<std::uint8_t>& bytes, std::size_t chunk) {
  std::uint64_t samples = 0;
  const std::span<const std::uint8_t> all(bytes);
  for (std::size_t p = 0; p < all.size(); p += chunk) {
    dec.feed(all.subspan(p, std::min(chunk, all.size() - p)), [&](const est::RawSample& s) {
      benchmark::DoNotOptimize(s);
      ++samples;
    });
  }
  return samples;
}

void set_stream(benchmark::State& state, std::size_t frames, std::size_t bytes) {
  state.SetItemsProcessed(state.iterations() * static_cast<std::int64_t>(frames));
  state.SetBytesProcessed(state.iterations() * static_cast<std::int64_t>(bytes));
}

// One native UART frame (type 0x01, 27 bytes) decoded from a byte stream read in chunks of
// state.range(0) bytes (32: about one frame per read, as on a live 200 Hz line; 4096: the
// serial driver's whole buffer, a backlog or a replay).
void BM_DecodeNativeUartFrame(benchmark::State& state) {
  std::vector<std::uint8_t> bytes;
  for (std::size_t k = 0; k < unit().size(); ++k) {
    const std::vector<std::uint8_t> f = proto::encode_native_uart(unit().native(k));
    bytes.insert(bytes.end(), f.begin(), f.end());
  }
  const auto chunk = static_cast<std::size_t>(state.range(0));
  std::uint64_t samples = 0;
  for (auto _ : state) {
    proto::NativeUartDecoder dec;
    samples = feed_stream(dec, bytes, chunk);
  }
  if (samples != unit().size())
    state.SkipWithError("native UART: samples lost");
  set_stream(state, unit().size(), bytes.size());
}
BENCHMARK(BM_DecodeNativeUartFrame)
    ->ArgName("chunk")
    ->Arg(32)
    ->Arg(4096)
    ->Unit(benchmark::kMicrosecond);

// One Xbus MTData2 message (float32: Temperature, PacketCounter, SampleTimeFine,
// Acceleration, RateOfTurn, as gaitd-sim sends it) decoded from a byte stream.
void BM_DecodeXbusMtData2(benchmark::State& state) {
  std::vector<std::uint8_t> bytes;
  for (std::size_t k = 0; k < unit().size(); ++k) {
    const est::RawSample counts = unit().counts(k);
    const est::RawSample phys = unit().physical(k);
    proto::MtData2Sample m;
    m.packet_counter = static_cast<std::uint16_t>(counts.counter);
    m.sample_time_fine = static_cast<std::uint32_t>(
        static_cast<std::uint64_t>(std::llround(counts.t_s * 1e4)) & 0xFFFFFFFFu);
    m.has_temp = true;
    m.temp_c = unit().settings().temp_c;
    m.gyro_rad_s = phys.gyro;
    m.accel_mps2 = phys.accel;
    const std::vector<std::uint8_t> msg =
        proto::encode_mtdata2(m, proto::XbusNumberFormat::kFloat32);
    bytes.insert(bytes.end(), msg.begin(), msg.end());
  }
  const auto chunk = static_cast<std::size_t>(state.range(0));
  std::uint64_t samples = 0;
  for (auto _ : state) {
    proto::XbusDecoder dec;
    samples = feed_stream(dec, bytes, chunk);
  }
  if (samples != unit().size())
    state.SkipWithError("Xbus: samples lost");
  set_stream(state, unit().size(), bytes.size());
  state.counters["bytes_per_message"] =
      static_cast<double>(bytes.size()) / static_cast<double>(unit().size());
}
BENCHMARK(BM_DecodeXbusMtData2)
    ->ArgName("chunk")
    ->Arg(64)
    ->Arg(4096)
    ->Unit(benchmark::kMicrosecond);

// ── The STRIDE line ─────────────────────────────────────────────────────────────────────

// A stride the estimator found in the walk (calibrated from counts, the native path).
const est::StrideResult& a_stride() {
  static const est::StrideResult r = [] {
    est::Calibrator cal(unit().counts_table({15.0, 25.0, 35.0}));
    est::StrideEstimator e;
    std::vector<est::StrideResult> found;
    for (std::size_t k = 0; k < unit().size(); ++k) {
      for (const est::StrideResult& s : e.feed(cal.apply(unit().counts(k))).strides)
        found.push_back(s);
    }
    return found.at(found.size() / 2);
  }();
  return r;
}

// One STRIDE line encoded as the daemon announces it (Daemon::on_stride): the record,
// client::stride_line() (JsonWriter).
void BM_EncodeStrideLine(benchmark::State& state) {
  proto::client::StrideRecord rec;
  rec.device = "left_foot";
  rec.index = 1234;
  rec.session = 7;
  rec.time_unix_s = 1796000000.123;
  rec.result = a_stride();
  std::size_t bytes = 0;
  for (auto _ : state) {
    std::string text = proto::client::stride_line(rec);
    bytes = text.size();
    benchmark::DoNotOptimize(text.data());
    benchmark::ClobberMemory();
  }
  state.SetItemsProcessed(state.iterations());
  state.SetBytesProcessed(state.iterations() * static_cast<std::int64_t>(bytes));
  state.counters["line_bytes"] = static_cast<double>(bytes);
}
BENCHMARK(BM_EncodeStrideLine);

}  // namespace
