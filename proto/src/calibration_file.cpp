#include "gaitd/proto/calibration_file.hpp"

#include <algorithm>
#include <array>
#include <cstdint>
#include <fstream>
#include <nlohmann/json.hpp>
#include <numeric>
#include <span>
#include <sstream>
#include <stdexcept>
#include <utility>
#include <vector>

namespace gaitd::proto {
namespace {

using Json = nlohmann::json;

using Keys = std::span<const std::string_view>;

constexpr int kOldestVersion = 1;
// Version 1 keys; version 2 adds "ranges" (before "points") and per point "fit".
constexpr std::array<std::string_view, 7> kTopKeysV1 = {
    "format", "version", "sensor", "description", "gyro_unit_note", "accel_unit_note", "points"};
constexpr std::array<std::string_view, 8> kTopKeysV2 = {
    "format",         "version",         "sensor", "description",
    "gyro_unit_note", "accel_unit_note", "ranges", "points"};
constexpr std::array<std::string_view, 3> kPointKeysV1 = {"temp_c", "gyro", "accel"};
constexpr std::array<std::string_view, 4> kPointKeysV2 = {"temp_c", "gyro", "accel", "fit"};
constexpr std::array<std::string_view, 2> kSensorKeys = {"scale", "bias"};
constexpr std::array<std::string_view, 2> kRangesKeys = {"gyro_dps", "accel_g"};
constexpr std::array<std::string_view, 7> kFitKeys = {
    "orientations",         "still_samples",         "rotations",    "accel_rms_mps2",
    "gyro_still_rms_radps", "gyro_rotation_rms_rad", "temp_spread_c"};

std::string join(Keys words) {
  std::string out;
  for (std::string_view w : words) {
    if (!out.empty())
      out += ", ";
    out += w;
  }
  return out;
}

// Walks a parsed document, naming the key path of every problem.
class DocumentReader {
 public:
  explicit DocumentReader(std::string source) : source_(std::move(source)) {}

  est::CalibrationTable read(const Json& doc, CalibrationMeta* meta) {
    if (!doc.is_object())
      fail("", "expected a JSON object at the top level");
    version_ = check_format(doc);
    check_keys(doc, "", version_ >= 2 ? Keys(kTopKeysV2) : Keys(kTopKeysV1));
    CalibrationMeta m;
    m.sensor = optional_string(doc, "sensor");
    m.description = optional_string(doc, "description");
    m.gyro_unit_note = optional_string(doc, "gyro_unit_note");
    m.accel_unit_note = optional_string(doc, "accel_unit_note");
    if (const auto r = doc.find("ranges"); r != doc.end())
      m.ranges = read_ranges(*r);
    est::CalibrationTable table = read_points(doc, m.fit);
    if (meta != nullptr)
      *meta = std::move(m);
    return table;
  }

 private:
  [[noreturn]] void fail(const std::string& path, const std::string& what) const {
    throw ConfigError(source_, 0, path.empty() ? what : path + ": " + what);
  }

  void check_keys(const Json& obj, const std::string& path, Keys allowed) const {
    for (const auto& [key, value] : obj.items()) {
      if (std::find(allowed.begin(), allowed.end(), key) == allowed.end()) {
        // A version-2 key in a version-1 file: say so rather than only "unknown".
        const bool v2_key = version_ < 2 && (path.empty() ? key == "ranges" : key == "fit");
        fail(child(path, key), "unknown key (expected " + join(allowed) + ")" +
                                   (v2_key ? "; " + key + " needs \"version\": 2" : ""));
      }
    }
  }

  static std::string child(const std::string& path, std::string_view key) {
    return path.empty() ? std::string(key) : path + "." + std::string(key);
  }

  // Returns the file's version (1 or 2).
  int check_format(const Json& doc) const {
    const auto format = doc.find("format");
    if (format == doc.end()) {
      fail("format", "missing (a gaitd calibration file has \"format\": \"gaitd-calibration\")");
    }
    if (!format->is_string() || format->get<std::string>() != kCalibrationFormat) {
      fail("format", "expected \"gaitd-calibration\", found " + format->dump());
    }
    const auto version = doc.find("version");
    if (version == doc.end())
      fail("version", "missing (expected 1)");
    if (!version->is_number_integer())
      fail("version", "expected an integer, found " + version->dump());
    const bool known = version->is_number_unsigned() &&
                       version->get<std::uint64_t>() >= std::uint64_t{kOldestVersion} &&
                       version->get<std::uint64_t>() <= std::uint64_t{kCalibrationVersion};
    if (!known) {
      fail("version",
           "version " + version->dump() + " is not supported (this gaitd reads versions " +
               std::to_string(kOldestVersion) + " to " + std::to_string(kCalibrationVersion) + ")");
    }
    return static_cast<int>(version->get<std::uint64_t>());
  }

