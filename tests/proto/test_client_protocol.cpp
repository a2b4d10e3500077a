#include "gaitd/proto/client_protocol.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <random>
#include <string>
#include <vector>

#include "gaitd/estimator/quaternion.hpp"

namespace gaitd::proto::client {
namespace {

// ---- helpers ----

// The single command of a line, which must parse.
Request one(std::string_view line) {
  auto cmds = parse_request_line(line);
  EXPECT_EQ(cmds.size(), 1u) << line;
  if (cmds.size() != 1u)
    return VersionReq{};
  if (const auto* err = std::get_if<RequestError>(&cmds[0])) {
    ADD_FAILURE() << line << " -> error: " << err->message;
    return VersionReq{};
  }
  return std::get<Request>(cmds[0]);
}

// The single error of a line, which must fail.
std::string one_error(std::string_view line) {
  auto cmds = parse_request_line(line);
  EXPECT_EQ(cmds.size(), 1u) << line;
  if (cmds.empty())
    return "";
  const auto* err = std::get_if<RequestError>(&cmds.back());
  if (err == nullptr) {
    ADD_FAILURE() << line << " parsed without error";
    return "";
  }
  return err->message;
}

nlohmann::json reparse(const Json& j) {
  const std::string l = line(j);
  EXPECT_EQ(l.back(), '\n');
  EXPECT_EQ(l.find('\n'), l.size() - 1);
  return nlohmann::json::parse(l);
}

// No value anywhere in j is null (fields with no value are left out).
bool has_null(const nlohmann::json& j) {
  if (j.is_null())
    return true;
  if (j.is_structured())
    for (const auto& v : j)
      if (has_null(v))
        return true;
  return false;
}

est::StrideResult a_stride() {
  est::StrideResult s;
  s.index = 7;
  s.t_start_s = 10.0;
  s.t_heel_off_s = 10.6123456789;
  s.t_end_s = 11.32;
  s.duration_s = 1.32;
  s.stance_s = 0.6123456789;
  s.swing_s = 0.7076543211;
  s.length_m = 1.1000004;
  s.displacement_r = {1.1, -0.02, 0.0001};
  s.heading_change_rad = est::kPi / 18;  // 10 deg
  s.max_clearance_m = 0.125;
  s.speed_mps = 1.1000004 / 1.32;
  s.attitude_end.q = est::from_euler(0.0, 20 * est::kDegToRad, 90 * est::kDegToRad);
  s.position_end_r = {5.5, 0.1, -0.0};
  s.slerp_correction_rad = 0.5 * est::kDegToRad;
  s.n_samples = 142;
  // The gait events (1.5): IC 20 ms before the foot-flat's onset, FC 40 ms after heel-off.
  s.t_pre_ic_s = 9.98;
  s.t_fc_s = 10.6523456789;
  s.t_ic_s = 11.3;
  s.stride_time_s = 1.32;
  s.stance_time_s = 0.6723456789;
  s.swing_time_s = 0.6476543211;
  return s;
}

// The keys of an object, in order.
std::vector<std::string> keys_of(const Json& j) {
  std::vector<std::string> keys;
  for (const auto& item : j.items())
    keys.push_back(item.key());
  return keys;
}

bool has_key(const std::vector<std::string>& keys, const std::string& k) {
  return std::find(keys.begin(), keys.end(), k) != keys.end();
}

constexpr const char* kEventKeys[] = {"t_pre_ic_s",    "t_fc_s",        "t_ic_s",
                                      "stride_time_s", "stance_time_s", "swing_time_s"};

DeviceInfo a_device() {
  DeviceInfo d;
  d.name = "left_foot";
  d.transport = "can";
  d.path = "can0";
  d.driver = "native CAN v1 node 0";
  d.state = DeviceState::kStreaming;
  d.rate_hz = 200.0004;
  d.cal_min_c = 15;
  d.cal_max_c = 35;
  d.counters.frames = 1000;
  d.counters.samples = 500;
  d.counters.strides = 12;
  d.counters.invalid_strides = 1;
  d.counters.ignored_motions = 3;
  return d;
}

// ---- requests: every type ----

TEST(ClientRequest, SimpleCommands) {
  EXPECT_TRUE(std::holds_alternative<VersionReq>(one("?VERSION;")));
  EXPECT_TRUE(std::holds_alternative<PollReq>(one("?POLL;")));
  EXPECT_TRUE(std::holds_alternative<DevicesReq>(one("?DEVICES;")));
  EXPECT_TRUE(std::holds_alternative<StatusReq>(one("?STATUS;")));
  EXPECT_TRUE(std::holds_alternative<StatusReq>(one("?STATUS={};")));
  const Request d = one("?DEVICE;");
  ASSERT_TRUE(std::holds_alternative<DeviceReq>(d));
  EXPECT_FALSE(std::get<DeviceReq>(d).device);
  const Request d2 = one(R"(?DEVICE={"device":"left_foot"};)");
  ASSERT_TRUE(std::holds_alternative<DeviceReq>(d2));
  EXPECT_EQ(std::get<DeviceReq>(d2).device, "left_foot");
}

TEST(ClientRequest, WatchWithAndWithoutJson) {
  const Request bare = one("?WATCH;");
  ASSERT_TRUE(std::holds_alternative<WatchReq>(bare));
  const auto& b = std::get<WatchReq>(bare);
  EXPECT_FALSE(b.enable || b.strides || b.early || b.attitude || b.rate_hz || b.device);

  const Request full = one(
      R"(?WATCH={"enable":true,"strides":false,"early":false,"attitude":true,"rate":2.5,"device":"r"};)");
  ASSERT_TRUE(std::holds_alternative<WatchReq>(full));
  const auto& w = std::get<WatchReq>(full);
  EXPECT_EQ(w.enable, true);
  EXPECT_EQ(w.strides, false);
  EXPECT_EQ(w.early, false);
  EXPECT_EQ(w.attitude, true);
  EXPECT_EQ(w.rate_hz, 2.5);
  EXPECT_EQ(
      request_text(full),
      R"(?WATCH={"enable":true,"strides":false,"early":false,"attitude":true,"rate":2.5,"device":"r"};)");
  const auto bad_early = parse_request_line(R"(?WATCH={"early":1};)");
  ASSERT_EQ(bad_early.size(), 1u);
  EXPECT_TRUE(std::holds_alternative<RequestError>(bad_early[0]));
  EXPECT_EQ(w.device, "r");

  const auto integer_rate = std::get<WatchReq>(one(R"(?WATCH={"rate":50};)"));
  EXPECT_EQ(integer_rate.rate_hz, 50.0);
}

TEST(ClientRequest, StridesDefaultsAndValues) {
  const auto d = std::get<StridesReq>(one("?STRIDES;"));
  EXPECT_EQ(d.since, 0u);
  EXPECT_EQ(d.limit, 100u);
  EXPECT_FALSE(d.device);
  const auto s = std::get<StridesReq>(one(R"(?STRIDES={"device":"l","since":42,"limit":1000};)"));
  EXPECT_EQ(s.device, "l");
  EXPECT_EQ(s.since, 42u);
  EXPECT_EQ(s.limit, 1000u);
  // Integral floats, as Python's json writes 5.0, are integers.
  const auto f = std::get<StridesReq>(one(R"(?STRIDES={"since":5.0,"limit":1};)"));
  EXPECT_EQ(f.since, 5u);
  EXPECT_EQ(f.limit, 1u);
  const auto big = std::get<StridesReq>(one(R"(?STRIDES={"since":18446744073709551615};)"));
  EXPECT_EQ(big.since, 18446744073709551615u);
}

TEST(ClientRequest, SeveralCommandsWhitespaceAndCr) {
  auto cmds = parse_request_line("?VERSION;?WATCH={\"enable\":true};  ?POLL;  \r");
  ASSERT_EQ(cmds.size(), 3u);
  EXPECT_TRUE(std::holds_alternative<VersionReq>(std::get<Request>(cmds[0])));
  EXPECT_TRUE(std::holds_alternative<WatchReq>(std::get<Request>(cmds[1])));
  EXPECT_TRUE(std::holds_alternative<PollReq>(std::get<Request>(cmds[2])));
  EXPECT_TRUE(parse_request_line("").empty());
  EXPECT_TRUE(parse_request_line("   \r").empty());
  // A ';' inside a JSON string does not end the command.
  const auto w = std::get<WatchReq>(one(R"(?WATCH={"device":"a;b}\"c"};)"));
  EXPECT_EQ(w.device, "a;b}\"c");
  // Whitespace inside the JSON is JSON's business.
  EXPECT_EQ(std::get<WatchReq>(one(R"(?WATCH={ "enable" : true };)")).enable, true);
}

TEST(ClientRequest, ErrorThenContinueWhenDelimited) {
  auto cmds = parse_request_line(R"(?WATCH={"rate":-1};?FOO;?POLL;)");
  ASSERT_EQ(cmds.size(), 3u);
  EXPECT_EQ(std::get<RequestError>(cmds[0]).message, R"(?WATCH: "rate" must be a number > 0 (Hz))");
  EXPECT_EQ(std::get<RequestError>(cmds[1]).message, "unknown command ?FOO");
  EXPECT_TRUE(std::holds_alternative<PollReq>(std::get<Request>(cmds[2])));
  // A structural error drops the rest of the line.
  auto broken = parse_request_line("?POLL;VERSION;?POLL;");
  ASSERT_EQ(broken.size(), 2u);
  EXPECT_TRUE(std::holds_alternative<Request>(broken[0]));
  EXPECT_EQ(std::get<RequestError>(broken[1]).message, "expected '?' to start a command, got 'V'");
}

// ---- requests: every error class ----

TEST(ClientRequestError, Structure) {
  EXPECT_EQ(one_error("?VERSION"), "?VERSION: missing ';' at the end of the command");
  EXPECT_EQ(one_error("VERSION;"), "expected '?' to start a command, got 'V'");
  EXPECT_EQ(one_error("?;"), "empty command \"?;\"");
  EXPECT_EQ(one_error("?"), "expected a command name after '?'");
  EXPECT_EQ(one_error("? VERSION;"), "expected a command name after '?', got ' '");
  EXPECT_EQ(one_error("?VERSION ;"),
            "?VERSION: expected ';' or '=' after the command name, got ' '");
  EXPECT_EQ(one_error(R"(?WATCH={"enable":true})"), "?WATCH: missing ';' after the JSON");
  EXPECT_EQ(one_error("?WATCH=;"), "?WATCH: expected a JSON object after '='");
  EXPECT_EQ(one_error("?WATCH=[1];"), "?WATCH: expected a JSON object after '='");
  EXPECT_EQ(one_error("?WATCH=true;"), "?WATCH: expected a JSON object after '='");
  EXPECT_EQ(one_error("\x01"), "expected '?' to start a command, got byte 0x01");
}

TEST(ClientRequestError, UnknownCommand) {
  EXPECT_EQ(one_error("?FOO;"), "unknown command ?FOO");
  EXPECT_EQ(one_error("?watch;"), "unknown command ?watch (commands are upper case: ?WATCH)");
  EXPECT_EQ(one_error(R"(?FOO={"x":1};)"), "unknown command ?FOO");
  const std::string long_name(100, 'X');
  EXPECT_EQ(one_error("?" + long_name + ";"), "unknown command ?" + std::string(32, 'X') + "...");
}

TEST(ClientRequestError, InvalidJson) {
  const std::string m = one_error(R"(?WATCH={"enable":tru};)");
  EXPECT_EQ(m.rfind("?WATCH: invalid JSON: ", 0), 0u) << m;
  EXPECT_EQ(m.find("[json.exception"), std::string::npos) << m;
  const std::string unterminated = one_error(R"(?WATCH={"enable":true;)");
  EXPECT_EQ(unterminated.rfind("?WATCH: invalid JSON: ", 0), 0u) << unterminated;
  const std::string mismatched = one_error(R"(?WATCH={"a":[1}};)");
  EXPECT_EQ(mismatched.rfind("?WATCH: invalid JSON: ", 0), 0u) << mismatched;
}

TEST(ClientRequestError, WrongTypesAndUnknownKeys) {
  EXPECT_EQ(one_error(R"(?WATCH={"rate":"fast"};)"), R"(?WATCH: "rate" must be a number)");
  EXPECT_EQ(one_error(R"(?WATCH={"enable":1};)"), R"(?WATCH: "enable" must be true or false)");
  EXPECT_EQ(one_error(R"(?WATCH={"strides":"yes"};)"),
            R"(?WATCH: "strides" must be true or false)");
  EXPECT_EQ(one_error(R"(?WATCH={"attitude":null};)"),
            R"(?WATCH: "attitude" must be true or false)");
  EXPECT_EQ(one_error(R"(?WATCH={"device":3};)"), R"(?WATCH: "device" must be a string)");
  EXPECT_EQ(one_error(R"(?WATCH={"json":true};)"), R"(?WATCH: unknown key "json")");
  EXPECT_EQ(one_error(R"(?STRIDES={"from":1};)"), R"(?STRIDES: unknown key "from")");
  EXPECT_EQ(one_error(R"(?DEVICE={"name":"x"};)"), R"(?DEVICE: unknown key "name")");
  EXPECT_EQ(one_error(R"(?DEVICE={"device":""};)"), R"(?DEVICE: "device" must not be empty)");
  EXPECT_EQ(one_error(R"(?STRIDES={"device":""};)"), R"(?STRIDES: "device" must not be empty)");
  EXPECT_EQ(one_error(R"(?POLL={"x":1};)"), R"(?POLL: unknown key "x")");
  EXPECT_EQ(one_error(R"(?VERSION={"x":1};)"), R"(?VERSION: unknown key "x")");
}

TEST(ClientRequestError, RateAndCounts) {
  EXPECT_EQ(one_error(R"(?WATCH={"rate":0};)"), R"(?WATCH: "rate" must be a number > 0 (Hz))");
  EXPECT_EQ(one_error(R"(?WATCH={"rate":-3.5};)"), R"(?WATCH: "rate" must be a number > 0 (Hz))");
  EXPECT_EQ(one_error(R"(?WATCH={"rate":1e400};)"),
            "?WATCH: invalid JSON: number overflow parsing '1e400'");
  EXPECT_EQ(one_error(R"(?STRIDES={"since":-1};)"), R"(?STRIDES: "since" must be an integer >= 0)");
  EXPECT_EQ(one_error(R"(?STRIDES={"since":1.5};)"),
            R"(?STRIDES: "since" must be an integer >= 0)");
  EXPECT_EQ(one_error(R"(?STRIDES={"since":"3"};)"),
            R"(?STRIDES: "since" must be an integer >= 0)");
  EXPECT_EQ(one_error(R"(?STRIDES={"since":1e300};)"),
            R"(?STRIDES: "since" must be an integer >= 0)");
  EXPECT_EQ(one_error(R"(?STRIDES={"limit":1001};)"),
            R"(?STRIDES: "limit" must be an integer from 1 to 1000)");
  EXPECT_EQ(one_error(R"(?STRIDES={"limit":0};)"),
            R"(?STRIDES: "limit" must be an integer from 1 to 1000)");
  EXPECT_EQ(one_error(R"(?STRIDES={"limit":-5};)"), R"(?STRIDES: "limit" must be an integer >= 0)");
  EXPECT_EQ(one_error(R"(?STRIDES={"limit":10.25};)"),
            R"(?STRIDES: "limit" must be an integer >= 0)");
}

TEST(ClientRequestError, TooLong) {
  const std::string at_limit =
      R"(?WATCH={"device":")" + std::string(kMaxRequestBytes - 21, 'a') + R"("};)";
  ASSERT_EQ(at_limit.size(), kMaxRequestBytes);
  EXPECT_TRUE(std::holds_alternative<WatchReq>(one(at_limit)));
  EXPECT_EQ(one_error(at_limit + " "), "request too long (limit 4096 bytes)");
}

TEST(ClientRequest, NeverThrowsOnGarbage) {
  std::mt19937 rng(12345);
  const std::string alphabet = "?;={}[]\":,\\ WATCHSTRIDESenablerate0123456789.-e\r\x80\xff";
  std::uniform_int_distribution<std::size_t> pick(0, alphabet.size() - 1);
  std::uniform_int_distribution<int> len(0, 80);
  for (int i = 0; i < 20000; ++i) {
    std::string s;
    const int n = len(rng);
    for (int k = 0; k < n; ++k)
      s += alphabet[pick(rng)];
    std::vector<ParsedCommand> out;
    ASSERT_NO_THROW(out = parse_request_line(s)) << s;
    for (const auto& c : out)
      if (const auto* e = std::get_if<RequestError>(&c)) {
        EXPECT_FALSE(e->message.empty());
        EXPECT_NO_THROW(line(error(e->message)));  // messages may quote bytes from the input
      }
  }
  // Deep nesting stays within the line limit and does not throw.
  const std::string deep =
      "?WATCH={\"a\":" + std::string(2000, '[') + std::string(2000, ']') + "};";
  EXPECT_NO_THROW(parse_request_line(deep));
}

TEST(ClientRequest, TextRoundTrips) {
  WatchReq w;
  w.enable = true;
  w.attitude = true;
  w.rate_hz = 5.0;
  w.device = "left_foot";
  EXPECT_EQ(request_text(w),
            R"(?WATCH={"enable":true,"attitude":true,"rate":5.0,"device":"left_foot"};)");
  const auto back = std::get<WatchReq>(one(request_text(w)));
  EXPECT_EQ(back.enable, true);
  EXPECT_FALSE(back.strides);
  EXPECT_EQ(back.attitude, true);
  EXPECT_EQ(back.rate_hz, 5.0);
  EXPECT_EQ(back.device, "left_foot");

  StridesReq s;
  s.since = 9;
  s.limit = 3;
  EXPECT_EQ(request_text(s), R"(?STRIDES={"since":9,"limit":3};)");
  const auto sb = std::get<StridesReq>(one(request_text(s)));
  EXPECT_EQ(sb.since, 9u);
  EXPECT_EQ(sb.limit, 3u);

  EXPECT_EQ(request_text(VersionReq{}), "?VERSION;");
  EXPECT_EQ(request_text(WatchReq{}), "?WATCH;");
  EXPECT_EQ(request_text(DeviceReq{"x"}), R"(?DEVICE={"device":"x"};)");
  for (const Request& r : {Request{VersionReq{}}, Request{PollReq{}}, Request{DevicesReq{}},
                           Request{StatusReq{}}, Request{DeviceReq{}}})
    EXPECT_EQ(one(request_text(r)).index(), r.index()) << request_text(r);
}

// ---- watch state ----

TEST(ClientWatch, ApplyWatch) {
  const WatchState initial;
  EXPECT_FALSE(initial.enable);
  WatchReq enable;
  enable.enable = true;
  WatchState s = apply_watch(initial, enable);
  EXPECT_TRUE(s.enable);
  EXPECT_TRUE(s.strides);
  EXPECT_TRUE(s.early);  // on unless the client turns it off (1.3)
  EXPECT_FALSE(s.attitude);
  EXPECT_EQ(s.rate_hz, 10.0);
  EXPECT_FALSE(s.device);
  WatchReq no_early;
  no_early.early = false;
  EXPECT_FALSE(apply_watch(s, no_early).early);
  EXPECT_TRUE(apply_watch(apply_watch(s, no_early), enable).strides);
  EXPECT_FALSE(apply_watch(apply_watch(s, no_early), enable).early);  // enabling keeps it

  WatchReq att_only;
  att_only.enable = true;
  att_only.strides = false;
  att_only.attitude = true;
  att_only.rate_hz = 4;
  att_only.device = "r";
  s = apply_watch(s, att_only);
  EXPECT_FALSE(s.strides);
  EXPECT_TRUE(s.attitude);
  EXPECT_EQ(s.rate_hz, 4.0);
  EXPECT_EQ(s.device, "r");

  // Enabling again without "strides" turns strides on; the rest stays.
  s = apply_watch(s, enable);
  EXPECT_TRUE(s.strides);
  EXPECT_TRUE(s.attitude);
  EXPECT_EQ(s.rate_hz, 4.0);
  EXPECT_EQ(s.device, "r");

  // A report-only ?WATCH; changes nothing; "device":"" goes back to all devices.
  const WatchState same = apply_watch(s, WatchReq{});
  EXPECT_EQ(same.enable, s.enable);
  EXPECT_EQ(same.device, s.device);
  WatchReq all;
  all.device = "";
  EXPECT_FALSE(apply_watch(s, all).device);

  WatchReq off;
  off.enable = false;
  const WatchState o = apply_watch(s, off);
  EXPECT_FALSE(o.enable);
  EXPECT_TRUE(o.attitude);
}

// ---- encoders ----

TEST(ClientEncode, VersionWatchErrorDroppedShutdown) {
  EXPECT_EQ(line(version("0.4.0")),
            R"({"class":"VERSION","release":"0.4.0","proto_major":1,"proto_minor":5})"
            "\n");
  WatchState w;
  EXPECT_EQ(
      line(watch(w)),
      R"({"class":"WATCH","enable":false,"strides":true,"early":true,"attitude":false,"rate":10.0})"
      "\n");
  w.device = "left_foot";
  EXPECT_EQ(reparse(watch(w))["device"], "left_foot");
  EXPECT_EQ(line(error("unknown command ?FOO")),
            R"({"class":"ERROR","message":"unknown command ?FOO"})"
            "\n");
  EXPECT_EQ(line(dropped(3, 2, 10)), R"({"class":"DROPPED","lines":3,"att":2,"total":10})"
                                     "\n");
  EXPECT_EQ(line(shutdown("gaitd stopping (SIGTERM)")),
            "{\"class\":\"SHUTDOWN\",\"message\":\"gaitd stopping (SIGTERM)\"}\n");
}

TEST(ClientEncode, StrideFieldsUnitsAndOrder) {
  StrideRecord r;
  r.device = "left_foot";
  r.index = 1234;
  r.session = 5;
  r.time_unix_s = 1797180614.1234;
  r.result = a_stride();
  const Json j = stride(r);
  const std::vector<std::string> keys = keys_of(j);
  const std::vector<std::string> expected = {"class",
                                             "device",
                                             "index",
                                             "session",
                                             "time",
                                             "t_start_s",
                                             "t_heel_off_s",
                                             "t_end_s",
                                             "duration_s",
                                             "stance_s",
                                             "swing_s",
                                             "length_m",
                                             "displacement_m",
                                             "heading_change_deg",
                                             "max_clearance_m",
                                             "speed_mps",
                                             "q_end",
                                             "euler_end_deg",
                                             "position_end_m",
                                             "slerp_correction_deg",
                                             "n_samples",
                                             "samples_lost",
                                             "t_pre_ic_s",
                                             "t_fc_s",
                                             "t_ic_s",
                                             "stride_time_s",
                                             "stance_time_s",
                                             "swing_time_s",
                                             "valid"};
  EXPECT_EQ(keys, expected);

  const nlohmann::json p = reparse(j);
  EXPECT_EQ(p["class"], "STRIDE");
  EXPECT_EQ(p["index"], 1234);  // the record's index, not the estimator's
  EXPECT_EQ(p["session"], 5);
  EXPECT_EQ(p["time"], "2026-12-13T16:50:14.123Z");
  EXPECT_EQ(p["t_heel_off_s"], 10.612346);   // 1 us
  EXPECT_EQ(p["length_m"], 1.1);             // 1 um
  EXPECT_EQ(p["heading_change_deg"], 10.0);  // rad -> deg
  EXPECT_EQ(p["slerp_correction_deg"], 0.5);
  EXPECT_EQ(p["position_end_m"][2], 0.0);
  EXPECT_FALSE(std::signbit(p["position_end_m"][2].get<double>()));  // -0 written as 0
  // q_end is [w, x, y, z]: yaw 90 deg, pitch 20 deg.
  const est::Quaternion q = r.result.attitude_end.q;
  ASSERT_EQ(p["q_end"].size(), 4u);
  EXPECT_NEAR(p["q_end"][0].get<double>(), q.q0, 1e-9);
  EXPECT_NEAR(p["q_end"][1].get<double>(), q.e.x(), 1e-9);
  EXPECT_NEAR(p["q_end"][3].get<double>(), q.e.z(), 1e-9);
  EXPECT_GT(p["q_end"][0].get<double>(), 0.6);
  EXPECT_GT(p["q_end"][3].get<double>(), 0.6);
  EXPECT_NEAR(p["euler_end_deg"][0].get<double>(), 0.0, 1e-4);
  EXPECT_NEAR(p["euler_end_deg"][1].get<double>(), 20.0, 1e-4);
  EXPECT_NEAR(p["euler_end_deg"][2].get<double>(), 90.0, 1e-4);
  EXPECT_EQ(p["n_samples"], 142);
  EXPECT_EQ(p["samples_lost"], 0);  // always there (1.5), an integer
  EXPECT_TRUE(p["samples_lost"].is_number_unsigned());
  // The gait events in seconds, rounded to 1 us like every time.
  EXPECT_EQ(p["t_pre_ic_s"], 9.98);
  EXPECT_EQ(p["t_fc_s"], 10.652346);
  EXPECT_EQ(p["t_ic_s"], 11.3);
  EXPECT_EQ(p["stride_time_s"], 1.32);
  EXPECT_EQ(p["stance_time_s"], 0.672346);
  EXPECT_EQ(p["swing_time_s"], 0.647654);
  EXPECT_EQ(p["valid"], true);
  EXPECT_FALSE(p.contains("reason"));  // left out, not null
  EXPECT_FALSE(p.contains("notes"));   // none
  EXPECT_FALSE(has_null(p));

  r.result.reasons = est::kTooShort | est::kSampleCounterGap;
  const nlohmann::json bad = reparse(stride(r));
  EXPECT_EQ(bad["valid"], false);
  EXPECT_EQ(bad["reason"], "too_short,counter_gap");
}

// A gait event not found (NaN), or a time formed from one, is left out: never null, never a
// number a client could take for a time. The others stay.
TEST(ClientEncode, StrideGaitEventsNotFoundAreLeftOut) {
  StrideRecord r;
  r.device = "left_foot";
  r.index = 3;
  r.result = a_stride();
  const double nan = std::numeric_limits<double>::quiet_NaN();
  r.result.t_fc_s = nan;  // no foot-off found: no stance or swing time either
  r.result.stance_time_s = nan;
  r.result.swing_time_s = nan;
  nlohmann::json p = reparse(stride(r));
  EXPECT_FALSE(has_null(p)) << p.dump();
  EXPECT_FALSE(p.contains("t_fc_s"));
  EXPECT_FALSE(p.contains("stance_time_s"));
  EXPECT_FALSE(p.contains("swing_time_s"));
  EXPECT_EQ(p["t_pre_ic_s"], 9.98);
  EXPECT_EQ(p["t_ic_s"], 11.3);
  EXPECT_EQ(p["stride_time_s"], 1.32);
  EXPECT_EQ(keys_of(stride(r)), (std::vector<std::string>{"class",
                                                          "device",
                                                          "index",
                                                          "session",
                                                          "time",
                                                          "t_start_s",
                                                          "t_heel_off_s",
                                                          "t_end_s",
                                                          "duration_s",
                                                          "stance_s",
                                                          "swing_s",
                                                          "length_m",
                                                          "displacement_m",
                                                          "heading_change_deg",
                                                          "max_clearance_m",
                                                          "speed_mps",
                                                          "q_end",
                                                          "euler_end_deg",
                                                          "position_end_m",
                                                          "slerp_correction_deg",
                                                          "n_samples",
                                                          "samples_lost",
                                                          "t_pre_ic_s",
                                                          "t_ic_s",
                                                          "stride_time_s",
                                                          "valid"}));

  // Infinity (and a value beyond the resolution's range) is not a time either.
  r.result.t_ic_s = INFINITY;
  r.result.stride_time_s = -INFINITY;
  r.result.t_pre_ic_s = 1e305;
  p = reparse(stride(r));
  EXPECT_FALSE(has_null(p)) << p.dump();
  for (const char* k : kEventKeys)
    EXPECT_FALSE(p.contains(k)) << k;

  // A StrideResult as the estimator makes it before it knows the events: none of them.
  r.result = est::StrideResult{};
  const std::vector<std::string> keys = keys_of(stride(r));
  for (const char* k : kEventKeys)
    EXPECT_FALSE(has_key(keys, k)) << k;
  EXPECT_TRUE(has_key(keys, "samples_lost"));
  EXPECT_FALSE(has_null(reparse(stride(r))));
}

// "notes" (1.5): words like "reason"'s, after it, only when there is a note; samples_lost
// counts the samples bridged. A note does not make the stride invalid.
TEST(ClientEncode, StrideNotesAndSamplesLost) {
  StrideRecord r;
  r.device = "left_foot";
  r.result = a_stride();
  r.result.notes = est::kNoteGap;
  r.result.samples_lost = 3;
  nlohmann::json p = reparse(stride(r));
  EXPECT_EQ(p["valid"], true);
  EXPECT_FALSE(p.contains("reason"));
  EXPECT_EQ(p["notes"], "gap");
  EXPECT_EQ(p["samples_lost"], 3);
  std::vector<std::string> keys = keys_of(stride(r));
  ASSERT_GE(keys.size(), 2u);
  EXPECT_EQ(keys[keys.size() - 2], "valid");
  EXPECT_EQ(keys.back(), "notes");

  r.result.reasons = est::kSampleCounterGap;
  keys = keys_of(stride(r));
  ASSERT_GE(keys.size(), 3u);
  EXPECT_EQ(keys[keys.size() - 3], "valid");
  EXPECT_EQ(keys[keys.size() - 2], "reason");
  EXPECT_EQ(keys.back(), "notes");
  p = reparse(stride(r));
  EXPECT_EQ(p["reason"], "counter_gap");
  EXPECT_EQ(p["notes"], "gap");

  // A note bit this version has no word for: no "notes" rather than an empty one.
  r.result.notes = 1u << 7;
  EXPECT_FALSE(reparse(stride(r)).contains("notes"));
  r.result.samples_lost = 4294967295u;
  EXPECT_EQ(reparse(stride(r))["samples_lost"], 4294967295u);
}

TEST(ClientEncode, Early) {
  EarlyRecord r;
  r.device = "left_foot";
  r.index = 1234;
  r.session = 5;
  r.time_unix_s = 1797180614.1234;  // 2026-12-13T16:50:14.123Z
  r.early.index = 7;
  r.early.t_s = 10.9123456;
  r.early.t_start_s = 9.5;
  r.early.t_heel_off_s = 10.0;
  r.early.t_end_s = 10.85;
  r.early.duration_s = 1.35;
  r.early.stance_s = 0.5;
  r.early.swing_s = 0.85;
  r.early.length_m = 1.10000049;
  r.early.displacement_r = {1.1, -0.0000001, 0.01};
  r.early.heading_change_rad = 10.0 * est::kDegToRad;
  r.early.speed_mps = 0.81481;
  r.early.slerp_correction_rad = 0.5 * est::kDegToRad;
  r.early.t_pre_ic_s = 9.48;
  r.early.t_fc_s = 10.0412345678;
  r.early.t_ic_s = 10.83;
  r.early.stride_time_s = 1.35;
  r.early.stance_time_s = 0.5612345678;
  r.early.swing_time_s = 0.7887654322;
  const Json j = early(r);
  const std::vector<std::string> keys = keys_of(j);
  const std::vector<std::string> expected = {"class",
                                             "device",
                                             "index",
                                             "session",
                                             "time",
                                             "t_s",
                                             "t_start_s",
                                             "t_heel_off_s",
                                             "t_end_s",
                                             "duration_s",
                                             "stance_s",
                                             "swing_s",
                                             "length_m",
                                             "displacement_m",
                                             "heading_change_deg",
                                             "speed_mps",
                                             "slerp_correction_deg",
                                             "samples_lost",
                                             "t_pre_ic_s",
                                             "t_fc_s",
                                             "t_ic_s",
                                             "stride_time_s",
                                             "stance_time_s",
                                             "swing_time_s",
                                             "valid"};
  EXPECT_EQ(keys, expected);
  const nlohmann::json p = reparse(j);
  EXPECT_EQ(p["class"], "EARLY");
  EXPECT_EQ(p["index"], 1234);  // the index its STRIDE will have, not the estimator's
  EXPECT_EQ(p["time"], "2026-12-13T16:50:14.123Z");
  EXPECT_EQ(p["t_s"], 10.912346);  // 1 us
  EXPECT_EQ(p["length_m"], 1.1);   // 1 um
  EXPECT_EQ(p["displacement_m"][1], 0.0);
  EXPECT_FALSE(std::signbit(p["displacement_m"][1].get<double>()));
  EXPECT_EQ(p["heading_change_deg"], 10.0);
  EXPECT_EQ(p["slerp_correction_deg"], 0.5);
  EXPECT_EQ(p["valid"], true);
  EXPECT_FALSE(p.contains("reason"));
  EXPECT_FALSE(p.contains("max_clearance_m"));  // an early estimate has none
  EXPECT_EQ(p["samples_lost"], 0);
  EXPECT_EQ(p["t_pre_ic_s"], 9.48);
  EXPECT_EQ(p["t_fc_s"], 10.041235);  // 1 us
  EXPECT_EQ(p["t_ic_s"], 10.83);
  EXPECT_EQ(p["stride_time_s"], 1.35);
  EXPECT_EQ(p["stance_time_s"], 0.561235);
  EXPECT_EQ(p["swing_time_s"], 0.788765);
  EXPECT_FALSE(p.contains("notes"));
  EXPECT_FALSE(has_null(p));
  r.early.reasons = est::kTooShort;
  EXPECT_EQ(reparse(early(r))["valid"], false);
  EXPECT_EQ(reparse(early(r))["reason"], "too_short");

  // So far no IC found after the swing (the foot has just landed): t_ic_s, stride_time_s and
  // swing_time_s left out; a gap bridged so far is noted.
  r.early.reasons = est::kStrideValid;
  r.early.t_ic_s = std::numeric_limits<double>::quiet_NaN();
  r.early.stride_time_s = std::numeric_limits<double>::quiet_NaN();
  r.early.swing_time_s = std::numeric_limits<double>::quiet_NaN();
  r.early.notes = est::kNoteGap;
  r.early.samples_lost = 2;
  const nlohmann::json q = reparse(early(r));
  EXPECT_FALSE(has_null(q)) << q.dump();
  EXPECT_FALSE(q.contains("t_ic_s"));
  EXPECT_FALSE(q.contains("stride_time_s"));
  EXPECT_FALSE(q.contains("swing_time_s"));
  EXPECT_EQ(q["t_fc_s"], 10.041235);
  EXPECT_EQ(q["notes"], "gap");
  EXPECT_EQ(q["samples_lost"], 2);
  EXPECT_EQ(keys_of(early(r)).back(), "notes");
  // Nothing known yet at all.
  r.early = est::EarlyStride{};
  const std::vector<std::string> none = keys_of(early(r));
  for (const char* k : kEventKeys)
    EXPECT_FALSE(has_key(none, k)) << k;
}

TEST(ClientEncode, Att) {
  AttRecord a;
  a.device = "right_foot";
  a.time_unix_s = 0.0005;  // rounds to 1 ms
  a.t_s = 12.3456789;
  a.att.q = est::from_euler(5 * est::kDegToRad, -10 * est::kDegToRad, 170 * est::kDegToRad);
  a.aligned = true;
  const nlohmann::json p = reparse(att(a));
  EXPECT_EQ(p["class"], "ATT");
  EXPECT_EQ(p["device"], "right_foot");
  EXPECT_EQ(p["time"], "1970-01-01T00:00:00.001Z");
  EXPECT_EQ(p["t_s"], 12.345679);
  ASSERT_EQ(p["q"].size(), 4u);
  EXPECT_NEAR(p["q"][0].get<double>(), a.att.q.q0, 1e-9);
  EXPECT_NEAR(p["q"][2].get<double>(), a.att.q.e.y(), 1e-9);
  EXPECT_NEAR(p["roll"].get<double>(), 5.0, 1e-4);
  EXPECT_NEAR(p["pitch"].get<double>(), -10.0, 1e-4);
  EXPECT_NEAR(p["yaw"].get<double>(), 170.0, 1e-4);
  EXPECT_EQ(p["aligned"], true);
  EXPECT_EQ(p["moving"], false);
  EXPECT_FALSE(has_null(p));
}

TEST(ClientEncode, DeviceAndDevicesLeaveOutEmptyFields) {
  DeviceInfo d = a_device();
  nlohmann::json p = reparse(device(d));
  EXPECT_EQ(device(d).begin().key(), "class");
  EXPECT_EQ(p["class"], "DEVICE");
  EXPECT_EQ(p["device"], "left_foot");
  EXPECT_EQ(p["transport"], "can");
  EXPECT_EQ(p["path"], "can0");
  EXPECT_EQ(p["driver"], "native CAN v1 node 0");
  EXPECT_EQ(p["state"], "streaming");
  EXPECT_EQ(p["rate"], 200.0);
  EXPECT_EQ(p["cal_min_c"], 15.0);
  EXPECT_EQ(p["cal_max_c"], 35.0);
  EXPECT_EQ(p["temp_out_of_range"], false);
  EXPECT_EQ(p["frames"], 1000);
  EXPECT_EQ(p["strides"], 12);
  EXPECT_EQ(p["invalid_strides"], 1);
  for (const char* absent : {"detail", "calibration", "temp_c", "ignored_motions"})
    EXPECT_FALSE(p.contains(absent)) << absent;
  EXPECT_FALSE(has_null(p));

  d.detail = "bus-off, reopening";
  d.calibration = "/etc/gaitd/imu42.json";
  d.temp_c = 36.123;
  d.temp_out_of_range_now = true;
  d.state = DeviceState::kReconnecting;
  p = reparse(device(d));
  EXPECT_EQ(p["detail"], "bus-off, reopening");
  EXPECT_EQ(p["calibration"], "/etc/gaitd/imu42.json");
  EXPECT_EQ(p["temp_c"], 36.12);
  EXPECT_EQ(p["temp_out_of_range"], true);
  EXPECT_EQ(p["state"], "reconnecting");

  d.temp_c = std::nan("");  // no value: left out, never null
  d.rate_hz = std::nan("");
  p = reparse(device(d));
  EXPECT_FALSE(p.contains("temp_c"));
  EXPECT_FALSE(p.contains("rate"));

  const nlohmann::json list = reparse(devices({a_device(), d}));
  EXPECT_EQ(list["class"], "DEVICES");
  ASSERT_EQ(list["devices"].size(), 2u);
  EXPECT_EQ(list["devices"][1]["class"], "DEVICE");
  EXPECT_EQ(reparse(devices({}))["devices"], nlohmann::json::array());
}

// Protocol 1.2: where the table comes from, its points, the file's ranges and the warning.
TEST(ClientEncode, DeviceCalibrationFields) {
  DeviceInfo d = a_device();
  nlohmann::json p = reparse(device(d));
  EXPECT_EQ(p["cal_points"], 1);
  for (const char* absent :
       {"cal_source", "cal_gyro_range_dps", "cal_accel_range_g", "cal_warning"})
    EXPECT_FALSE(p.contains(absent)) << absent;

  d.calibration = "/etc/gaitd/imu42.json";
  d.cal_source = "file";
  d.cal_points = 3;
  d.cal_gyro_range_dps = 2000;
  d.cal_accel_range_g = 1.0 / 3.0;
  d.temp_c = 36.5;
  d.temp_out_of_range_now = true;
  d.cal_warning = calibration_warning(d);
  const Json j = device(d);
  p = reparse(j);
  EXPECT_EQ(p["cal_source"], "file");
  EXPECT_EQ(p["cal_points"], 3);
  EXPECT_EQ(p["cal_gyro_range_dps"], 2000.0);
  EXPECT_EQ(p["cal_accel_range_g"], 0.333);
  EXPECT_EQ(p["cal_warning"],
            "temperature above the calibration table (15.0 to 35.0 °C): calibrated at its high "
            "end, strides invalid");
  EXPECT_FALSE(has_null(p));
  // The order: the calibration fields together, the warning after temp_out_of_range.
  std::vector<std::string> keys;
  for (const auto& [k, v] : j.items())
    keys.push_back(k);
  const auto at = [&](const char* k) {
    return std::find(keys.begin(), keys.end(), k) - keys.begin();
  };
  EXPECT_EQ(at("cal_source"), at("calibration") + 1);
  EXPECT_EQ(at("cal_warning"), at("temp_out_of_range") + 1);
  EXPECT_LT(at("cal_warning"), at("aligned"));

  // STATUS carries the file, the source and the warning too.
  StatusInfo s;
  s.devices = {d};
  const auto e = reparse(status(s))["devices"][0];
  EXPECT_EQ(e["calibration"], "/etc/gaitd/imu42.json");
  EXPECT_EQ(e["cal_source"], "file");
  EXPECT_EQ(e["cal_warning"], p["cal_warning"]);
  EXPECT_EQ(e["cal_points"], 3);
  EXPECT_EQ(e["cal_gyro_range_dps"], 2000.0);
  EXPECT_EQ(e["cal_accel_range_g"], 0.333);
  EXPECT_EQ(e["temp_out_of_range_now"], true);
  s.devices = {a_device()};
  const auto plain = reparse(status(s))["devices"][0];
  for (const char* absent :
       {"calibration", "cal_source", "cal_warning", "cal_gyro_range_dps", "cal_accel_range_g"})
    EXPECT_FALSE(plain.contains(absent)) << absent;
  EXPECT_EQ(plain["cal_points"], 1);
}

// Protocol 1.5: the notice, in DEVICE right after "aligned" and in STATUS, left out when none.
TEST(ClientEncode, DeviceNotice) {
  DeviceInfo d = a_device();
  EXPECT_FALSE(reparse(device(d)).contains("notice"));
  StatusInfo s;
  s.devices = {d};
  EXPECT_FALSE(reparse(status(s))["devices"][0].contains("notice"));

  d.notice = "no foot-flat found for 10 s of motion: strides cannot be measured";
  const Json j = device(d);
  EXPECT_EQ(reparse(j)["notice"], d.notice);
  std::vector<std::string> keys;
  for (const auto& [k, v] : j.items())
    keys.push_back(k);
  const auto at = [&](const char* k) {
    return std::find(keys.begin(), keys.end(), k) - keys.begin();
  };
  EXPECT_EQ(at("notice"), at("aligned") + 1);
  s.devices = {d};
  EXPECT_EQ(reparse(status(s))["devices"][0]["notice"], d.notice);
  EXPECT_FALSE(has_null(reparse(j)));
}

TEST(ClientEncode, CalibrationWarningWords) {
  DeviceInfo d = a_device();
  d.cal_min_c = -5.5;
  d.cal_max_c = 37.25;
  EXPECT_EQ(calibration_warning(d), "");
  d.temp_c = -10;
  d.temp_out_of_range_now = true;
  EXPECT_EQ(calibration_warning(d),
            "temperature below the calibration table (-5.5 to 37.25 °C): calibrated at its low "
            "end, strides invalid");
  d.temp_c = 40;  // only the state counts, not the temperature itself
  const std::string above = calibration_warning(d);
  d.temp_c = 45;
  EXPECT_EQ(calibration_warning(d), above);
  EXPECT_NE(above.find("temperature above"), std::string::npos);
  d.temp_out_of_range_now = false;
  d.temp_unknown_now = true;
  EXPECT_EQ(calibration_warning(d),
            "no temperature from the sensor: the calibration table (-5.5 to 37.25 °C) used at "
            "25 °C, strides invalid");
}

TEST(ClientEncode, DeviceStateNames) {
  EXPECT_EQ(to_string(DeviceState::kStreaming), "streaming");
  EXPECT_EQ(to_string(DeviceState::kStale), "stale");
  EXPECT_EQ(to_string(DeviceState::kReconnecting), "reconnecting");
  EXPECT_EQ(to_string(DeviceState::kEnded), "ended");
}

TEST(ClientEncode, Status) {
  StatusInfo s;
  s.release = "0.4.0";
  s.time_unix_s = 1797180614.5;
  s.uptime_s = 3600.00049;
  s.clients = 2;
  s.session = 17;
  s.store = "/var/lib/gaitd/strides.db";
  s.strides_stored = 9000;
  DeviceInfo d = a_device();
  d.temp_c = 24.5;
  s.devices = {d};
  const nlohmann::json p = reparse(status(s));
  EXPECT_EQ(p["class"], "STATUS");
  EXPECT_EQ(p["release"], "0.4.0");
  EXPECT_EQ(p["time"], "2026-12-13T16:50:14.500Z");
  EXPECT_EQ(p["uptime_s"], 3600.0);
  EXPECT_EQ(p["clients"], 2);
  EXPECT_EQ(p["session"], 17);
  EXPECT_EQ(p["store"], "/var/lib/gaitd/strides.db");
  EXPECT_EQ(p["strides_stored"], 9000);
  ASSERT_EQ(p["devices"].size(), 1u);
  const auto& e = p["devices"][0];
  EXPECT_EQ(e["device"], "left_foot");
  EXPECT_EQ(e["state"], "streaming");
  for (const char* k : {"frames", "samples", "decode_errors", "drops", "bus_errors", "counter_gaps",
                        "reopens", "strides", "invalid_strides", "saturated", "non_finite",
                        "implausible", "time_backwards", "time_jumps", "temp_out_of_range",
                        "temp_unknown", "missing_channel", "too_long", "ignored_motions"})
    EXPECT_TRUE(e[k].is_number_unsigned()) << k;
  EXPECT_EQ(e["ignored_motions"], 3);
  EXPECT_EQ(e["temp_c"], 24.5);
  EXPECT_EQ(e["cal_min_c"], 15.0);
  EXPECT_EQ(e["temp_out_of_range_now"], false);
  EXPECT_FALSE(e.contains("transport"));  // STATUS entries are the health view only

  s.store.clear();
  EXPECT_FALSE(reparse(status(s)).contains("store"));
}

TEST(ClientEncode, PollAndStridesReply) {
  StrideRecord r;
  r.device = "left_foot";
  r.result = a_stride();
  AttRecord a;
  a.device = "left_foot";
  const nlohmann::json p = reparse(poll(1797180614.0, 1, {stride(r)}, {att(a)}));
  EXPECT_EQ(p["class"], "POLL");
  EXPECT_EQ(p["time"], "2026-12-13T16:50:14.000Z");
  EXPECT_EQ(p["active"], 1);
  ASSERT_EQ(p["strides"].size(), 1u);
  EXPECT_EQ(p["strides"][0]["class"], "STRIDE");
  ASSERT_EQ(p["att"].size(), 1u);
  EXPECT_EQ(p["att"][0]["class"], "ATT");
  const nlohmann::json empty = reparse(poll(0, 0, {}, {}));
  EXPECT_EQ(empty["strides"], nlohmann::json::array());
  EXPECT_EQ(empty["att"], nlohmann::json::array());

  StridesReq q;
  q.since = 10;
  q.limit = 2;
  const nlohmann::json sr = reparse(strides_reply(q, {stride(r), stride(r)}, true));
  EXPECT_EQ(sr["class"], "STRIDES");
  EXPECT_FALSE(sr.contains("device"));
  EXPECT_EQ(sr["since"], 10);
  EXPECT_EQ(sr["limit"], 2);
  EXPECT_EQ(sr["strides"].size(), 2u);
  EXPECT_EQ(sr["more"], true);
  q.device = "left_foot";
  EXPECT_EQ(reparse(strides_reply(q, {}, false))["device"], "left_foot");
}

TEST(ClientEncode, LineReplacesInvalidUtf8) {
  const std::string l = line(error("bad \xff byte"));
  const nlohmann::json p = nlohmann::json::parse(l);
  EXPECT_EQ(p["message"], "bad \xEF\xBF\xBD byte");
}

TEST(ClientTime, IsoTime) {
  EXPECT_EQ(iso_time(0), "1970-01-01T00:00:00.000Z");
  EXPECT_EQ(iso_time(1797180614.123), "2026-12-13T16:50:14.123Z");
  EXPECT_EQ(iso_time(951782400.9996), "2000-02-29T00:00:01.000Z");  // leap day, rounding up
  EXPECT_EQ(iso_time(1709251199.0), "2024-02-29T23:59:59.000Z");
  EXPECT_EQ(iso_time(-5), "1970-01-01T00:00:00.000Z");
  EXPECT_EQ(iso_time(std::nan("")), "1970-01-01T00:00:00.000Z");
  EXPECT_EQ(iso_time(1e300), "9999-12-31T23:59:59.999Z");
  EXPECT_NEAR(parse_iso_time("2026-12-13T16:50:14.123Z").value_or(0), 1797180614.123, 1e-6);
  EXPECT_EQ(parse_iso_time("1970-01-01T00:00:00Z").value_or(-1), 0.0);
  EXPECT_FALSE(parse_iso_time("2026-12-13 16:50:14.123Z"));
  EXPECT_FALSE(parse_iso_time("2026-12-13T16:50:14.Z"));
  EXPECT_FALSE(parse_iso_time("2026-13-13T16:50:14Z"));
  EXPECT_FALSE(parse_iso_time("2026-12-13T16:50:14"));
  for (double t = 0; t < 4e9; t += 12345678.901)
    EXPECT_NEAR(parse_iso_time(iso_time(t)).value_or(-1), t, 0.0005 + 1e-6) << t;
}

}  // namespace
}  // namespace gaitd::proto::client
