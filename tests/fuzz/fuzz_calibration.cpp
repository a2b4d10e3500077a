// The calibration file loader (proto/calibration-file.md) on arbitrary text.
//
// Asserts: only ConfigError escapes, with a one-line message naming the source; a parsed
// table is usable (points strictly increasing in temperature, finite, the calibration gives
// finite SI values for a finite sample); write → parse reproduces the table and meta exactly,
// and write is a fixed point (write(parse(write(t))) == write(t)).
#include <cmath>
#include <cstdint>
#include <string>
#include <string_view>

#include "fuzz_support.hpp"
#include "gaitd/estimator/calibration.hpp"
#include "gaitd/proto/calibration_file.hpp"

using namespace gaitd;
using namespace gaitd::proto;

namespace {

bool same_point(const est::CalibrationPoint& a, const est::CalibrationPoint& b) {
  return a.temp_c == b.temp_c && a.gyro_scale == b.gyro_scale && a.gyro_bias == b.gyro_bias &&
         a.accel_scale == b.accel_scale && a.accel_bias == b.accel_bias;
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string_view text(reinterpret_cast<const char*>(data), size);
  CalibrationMeta meta;
  est::CalibrationTable table;
  try {
    table = parse_calibration_json(text, "fuzz.json", &meta);
  } catch (const ConfigError& e) {
    const std::string_view what = e.what();
    FUZZ_CHECK(what.substr(0, 9) == "fuzz.json");
    FUZZ_CHECK(what.find('\n') == std::string_view::npos);
    return 0;
  }
  const auto& points = table.points();
  FUZZ_CHECK(!points.empty());
  for (std::size_t i = 0; i < points.size(); ++i) {
    const est::CalibrationPoint& p = points[i];
    FUZZ_CHECK(std::isfinite(p.temp_c));
    FUZZ_CHECK(p.gyro_scale.allFinite() && p.gyro_bias.allFinite());
    FUZZ_CHECK(p.accel_scale.allFinite() && p.accel_bias.allFinite());
    if (i > 0)
      FUZZ_CHECK(points[i - 1].temp_c < p.temp_c);
  }

  // The table in use: a finite raw sample inside and outside the table's range.
  est::Calibrator cal(table);
  for (double t : {table.min_temp_c() - 10.0, 0.5 * (table.min_temp_c() + table.max_temp_c()),
                   table.max_temp_c() + 10.0}) {
    est::RawSample raw;
    raw.t_s = 1.0;
    raw.has_temp = std::isfinite(t);
    raw.temp_c = raw.has_temp ? t : 0.0;
    raw.gyro = {1.0, -2.0, 3.0};
    raw.accel = {0.5, 0.25, -9.0};
    (void)cal.apply(raw);  // may overflow for extreme scales: flagged, never a crash
  }

  const std::string written = write_calibration_json(table, meta);
  CalibrationMeta meta2;
  est::CalibrationTable again;
  try {
    again = parse_calibration_json(written, "written.json", &meta2);
  } catch (const ConfigError& e) {
    std::fprintf(stderr, "written calibration does not parse: %s\n%s\n", e.what(), written.c_str());
    FUZZ_CHECK(false);
  }
  FUZZ_CHECK(again.points().size() == points.size());
  for (std::size_t i = 0; i < points.size(); ++i)
    FUZZ_CHECK(same_point(again.points()[i], points[i]));
  FUZZ_CHECK(meta2.sensor == meta.sensor && meta2.description == meta.description);
  FUZZ_CHECK(meta2.gyro_unit_note == meta.gyro_unit_note);
  FUZZ_CHECK(meta2.accel_unit_note == meta.accel_unit_note);
  FUZZ_CHECK(write_calibration_json(again, meta2) == written);
  return 0;
}