  // "ranges": {"gyro_dps": 2000, "accel_g": 16}; each key optional (left out = not stated),
  // when given a full scale > 0.
  CalibrationRanges read_ranges(const Json& r) const {
    if (!r.is_object())
      fail("ranges", "expected an object with gyro_dps and/or accel_g, found " + r.dump());
    check_keys(r, "ranges", kRangesKeys);
    CalibrationRanges out;
    const auto full_scale = [&](const char* key, const char* unit, double& value) {
      const auto it = r.find(key);
      if (it == r.end())
        return;
      value = number(*it, child("ranges", key));
      if (!(value > 0.0)) {
        fail(child("ranges", key), std::string("expected the full scale in ") + unit +
                                       " (a number > 0; leave the key out if not known), found " +
                                       it->dump());
      }
    };
    full_scale("gyro_dps", "°/s", out.gyro_dps);
    full_scale("accel_g", "g", out.accel_g);
    return out;
  }

  CalibrationPointFit read_fit(const Json& f, const std::string& path) const {
    if (!f.is_object())
      fail(path, "expected an object with " + join(kFitKeys) + ", found " + f.dump());
    check_keys(f, path, kFitKeys);
    const auto count = [&](const char* key) {
      const Json& v = required(f, path, key);
      if (!v.is_number_unsigned())
        fail(child(path, key), "expected an integer >= 0, found " + v.dump());
      return static_cast<std::size_t>(v.get<std::uint64_t>());
    };
    const auto non_negative = [&](const char* key) {
      const Json& v = required(f, path, key);
      const double x = number(v, child(path, key));
      if (!(x >= 0.0))
        fail(child(path, key), "expected a number >= 0, found " + v.dump());
      return x;
    };
    CalibrationPointFit out;
    out.orientations = count("orientations");
    out.still_samples = count("still_samples");
    out.rotations = count("rotations");
    out.accel_rms_mps2 = non_negative("accel_rms_mps2");
    out.gyro_still_rms_radps = non_negative("gyro_still_rms_radps");
    out.gyro_rotation_rms_rad = non_negative("gyro_rotation_rms_rad");
    out.temp_spread_c = non_negative("temp_spread_c");
    return out;
  }

  std::string optional_string(const Json& doc, const char* key) const {
    const auto it = doc.find(key);
    if (it == doc.end())
      return {};
    if (!it->is_string())
      fail(key, "expected a string, found " + it->dump());
    return it->get<std::string>();
  }

  const Json& required(const Json& obj, const std::string& path, const char* key) const {
    const auto it = obj.find(key);
    if (it == obj.end())
      fail(child(path, key), "missing");
    return *it;
  }

  // fit receives the points' "fit" objects in temperature order (the table's order), or
  // stays empty when no point has one.
  est::CalibrationTable read_points(const Json& doc, std::vector<CalibrationPointFit>& fit) const {
    const Json& points = required(doc, "", "points");
    if (!points.is_array())
      fail("points", "expected an array of temperature points");
    if (points.empty())
      fail("points", "expected at least one temperature point");
    std::vector<est::CalibrationPoint> out;
    std::vector<CalibrationPointFit> fits;
    for (std::size_t i = 0; i < points.size(); ++i) {
      const std::string path = "points[" + std::to_string(i) + "]";
      out.push_back(read_point(points[i], path));
      // "fit" on every point or on none: a table half of whose points say how well they were
      // fitted is more likely a hand-edited mistake than a meaningful file.
      const auto f = points[i].find("fit");
      const bool has_fit = f != points[i].end();
      if (i > 0 && has_fit != !fits.empty()) {
        fail(child(path, "fit"), has_fit ? "given here but not on points[0] (give fit on every "
                                           "point or on none)"
                                         : "missing (points[0] has fit; give fit on every point "
                                           "or on none)");
      }
      if (has_fit)
        fits.push_back(read_fit(*f, child(path, "fit")));
    }
    // The table sorts its points by temperature; sort the fits the same way (the temperatures
    // are finite, and set_points below rejects two equal ones).
    std::vector<std::size_t> order(out.size());
    std::iota(order.begin(), order.end(), std::size_t{0});
    std::stable_sort(order.begin(), order.end(),
                     [&](std::size_t a, std::size_t b) { return out[a].temp_c < out[b].temp_c; });
    est::CalibrationTable table;
    std::string problem = table.set_points(std::move(out));
    if (!problem.empty()) {
      for (std::size_t pos; (pos = problem.find('\n')) != std::string::npos;) {
        problem.replace(pos, 1, "; ");
      }
      fail("points", problem);
    }
    fit.clear();
    for (std::size_t i : order) {
      if (!fits.empty())
        fit.push_back(fits[i]);
    }
    return table;
  }

