#include "gaitd/proto/calibration_file.hpp"

#include <algorithm>
#include <array>
#include <fstream>
#include <nlohmann/json.hpp>
#include <span>
#include <sstream>
#include <utility>
#include <vector>

namespace gaitd::proto {
namespace {

using Json = nlohmann::json;

using Keys = std::span<const std::string_view>;

constexpr std::array<std::string_view, 7> kTopKeys = {
    "format", "version", "sensor", "description", "gyro_unit_note", "accel_unit_note", "points"};
constexpr std::array<std::string_view, 3> kPointKeys = {"temp_c", "gyro", "accel"};
constexpr std::array<std::string_view, 2> kSensorKeys = {"scale", "bias"};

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

  est::CalibrationTable read(const Json& doc, CalibrationMeta* meta) const {
    if (!doc.is_object())
      fail("", "expected a JSON object at the top level");
    check_keys(doc, "", kTopKeys);
    check_format(doc);
    CalibrationMeta m;
    m.sensor = optional_string(doc, "sensor");
    m.description = optional_string(doc, "description");
    m.gyro_unit_note = optional_string(doc, "gyro_unit_note");
    m.accel_unit_note = optional_string(doc, "accel_unit_note");
    est::CalibrationTable table = read_points(doc);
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
        fail(child(path, key), "unknown key (expected " + join(allowed) + ")");
      }
    }
  }

  static std::string child(const std::string& path, std::string_view key) {
    return path.empty() ? std::string(key) : path + "." + std::string(key);
  }

  void check_format(const Json& doc) const {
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
    if (version->get<long long>() != kCalibrationVersion) {
      fail("version", "version " + version->dump() +
                          " is not supported (this gaitd reads version " +
                          std::to_string(kCalibrationVersion) + ")");
    }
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

  est::CalibrationTable read_points(const Json& doc) const {
    const Json& points = required(doc, "", "points");
    if (!points.is_array())
      fail("points", "expected an array of temperature points");
    if (points.empty())
      fail("points", "expected at least one temperature point");
    std::vector<est::CalibrationPoint> out;
    for (std::size_t i = 0; i < points.size(); ++i) {
      out.push_back(read_point(points[i], "points[" + std::to_string(i) + "]"));
    }
    est::CalibrationTable table;
    std::string problem = table.set_points(std::move(out));
    if (!problem.empty()) {
      for (std::size_t pos; (pos = problem.find('\n')) != std::string::npos;) {
        problem.replace(pos, 1, "; ");
      }
      fail("points", problem);
    }
    return table;
  }

  est::CalibrationPoint read_point(const Json& p, const std::string& path) const {
    if (!p.is_object())
      fail(path, "expected an object with temp_c, gyro and accel");
    check_keys(p, path, kPointKeys);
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
  std::ostringstream out;
  out << "{\n  \"format\": " << text(std::string(kCalibrationFormat)) << ",\n"
      << "  \"version\": " << kCalibrationVersion << ",\n";
  write_meta(out, "sensor", meta.sensor);
  write_meta(out, "description", meta.description);
  write_meta(out, "gyro_unit_note", meta.gyro_unit_note);
  write_meta(out, "accel_unit_note", meta.accel_unit_note);
  out << "  \"points\": [\n";
  const auto& points = table.points();
  for (std::size_t i = 0; i < points.size(); ++i) {
    const est::CalibrationPoint& p = points[i];
    out << "    {\n      \"temp_c\": " << num(p.temp_c) << ",\n"
        << "      \"gyro\": {\"scale\": " << scale_json(p.gyro_scale)
        << ", \"bias\": " << vec(p.gyro_bias) << "},\n"
        << "      \"accel\": {\"scale\": " << scale_json(p.accel_scale)
        << ", \"bias\": " << vec(p.accel_bias) << "}\n"
        << "    }" << (i + 1 < points.size() ? "," : "") << "\n";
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
