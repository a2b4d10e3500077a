// gaitd-offline's two costs, separately: parsing the CSV recording (docs/offline-csv.md) in
// bytes per second, and processing the parsed samples (calibration, estimator, one JSON line
// per stride: OfflinePipeline, the code gaitd-offline runs) in samples per second. The input
// is the simulated unit's walk as `gaitd-sim --sensor-csv` writes it (ADC counts, temp_c,
// counter; fair IMU, fixed seed) with its three-point counts calibration, built once; and
// the same walk as a candump log of native CAN frames, for the candump reader.
#include <benchmark/benchmark.h>

#include <unistd.h>
#include <cstddef>
#include <cstdint>
#include <filesystem>
#include <fstream>
#include <istream>
#include <sstream>
#include <streambuf>
#include <string>
#include <system_error>
#include <vector>

#include "csv_output.hpp"
#include "file_streams.hpp"
#include "gaitd/drivers/csv_sample_reader.hpp"
#include "gaitd/drivers/sim_unit.hpp"
#include "gaitd/proto/candump_log.hpp"
#include "gaitd/proto/native_can.hpp"
#include "offline_pipeline.hpp"
#include "stride_json.hpp"

namespace {

using namespace gaitd;

constexpr double kWalkS = 600.0;  // 120 001 samples at 200 Hz, about 7 MB of CSV

struct Recording {
  drivers::SimUnit unit{[] {
    drivers::SimUnitSettings s;
    s.trajectory.duration_s = kWalkS;
    s.quality = est::sim::ImuQuality::kFair;
    s.temp_c = 27.3;
    s.seed = 1;
    return s;
  }()};
  est::CalibrationTable table = unit.counts_table({15.0, 25.0, 35.0});
  std::string csv;                  // the file's text
  std::string candump;              // the same samples as gaitd-sim --candump logs them
  std::vector<est::RawSample> raw;  // the same samples parsed (what the pipeline is fed)
  std::filesystem::path file;       // the same text in a temporary file

