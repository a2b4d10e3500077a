// JsonWriter writes what nlohmann's dump() writes for the same values, byte for byte but where
// nlohmann's number is longer than it needs to be; and the lines of STRIDE, EARLY and ATT it
// writes hold the fields the protocol names, rounded.
#include "gaitd/proto/json_writer.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <cstdint>
#include <cstdlib>
#include <cstring>
#include <limits>
#include <random>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "gaitd/proto/client_protocol.hpp"

namespace {

using gaitd::proto::append_json_number;
using gaitd::proto::JsonWriter;
using gaitd::proto::client::rounded;

std::string dumped(const nlohmann::json& j) {
  return j.dump(-1, ' ', false, nlohmann::json::error_handler_t::replace);
}

std::string written(double x, int decimals) {
  std::string s;
  append_json_number(s, x, decimals);
  return s;
}

TEST(JsonWriter, Pow10IsPow) {
  for (int d = 0; d <= 15; ++d)
    EXPECT_EQ(gaitd::proto::pow10_exact(d), std::pow(10.0, d)) << d;
}

TEST(JsonWriter, EdgeNumbersAreNlohmannsText) {
  const double inf = std::numeric_limits<double>::infinity();
  const std::vector<double> xs = {0.0,
                                  -0.0,
                                  1.0,
                                  -1.0,
                                  0.5,
                                  -0.5,
                                  2.5,
                                  1e-4,
                                  -1e-4,
                                  9.99995e-5,
                                  5e-5,
                                  1.5e-5,
                                  1e-9,
                                  4e-10,
                                  5e-10,
                                  123456.789,
                                  1e15 - 1,
                                  1e15,
                                  1e16,
                                  1.5e20,
                                  123456789.123456789,
                                  std::numeric_limits<double>::max(),
                                  -std::numeric_limits<double>::max(),
                                  std::numeric_limits<double>::min(),
                                  std::numeric_limits<double>::denorm_min(),
                                  inf,
                                  -inf,
                                  std::numeric_limits<double>::quiet_NaN()};
  for (int d = 0; d <= 15; ++d) {
    for (const double x : xs)
      EXPECT_EQ(written(x, d), dumped(rounded(x, d))) << x << " to " << d << " decimals";
  }
  EXPECT_EQ(written(-0.0, 6), "0.0");  // rounded() turns -0 into 0
  EXPECT_EQ(written(1.0, 6), "1.0");
  EXPECT_EQ(written(120.0, 6), "120.0");
  EXPECT_EQ(written(0.00005, 6), "5e-05");
  EXPECT_EQ(written(0.0001, 6), "0.0001");
  EXPECT_EQ(written(-1.23456789, 4), "-1.2346");
  EXPECT_EQ(written(inf, 6), "null");
}

// The number read back from the text, bit for bit.
bool reads_back_as(const std::string& text, double want) {
  if (text == "null")
    return !std::isfinite(want);
  const double got = std::strtod(text.c_str(), nullptr);
  return std::memcmp(&got, &want, sizeof got) == 0;
}

// Random values over the magnitudes and decimals the encoders use (and beyond), and values
// that are exact decimals of up to 15 digits, where the shortest text has the most digits.
// The text reads back as rounded(x, d), laid out as nlohmann lays it out; it is nlohmann's
// text but where Grisu2 (nlohmann's) gives more digits than needed: it works in a slightly
// narrower interval than the double's, and the decimal a rounded number is nearest to may lie
// outside it (78497.8053 comes out as 78497.80530000001).
TEST(JsonWriter, RandomNumbersAreShortestAndOtherwiseNlohmannsText) {
  std::mt19937_64 rng(20261218);
  std::uniform_real_distribution<double> log_mag(-13.0, 18.0);
  std::uniform_int_distribution<std::int64_t> digits(0, 999'999'999'999'999);
  std::uniform_int_distribution<int> sign(0, 1);
  int failures = 0, longer_in_nlohmann = 0, n = 0;
  for (int d = 0; d <= 9; ++d) {
    for (int i = 0; i < 40'000; ++i) {
      const double s = sign(rng) != 0 ? -1.0 : 1.0;
      const double x = s * std::pow(10.0, log_mag(rng));
      const double y = s * static_cast<double>(digits(rng)) / std::pow(10.0, d);
      for (const double v : {x, y}) {
        ++n;
        const double r = rounded(v, d);
        const std::string got = written(v, d);
        const std::string want = dumped(r);
        if (got == want)
          continue;
        // Only a shorter text of the same number, in the same notation.
        const bool same_notation =
            (got.find('e') == std::string::npos) == (want.find('e') == std::string::npos);
        if (reads_back_as(got, r) && got.size() < want.size() && same_notation) {
          ++longer_in_nlohmann;
        } else if (++failures <= 10) {
          ADD_FAILURE() << v << " to " << d << " decimals: " << got << " != " << want;
        }
      }
    }
  }
  EXPECT_EQ(failures, 0);
  // The decimals the encoders use on the values they see are rarely affected.
  EXPECT_LT(longer_in_nlohmann, n / 50) << longer_in_nlohmann << " of " << n;
  RecordProperty("longer_in_nlohmann", longer_in_nlohmann);
}

TEST(JsonWriter, StringsAreNlohmannsText) {
  const std::vector<std::string> ss = {
      "",
      "left_foot",
      "2026-12-13T16:50:14.123Z",
      "a \"quoted\" \\ name",
      "tab\there, newline\n, cr\r, bell\a, nul" + std::string(1, '\0'),
      "del \x7f",
      "\xc2\xb0"
      "C (UTF-8)",
      "bad \xff\xfe UTF-8 \xc3",
      "\xe2\x82"};
  for (const std::string& s : ss) {
    std::string got;
    JsonWriter(got).string(s);
    EXPECT_EQ(got, dumped(s)) << s;
  }
}

TEST(JsonWriter, ObjectsArraysAndScalarsAsNlohmannDumpsThem) {
  std::string got;
  JsonWriter w(got);
  w.begin_object();
  w.key("class").string("X");
  w.key("n").integer(std::uint64_t{18446744073709551615u});
  w.key("i").integer(std::int64_t{-9223372036854775807 - 1});
  w.key("zero").integer(std::uint64_t{0});
  w.key("ok").boolean(true);
  w.key("no").boolean(false);
  w.key("empty").begin_array().end_array();
  w.key("v").begin_array().number(1.25, 6).number(-0.0, 6).number(NAN, 6).end_array();
  w.key("nested").begin_object().key("a").begin_array().begin_object().end_object().end_array();
  w.key("b").number(3.0, 2).end_object();
  w.key("last").string("end");
  w.end_object();

  nlohmann::ordered_json j;
  j["class"] = "X";
  j["n"] = std::uint64_t{18446744073709551615u};
  j["i"] = std::int64_t{-9223372036854775807 - 1};
  j["zero"] = std::uint64_t{0};
  j["ok"] = true;
  j["no"] = false;
  j["empty"] = nlohmann::ordered_json::array();
  j["v"] = nlohmann::ordered_json::array({1.25, 0.0, NAN});
  j["nested"]["a"] = nlohmann::ordered_json::array({nlohmann::ordered_json::object()});
  j["nested"]["b"] = 3.0;
  j["last"] = "end";
  EXPECT_EQ(got, j.dump());
}

namespace client = gaitd::proto::client;
namespace est = gaitd::est;
using OJson = nlohmann::ordered_json;

// The objects as nlohmann trees of the rounded values, the way the encoders built them
// before JsonWriter: the oracle for the lines, field by field and in order.
constexpr double kDeg = 180.0 / est::kPi;

// A non-finite value: null, as nlohmann dumps it.
OJson number(double x, int d) {
  const double r = rounded(x, d);
  return std::isfinite(r) ? OJson(r) : OJson(nullptr);
}

OJson vec(const Eigen::Vector3d& v, int d, double f = 1.0) {
  return OJson::array({number(f * v.x(), d), number(f * v.y(), d), number(f * v.z(), d)});
}

OJson quat(const est::Quaternion& q) {
  return OJson::array(
      {number(q.q0, 9), number(q.e.x(), 9), number(q.e.y(), 9), number(q.e.z(), 9)});
}

OJson head(const char* cls, const std::string& device, std::uint64_t index, std::int64_t session,
           double time) {
  OJson j;
  j["class"] = cls;
  j["device"] = device;
  j["index"] = index;
  j["session"] = session;
  j["time"] = client::iso_time(time);
  return j;
}

// t_start_s .. heading_change_deg, as STRIDE and EARLY both have them.
template <class S>
void times_and_path(OJson& j, const S& s) {
  j["t_start_s"] = number(s.t_start_s, 6);
  j["t_heel_off_s"] = number(s.t_heel_off_s, 6);
  j["t_end_s"] = number(s.t_end_s, 6);
  j["duration_s"] = number(s.duration_s, 6);
  j["stance_s"] = number(s.stance_s, 6);
  j["swing_s"] = number(s.swing_s, 6);
  j["length_m"] = number(s.length_m, 6);
  j["displacement_m"] = vec(s.displacement_r, 6);
  j["heading_change_deg"] = number(s.heading_change_rad * kDeg, 4);
}

// samples_lost and the gait events (1.5): an event not known (not finite) is left out.
template <class S>
void gaps_and_events(OJson& j, const S& s) {
  j["samples_lost"] = s.samples_lost;
  const auto put = [&j](const char* key, double x) {
    if (const OJson n = number(x, 6); !n.is_null())
      j[key] = n;
  };
  put("t_pre_ic_s", s.t_pre_ic_s);
  put("t_fc_s", s.t_fc_s);
  put("t_ic_s", s.t_ic_s);
  put("stride_time_s", s.stride_time_s);
  put("stance_time_s", s.stance_time_s);
  put("swing_time_s", s.swing_time_s);
}

// valid, reason (when invalid), notes (when there is one).
template <class S>
void validity(OJson& j, const S& s) {
  j["valid"] = s.valid();
  if (!s.valid())
    j["reason"] = est::stride_reason_string(s.reasons);
  if (const std::string notes = est::stride_note_string(s.notes); !notes.empty())
    j["notes"] = notes;
}

OJson expected_stride(const client::StrideRecord& r) {
  const est::StrideResult& s = r.result;
  OJson j = head("STRIDE", r.device, r.index, r.session, r.time_unix_s);
  times_and_path(j, s);
  j["max_clearance_m"] = number(s.max_clearance_m, 6);
  j["speed_mps"] = number(s.speed_mps, 6);
  j["q_end"] = quat(s.attitude_end.q);
  j["euler_end_deg"] = vec(est::to_euler(s.attitude_end.q), 4, kDeg);
  j["position_end_m"] = vec(s.position_end_r, 6);
  j["slerp_correction_deg"] = number(s.slerp_correction_rad * kDeg, 4);
  j["n_samples"] = s.n_samples;
  gaps_and_events(j, s);
  validity(j, s);
  return j;
}

OJson expected_early(const client::EarlyRecord& r) {
  const est::EarlyStride& e = r.early;
  OJson j = head("EARLY", r.device, r.index, r.session, r.time_unix_s);
  j["t_s"] = number(e.t_s, 6);
  times_and_path(j, e);
  j["speed_mps"] = number(e.speed_mps, 6);
  j["slerp_correction_deg"] = number(e.slerp_correction_rad * kDeg, 4);
  gaps_and_events(j, e);
  validity(j, e);
  return j;
}

OJson expected_att(const client::AttRecord& a) {
  const Eigen::Vector3d e = est::to_euler(a.att.q);
  OJson j;
  j["class"] = "ATT";
  j["device"] = a.device;
  j["time"] = client::iso_time(a.time_unix_s);
  if (std::isfinite(a.t_s))
    j["t_s"] = number(a.t_s, 6);
  j["q"] = quat(a.att.q);
  j["roll"] = number(e.x() * kDeg, 4);
  j["pitch"] = number(e.y() * kDeg, 4);
  j["yaw"] = number(e.z() * kDeg, 4);
  j["aligned"] = a.aligned;
  j["moving"] = a.moving;
  return j;
}

// The line parses to the oracle's object (the same keys in the same order, the same values:
// nlohmann compares numbers as doubles); a non-finite number is null in both.
void expect_line_is(const std::string& line, const OJson& want, int i) {
  ASSERT_FALSE(line.empty());
  EXPECT_EQ(line.back(), '\n');
  EXPECT_EQ(line.find('\n'), line.size() - 1);
  const OJson got = OJson::parse(line);
  EXPECT_EQ(got, want) << i << ": " << line;
}

// The lines written directly, for random strides (valid and not, with non-finite fields, notes,
// gait events found or not), early estimates and attitudes.
TEST(JsonWriter, StrideEarlyAndAttLinesHoldTheRoundedFields) {
  std::mt19937_64 rng(7);
  std::uniform_real_distribution<double> u(-3.0, 3.0);
  std::uniform_int_distribution<std::uint32_t> reasons(0, 255);
  const double nan = std::numeric_limits<double>::quiet_NaN();
  for (int i = 0; i < 2000; ++i) {
    client::StrideRecord r;
    r.device = i % 2 == 0 ? "left_foot" : "pied \"droit\" \xc3\xa9";
    r.index = rng();
    r.session = static_cast<std::int64_t>(rng()) / 2;
    r.time_unix_s = 1.7e9 + 1e6 * u(rng);
    est::StrideResult& s = r.result;
    s.t_start_s = 1000.0 * std::abs(u(rng));
    s.t_heel_off_s = s.t_start_s + std::abs(u(rng));
    s.t_end_s = s.t_heel_off_s + std::abs(u(rng));
    s.duration_s = s.t_end_s - s.t_start_s;
    s.stance_s = s.t_heel_off_s - s.t_start_s;
    s.swing_s = s.t_end_s - s.t_heel_off_s;
    s.length_m = i % 17 == 0 ? nan : std::abs(u(rng));
    s.displacement_r = {u(rng), 1e-5 * u(rng), 1e-7 * u(rng)};
    s.heading_change_rad = u(rng);
    s.max_clearance_m = 0.1 * std::abs(u(rng));
    s.speed_mps = s.length_m / s.duration_s;
    s.attitude_end.q = est::from_euler(u(rng), 0.5 * u(rng), u(rng));
    s.position_end_r = {100 * u(rng), 100 * u(rng), i % 13 == 0 ? nan : u(rng)};
    s.slerp_correction_rad = 0.01 * std::abs(u(rng));
    s.n_samples = static_cast<std::uint32_t>(rng());
    s.reasons = i % 3 == 0 ? reasons(rng) : 0;
    s.notes = i % 4 == 0 ? est::kNoteGap : (i % 19 == 0 ? 1u << 9 : est::kNoteNone);
    s.samples_lost = s.notes != 0 ? static_cast<std::uint32_t>(rng()) : 0;
    // The gait events: found (finite), or some of them not (NaN).
    s.t_pre_ic_s = i % 7 == 0 ? nan : s.t_start_s - 0.02 * std::abs(u(rng));
    s.t_fc_s = i % 5 == 1 ? nan : s.t_heel_off_s + 0.02 * std::abs(u(rng));
    s.t_ic_s = i % 9 == 2 ? nan : s.t_end_s - 0.02 * std::abs(u(rng));
    s.stride_time_s = s.t_ic_s - s.t_pre_ic_s;
    s.stance_time_s = s.t_fc_s - s.t_pre_ic_s;
    s.swing_time_s = s.t_ic_s - s.t_fc_s;
    expect_line_is(client::stride_line(r), expected_stride(r), i);

    client::EarlyRecord e;
    e.device = r.device;
    e.index = r.index;
    e.session = r.session;
    e.time_unix_s = r.time_unix_s;
    e.early.t_s = s.t_end_s + 0.06;
    e.early.t_start_s = s.t_start_s;
    e.early.t_heel_off_s = s.t_heel_off_s;
    e.early.t_end_s = s.t_end_s;
    e.early.duration_s = s.duration_s;
    e.early.stance_s = s.stance_s;
    e.early.swing_s = s.swing_s;
    e.early.length_m = s.length_m;
    e.early.displacement_r = s.displacement_r;
    e.early.heading_change_rad = s.heading_change_rad;
    e.early.speed_mps = s.speed_mps;
    e.early.slerp_correction_rad = s.slerp_correction_rad;
    e.early.reasons = s.reasons;
    e.early.notes = s.notes;
    e.early.samples_lost = s.samples_lost;
    e.early.t_pre_ic_s = s.t_pre_ic_s;
    e.early.t_fc_s = s.t_fc_s;
    e.early.t_ic_s = s.t_ic_s;
    e.early.stride_time_s = s.stride_time_s;
    e.early.stance_time_s = s.stance_time_s;
    e.early.swing_time_s = s.swing_time_s;
    expect_line_is(client::early_line(e), expected_early(e), i);

    client::AttRecord a;
    a.device = r.device;
    a.time_unix_s = r.time_unix_s;
    a.t_s = i % 11 == 0 ? nan : s.t_end_s;
    a.att.q = s.attitude_end.q;
    a.aligned = i % 2 == 0;
    a.moving = i % 5 == 0;
    expect_line_is(client::att_line(a), expected_att(a), i);
  }
}

}  // namespace