  est::CalibrationPoint read_point(const Json& p, const std::string& path) const {
    if (!p.is_object())
      fail(path, "expected an object with temp_c, gyro and accel");
    check_keys(p, path, version_ >= 2 ? Keys(kPointKeysV2) : Keys(kPointKeysV1));
    est::CalibrationPoint point;
    point.temp_c = number(required(p, path, "temp_c"), child(path, "temp_c"));
    read_sensor(required(p, path, "gyro"), child(path, "gyro"), point.gyro_scale, point.gyro_bias);
    read_sensor(required(p, path, "accel"), child(path, "accel"), point.accel_scale,
                point.accel_bias);
    return point;
  }

  void read_sensor(const Json& s, const std::string& path, Eigen::Matrix3d& scale,
                   Eigen::Vector3d& bias) const {
    if (!s.is_object())
      fail(path, "expected an object with scale and bias");
    check_keys(s, path, kSensorKeys);
    scale = read_scale(required(s, path, "scale"), child(path, "scale"));
    bias = read_vector(required(s, path, "bias"), child(path, "bias"));
  }

  double number(const Json& v, const std::string& path) const {
    if (!v.is_number())
      fail(path, "expected a number, found " + v.dump());
    return v.get<double>();
  }

  static bool is_three_numbers(const Json& v) {
    return v.is_array() && v.size() == 3 &&
           std::all_of(v.begin(), v.end(), [](const Json& x) { return x.is_number(); });
  }

  Eigen::Vector3d read_vector(const Json& v, const std::string& path) const {
    if (!is_three_numbers(v))
      fail(path, "expected 3 numbers, found " + v.dump());
    return {v[0].get<double>(), v[1].get<double>(), v[2].get<double>()};
  }

  Eigen::Matrix3d read_scale(const Json& v, const std::string& path) const {
    if (is_three_numbers(v))
      return read_vector(v, path).asDiagonal();
    const bool matrix =
        v.is_array() && v.size() == 3 && std::all_of(v.begin(), v.end(), is_three_numbers);
    if (!matrix)
      fail(path, "expected 3 numbers or a 3×3 array");
    Eigen::Matrix3d m;
    for (int r = 0; r < 3; ++r) {
      for (int c = 0; c < 3; ++c)
        m(r, c) = v[r][c].get<double>();
    }
    return m;
  }

