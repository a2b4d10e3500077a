// The pieces of gaitd-offline: rate estimation, the stride JSON line, the counters summary,
// the scan of a candump log for the native protocol's stated rate.
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <unistd.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <sstream>
#include <vector>

#include "csv_output.hpp"
#include "gaitd/proto/candump_log.hpp"
#include "gaitd/proto/client_protocol.hpp"
#include "gaitd/proto/errors.hpp"
#include "gaitd/proto/native_can.hpp"
#include "number_format.hpp"
#include "offline_pipeline.hpp"
#include "rate_estimate.hpp"
#include "run_candump.hpp"
#include "stride_json.hpp"

namespace gaitd::offline {
namespace {

TEST(RateEstimate, MedianStep) {
  std::vector<double> t;
  for (int k = 0; k < 500; ++k)
    t.push_back(k / 204.8);
  EXPECT_EQ(estimate_rate_hz(t), 204.8);
  // A few gaps and repeated stamps do not move the median.
  t[100] = t[99];
  t[300] += 0.5 / 204.8;
  for (std::size_t k = 400; k < t.size(); ++k)
    t[k] += 0.1;
  EXPECT_EQ(estimate_rate_hz(t), 204.8);
}

TEST(RateEstimate, MostlyRepeatedStampsUseTheMeanStep) {
  std::vector<double> t;
  for (int k = 0; k < 400; ++k)
    t.push_back((k / 2) * 0.01);                       // each stamp twice
  EXPECT_NEAR(estimate_rate_hz(t), 399 / 1.99, 1e-3);  // 400 samples over 1.99 s
}

TEST(RateEstimate, NoPositiveStep) {
  EXPECT_EQ(estimate_rate_hz(std::vector<double>{}), 0.0);
  EXPECT_EQ(estimate_rate_hz(std::vector<double>{1.0}), 0.0);
  EXPECT_EQ(estimate_rate_hz(std::vector<double>{1.0, 1.0, 1.0}), 0.0);
}

est::StrideResult a_stride() {
  est::StrideResult s;
  s.index = 3;
  s.t_start_s = 1.0;
  s.t_heel_off_s = 1.5;
  s.t_end_s = 2.32;
  s.duration_s = 1.32;
  s.stance_s = 0.5;
  s.swing_s = 0.82;
  s.length_m = 1.0999999999999996;
  s.displacement_r = {1.1, -0.0000001, 0.001};
  s.heading_change_rad = 0.1;
  s.attitude_end.q = est::from_euler(0.0, -30.0 * 3.14159265358979323846 / 180.0, 0.0);
  s.n_samples = 164;
  return s;
}

TEST(StrideJson, HasEveryFieldAndNoNulls) {
  const nlohmann::json j = nlohmann::json::parse(stride_json(a_stride()));
  for (const char* key :
       {"index", "t_start_s", "t_heel_off_s", "t_end_s", "length_m", "duration_s", "stance_s",
        "swing_s", "displacement_m", "heading_change_deg", "max_clearance_m", "speed_mps", "q_end",
        "euler_end_deg", "slerp_correction_deg", "valid"}) {
    EXPECT_TRUE(j.contains(key)) << key;
  }
  for (const auto& [key, value] : j.items())
    EXPECT_FALSE(value.is_null()) << key;
  EXPECT_FALSE(j.contains("reason"));
  EXPECT_EQ(j["index"], 3);
  EXPECT_EQ(j["length_m"], 1.1);           // rounded to the micrometre
  EXPECT_EQ(j["displacement_m"][1], 0.0);  // not -0.0
  EXPECT_EQ(j["heading_change_deg"], 5.7296);
  EXPECT_EQ(j["euler_end_deg"][1], -30.0);
  EXPECT_EQ(j["q_end"].size(), 4u);
  EXPECT_EQ(j["valid"], true);
}

TEST(StrideJson, ReasonOnlyWhenInvalid) {
  est::StrideResult s = a_stride();
  s.reasons = est::kTooShort | est::kSampleCounterGap;
  const nlohmann::json j = nlohmann::json::parse(stride_json(s));
  EXPECT_EQ(j["valid"], false);
  EXPECT_EQ(j["reason"], "too_short,counter_gap");
  EXPECT_EQ(stride_json(s).find('\n'), std::string::npos);
}

// The gait events, samples_lost and notes through the shared writer: the fields after
// "index" are those of the daemon's STRIDE object after its "time", unknown events left out.
TEST(StrideJson, GaitEventsAndNotesAsInTheStrideObject) {
  est::StrideResult s = a_stride();
  s.t_pre_ic_s = 0.98;
  s.t_fc_s = 1.6123456789;
  s.t_ic_s = 2.3;
  s.stride_time_s = 1.32;
  s.stance_time_s = 0.6323456789;
  s.swing_time_s = std::nan("");  // as if t_ic_s were known and the difference not
  s.notes = est::kNoteGap;
  s.samples_lost = 2;
  const nlohmann::ordered_json j = nlohmann::ordered_json::parse(stride_json(s));
  EXPECT_EQ(j["t_pre_ic_s"], 0.98);
  EXPECT_EQ(j["t_fc_s"], 1.612346);
  EXPECT_EQ(j["t_ic_s"], 2.3);
  EXPECT_EQ(j["stride_time_s"], 1.32);
  EXPECT_EQ(j["stance_time_s"], 0.632346);
  EXPECT_FALSE(j.contains("swing_time_s"));
  EXPECT_EQ(j["samples_lost"], 2);
  EXPECT_EQ(j["notes"], "gap");
  EXPECT_EQ(j["valid"], true);
  for (const auto& [key, value] : j.items())
    EXPECT_FALSE(value.is_null()) << key;

  proto::client::StrideRecord r;
  r.device = "left_foot";
  r.result = s;
  nlohmann::ordered_json live = nlohmann::ordered_json::parse(proto::client::stride_line(r));
  for (const char* k : {"class", "device", "session", "time"})
    live.erase(k);
  nlohmann::ordered_json offline = j;
  offline.erase("index");
  live.erase("index");
  EXPECT_EQ(offline, live);

  const nlohmann::json e = nlohmann::json::parse(early_json(est::EarlyStride{}));
  EXPECT_EQ(e["samples_lost"], 0);
  EXPECT_FALSE(e.contains("t_fc_s"));  // NaN: not found
  EXPECT_FALSE(e.contains("notes"));
}

TEST(CountersSummary, ListsOnlyNonZeroConditions) {
  est::EstimatorCounters c;
  c.samples = 100;
  c.strides = 3;
  EXPECT_EQ(counters_summary(c), "");
  c.saturated = 2;
  c.time_jumps = 1;
  EXPECT_EQ(counters_summary(c), "saturated=2 time_jumps=1");
}

// The note before the summary line (foot_flat_notice.hpp): only when the detector's missing
// foot-flats kept the strides from being measured, and then in words.
TEST(FootFlatNote, SaysWhyNoStrideWasMeasured) {
  RunCounters c;
  c.rate_hz = 200;
  EXPECT_EQ(foot_flat_note(c), "");  // no samples: nothing to say (the summary says 0 samples)

  c.samples = 2900;  // moving all along: no foot-flat at all
  c.last_sample_t_s = 14.495;
  EXPECT_EQ(foot_flat_note(c),
            "no foot-flat found in the whole recording (2900 samples, about 14.5 s): the "
            "detector cannot see this unit's foot-flats (see docs/estimator.md, 'The adaptive "
            "foot-flat threshold'); no stride could be measured");

  c.foot_flats = 1;  // a foot-flat, then a too_long motion from 1 s, and none to the end
  c.strides = c.invalid_strides = c.too_long = 1;
  c.no_foot_flat_since_t_s = 1.0;
  EXPECT_EQ(foot_flat_note(c),
            "no foot-flat found in the last 13.5 s of the recording (from 1 s to its end) while "
            "the unit moved: the detector cannot see this unit's foot-flats (see "
            "docs/estimator.md, 'The adaptive foot-flat threshold'); strides cannot be measured "
            "there");
  c.no_foot_flat_since_t_s = 4.6;  // 9.9 s: under foot_flat::kNoticeAfterS
  EXPECT_EQ(foot_flat_note(c), "");
  c.no_foot_flat_since_t_s = 1.0;
  c.aligned_at_end = true;  // a foot-flat at the end after all
  EXPECT_EQ(foot_flat_note(c), "");

  RunCounters still;  // lying still: one foot-flat, aligned to the end, no stride
  still.rate_hz = 200;
  still.samples = 4000;
  still.foot_flats = 1;
  still.aligned_at_end = true;
  still.last_sample_t_s = 19.995;
  EXPECT_EQ(foot_flat_note(still),
            "no strides: one foot-flat found, but no motion from one to the next (the unit kept "
            "still, its motions were too short or shuffles, or the recording ended in a motion)");
  still.strides = 3;  // a walk: nothing to say
  EXPECT_EQ(foot_flat_note(still), "");

  // The note comes before the summary line, which stays the last.
  std::ostringstream log;
  write_summary(log, "gaitd-offline: x.csv: 0 strides, 0 valid", RunCounters{});
  EXPECT_EQ(log.str(), "gaitd-offline: x.csv: 0 strides, 0 valid\n");
  log.str("");
  still.strides = 0;
  write_summary(log, "gaitd-offline: x.csv: 0 strides, 0 valid", still);
  EXPECT_THAT(log.str(), ::testing::StartsWith("gaitd-offline: note: no strides: one foot-flat"));
  EXPECT_THAT(log.str(), ::testing::EndsWith("\ngaitd-offline: x.csv: 0 strides, 0 valid\n"));
}

TEST(NumberFormat, ShortestExactAndRounded) {
  std::string s;
  append_number(s, 0.1);
  s += ' ';
  append_number(s, 1.0 / 3.0);
  s += ' ';
  append_number(s, 25.0);
  EXPECT_EQ(s, "0.1 0.3333333333333333 25");
  EXPECT_EQ(rounded(-1e-9, 6), 0.0);
  EXPECT_FALSE(std::signbit(rounded(-1e-9, 6)));
  EXPECT_EQ(rounded(1.23456789, 4), 1.2346);
}

TEST(SensorCsvWriter, WritesTheOfflineFormat) {
  std::ostringstream out;
  SensorCsvWriter w(out, "line one\nline two");
  est::RawSample s;
  s.t_s = 0.005;
  s.gyro = {0.1, -0.2, 0.3};
  s.accel = {1, 2, 3};
  s.temp_c = 25;
  s.counter = 7;
  w.write(s);
  EXPECT_EQ(out.str(),
            "# line one\n# line two\n"
            "time_s,gyro_x,gyro_y,gyro_z,acc_x,acc_y,acc_z,temp_c,counter\n"
            "0.005,0.1,-0.2,0.3,1,2,3,25,7\n");
}

// The rate of the first status frame of the node asked for, whatever other nodes state; an
// FD sample frame states it too; frames of another protocol version do not count.
TEST(ScanNativeLog, RateOfTheNodesFirstStatusFrame) {
  namespace fs = std::filesystem;
  const fs::path path =
      fs::temp_directory_path() / ("gaitd_offline_scan_" + std::to_string(::getpid()) + ".log");
  proto::NativeStatus st;
  st.rate_hz = 100;
  proto::NativeStatus other = st;
  other.version = 2;
  other.rate_hz = 300;
  proto::NativeStatus fd = st;
  fd.rate_hz = 400;
  {
    std::ofstream out(path);
    out << "# two nodes\n"
        << proto::format_candump_line(proto::encode_native_status(3, st, 1.0), "can0") << '\n'
        << proto::format_candump_line(proto::encode_native_gyro(7, {}, 1.0), "can0") << '\n'
        << proto::format_candump_line(proto::encode_native_status(7, other, 1.0), "can0") << '\n'
        << proto::format_candump_line(proto::encode_native_status(7, {}, 1.0), "can0") << '\n'
        << proto::format_candump_line(proto::encode_native_fd(7, {}, fd, 1.0), "can0") << '\n'
        << proto::format_candump_line(proto::encode_native_status(3, st, 2.0), "can0") << '\n';
  }
  NativeLogScan s = scan_native_log(path.string(), 7);
  EXPECT_EQ(s.rate_hz, 400.0);  // version 2 ignored, rate 0 = not stated
  EXPECT_EQ(s.frames, 5u);      // stops at the frame that states it
  EXPECT_EQ(s.nodes, (1u << 3) | (1u << 7));
  s = scan_native_log(path.string(), 3);
  EXPECT_EQ(s.rate_hz, 100.0);
  EXPECT_EQ(s.frames, 1u);
  s = scan_native_log(path.string(), 5);
  EXPECT_EQ(s.rate_hz, 0.0);
  EXPECT_EQ(s.frames, 6u);

  std::ofstream(path, std::ios::app) << "(3.0) can0 1X3#00\n";
  try {
    scan_native_log(path.string(), 5);
    ADD_FAILURE() << "no error for a malformed line";
  } catch (const proto::InputError& e) {
    EXPECT_EQ(e.line(), 8u) << e.what();
  }
  fs::remove(path);
  EXPECT_THROW(scan_native_log(path.string(), 5), proto::InputError);
}

}  // namespace
}  // namespace gaitd::offline
