// The DBC-driven decoder with the shipped DBC + mapping files (proto/can/): known physical
// values put on the wire by test-side encoders written from the protocols' specs (not from
// the DBC code) come back out; samples are assembled as proto/can/mappings.md says; every
// mapping mistake names the file, line and key; garbage is counted.
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <cmath>
#include <cstdint>
#include <filesystem>
#include <fstream>
#include <random>
#include <string>
#include <vector>

#include "gaitd/proto/can_signal_decoder.hpp"
#include "gaitd/proto/dbc.hpp"
#include "gaitd/proto/native_can.hpp"

namespace gaitd::proto {
namespace {

using ::testing::AllOf;
using ::testing::HasSubstr;
using ::testing::StartsWith;
using Bytes = std::vector<std::uint8_t>;

constexpr double kPi = 3.14159265358979323846;
constexpr double kDeg = kPi / 180.0;
const std::filesystem::path kCanDir = std::filesystem::path(GAITD_SOURCE_DIR) / "proto" / "can";

CanFrame frame(std::uint32_t id, bool extended, const Bytes& b, double t_s) {
  CanFrame f;
  f.id = id;
  f.extended = extended;
  f.len = static_cast<std::uint8_t>(b.size());
  std::copy(b.begin(), b.end(), f.data.begin());
  f.t_s = t_s;
  return f;
}

// ── Xsens MTi CAN, written from the MTi's CAN message definitions ──────────────────────

void put_be16(Bytes& b, long v) {
  const auto u = static_cast<std::uint16_t>(static_cast<std::int16_t>(v));
  b.push_back(static_cast<std::uint8_t>(u >> 8));
  b.push_back(static_cast<std::uint8_t>(u & 0xFF));
}

CanFrame xsens_triple(std::uint32_t id, const Eigen::Vector3d& v, double lsb_per_unit, double t_s) {
  Bytes b;
  for (int i = 0; i < 3; ++i)
    put_be16(b, std::lround(v[i] * lsb_per_unit));
  return frame(id, false, b, t_s);
}
CanFrame xsens_rate_of_turn(const Eigen::Vector3d& rad_s, double t) {
  return xsens_triple(0x032, rad_s, 512.0, t);  // 2^-9 rad/s per LSB
}
CanFrame xsens_acceleration(const Eigen::Vector3d& mps2, double t) {
  return xsens_triple(0x034, mps2, 256.0, t);  // 2^-8 m/s² per LSB
}
CanFrame xsens_temperature(double c, double t) {
  Bytes b;
  put_be16(b, std::lround(c * 256.0));
  return frame(0x051, false, b, t);
}
CanFrame xsens_group_counter(std::uint16_t c, double t) {
  return frame(0x006, false, {static_cast<std::uint8_t>(c >> 8), static_cast<std::uint8_t>(c)}, t);
}
CanFrame xsens_sample_time(std::uint32_t ticks, double t) {
  return frame(0x005, false,
               {static_cast<std::uint8_t>(ticks >> 24), static_cast<std::uint8_t>(ticks >> 16),
                static_cast<std::uint8_t>(ticks >> 8), static_cast<std::uint8_t>(ticks)},
               t);
}

struct XsensSample {
  std::uint32_t ticks = 0;  // SampleTimeFine, 10 kHz
  std::uint16_t counter = 0;
  Eigen::Vector3d gyro{0, 0, 0};
  Eigen::Vector3d accel{0, 0, 9.81};
  double temp_c = 25.0;
};

// The frames of one MTi sample, in the order the MTi sends them (ascending id).
std::vector<CanFrame> xsens_frames(const XsensSample& s, double t_rx, bool with_rot = true) {
  std::vector<CanFrame> f;
  f.push_back(xsens_sample_time(s.ticks, t_rx));
  f.push_back(xsens_group_counter(s.counter, t_rx));
  if (with_rot)
    f.push_back(xsens_rate_of_turn(s.gyro, t_rx));
  f.push_back(xsens_acceleration(s.accel, t_rx));
  f.push_back(xsens_temperature(s.temp_c, t_rx));
  return f;
}

TEST(CanSignalDecoder, XsensKnownValuesComeBack) {
  CanSignalDecoder d = CanSignalDecoder::load(kCanDir / "xsens-mti600.toml");
  EXPECT_TRUE(d.physical_units());
  std::vector<XsensSample> in;
  std::vector<est::RawSample> out;
  for (int k = 0; k < 100; ++k) {
    XsensSample s;
    s.ticks = 4294960000u + 100u * static_cast<std::uint32_t>(k);  // wraps at 2^32 (k = 73)
    s.counter = static_cast<std::uint16_t>(65500 + k);             // wraps at 65536
    s.gyro = {0.5 * std::sin(0.1 * k), -3.0 + 0.01 * k, 30.0 * std::cos(0.2 * k)};
    s.accel = {9.81 * std::sin(0.05 * k), -1.25, 9.81 + 20.0 * std::sin(0.3 * k)};
    s.temp_c = 31.25 - 0.5 * k;
    in.push_back(s);
    for (const CanFrame& f : xsens_frames(s, 50.0 + 0.01 * k))
      d.feed(f, out);
  }
  ASSERT_EQ(out.size(), 100u);
  for (int k = 0; k < 100; ++k) {
    const est::RawSample& r = out[static_cast<std::size_t>(k)];
    const XsensSample& s = in[static_cast<std::size_t>(k)];
    for (int i = 0; i < 3; ++i) {
      EXPECT_NEAR(r.gyro[i], s.gyro[i], 0.5 / 512.0 + 1e-12);
      EXPECT_NEAR(r.accel[i], s.accel[i], 0.5 / 256.0 + 1e-12);
    }
    EXPECT_TRUE(r.has_counter);
    EXPECT_EQ(r.counter, s.counter);
    EXPECT_EQ(r.flags, est::kSampleOk) << k;
    // SampleTimeFine, unwrapped across 2^32 ticks: 100 µs per tick.
    EXPECT_NEAR(r.t_s, (4294960000.0 + 100.0 * k) * 1e-4, 1e-6);
    // The Temperature message comes after the data of its sample: a sample carries the
    // temperature of the one before it.
    EXPECT_EQ(r.has_temp, k > 0);
    if (k > 0) {
      EXPECT_NEAR(r.temp_c, in[static_cast<std::size_t>(k - 1)].temp_c, 0.5 / 256.0);
    }
  }
  EXPECT_EQ(d.counters().samples, 100u);
  EXPECT_EQ(d.counters().counter_gaps, 0u);
  EXPECT_EQ(d.counters().unknown_ids, 0u);
  EXPECT_EQ(d.counters().matched, 500u);
}

TEST(CanSignalDecoder, XsensLostMessagesAndCounterGaps) {
  CanSignalDecoder d = CanSignalDecoder::load(kCanDir / "xsens-mti600.toml");
  std::vector<est::RawSample> out;
  XsensSample s;
  s.gyro = {1, 2, 3};
  const auto send = [&](std::uint16_t counter, bool with_rot) {
    s.counter = counter;
    s.ticks = 100u * counter;
    for (const CanFrame& f : xsens_frames(s, counter * 0.01, with_rot))
      d.feed(f, out);
  };
  send(1, true);
  s.gyro = {4, 5, 6};
  send(2, false);  // RateOfTurn lost: sample 2 is complete when SampleTime 3 arrives
  EXPECT_EQ(out.size(), 1u);
  send(3, true);
  send(7, true);  // counters 4..6 never arrived
  ASSERT_EQ(out.size(), 4u);
  EXPECT_EQ(out[1].counter, 2u);
  EXPECT_EQ(out[1].flags, est::kMissingChannel);
  EXPECT_EQ(out[1].gyro, Eigen::Vector3d(1, 2, 3));  // held
  EXPECT_EQ(out[2].flags, est::kSampleOk);
  EXPECT_EQ(out[2].gyro, Eigen::Vector3d(4, 5, 6));
  EXPECT_EQ(out[3].flags, est::kCounterGap);
  EXPECT_EQ(d.counters().missing_gyro, 1u);
  EXPECT_EQ(d.counters().counter_gaps, 1u);
  EXPECT_EQ(d.counters().skipped, 3u);
  EXPECT_EQ(d.flush(out), 0u);
}

TEST(CanSignalDecoder, XsensShortFramesAndOtherIdsAreCounted) {
  CanSignalDecoder d = CanSignalDecoder::load(kCanDir / "xsens-mti600.toml");
  std::vector<est::RawSample> out;
  d.feed(frame(0x032, false, {1, 2, 3, 4, 5}, 0.0), out);           // RateOfTurn needs 6 bytes
  d.feed(frame(0x021, false, {1, 2, 3, 4, 5, 6, 7, 8}, 0.0), out);  // Quaternion: not mapped
  d.feed(frame(0x032, true, {1, 2, 3, 4, 5, 6}, 0.0), out);         // 29-bit id 0x32
  EXPECT_TRUE(out.empty());
  EXPECT_EQ(d.counters().bad_length, 1u);
  EXPECT_EQ(d.counters().unknown_ids, 2u);
  EXPECT_EQ(d.counters().frames, 3u);
}

// ── SAE J1939 ARI / ACCS, written from J1939-71 ───────────────────────────────────────

CanFrame j1939(std::uint32_t pgn, std::uint8_t sa, std::uint32_t priority, const Bytes& b,
               double t) {
  return frame((priority << 26) | (pgn << 8) | sa, true, b, t);
}
void put_le16(Bytes& b, long v) {
  const auto u = static_cast<std::uint16_t>(v);
  b.push_back(static_cast<std::uint8_t>(u & 0xFF));
  b.push_back(static_cast<std::uint8_t>(u >> 8));
}
// ARI: pitch, roll, yaw rate; u16 LE, 1/128 °/s per bit, offset −250 °/s.
CanFrame ari(double pitch_dps, double roll_dps, double yaw_dps, double t, std::uint8_t sa = 0x80,
             std::uint32_t priority = 3) {
  Bytes b;
  for (const double v : {pitch_dps, roll_dps, yaw_dps})
    put_le16(b, std::lround((v + 250.0) * 128.0));
  b.push_back(0xFF);
  b.push_back(0xFF);
  return j1939(61482, sa, priority, b, t);
}
// ACCS: lateral, longitudinal, vertical; u16 LE, 0.01 m/s² per bit, offset −320 m/s².
CanFrame accs(double lat, double lon, double vert, double t, std::uint8_t sa = 0x80,
              std::uint32_t priority = 3) {
  Bytes b;
  for (const double v : {lat, lon, vert})
    put_le16(b, std::lround((v + 320.0) * 100.0));
  b.push_back(0xFF);
  b.push_back(0xFF);
  return j1939(61485, sa, priority, b, t);
}

TEST(CanSignalDecoder, J1939KnownValuesInEitherOrder) {
  CanSignalDecoder d = CanSignalDecoder::load(kCanDir / "j1939-ari-accs.toml");
  std::vector<est::RawSample> out;
  for (int k = 0; k < 40; ++k) {
    const double pitch = 100.0 * std::sin(0.2 * k);
    const double roll = -40.0 + k;
    const double yaw = 200.0 * std::cos(0.1 * k);
    const double lat = 1.5 * k - 20.0;
    const double lon = -9.81;
    const double vert = 9.81 + 0.25 * k;
    const double t = 0.01 * k;
    const CanFrame a = ari(pitch, roll, yaw, t, 0x80, k % 2 == 0 ? 3 : 6);  // any priority
    const CanFrame c = accs(lat, lon, vert, t + 0.001, static_cast<std::uint8_t>(0x80));
    if (k % 3 == 0) {
      d.feed(c, out);
      d.feed(a, out);
    } else {
      d.feed(a, out);
      d.feed(c, out);
    }
    ASSERT_EQ(out.size(), static_cast<std::size_t>(k + 1));
    const est::RawSample& r = out.back();
    // gyro x = roll, y = pitch, z = yaw (the mapping's axis choice), in rad/s.
    EXPECT_NEAR(r.gyro.x(), roll * kDeg, 0.5 / 128.0 * kDeg + 1e-12);
    EXPECT_NEAR(r.gyro.y(), pitch * kDeg, 0.5 / 128.0 * kDeg + 1e-12);
    EXPECT_NEAR(r.gyro.z(), yaw * kDeg, 0.5 / 128.0 * kDeg + 1e-12);
    // accel x = longitudinal, y = lateral, z = vertical.
    EXPECT_NEAR(r.accel.x(), lon, 0.005 + 1e-9);
    EXPECT_NEAR(r.accel.y(), lat, 0.005 + 1e-9);
    EXPECT_NEAR(r.accel.z(), vert, 0.005 + 1e-9);
    EXPECT_FALSE(r.has_counter);
    EXPECT_FALSE(r.has_temp);
    EXPECT_EQ(r.flags, est::kSampleOk);
    EXPECT_DOUBLE_EQ(r.t_s, k % 3 == 0 ? t : t + 0.001);  // the completing frame's time
  }
}

TEST(CanSignalDecoder, J1939SourceAddressFilter) {
  const Dbc dbc = load_dbc_file(kCanDir / "j1939-ari-accs.dbc");
  std::ifstream in(kCanDir / "j1939-ari-accs.toml");
  std::string text((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  const std::string any = text;
  text.replace(text.find("# source_address = 0x80"), 23, "source_address = 0x42");
  CanSignalDecoder only42(dbc, parse_can_mapping(text, "j.toml", kCanDir));
  CanSignalDecoder all(dbc, parse_can_mapping(any, "j.toml", kCanDir));
  std::vector<est::RawSample> out42;
  std::vector<est::RawSample> out_all;
  for (const std::uint8_t sa : {0x42, 0x17}) {
    for (const CanFrame& f : {ari(1, 2, 3, 0.0, sa), accs(4, 5, 6, 0.0, sa)}) {
      only42.feed(f, out42);
      all.feed(f, out_all);
    }
  }
  EXPECT_EQ(out42.size(), 1u);
  EXPECT_EQ(only42.counters().unknown_ids, 2u);
  EXPECT_EQ(out_all.size(), 2u);
  // An 11-bit frame with the same low bits is not J1939.
  CanFrame std_frame = ari(1, 2, 3, 0.0);
  std_frame.extended = false;
  all.feed(std_frame, out_all);
  EXPECT_EQ(all.counters().unknown_ids, 1u);
}

TEST(CanSignalDecoder, J1939NotAvailableAndSaturation) {
  CanSignalDecoder d = CanSignalDecoder::load(kCanDir / "j1939-ari-accs.toml");
  std::vector<est::RawSample> out;
  d.feed(ari(10, 20, 30, 0.0), out);
  d.feed(accs(1, 2, 3, 0.0), out);
  CanFrame na = ari(11, 21, 31, 0.01);
  na.data[4] = 0xFF;  // yaw rate 0xFFFF: not available
  na.data[5] = 0xFF;
  d.feed(na, out);
  d.feed(accs(1, 2, 3, 0.01), out);
  d.feed(ari(-250.0, 0, 0, 0.02), out);  // raw 0: the bottom of the range
  d.feed(accs(1, 2, 3, 0.02), out);
  ASSERT_EQ(out.size(), 3u);
  EXPECT_EQ(out[1].flags, est::kMissingChannel);
  EXPECT_NEAR(out[1].gyro.x(), 20 * kDeg, 1e-9);  // the whole gyro is held
  EXPECT_EQ(out[2].flags, est::kSaturated);
  EXPECT_EQ(d.counters().not_available, 1u);
  EXPECT_EQ(d.counters().missing_gyro, 1u);
  EXPECT_EQ(d.counters().saturated, 1u);
}

TEST(CanSignalDecoder, J1939LostMessageEndsTheSampleWhenItRepeats) {
  CanSignalDecoder d = CanSignalDecoder::load(kCanDir / "j1939-ari-accs.toml");
  std::vector<est::RawSample> out;
  d.feed(accs(1, 2, 3, 0.00), out);  // its ARI is lost
  d.feed(accs(4, 5, 6, 0.01), out);
  ASSERT_EQ(out.size(), 1u);
  EXPECT_EQ(out[0].flags, est::kMissingChannel);
  EXPECT_NEAR(out[0].accel.y(), 1.0, 0.006);
  d.feed(ari(0, 0, 0, 0.01), out);
  ASSERT_EQ(out.size(), 2u);
  EXPECT_EQ(out[1].flags, est::kSampleOk);
  EXPECT_NEAR(out[1].accel.y(), 4.0, 0.006);
  EXPECT_EQ(d.counters().missing_gyro, 1u);
}

// ── The native protocol through its DBC ───────────────────────────────────────────────

TEST(CanSignalDecoder, NativeDbcAgreesWithTheNativeDecoder) {
  CanSignalDecoder via_dbc = CanSignalDecoder::load(kCanDir / "native-v1-node0.toml");
  EXPECT_FALSE(via_dbc.physical_units());
  NativeCanDecoderSettings ns;
  ns.time_source = NativeTimeSource::kReceiveTime;
  NativeCanDecoder native(ns);
  NativeCanEncoder enc;
  std::mt19937_64 rng(99);
  std::uniform_int_distribution<int> counts(-32768, 32767);
  std::vector<est::RawSample> a;
  std::vector<NodeSample> b;
  std::vector<CanFrame> frames;
  for (std::uint32_t k = 0; k < 300; ++k) {
    est::RawSample s;
    s.t_s = 0.005 * k;
    s.counter = 65400 + k;
    s.has_temp = k > 50;
    s.temp_c = 28.5;
    for (int i = 0; i < 3; ++i) {
      s.gyro[i] = counts(rng);
      s.accel[i] = counts(rng);
    }
    frames.clear();
    enc.encode(s, frames);
    for (const CanFrame& f : frames) {
      if (k == 100 && f.id == 0x101)
        continue;  // lose one accel frame
      if (k >= 200 && k < 203)
        continue;  // lose three samples
      via_dbc.feed(f, a);
      native.feed(f, b);
    }
  }
  via_dbc.flush(a);
  native.flush(b);
  ASSERT_EQ(a.size(), b.size());
  ASSERT_EQ(a.size(), 297u);
  for (std::size_t i = 0; i < a.size(); ++i) {
    EXPECT_EQ(a[i].gyro, b[i].sample.gyro) << i;
    EXPECT_EQ(a[i].accel, b[i].sample.accel) << i;
    EXPECT_EQ(a[i].counter, b[i].sample.counter) << i;
    EXPECT_EQ(a[i].flags, b[i].sample.flags) << i;
    EXPECT_EQ(a[i].has_temp, b[i].sample.has_temp) << i;
    EXPECT_DOUBLE_EQ(a[i].temp_c, b[i].sample.temp_c) << i;
    EXPECT_DOUBLE_EQ(a[i].t_s, b[i].sample.t_s) << i;
  }
  EXPECT_EQ(via_dbc.counters().missing_accel, 1u);
  EXPECT_EQ(via_dbc.counters().counter_gaps, 1u);
  EXPECT_EQ(via_dbc.counters().skipped, 3u);
}

// The shipped DBC describes the encoder's frames for every node, signal by signal.
TEST(CanSignalDecoder, NativeDbcDescribesEveryNodesFrames) {
  const Dbc dbc = load_dbc_file(kCanDir / "gaitd-native-v1.dbc");
  NativeSample s;
  s.counter = 0xBEEF;
  s.gyro = {-123, 4567, -32768};
  s.accel = {32767, -1, 0};
  NativeStatus st;
  st.temp_centi_c = -1234;
  st.bits = kNativeAccelSaturated;
  st.rate_hz = 400;
  st.counter = 0xBEF0;
  for (std::uint8_t n = 0; n < 16; ++n) {
    const std::string sfx = "_N" + std::to_string(n);
    const CanFrame g = encode_native_gyro(n, s);
    const CanFrame a = encode_native_accel(n, s);
    const CanFrame t = encode_native_status(n, st);
    const CanFrame fd = encode_native_fd(n, s, st);
    const DbcMessage* mg = dbc.message(g.id, false);
    const DbcMessage* ma = dbc.message(a.id, false);
    const DbcMessage* mt = dbc.message(t.id, false);
    const DbcMessage* mf = dbc.message(fd.id, false);
    ASSERT_TRUE(mg && ma && mt && mf);
    EXPECT_EQ(mg->name, "Gyro" + sfx);
    EXPECT_EQ(mf->name, "Sample" + sfx);
    EXPECT_EQ(mf->dlc, fd.len);
    const char* axes[] = {"X", "Y", "Z"};
    for (std::size_t i = 0; i < 3; ++i) {
      EXPECT_EQ(mg->signal(std::string("Gyro") + axes[i])->decode(g.payload()), s.gyro[i]);
      EXPECT_EQ(ma->signal(std::string("Accel") + axes[i])->decode(a.payload()), s.accel[i]);
      EXPECT_EQ(mf->signal(std::string("Gyro") + axes[i])->decode(fd.payload()), s.gyro[i]);
      EXPECT_EQ(mf->signal(std::string("Accel") + axes[i])->decode(fd.payload()), s.accel[i]);
    }
    for (const auto& [m, f] : {std::pair{mg, g}, std::pair{ma, a}, std::pair{mf, fd}})
      EXPECT_EQ(m->signal("Counter")->decode(f.payload()), 0xBEEF);
    EXPECT_EQ(mt->signal("Counter")->decode(t.payload()), 0xBEF0);
    for (const auto& [m, f] : {std::pair{mt, t}, std::pair{mf, fd}}) {
      EXPECT_DOUBLE_EQ(m->signal("Temperature")->decode(f.payload()), -12.34);
      EXPECT_EQ(m->signal("GyroSaturated")->decode(f.payload()), 0);
      EXPECT_EQ(m->signal("AccelSaturated")->decode(f.payload()), 1);
      EXPECT_EQ(m->signal("ProtocolVersion")->decode(f.payload()), 1);
      EXPECT_EQ(m->signal("SampleRate")->decode(f.payload()), 400);
    }
  }
}

TEST(CanSignalDecoder, CounterAndNominalRateGiveSampleClockTimes) {
  std::ifstream in(kCanDir / "native-v1-node0.toml");
  std::string text((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  text += "\n[time]\nrate_hz = 200\n";
  CanSignalDecoder d(load_dbc_file(kCanDir / "gaitd-native-v1.dbc"),
                     parse_can_mapping(text, "n.toml", kCanDir));
  std::mt19937_64 rng(5);
  std::uniform_real_distribution<double> jitter(0.0, 0.002);
  std::vector<est::RawSample> out;
  for (std::uint16_t k = 0; k < 1000; ++k) {
    NativeSample s;
    s.counter = k;
    const double t = 0.005 * k + jitter(rng);
    d.feed(encode_native_gyro(0, s, t), out);
    d.feed(encode_native_accel(0, s, t), out);
  }
  ASSERT_EQ(out.size(), 1000u);
  for (std::size_t k = 500; k < out.size(); ++k)
    EXPECT_NEAR(out[k].t_s - out[k - 1].t_s, 0.005, 0.0003);
}

// ── Mapping errors ─────────────────────────────────────────────────────────────────────

const std::string kXsensMapping =
    "format = \"gaitd-can-mapping\"\n"  // 1
    "version = 1\n"                     // 2
    "dbc = \"xsens-mti600.dbc\"\n"      // 3
    "[gyro]\n"                          // 4
    "x = \"RateOfTurn.gyrX\"\n"         // 5
    "y = \"RateOfTurn.gyrY\"\n"         // 6
    "z = \"RateOfTurn.gyrZ\"\n"         // 7
    "[accel]\n"                         // 8
    "x = \"Acceleration.accX\"\n"       // 9
    "y = \"Acceleration.accY\"\n"       // 10
    "z = \"Acceleration.accZ\"\n";      // 11

std::string edited(std::string text, const std::string& from, const std::string& to) {
  const std::size_t at = text.find(from);
  EXPECT_NE(at, std::string::npos) << from;
  if (at != std::string::npos)
    text.replace(at, from.size(), to);
  return text;
}

// The message of the ConfigError that parsing `text` and checking it against the Xsens DBC
// throws.
std::string mapping_error(const std::string& text, const Dbc* dbc = nullptr) {
  static const Dbc xsens = load_dbc_file(kCanDir / "xsens-mti600.dbc");
  try {
    const CanMapping m = parse_can_mapping(text, "m.toml", kCanDir);
    CanSignalDecoder d(dbc != nullptr ? *dbc : xsens, m);
  } catch (const ConfigError& e) {
    return e.what();
  }
  ADD_FAILURE() << "no ConfigError for:\n" << text;
  return {};
}

TEST(CanSignalDecoder, ShippedMappingsLoad) {
  for (const char* name : {"native-v1-node0.toml", "xsens-mti600.toml", "j1939-ari-accs.toml"}) {
    const CanMapping m = load_can_mapping(kCanDir / name);
    EXPECT_TRUE(std::filesystem::exists(m.dbc)) << m.dbc;
    EXPECT_FALSE(m.description.empty());
    EXPECT_NO_THROW(CanSignalDecoder::load(kCanDir / name)) << name;
  }
  const CanMapping j = load_can_mapping(kCanDir / "j1939-ari-accs.toml");
  EXPECT_TRUE(j.j1939);
  EXPECT_FALSE(j.source_address.has_value());
  EXPECT_EQ(j.gyro[0].signal, "RollRate");
  const CanMapping n = load_can_mapping(kCanDir / "native-v1-node0.toml");
  ASSERT_EQ(n.counters.size(), 2u);
  EXPECT_EQ(n.counters[1].key, "counter.signals[1]");
  EXPECT_EQ(n.counters[1].message, "Accel_N0");
}

TEST(CanSignalDecoder, MappingErrorsNameFileLineAndKey) {
  EXPECT_EQ(mapping_error(edited(kXsensMapping, "gyrZ", "gyrQ")),
            "m.toml:7: gyro.z: message RateOfTurn has no signal gyrQ (it has gyrX, gyrY, gyrZ)");
  EXPECT_THAT(mapping_error(edited(kXsensMapping, "RateOfTurn.gyrX", "RateOfTurm.gyrX")),
              AllOf(StartsWith("m.toml:5: gyro.x: no message RateOfTurm in "),
                    HasSubstr("xsens-mti600.dbc")));
  EXPECT_EQ(mapping_error(edited(kXsensMapping, "\"Acceleration.accY\"", "\"Acceleration\"")),
            "m.toml:10: accel.y: expected \"Message.Signal\" (or \"-Message.Signal\"), found "
            "\"Acceleration\"");
  EXPECT_EQ(mapping_error(edited(kXsensMapping, "z = \"RateOfTurn.gyrZ\"\n", "")),
            "m.toml:4: gyro.z: missing");
  EXPECT_THAT(mapping_error(edited(kXsensMapping, "[accel]\n", "w = 1\n[accel]\n")),
              StartsWith("m.toml:8: gyro.w: unknown key (expected x, y, z, unit)"));
  EXPECT_THAT(mapping_error(kXsensMapping + "[gyroscope]\n"),
              StartsWith("m.toml:12: gyroscope: unknown key (expected format, version, dbc"));
  EXPECT_EQ(mapping_error(edited(kXsensMapping, "[accel]\n", "unit = \"furlong/s\"\n[accel]\n")),
            "m.toml:8: gyro.unit: unknown unit \"furlong/s\" (expected rad/s, deg/s or counts)");
  EXPECT_THAT(mapping_error(edited(kXsensMapping, "\"RateOfTurn.gyrX\"", "\"RateOfTurn.gyrX")),
              StartsWith("m.toml:5: TOML syntax error"));
  EXPECT_EQ(mapping_error(edited(kXsensMapping, "version = 1", "version = 2")),
            "m.toml:2: version: version 2 is not supported (this gaitd reads version 1)");
  EXPECT_EQ(mapping_error(edited(kXsensMapping, "gaitd-can-mapping", "gaitd-calibration")),
            "m.toml:1: format: expected \"gaitd-can-mapping\"");
  EXPECT_EQ(mapping_error(edited(kXsensMapping, "gyrY", "gyrX")),
            "m.toml:6: gyro.y: RateOfTurn.gyrX is mapped twice");
  EXPECT_EQ(mapping_error(kXsensMapping + "[counter]\nsignal = \"Temperature.temp\"\n"),
            "m.toml:13: counter.signal: Temperature.temp must be an unsigned integer signal "
            "with factor 1 and offset 0");
  EXPECT_EQ(mapping_error(kXsensMapping + "[counter]\nsignal = \"GroupCounter.counterr\"\n"),
            "m.toml:13: counter.signal: message GroupCounter has no signal counterr (it has "
            "counter)");
  EXPECT_EQ(mapping_error(kXsensMapping + "[time]\nrate_hz = 100\n"),
            "m.toml:13: time.rate_hz: needs a [counter] (times come from the counter)");
  EXPECT_THAT(
      mapping_error(kXsensMapping + "[time]\nrate_hz = 100\nsignal = \"SampleTime.timeFine\"\n"),
      StartsWith("m.toml:12: time: give either signal"));
  EXPECT_EQ(mapping_error(kXsensMapping + "[time]\nrate_hz = -5\n"),
            "m.toml:13: time.rate_hz: expected a positive number (Hz)");
  EXPECT_EQ(mapping_error(kXsensMapping +
                          "[time]\nsignal = \"SampleTime.timeFine\"\nunit = \"fortnight\"\n"),
            "m.toml:14: time.unit: unknown unit \"fortnight\" (expected s, ms or us)");
  EXPECT_EQ(mapping_error(kXsensMapping + "[temperature]\nsignal = \"-Temperature.temp\"\n"),
            "m.toml:13: temperature.signal: a temperature cannot be negated");
  EXPECT_EQ(mapping_error(kXsensMapping + "[j1939]\n"),
            "m.toml:12: j1939: message RateOfTurn has an 11-bit id (J1939 uses 29-bit ids)");
  EXPECT_THAT(mapping_error(kXsensMapping + "[j1939]\nsource_address = 300\n"),
              StartsWith("m.toml:13: j1939.source_address: expected an integer 0..253"));
  EXPECT_EQ(mapping_error(edited(kXsensMapping, "version = 1\n", "")),
            "m.toml: version: missing (expected 1)");
  EXPECT_EQ(mapping_error(edited(kXsensMapping, "[gyro]", "gyro = 3\n[gyr]")),
            "m.toml:5: gyr: unknown key (expected format, version, dbc, description, gyro, "
            "accel, temperature, counter, time, j1939)");
}

TEST(CanSignalDecoder, DbcUnitsGaitdDoesNotKnowMustBeNamed) {
  const Dbc dbc = parse_dbc(
      "BO_ 1 G: 6 A\n"
      " SG_ X : 0|16@1- (1,0) [0|0] \"rpm\" B\n"
      " SG_ Y : 16|16@1- (1,0) [0|0] \"deg/s\" B\n"
      " SG_ Z : 32|16@1- (1,0) [0|0] \"deg/s\" B\n"
      "BO_ 2 A: 6 A\n"
      " SG_ X : 0|16@1- (1,0) [0|0] \"g\" B\n"
      " SG_ Y : 16|16@1- (1,0) [0|0] \"g\" B\n"
      " SG_ Z : 32|16@1- (1,0) [0|0] \"g\" B\n",
      "u.dbc");
  const std::string base =
      "format = \"gaitd-can-mapping\"\nversion = 1\ndbc = \"u.dbc\"\n"
      "[gyro]\nx = \"G.X\"\ny = \"G.Y\"\nz = \"G.Z\"\n"
      "[accel]\nx = \"A.X\"\ny = \"A.Y\"\nz = \"A.Z\"\n";
  EXPECT_EQ(mapping_error(base, &dbc),
            "m.toml:5: gyro.x: the DBC unit \"rpm\" of G.X is not one gaitd knows here; set "
            "gyro.unit (rad/s, deg/s or counts)");
  // A unit in the mapping overrides the DBC's: here the "rpm" signal is in fact deg/s.
  const CanSignalDecoder d(
      dbc, parse_can_mapping(edited(base, "[accel]", "unit = \"deg/s\"\n[accel]"), "m.toml"));
  EXPECT_TRUE(d.physical_units());
  std::vector<est::RawSample> out;
  CanFrame g = frame(1, false, {180, 0, 0x4C, 0xFF, 0, 0}, 0.0);  // 180, -180 deg/s
  CanSignalDecoder dd = d;
  dd.feed(g, out);
  dd.feed(frame(2, false, {1, 0, 0, 0, 0xFF, 0xFF}, 0.0), out);  // 1 g, 0, -1 g
  ASSERT_EQ(out.size(), 1u);
  EXPECT_NEAR(out[0].gyro.x(), kPi, 1e-12);
  EXPECT_NEAR(out[0].gyro.y(), -kPi, 1e-12);
  EXPECT_NEAR(out[0].accel.x(), 9.80665, 1e-12);
  EXPECT_NEAR(out[0].accel.z(), -9.80665, 1e-12);
}

TEST(CanSignalDecoder, MixingCountsAndPhysicalUnitsIsAnError) {
  const Dbc dbc = parse_dbc(
      "BO_ 1 G: 6 A\n"
      " SG_ X : 0|16@1- (1,0) [0|0] \"deg/s\" B\n"
      " SG_ Y : 16|16@1- (1,0) [0|0] \"counts\" B\n"
      " SG_ Z : 32|16@1- (1,0) [0|0] \"deg/s\" B\n"
      "BO_ 2 A: 6 A\n"
      " SG_ X : 0|16@1- (1,0) [0|0] \"g\" B\n"
      " SG_ Y : 16|16@1- (1,0) [0|0] \"mg\" B\n"
      " SG_ Z : 32|16@1- (1,0) [0|0] \"m/s^2\" B\n",
      "u.dbc");
  const std::string text =
      "format = \"gaitd-can-mapping\"\nversion = 1\ndbc = \"u.dbc\"\n"
      "[gyro]\nx = \"G.X\"\ny = \"G.Y\"\nz = \"G.Z\"\n"
      "[accel]\nx = \"A.X\"\ny = \"A.Y\"\nz = \"A.Z\"\n";
  EXPECT_EQ(mapping_error(text, &dbc),
            "m.toml:6: gyro.y: mixes counts and physical units across the axes");
  // With the unit given in the mapping, every axis is read in it; g and mg both convert.
  const CanSignalDecoder d(
      dbc,
      parse_can_mapping(edited(text, "[accel]", "unit = \"deg/s\"\n[accel]"), "m.toml", kCanDir));
  EXPECT_TRUE(d.physical_units());
}

TEST(CanSignalDecoder, MissingFilesAreConfigErrors) {
  try {
    load_can_mapping("/nonexistent/m.toml");
    FAIL();
  } catch (const ConfigError& e) {
    EXPECT_STREQ(e.what(), "/nonexistent/m.toml: cannot open the mapping file");
  }
  const std::filesystem::path dir =
      std::filesystem::path(GAITD_BINARY_DIR) / "test_can_signal_decoder";
  std::filesystem::create_directories(dir);
  const std::filesystem::path file = dir / "lost.toml";
  std::ofstream(file) << edited(kXsensMapping, "xsens-mti600.dbc", "lost.dbc");
  try {
    CanSignalDecoder::load(file);
    FAIL();
  } catch (const ConfigError& e) {
    EXPECT_THAT(e.what(), StartsWith(file.string() + ":3: dbc: cannot open \""));
    EXPECT_THAT(e.what(), HasSubstr("lost.dbc"));
  }
  std::filesystem::remove_all(dir);
}

// ── Garbage ────────────────────────────────────────────────────────────────────────────

TEST(CanSignalDecoder, GarbageNeverCrashesAndIsCounted) {
  std::mt19937_64 rng(777);
  for (const char* name : {"native-v1-node0.toml", "xsens-mti600.toml", "j1939-ari-accs.toml"}) {
    CanSignalDecoder d = CanSignalDecoder::load(kCanDir / name);
    std::vector<est::RawSample> out;
    const std::vector<std::uint32_t> ids = {0x005,      0x006,      0x032,      0x034,
                                            0x051,      0x100,      0x101,      0x102,
                                            0x0CF02A80, 0x18F02D17, 0x0CF02A00, 0x7FF};
    for (int i = 0; i < 5000; ++i) {
      CanFrame f;
      f.id = (rng() % 2) != 0 ? ids[rng() % ids.size()]
                              : static_cast<std::uint32_t>(rng() & 0x1FFFFFFF);
      f.extended = f.id > 0x7FF || (rng() % 5) == 0;
      f.len = static_cast<std::uint8_t>(rng() % 9);
      if (rng() % 50 == 0)
        f.len = 255;  // a corrupt length must not be trusted
      for (auto& b : f.data)
        b = static_cast<std::uint8_t>(rng());
      f.t_s = 1e-3 * i;
      d.feed(f, out);
    }
    d.flush(out);
    const CanSignalDecoderCounters& c = d.counters();
    EXPECT_EQ(c.frames, 5000u) << name;
    EXPECT_EQ(c.matched + c.unknown_ids, c.frames) << name;
    EXPECT_EQ(c.samples, out.size()) << name;
    EXPECT_GT(c.samples, 0u) << name;
    EXPECT_GT(c.bad_length, 0u) << name;
    for (const est::RawSample& r : out) {
      EXPECT_TRUE(r.gyro.allFinite());
      EXPECT_TRUE(r.accel.allFinite());
      EXPECT_TRUE(std::isfinite(r.t_s));
    }
  }
}

}  // namespace
}  // namespace gaitd::proto