  std::string source_;
  int version_ = 1;
};

// The 1-based line of a byte offset of nlohmann's parse_error (the offset counts the
// characters read, so the offending character is at byte - 1).
std::size_t line_of(std::string_view text, std::size_t byte) {
  const std::size_t end = std::min(text.size(), byte > 0 ? byte - 1 : 0);
  return 1 + static_cast<std::size_t>(std::count(text.begin(), text.begin() + end, '\n'));
}

// "[json.exception.parse_error.101] parse error at line 3, column 5: syntax error ..." →
// "syntax error ..."
std::string syntax_detail(const std::string& what) {
  const std::size_t pos = what.find(": ");
  return pos == std::string::npos ? what : what.substr(pos + 2);
}

// Writing: a compact form, with one line per sensor block.
std::string num(double x) {
  return Json(x + 0.0).dump();
}  // + 0.0: -0 → 0

std::string vec(const Eigen::Vector3d& v) {
  return "[" + num(v.x()) + ", " + num(v.y()) + ", " + num(v.z()) + "]";
}

std::string scale_json(const Eigen::Matrix3d& m) {
  const Eigen::Matrix3d off = m - Eigen::Matrix3d(m.diagonal().asDiagonal());
  if ((off.array() == 0.0).all())
    return vec(m.diagonal());
  return "[" + vec(m.row(0).transpose()) + ", " + vec(m.row(1).transpose()) + ", " +
         vec(m.row(2).transpose()) + "]";
}

std::string text(const std::string& s) {
  return Json(s).dump(-1, ' ', false, Json::error_handler_t::replace);
}

void write_meta(std::ostringstream& out, const char* key, const std::string& value) {
  if (!value.empty())
    out << "  \"" << key << "\": " << text(value) << ",\n";
}

// "ranges": {"gyro_dps": 2000, "accel_g": 16}, leaving out the values not stated (0).
std::string ranges_json(const CalibrationRanges& r) {
  std::string out = "{";
  if (r.gyro_dps != 0.0)
    out += "\"gyro_dps\": " + num(r.gyro_dps);
  if (r.accel_g != 0.0)
    out += std::string(out.size() > 1 ? ", " : "") + "\"accel_g\": " + num(r.accel_g);
  return out + "}";
}

std::string fit_json(const CalibrationPointFit& f) {
  return "{\"orientations\": " + std::to_string(f.orientations) +
         ", \"still_samples\": " + std::to_string(f.still_samples) +
         ", \"rotations\": " + std::to_string(f.rotations) + ",\n              " +
         "\"accel_rms_mps2\": " + num(f.accel_rms_mps2) +
         ", \"gyro_still_rms_radps\": " + num(f.gyro_still_rms_radps) + ",\n              " +
         "\"gyro_rotation_rms_rad\": " + num(f.gyro_rotation_rms_rad) +
         ", \"temp_spread_c\": " + num(f.temp_spread_c) + "}";
}

}  // namespace

est::CalibrationTable parse_calibration_json(std::string_view text, std::string_view source_name,
                                             CalibrationMeta* meta) {
  const std::string source(source_name);
  Json doc;
  try {
    doc = Json::parse(text.begin(), text.end());
  } catch (const Json::parse_error& e) {
    throw ConfigError(source, line_of(text, e.byte),
                      "JSON syntax error: " + syntax_detail(e.what()));
  } catch (const Json::out_of_range& e) {
    // A number too large for a double ("1e999"): nlohmann reports it as out_of_range 406,
    // without a position (found by tests/fuzz/fuzz_calibration).
    const std::string what = e.what();
    const std::size_t pos = what.find("] ");
    throw ConfigError(source, 0, pos == std::string::npos ? what : what.substr(pos + 2));
  }
  return DocumentReader(source).read(doc, meta);
}

est::CalibrationTable load_calibration_file(const std::filesystem::path& path,
                                            CalibrationMeta* meta) {
  const std::string text = read_config_file(path, "calibration");
  return parse_calibration_json(text, path.string(), meta);
}

std::string write_calibration_json(const est::CalibrationTable& table,
                                   const CalibrationMeta& meta) {
  const auto& points = table.points();
  if (!meta.fit.empty() && meta.fit.size() != points.size()) {
    throw std::invalid_argument("write_calibration_json: " + std::to_string(meta.fit.size()) +
                                " fit entries for " + std::to_string(points.size()) + " points");
  }
  // Version 1 unless a version-2 key is written, so that version-1 tables stay byte-identical.
  const bool v2 = meta.ranges.has_value() || !meta.fit.empty();
  std::ostringstream out;
  out << "{\n  \"format\": " << text(std::string(kCalibrationFormat)) << ",\n"
      << "  \"version\": " << (v2 ? 2 : 1) << ",\n";
  write_meta(out, "sensor", meta.sensor);
  write_meta(out, "description", meta.description);
  write_meta(out, "gyro_unit_note", meta.gyro_unit_note);
  write_meta(out, "accel_unit_note", meta.accel_unit_note);
  if (meta.ranges)
    out << "  \"ranges\": " << ranges_json(*meta.ranges) << ",\n";
  out << "  \"points\": [\n";
  for (std::size_t i = 0; i < points.size(); ++i) {
    const est::CalibrationPoint& p = points[i];
    out << "    {\n      \"temp_c\": " << num(p.temp_c) << ",\n"
        << "      \"gyro\": {\"scale\": " << scale_json(p.gyro_scale)
        << ", \"bias\": " << vec(p.gyro_bias) << "},\n"
        << "      \"accel\": {\"scale\": " << scale_json(p.accel_scale)
        << ", \"bias\": " << vec(p.accel_bias) << "}";
    if (!meta.fit.empty())
      out << ",\n      \"fit\": " << fit_json(meta.fit[i]);
    out << "\n    }" << (i + 1 < points.size() ? "," : "") << "\n";
  }
  out << "  ]\n}\n";
  return out.str();
}

void save_calibration_file(const std::filesystem::path& path, const est::CalibrationTable& table,
                           const CalibrationMeta& meta) {
  std::ofstream out(path, std::ios::binary | std::ios::trunc);
  if (!out)
    throw ConfigError(path.string(), 0, "cannot create the calibration file");
  out << write_calibration_json(table, meta);
  out.flush();
  if (!out)
    throw ConfigError(path.string(), 0, "cannot write the calibration file");
}

}  // namespace gaitd::proto