  Recording() {
    std::ostringstream o;
    offline::SensorCsvWriter w(o, "gaitd bench: simulated walk in ADC counts");
    for (std::size_t k = 0; k < unit.size(); ++k)
      w.write(unit.counts(k));
    csv = o.str();
    proto::NativeCanEncoder encoder;
    std::vector<proto::CanFrame> frames;
    std::string log;
    for (std::size_t k = 0; k < unit.size(); ++k)
      encoder.encode(unit.counts(k), frames);
    for (const proto::CanFrame& f : frames)
      log += proto::format_candump_line(f, "vcan0") + '\n';
    candump = std::move(log);
    std::istringstream in(csv);
    drivers::CsvSampleReader reader(in, "walk.csv");
    est::RawSample s;
    while (reader.next(s))
      raw.push_back(s);
    file = std::filesystem::temp_directory_path() /
           ("gaitd-bench-walk-" + std::to_string(::getpid()) + ".csv");
    std::ofstream(file, std::ios::binary) << csv;
  }
  ~Recording() {
    std::error_code ec;
    std::filesystem::remove(file, ec);
  }
  Recording(const Recording&) = delete;
  Recording& operator=(const Recording&) = delete;
};

const Recording& recording() {
  static const Recording r;  // built once per process, outside every timed loop
  return r;
}

// An istream over memory without copying it.
class MemoryBuf : public std::streambuf {
 public:
  explicit MemoryBuf(const std::string& s) {
    char* p = const_cast<char*>(s.data());
    setg(p, p, p + s.size());
  }
};

void set_parsed(benchmark::State& state, std::uint64_t samples) {
  const Recording& r = recording();
  if (samples != r.raw.size())
    state.SkipWithError("CSV: wrong number of samples");
  state.SetItemsProcessed(state.iterations() * static_cast<std::int64_t>(r.raw.size()));
  state.SetBytesProcessed(state.iterations() * static_cast<std::int64_t>(r.csv.size()));
  state.counters["csv_bytes"] = static_cast<double>(r.csv.size());
}

// The CSV reader over the recording held in memory: the parser alone.
void BM_OfflineCsvParseMemory(benchmark::State& state) {
  const Recording& r = recording();
  std::uint64_t samples = 0;
  for (auto _ : state) {
    MemoryBuf buf(r.csv);
    std::istream in(&buf);
    drivers::CsvSampleReader reader(in, "walk.csv");
    est::RawSample s;
    while (reader.next(s))
      benchmark::DoNotOptimize(s);
    samples = reader.samples_read();
  }
  set_parsed(state, samples);
}
BENCHMARK(BM_OfflineCsvParseMemory)->Unit(benchmark::kMillisecond);

// The CSV reader over the recording in a file (in the page cache), opened as gaitd-offline
// opens it (offline::InputFile, an std::ifstream).
void BM_OfflineCsvParseFile(benchmark::State& state) {
  const Recording& r = recording();
  std::uint64_t samples = 0;
  for (auto _ : state) {
    offline::InputFile input(r.file.string());
    drivers::CsvSampleReader reader(input.stream(), input.name());
    est::RawSample s;
    while (reader.next(s))
      benchmark::DoNotOptimize(s);
    samples = reader.samples_read();
  }
  set_parsed(state, samples);
}
BENCHMARK(BM_OfflineCsvParseFile)->Unit(benchmark::kMillisecond);

// The candump reader (gaitd-offline --candump) over the same walk logged as native CAN
// frames (gyro, accel, and a status frame at 10 Hz), from memory: lines into frames, not
// decoded. Items are frames.
void BM_OfflineCandumpParseMemory(benchmark::State& state) {
  const Recording& r = recording();
  std::uint64_t frames = 0;
  for (auto _ : state) {
    MemoryBuf buf(r.candump);
    std::istream in(&buf);
    proto::CandumpReader reader(in, "walk.log");
    proto::CandumpRecord rec;
    frames = 0;
    while (reader.next(rec)) {
      benchmark::DoNotOptimize(rec);
      ++frames;
    }
  }
  state.SetItemsProcessed(state.iterations() * static_cast<std::int64_t>(frames));
  state.SetBytesProcessed(state.iterations() * static_cast<std::int64_t>(r.candump.size()));
  state.counters["log_bytes"] = static_cast<double>(r.candump.size());
  state.counters["frames"] = static_cast<double>(frames);
}
BENCHMARK(BM_OfflineCandumpParseMemory)->Unit(benchmark::kMillisecond);

// Processing once parsed: OfflinePipeline over the pre-parsed samples, strides written as
// JSON lines (stride_json) to memory (to_memory), or to /dev/null through an std::ofstream in
// blocks, as gaitd-offline writes them for a file input (to_devnull), or with a write per
// stride, as for a live input such as a pipe (to_devnull_per_line).
enum class Sink { kMemory, kDevNull, kDevNullPerLine };

void BM_OfflineProcess(benchmark::State& state, Sink sink) {
  const Recording& r = recording();
  est::EstimatorSettings es;
  es.rate_hz = r.unit.rate_hz();
  std::uint64_t strides = 0;
  for (auto _ : state) {
    std::ostringstream mem;
    std::ofstream devnull;
    if (sink != Sink::kMemory)
      devnull.open("/dev/null");
    offline::PipelineOutputs out;
    out.strides = sink != Sink::kMemory ? static_cast<std::ostream*>(&devnull) : &mem;
    out.flush_each_line = sink == Sink::kDevNullPerLine;
    offline::OfflinePipeline p(es, r.table, out);
    for (const est::RawSample& s : r.raw)
      p.feed(s);
    p.finish();
    strides = p.strides();
    benchmark::DoNotOptimize(mem);
  }
  state.SetItemsProcessed(state.iterations() * static_cast<std::int64_t>(r.raw.size()));
  state.counters["samples"] = static_cast<double>(r.raw.size());
  state.counters["strides"] = static_cast<double>(strides);
}
BENCHMARK_CAPTURE(BM_OfflineProcess, to_memory, Sink::kMemory)->Unit(benchmark::kMillisecond);
BENCHMARK_CAPTURE(BM_OfflineProcess, to_devnull, Sink::kDevNull)->Unit(benchmark::kMillisecond);
BENCHMARK_CAPTURE(BM_OfflineProcess, to_devnull_per_line, Sink::kDevNullPerLine)
    ->Unit(benchmark::kMillisecond);

// gaitd-offline end to end from memory: parse and process, per sample.
void BM_OfflineParseAndProcess(benchmark::State& state) {
  const Recording& r = recording();
  est::EstimatorSettings es;
  es.rate_hz = r.unit.rate_hz();
  std::uint64_t samples = 0;
  for (auto _ : state) {
    MemoryBuf buf(r.csv);
    std::istream in(&buf);
    drivers::CsvSampleReader reader(in, "walk.csv");
    std::ostringstream mem;
    offline::PipelineOutputs out;
    out.strides = &mem;
    offline::OfflinePipeline p(es, r.table, out);
    est::RawSample s;
    while (reader.next(s))
      p.feed(s);
    p.finish();
    samples = reader.samples_read();
    benchmark::DoNotOptimize(mem);
  }
  set_parsed(state, samples);
}
BENCHMARK(BM_OfflineParseAndProcess)->Unit(benchmark::kMillisecond);

// One stride as gaitd-offline writes it (stride_json, the --strides line).
void BM_EncodeOfflineStrideJson(benchmark::State& state) {
  const Recording& r = recording();
  est::StrideResult stride;
  {
    est::Calibrator cal(r.table);
    est::StrideEstimator e;
    for (std::size_t k = 0; k < 20 * 264 && k < r.raw.size(); ++k) {
      for (const est::StrideResult& s : e.feed(cal.apply(r.raw[k])).strides)
        stride = s;
    }
  }
  std::size_t bytes = 0;
  for (auto _ : state) {
    std::string text = offline::stride_json(stride);
    bytes = text.size();
    benchmark::DoNotOptimize(text.data());
    benchmark::ClobberMemory();
  }
  state.SetItemsProcessed(state.iterations());
  state.SetBytesProcessed(state.iterations() * static_cast<std::int64_t>(bytes));
  state.counters["line_bytes"] = static_cast<double>(bytes);
}
BENCHMARK(BM_EncodeOfflineStrideJson);

}  // namespace
