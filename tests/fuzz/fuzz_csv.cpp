// The offline CSV reader (docs/offline-csv.md) on arbitrary text; the first byte picks the
// settings (time column, or a fixed rate).
//
// Asserts: only InputError escapes (ConfigError only for bad settings, which are never
// given), with a one-line message naming file:line; time stamps are finite (time column) or
// exactly k / rate (fixed rate); NaN and infinity in the sensor columns are passed on as
// sensor data (docs/offline-csv.md) and must then be flagged kNonFinite by the calibration
// stage; counters and line numbers follow the documented rules.
#include <cmath>
#include <cstdint>
#include <sstream>
#include <string>
#include <string_view>

#include "fuzz_support.hpp"
#include "gaitd/drivers/csv_sample_reader.hpp"
#include "gaitd/proto/errors.hpp"

using namespace gaitd;

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  if (size == 0)
    return 0;
  drivers::CsvReaderSettings settings;
  settings.fixed_rate_hz = (data[0] & 1) != 0 ? 204.8 : 0.0;
  std::istringstream in(std::string(reinterpret_cast<const char*>(data + 1), size - 1));
  try {
    drivers::CsvSampleReader reader(in, "fuzz.csv", settings);
    FUZZ_CHECK(reader.uses_time_column() == (settings.fixed_rate_hz == 0.0));
    est::RawSample s;
    std::uint64_t k = 0;
    std::size_t prev_line = reader.line_number();
    std::uint32_t prev_counter = 0;
    while (reader.next(s)) {
      FUZZ_CHECK(std::isfinite(s.t_s));
      fuzz::check_sample(s);
      FUZZ_CHECK(s.has_temp == reader.has_temp());
      FUZZ_CHECK(s.has_counter == reader.has_counter());
      if (!reader.uses_time_column())
        FUZZ_CHECK(s.t_s == static_cast<double>(k) / settings.fixed_rate_hz);
      if (s.has_counter && k > 0)
        FUZZ_CHECK(((s.flags & est::kCounterGap) != 0) == (s.counter != prev_counter + 1));
      FUZZ_CHECK(reader.line_number() > prev_line);
      prev_line = reader.line_number();
      prev_counter = s.counter;
      ++k;
      FUZZ_CHECK(reader.samples_read() == k);
    }
  } catch (const proto::InputError& e) {
    const std::string_view what = e.what();
    FUZZ_CHECK(what.substr(0, 8) == "fuzz.csv");
    FUZZ_CHECK(what.find('\n') == std::string_view::npos);
  }
  return 0;
}
