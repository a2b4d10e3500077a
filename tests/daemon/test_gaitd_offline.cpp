// gaitd-offline as a process: the simulated walk, replay of a written recording, the unit
// flags, candump logs of gaitd-sim (native nodes, an Xsens mapping), and the exit code and
// message for bad input.
#include <gmock/gmock.h>
#include <gtest/gtest.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <sstream>
#include <string>
#include <vector>

#include "gaitd/estimator/simulation.hpp"
#include "offline_tool_test.hpp"
#include "test_recordings.hpp"
#include "tool_test.hpp"

namespace {

namespace fs = std::filesystem;
using ::testing::HasSubstr;
using ::testing::Not;
using ::testing::StartsWith;

using Result = gaitd::test::ToolResult;
using gaitd::test::lines_of;
using gaitd::test::slurp;

class GaitdOffline : public gaitd::test::OfflineToolTest {
 protected:
  GaitdOffline() : OfflineToolTest("gaitd_offline") {}
};

std::vector<nlohmann::json> strides_of(const std::string& jsonl) {
  std::vector<nlohmann::json> out;
  for (const std::string& l : lines_of(jsonl))
    out.push_back(nlohmann::json::parse(l));
  return out;
}

void expect_paper_walk(const std::vector<nlohmann::json>& strides) {
  EXPECT_GE(strides.size(), 21u);
  EXPECT_LE(strides.size(), 23u);
  for (const auto& s : strides) {
    EXPECT_TRUE(s["valid"].get<bool>()) << s.dump();
    EXPECT_NEAR(s["length_m"].get<double>(), 1.10, 0.01) << s.dump();
  }
}

TEST_F(GaitdOffline, SimulatedNoiselessWalk) {
  const Result r = run("--simulate");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  expect_paper_walk(strides_of(r.out));
  EXPECT_THAT(r.err, HasSubstr("RMSE_theta"));
  EXPECT_THAT(r.err, HasSubstr("RMSE_d"));
  EXPECT_EQ(lines_of(r.err).size(), 1u) << r.err;
}

TEST_F(GaitdOffline, WrittenRecordingReplaysExactly) {
  // A noisy walk at a temperature between the points of a temperature-indexed table.
  const Result direct =
      run("--simulate --sim-quality high --seed 7 --sim-temp 28 --sim-duration 12 "
          "--sim-calibration-temps 15,20,25,30,35 --trajectory " +
          quoted(file("traj_direct.csv")) + " --sim-write-sensor " + quoted(file("sensor.csv")) +
          " --sim-write-calibration " + quoted(file("cal.json")) + " --sim-write-truth " +
          quoted(file("truth.csv")));
  ASSERT_EQ(direct.exit_code, 0) << direct.err;
  ASSERT_FALSE(direct.out.empty());
  const Result replay =
      run("--input " + quoted(file("sensor.csv")) + " --calibration " + quoted(file("cal.json")) +
          " --trajectory " + quoted(file("traj_replay.csv")));
  ASSERT_EQ(replay.exit_code, 0) << replay.err;
  EXPECT_EQ(replay.out, direct.out);
  EXPECT_EQ(slurp(file("traj_replay.csv")), slurp(file("traj_direct.csv")));
  EXPECT_THAT(replay.err, HasSubstr("at 200 Hz (1/median time step)"));

  // The same through stdin.
  const Result piped =
      run("--input - --calibration " + quoted(file("cal.json")), file("sensor.csv"));
  ASSERT_EQ(piped.exit_code, 0) << piped.err;
  EXPECT_EQ(piped.out, direct.out);

  // The side files: the truth has one row per sensor sample, the trajectory too.
  const auto sensor = lines_of(slurp(file("sensor.csv")));
  const auto truth = lines_of(slurp(file("truth.csv")));
  const auto traj = lines_of(slurp(file("traj_direct.csv")));
  ASSERT_EQ(truth.size(), sensor.size());
  EXPECT_EQ(sensor[2], "time_s,gyro_x,gyro_y,gyro_z,acc_x,acc_y,acc_z,temp_c,counter");
  EXPECT_EQ(truth[2], "time_s,qw,qx,qy,qz,px,py,pz,phase");
  EXPECT_EQ(traj[0], "time_s,qw,qx,qy,qz,px,py,pz");
  EXPECT_EQ(traj.size(), sensor.size() - 2);  // no comment lines
}

// A live input (a pipe): each stride is written as soon as it is made, not when the output's
// buffer fills or the input ends. A file input's strides are the same lines.
TEST_F(GaitdOffline, LiveInputWritesEachStrideAsItIsMade) {
  const Result direct =
      run("--simulate --sim-quality high --seed 7 --sim-duration 12 "
          "--sim-write-sensor " +
          quoted(file("sensor.csv")) + " --sim-write-calibration " + quoted(file("cal.json")));
  ASSERT_EQ(direct.exit_code, 0) << direct.err;
  const auto sensor = lines_of(slurp(file("sensor.csv")));
  ASSERT_GT(sensor.size(), 2000u);

  int in[2];
  ASSERT_EQ(::pipe(in), 0);
  const fs::path out = file("live.jsonl");
  const pid_t pid = ::fork();
  ASSERT_GE(pid, 0);
  if (pid == 0) {
    ::dup2(in[0], STDIN_FILENO);
    ::close(in[0]);
    ::close(in[1]);
    const std::string cal = file("cal.json").string(), o = out.string();
    // --rate: no read-ahead of 2048 samples (10 s) to estimate it.
    ::execl(GAITD_OFFLINE_EXE, GAITD_OFFLINE_EXE, "--input", "-", "--rate", "200", "--calibration",
            cal.c_str(), "--strides", o.c_str(), static_cast<char*>(nullptr));
    ::_exit(127);
  }
  ::close(in[0]);
  // The first half of the walk (about 6 s, a few strides: far less than a write block).
  std::string half;
  for (std::size_t i = 0; i < sensor.size() / 2; ++i)
    half += sensor[i] + "\n";
  ASSERT_EQ(::write(in[1], half.data(), half.size()), static_cast<ssize_t>(half.size()));
  std::vector<std::string> early_lines;
  for (int i = 0; i < 200 && early_lines.empty(); ++i) {  // up to 20 s
    ::usleep(100'000);
    std::string text = slurp(out);
    text.erase(text.find_last_of('\n') + 1);  // a line still being written is not read
    early_lines = lines_of(text);
  }
  std::string rest;
  for (std::size_t i = sensor.size() / 2; i < sensor.size(); ++i)
    rest += sensor[i] + "\n";
  ASSERT_EQ(::write(in[1], rest.data(), rest.size()), static_cast<ssize_t>(rest.size()));
  ::close(in[1]);
  int status = 0;
  ASSERT_EQ(::waitpid(pid, &status, 0), pid);
  ASSERT_TRUE(WIFEXITED(status) && WEXITSTATUS(status) == 0) << status;

  ASSERT_FALSE(early_lines.empty()) << "no stride was written while the input was open";
  const auto all = lines_of(slurp(out));
  EXPECT_LT(early_lines.size(), all.size());
  for (std::size_t i = 0; i < early_lines.size(); ++i)
    EXPECT_EQ(early_lines[i], all[i]);
  EXPECT_EQ(slurp(out), direct.out);
}

// A noiseless walk written in physical units, as a lab's CSV export would be.
void write_physical_csv(const fs::path& path, bool deg_and_g) {
  const double kg = 9.81;
  const gaitd::est::sim::Trajectory traj;
  std::ofstream out(path);
  out << "# simulated walk in " << (deg_and_g ? "deg/s and g" : "rad/s and m/s2") << "\n";
  out << "acc_x,acc_y,acc_z,gyro_x,gyro_y,gyro_z,time_s\n";
  out.precision(17);
  for (const auto& s : traj.samples()) {
    const Eigen::Vector3d w =
        deg_and_g ? Eigen::Vector3d(s.omega_b / gaitd::est::sim::kDeg) : s.omega_b;
    const Eigen::Vector3d f = deg_and_g ? Eigen::Vector3d(s.f_b / kg) : s.f_b;
    out << f.x() << ',' << f.y() << ',' << f.z() << ',' << w.x() << ',' << w.y() << ',' << w.z()
        << ',' << s.t_s << '\n';
  }
}

TEST_F(GaitdOffline, UnitFlags) {
  write_physical_csv(file("dg.csv"), true);
  const Result r = run("--input " + quoted(file("dg.csv")) + " --gyro-unit deg/s --accel-unit g");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  expect_paper_walk(strides_of(r.out));

  write_physical_csv(file("si.csv"), false);
  const Result si = run("--input " + quoted(file("si.csv")) + " --gyro-unit rad/s --rate 200");
  ASSERT_EQ(si.exit_code, 0) << si.err;
  expect_paper_walk(strides_of(si.out));
  EXPECT_THAT(si.err, HasSubstr("(--rate)"));
}

using gaitd::test::spinning_csv;

// Issue 26: a recording that moves but shows no foot-flat says so in words, on a line of its
// own before the summary line (which stays the last); a still one says why it has no stride,
// and a walk has no such line (SimulatedNoiselessWalk: one line).
TEST_F(GaitdOffline, SaysSoWhenARecordingShowsNoFootFlat) {
  const std::string units = " --gyro-unit rad/s";
  Result r = run("--input " + quoted(write("spin.csv", spinning_csv(0, 14.5, 0))) + units);
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_TRUE(r.out.empty()) << r.out;
  std::vector<std::string> err = lines_of(r.err);
  ASSERT_EQ(err.size(), 2u) << r.err;
  EXPECT_EQ(err[0],
            "gaitd-offline: note: no foot-flat found in the whole recording (2900 samples, about "
            "14.5 s): the detector cannot see this unit's foot-flats (see docs/estimator.md, 'The "
            "adaptive foot-flat threshold'); no stride could be measured");
  EXPECT_THAT(err[1], StartsWith("gaitd-offline: " + file("spin.csv").string() +
                                 ": 0 strides, 0 valid, from 2900 samples at 200 Hz"));

  // Still for 2 s, then turning to the end: one too_long stride, and the last 13 s (from its
  // heel-off) without a foot-flat.
  r = run("--input " + quoted(write("late.csv", spinning_csv(2, 13, 0))) + units);
  ASSERT_EQ(r.exit_code, 0) << r.err;
  err = lines_of(r.err);
  ASSERT_EQ(err.size(), 2u) << r.err;
  EXPECT_THAT(err[0], StartsWith("gaitd-offline: note: no foot-flat found in the last 13"));
  EXPECT_THAT(err[0], HasSubstr(" s to its end) while the unit moved: the detector cannot see this "
                                "unit's foot-flats (see docs/estimator.md, 'The adaptive "
                                "foot-flat threshold'); strides cannot be measured there"));
  EXPECT_THAT(err[1], HasSubstr(": 1 strides, 0 valid, from 3000 samples"));
  EXPECT_THAT(err[1], HasSubstr("too_long=1"));
  ASSERT_EQ(strides_of(r.out).size(), 1u);
  EXPECT_EQ(strides_of(r.out)[0]["reason"], "too_long");

  // The same with a foot-flat at the end: nothing to say; and turning for less than 10 s
  // after the last foot-flat neither.
  for (const std::string& csv : {spinning_csv(2, 13, 1), spinning_csv(2, 7, 0)}) {
    r = run("--input " + quoted(write("ok.csv", csv)) + units);
    ASSERT_EQ(r.exit_code, 0) << r.err;
    EXPECT_EQ(lines_of(r.err).size(), 1u) << r.err;
    EXPECT_THAT(r.err, Not(HasSubstr("note:")));
  }

  // Lying still: one foot-flat, no motion, no stride, and the words say so.
  r = run("--input " + quoted(write("still.csv", spinning_csv(20, 0, 0))) + units);
  ASSERT_EQ(r.exit_code, 0) << r.err;
  err = lines_of(r.err);
  ASSERT_EQ(err.size(), 2u) << r.err;
  EXPECT_EQ(err[0],
            "gaitd-offline: note: no strides: one foot-flat found, but no motion from one to the "
            "next (the unit kept still, its motions were too short or shuffles, or the recording "
            "ended in a motion)");
  EXPECT_THAT(err[1], HasSubstr(": 0 strides, 0 valid, from 4000 samples"));
}

TEST_F(GaitdOffline, BadInputNamesFileAndLine) {
  const std::string header = "time_s,gyro_x,gyro_y,gyro_z,acc_x,acc_y,acc_z\n";
  const fs::path bad =
      write("bad.csv", header + "0,0,0,0,0,0,9.81\n# c\n0.005,0,zero,0,0,0,9.81\n");
  Result r = run("--input " + quoted(bad));
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_EQ(r.err, "gaitd-offline: error: " + bad.string() +
                       ":4: column gyro_y: 'zero' is not a number\n");
  EXPECT_TRUE(r.out.empty());

  const fs::path nan_time = write("nan.csv", header + "0.01,0,0,0,0,0,9.81\nnan,0,0,0,0,0,9.81\n");
  r = run("--input " + quoted(nan_time));
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_THAT(r.err, HasSubstr(nan_time.string() + ":3: column time_s: 'nan' is not a finite"));

  r = run("--input " + quoted(write("cols.csv", "time_s,gyro_x,gyro_y,acc_x,acc_y,acc_z\n")));
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_THAT(r.err, HasSubstr("cols.csv:1: missing column in the header: gyro_z"));

  r = run("--input " + quoted(write("empty.csv", "")));
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_THAT(r.err, HasSubstr("empty.csv: empty file"));

  r = run("--input " + quoted(file("nonexistent.csv")));
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_THAT(r.err, HasSubstr("nonexistent.csv: cannot open the input file"));

  r = run("--input " + quoted(write("one.csv", header + "0,0,0,0,0,0,9.81\n")));
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_THAT(r.err, HasSubstr("cannot estimate the sample rate"));
}

TEST_F(GaitdOffline, BadCalibrationNamesFileAndLine) {
  const fs::path csv = write("ok.csv", "time_s,gyro_x,gyro_y,gyro_z,acc_x,acc_y,acc_z\n");
  const fs::path cal =
      write("cal.json",
            "{\n  \"format\": \"gaitd-calibration\",\n  \"version\": 1\n  \"points\": []\n}\n");
  Result r = run("--input " + quoted(csv) + " --calibration " + quoted(cal));
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_THAT(r.err, StartsWith("gaitd-offline: error: " + cal.string() + ":4: JSON syntax error"));
  EXPECT_EQ(lines_of(r.err).size(), 1u);

  const fs::path cal2 =
      write("cal2.json", R"({"format": "gaitd-calibration", "version": 1, "points": [
      {"temp_c": 25, "gyro": {"scale": [1, 1], "bias": [0, 0, 0]}, "accel": {"scale": [1, 1, 1], "bias": [0, 0, 0]}}]})");
  r = run("--input " + quoted(csv) + " --calibration " + quoted(cal2));
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_THAT(r.err,
              HasSubstr("cal2.json: points[0].gyro.scale: expected 3 numbers or a 3×3 array"));
}

TEST_F(GaitdOffline, UsageErrors) {
  const fs::path csv = write("ok.csv", "time_s,gyro_x,gyro_y,gyro_z,acc_x,acc_y,acc_z\n");
  const fs::path cal = write("c.json", "{}");
  const std::vector<std::pair<std::string, std::string>> cases = {
      {"", "give --input FILE"},
      {"--input " + quoted(csv) + " --calibration " + quoted(cal) + " --gyro-unit deg/s",
       "--gyro-unit cannot be used with --calibration"},
      {"--input " + quoted(csv) + " --calibration " + quoted(cal) + " --accel-unit g",
       "--accel-unit cannot be used with --calibration"},
      {"--simulate --input " + quoted(csv), "--input cannot be used with --simulate"},
      {"--simulate --rate 100", "--rate cannot be used with --simulate"},
      {"--input " + quoted(csv) + " --sim-rate 100", "--sim-rate needs --simulate"},
      {"--input " + quoted(csv) + " --gyro-unit furlong/s", "--gyro-unit"},
      {"--simulate --cycles 3", "--cycles"},
      {"--simulate --min-swing 3",
       "estimator settings: --max-swing must be a number greater "
       "than --min-swing"},
      {"--simulate --early-still 5",
       "estimator settings: --early-still must be 0 (none) or in [--min-still, 1] s"},
      {"--simulate --max-gap 0.001",
       "estimator settings: --max-gap is shorter than one sample "
       "period at rate_hz"},
      {"--simulate --sim-calibration-temps 25,25", "--sim-calibration-temps"},
      {"--simulate --strides - --trajectory -", "only one output can go to stdout"},
      {"--simulate --no-such-option", "no-such-option"},
      {"--input " + quoted(csv) + " --candump " + quoted(csv) + " --node 1",
       "--input and --candump cannot be used together"},
      {"--simulate --candump " + quoted(csv), "--candump cannot be used with --simulate"},
      {"--candump " + quoted(csv), "--candump needs --node N"},
      {"--candump " + quoted(csv) + " --node 1", "--node needs --calibration FILE"},
      {"--candump " + quoted(csv) + " --node 1 --mapping m.toml --calibration " + quoted(cal),
       "--node and --mapping cannot be used together"},
      {"--candump " + quoted(csv) + " --node 16 --calibration " + quoted(cal), "--node"},
      {"--candump " + quoted(csv) + " --mapping m.toml --gyro-unit rad/s",
       "--gyro-unit cannot be used with --candump"},
      {"--input " + quoted(csv) + " --node 1", "--node needs --candump"},
      {"--candump - --node 1 --calibration " + quoted(cal), "--candump needs a file"},
  };
  expect_refused(cases);
}

TEST_F(GaitdOffline, HelpExplainsTheOptions) {
  const Result r = run("--help");
  EXPECT_EQ(r.exit_code, 0);
  for (const char* word : {"--input",
                           "--candump",
                           "--node",
                           "--mapping",
                           "--gyro-unit",
                           "--accel-unit",
                           "--rate",
                           "--calibration",
                           "--strides",
                           "--trajectory",
                           "--detector",
                           "--cycles",
                           "--no-slerp",
                           "--end-reference",
                           "--gravity",
                           "--max-swing",
                           "--simulate",
                           "--sim-duration",
                           "--sim-rate",
                           "--sim-temp",
                           "--sim-quality",
                           "--seed",
                           "--sim-heading-change",
                           "--sim-calibration-temps",
                           "--sim-write-sensor",
                           "--sim-write-truth",
                           "--sim-write-calibration",
                           "deg/s",
                           "[default: "}) {
    EXPECT_THAT(r.out, HasSubstr(word));
  }
}

// Runs gaitd-sim (args: a shell word list) in dir; true when it succeeded.
bool run_sim(const fs::path& dir, const std::string& args) {
  const std::string cmd = "cd '" + dir.string() + "' && '" + GAITD_SIM_EXE + "' " + args +
                          " >sim-out.txt 2>sim-err.txt";
  return std::system(cmd.c_str()) == 0;
}

// Two feet on one bus (gaitd's native protocol) in a candump log: the right foot's node
// analysed from the log gives the strides of the simulator's own record of its samples.
TEST_F(GaitdOffline, CandumpNativeNodeGivesTheRecordedStrides) {
  ASSERT_TRUE(run_sim(dir_,
                      "--speed 0 --candump walk.log --sensor left_foot:0 --sensor "
                      "right_foot:1:0.66 --sensor-csv walk.csv --calibration-out cal.json"));
  const std::string cal = quoted(file("cal-right_foot.json"));
  const Result can = run("--candump " + quoted(file("walk.log")) + " --node 1 --calibration " +
                         cal + " --trajectory " + quoted(file("traj.csv")));
  ASSERT_EQ(can.exit_code, 0) << can.err;
  const Result csv = run("--input " + quoted(file("walk-right_foot.csv")) + " --calibration " +
                         cal + " --trajectory " + quoted(file("traj-csv.csv")));
  ASSERT_EQ(csv.exit_code, 0) << csv.err;
  const auto a = strides_of(can.out);
  const auto b = strides_of(csv.out);
  ASSERT_GE(a.size(), 21u);  // the 30 s walk
  ASSERT_EQ(a.size(), b.size());
  for (std::size_t i = 0; i < a.size(); ++i) {
    EXPECT_TRUE(a[i]["valid"].get<bool>()) << a[i].dump();
    // The right foot's, not the left's (0.66 s later in its cycle).
    EXPECT_NEAR(a[i]["t_start_s"].get<double>(), b[i]["t_start_s"].get<double>(), 1e-3);
    // Measured: identical (the same JSON lines; the log's 1 µs stamps of k/200 s times give
    // the SampleClock the CSV's times back exactly). 1 mm leaves room for a clock filter.
    EXPECT_NEAR(a[i]["length_m"].get<double>(), b[i]["length_m"].get<double>(), 0.001) << i;
  }
  EXPECT_THAT(can.err, HasSubstr("(node 1): " + std::to_string(a.size()) + " strides, " +
                                 std::to_string(a.size()) + " valid, from 6001 samples ("));
  EXPECT_THAT(can.err, HasSubstr(" frames, 0 decode errors) at 200 Hz (the node's status frames)"));
  EXPECT_EQ(lines_of(can.err).size(), 1u) << can.err;
  EXPECT_EQ(lines_of(slurp(file("traj.csv"))).size(), lines_of(slurp(file("traj-csv.csv"))).size());

  // A node that is not on the bus: no strides, and a note saying which nodes are.
  const Result none =
      run("--candump " + quoted(file("walk.log")) + " --node 5 --calibration " + cal);
  ASSERT_EQ(none.exit_code, 0) << none.err;
  EXPECT_TRUE(none.out.empty());
  EXPECT_THAT(none.err, HasSubstr("note: " + file("walk.log").string() +
                                  ": node 5: no samples in the log (native nodes in it: 0, 1)"));
  EXPECT_THAT(none.err, HasSubstr("(node 5): 0 strides, 0 valid, from 0 samples"));
}

TEST_F(GaitdOffline, CandumpBadLogNamesFileAndLine) {
  ASSERT_TRUE(
      run_sim(dir_, "--speed 0 --duration 2 --candump walk.log --calibration-out cal.json"));
  const auto log = lines_of(slurp(file("walk.log")));
  ASSERT_GT(log.size(), 500u);
  std::string text;
  for (std::size_t i = 0; i < log.size(); ++i)
    text += (i == 400 ? "(1.0) vcan0 1G0#00" : log[i]) + "\n";
  const fs::path bad = write("bad.log", text);
  const std::string cal = " --calibration " + quoted(file("cal.json"));
  Result r = run("--candump " + quoted(bad) + " --node 0" + cal);
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_EQ(r.err, "gaitd-offline: error: " + bad.string() + ":401: bad CAN id \"1G0\"\n");

  r = run("--candump " + quoted(file("nonexistent.log")) + " --node 0" + cal);
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_THAT(r.err, HasSubstr("nonexistent.log: cannot open the file for reading"));
  EXPECT_EQ(lines_of(r.err).size(), 1u);

  // A mapping whose samples are counts needs a calibration, like --node.
  const std::string native_map =
      quoted(fs::path(GAITD_SOURCE_DIR) / "proto" / "can" / "native-v1-node0.toml");
  r = run("--candump " + quoted(file("walk.log")) + " --mapping " + native_map);
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_THAT(r.err, HasSubstr("the mapping gives raw counts: give --calibration FILE"));
  r = run("--candump " + quoted(file("walk.log")) + " --mapping " + native_map + cal);
  EXPECT_EQ(r.exit_code, 0) << r.err;
  EXPECT_THAT(r.err, HasSubstr("from 401 samples"));
}

// The Xsens MTi-600 CAN format through the shipped mapping: SI samples (no calibration),
// times from the sensor's SampleTimeFine.
TEST_F(GaitdOffline, CandumpXsensMapping) {
  ASSERT_TRUE(run_sim(dir_,
                      "--speed 0 --can-protocol xsens --candump x.log --sensor-csv x.csv "
                      "--calibration-out cal.json"));
  const Result can =
      run("--candump " + quoted(file("x.log")) + " --mapping " +
          quoted(fs::path(GAITD_SOURCE_DIR) / "proto" / "can" / "xsens-mti600.toml"));
  ASSERT_EQ(can.exit_code, 0) << can.err;
  const Result csv =
      run("--input " + quoted(file("x.csv")) + " --calibration " + quoted(file("cal.json")));
  ASSERT_EQ(csv.exit_code, 0) << csv.err;
  const auto a = strides_of(can.out);
  const auto b = strides_of(csv.out);
  ASSERT_GE(a.size(), 21u);
  ASSERT_EQ(a.size(), b.size());
  for (std::size_t i = 0; i < a.size(); ++i) {
    EXPECT_TRUE(a[i]["valid"].get<bool>()) << a[i].dump();
    // Measured: 0.025 mm at most (Xsens carries 2^-8 m/s2 and 2^-9 rad/s).
    EXPECT_NEAR(a[i]["length_m"].get<double>(), b[i]["length_m"].get<double>(), 0.002) << i;
  }
  EXPECT_THAT(can.err, HasSubstr("from 6001 samples ("));
  EXPECT_THAT(can.err, HasSubstr("0 decode errors) at 200 Hz (1/median time step)"));
}

// Wrong but well-formed sensor data, end to end: a recorded walk (candump log of gaitd's
// native CAN frames, or the offline CSV) with one fault put in the middle of one stride's
// swing. Each fault is counted and makes that stride invalid with its reason; every other
// stride stays as it was, and nothing crashes. (The estimator's own tests cover each flag
// in isolation; these go through the decoder, the sample clock and the calibration too.)
class BadSensorData : public GaitdOffline {
 protected:
  static constexpr double kRate = 200.0;

  void SetUp() override {
    GaitdOffline::SetUp();
    // Calibration points at 20 and 30 °C: the walk's 25 °C lies inside, 45 °C does not.
    ASSERT_TRUE(run_sim(dir_,
                        "--speed 0 --duration 12 --candump walk.log --sensor-csv walk.csv "
                        "--calibration-out cal.json --calibration-temps 20 30"));
    const Result clean = run_log(slurp(file("walk.log")));
    ASSERT_EQ(clean.exit_code, 0) << clean.err;
    clean_ = strides_of(clean.out);
    ASSERT_GE(clean_.size(), 8u);
    for (const auto& st : clean_)
      ASSERT_TRUE(st["valid"].get<bool>()) << st.dump();
    // The fault goes into the middle of the fifth stride's swing.
    const auto& st = clean_[4];
    t_bad_ = 0.5 * (st["t_heel_off_s"].get<double>() + st["t_end_s"].get<double>());
    k_bad_ = static_cast<unsigned>(std::lround(t_bad_ * kRate));
  }

  Result run_log(const std::string& log) const {
    write("bad.log", log);
    return run("--candump " + quoted(file("bad.log")) + " --node 0 --calibration " +
               quoted(file("cal.json")));
  }
  Result run_csv(const std::string& csv) const {
    write("bad.csv", csv);
    return run("--input " + quoted(file("bad.csv")) + " --calibration " + quoted(file("cal.json")));
  }

  // The candump log with each frame line passed through edit(id, counter, data bytes),
  // which may change the bytes or return false to drop the frame.
  template <class Edit>
  std::string edit_log(Edit edit) const {
    std::string out;
    for (const std::string& line : lines_of(slurp(file("walk.log")))) {
      const std::size_t hash = line.find('#');
      const std::size_t space = line.rfind(' ', hash);
      const unsigned id = std::stoul(line.substr(space + 1, hash - space - 1), nullptr, 16);
      std::vector<unsigned char> data;
      for (std::size_t i = hash + 1; i + 1 < line.size(); i += 2)
        data.push_back(static_cast<unsigned char>(std::stoul(line.substr(i, 2), nullptr, 16)));
      const unsigned counter = data.size() >= 8 ? data[6] | (data[7] << 8) : 0;
      if (!edit(id, counter, data))
        continue;
      std::string hex;
      for (const unsigned char b : data) {
        static constexpr char kHex[] = "0123456789ABCDEF";
        hex += kHex[b >> 4];
        hex += kHex[b & 0xF];
      }
      out += line.substr(0, hash + 1) + hex + "\n";
    }
    return out;
  }

  // The offline CSV with row edit(counter, fields) applied to each data row (false drops it).
  template <class Edit>
  std::string edit_csv(Edit edit) const {
    std::string out;
    for (const std::string& line : lines_of(slurp(file("walk.csv")))) {
      if (line.empty() || line[0] == '#' || line.starts_with("time_s")) {
        out += line + "\n";
        continue;
      }
      std::vector<std::string> f;
      std::istringstream in(line);
      for (std::string x; std::getline(in, x, ',');)
        f.push_back(x);
      if (!edit(static_cast<unsigned>(std::stoul(f.at(8))), f))
        continue;
      std::string row;
      for (const std::string& x : f)
        row += (row.empty() ? "" : ",") + x;
      out += row + "\n";
    }
    return out;
  }

  // One stride (the one with the fault) invalid for `reason`, the rest as in the clean run,
  // and `counter` named in the summary.
  void expect_one_invalid(const Result& r, const std::string& reason,
                          const std::string& counter) const {
    ASSERT_EQ(r.exit_code, 0) << r.err;
    EXPECT_THAT(r.err, HasSubstr(counter)) << r.err;
    const auto got = strides_of(r.out);
    ASSERT_GE(got.size(), clean_.size() - 1) << r.out;
    std::size_t invalid = 0;
    for (const auto& st : got) {
      const double t0 = st["t_start_s"].get<double>(), t1 = st["t_end_s"].get<double>();
      if (!st["valid"].get<bool>()) {
        ++invalid;
        EXPECT_LE(t0, t_bad_) << st.dump();
        EXPECT_GE(t1, t_bad_) << st.dump();
        EXPECT_EQ(st["reason"].get<std::string>(), reason) << st.dump();
        continue;
      }
      EXPECT_TRUE(std::isfinite(st["length_m"].get<double>()));
      for (const auto& c : clean_) {
        if (std::abs(c["t_start_s"].get<double>() - t0) < 1e-6) {
          EXPECT_NEAR(st["length_m"].get<double>(), c["length_m"].get<double>(), 1e-3) << t0;
        }
      }
    }
    EXPECT_EQ(invalid, 1u) << r.out;
  }

  // Samples lost and bridged (docs/estimator.md, "Packet loss"): every stride valid, the one
  // that holds t_bad_ noted "gap" with `lost` samples, the others as in the clean run.
  void expect_one_bridged(const Result& r, std::uint64_t lost, const std::string& counter) const {
    ASSERT_EQ(r.exit_code, 0) << r.err;
    EXPECT_THAT(r.err, HasSubstr(counter)) << r.err;
    EXPECT_THAT(r.err, HasSubstr("samples_lost=" + std::to_string(lost))) << r.err;
    const auto got = strides_of(r.out);
    ASSERT_EQ(got.size(), clean_.size()) << r.out;
    std::size_t noted = 0;
    for (const auto& st : got) {
      EXPECT_TRUE(st["valid"].get<bool>()) << st.dump();
      const double t0 = st["t_start_s"].get<double>(), t1 = st["t_end_s"].get<double>();
      if (st.contains("notes")) {
        ++noted;
        EXPECT_EQ(st["notes"].get<std::string>(), "gap") << st.dump();
        EXPECT_EQ(st["samples_lost"].get<std::uint64_t>(), lost) << st.dump();
        EXPECT_LE(t0, t_bad_) << st.dump();
        EXPECT_GE(t1, t_bad_) << st.dump();
        continue;
      }
      for (const auto& c : clean_) {
        if (std::abs(c["t_start_s"].get<double>() - t0) < 1e-6) {
          EXPECT_NEAR(st["length_m"].get<double>(), c["length_m"].get<double>(), 1e-3) << t0;
        }
      }
    }
    EXPECT_EQ(noted, 1u) << r.out;
  }

  std::vector<nlohmann::json> clean_;
  double t_bad_ = 0.0;
  unsigned k_bad_ = 0;
};

constexpr unsigned kGyroId = 0x100, kAccelId = 0x101, kStatusId = 0x102;

TEST_F(BadSensorData, AGyroFrameWithoutItsAccelerometerFrame) {
  const Result r = run_log(edit_log([&](unsigned id, unsigned counter, auto&) {
    return !(id == kAccelId && counter == k_bad_);
  }));
  expect_one_invalid(r, "bad_sample", "missing_channel=1");
  EXPECT_THAT(r.err, HasSubstr(" 1 decode errors)"));
}

TEST_F(BadSensorData, AGyroChannelAtFullScale) {
  const Result r = run_log(edit_log([&](unsigned id, unsigned counter, auto& d) {
    if (id == kGyroId && counter == k_bad_) {
      d[2] = 0xFF;  // gyro y = +32767
      d[3] = 0x7F;
    }
    return true;
  }));
  expect_one_invalid(r, "saturated", "saturated=1");
}

TEST_F(BadSensorData, GapsInTheSampleCounter) {
  // Five samples (25 ms) lost: both frames of each. Bridged: the stride stays valid.
  const Result r = run_log(edit_log([&](unsigned id, unsigned counter, auto&) {
    return !((id == kGyroId || id == kAccelId) && counter >= k_bad_ && counter < k_bad_ + 5);
  }));
  expect_one_bridged(r, 5, "counter_gaps=1");
}

TEST_F(BadSensorData, ATemperatureOutsideTheCalibrationTable) {
  // The status frame before the faulty sample says 45 °C (the table covers 20..30 °C); it
  // holds for the 20 samples up to the next one (10 Hz), all inside the swing.
  const Result r = run_log(edit_log([&](unsigned id, unsigned counter, auto& d) {
    if (id == kStatusId && counter <= k_bad_ && counter + 20 > k_bad_) {
      d[0] = 4500 & 0xFF;  // 45.00 °C in 0.01 °C
      d[1] = 4500 >> 8;
    }
    return true;
  }));
  expect_one_invalid(r, "temperature_out_of_range", "temp_out_of_range=20");
}

TEST_F(BadSensorData, NotANumberAndInfinityInTheCsv) {
  expect_one_invalid(run_csv(edit_csv([&](unsigned counter, auto& f) {
                       if (counter == k_bad_)
                         f[2] = "nan";  // gyro_y
                       return true;
                     })),
                     "bad_sample", "non_finite=1");
  expect_one_invalid(run_csv(edit_csv([&](unsigned counter, auto& f) {
                       if (counter == k_bad_)
                         f[6] = "-inf";  // acc_z
                       return true;
                     })),
                     "bad_sample", "non_finite=1");
  // An unreadable temperature: the calibration cannot be indexed.
  expect_one_invalid(run_csv(edit_csv([&](unsigned counter, auto& f) {
                       if (counter == k_bad_)
                         f[7] = "nan";  // temp_c
                       return true;
                     })),
                     "temperature_unknown", "temp_unknown=1");
}

TEST_F(BadSensorData, TimeGoingBackwardsOrJumpingInTheCsv) {
  expect_one_invalid(run_csv(edit_csv([&](unsigned counter, auto& f) {
                       if (counter == k_bad_)
                         f[0] = std::to_string(t_bad_ - 0.5);
                       return true;
                     })),
                     "time_discontinuity", "time_backwards=1");
  // 100 ms of rows missing, their counters too: bridged.
  expect_one_bridged(run_csv(edit_csv([&](unsigned counter, auto&) {
                       return !(counter >= k_bad_ && counter < k_bad_ + 20);
                     })),
                     20, "gaps_bridged=1");
  // 200 ms: beyond max_sample_gap_s (0.15 s), a time jump.
  expect_one_invalid(run_csv(edit_csv([&](unsigned counter, auto&) {
                       return !(counter >= k_bad_ && counter < k_bad_ + 40);
                     })),
                     "counter_gap,time_discontinuity", "time_jumps=1");
  // One time stamp 100 s ahead: the jump to it and the step back from it.
  expect_one_invalid(run_csv(edit_csv([&](unsigned counter, auto& f) {
                       if (counter == k_bad_)
                         f[0] = std::to_string(t_bad_ + 100.0);
                       return true;
                     })),
                     "time_discontinuity", "time_backwards=1 time_jumps=1");
}

// A value no sensor gives (1e300 V out of the gyro): counted as implausible, the stride it
// falls in invalid, and no number of any stride lost (it made the attitude NaN, every later
// stride "valid" with null fields).
TEST_F(BadSensorData, AValueNoSensorGivesInTheCsv) {
  const Result r = run_csv(edit_csv([&](unsigned counter, auto& f) {
    if (counter == k_bad_)
      f[1] = "1e300";  // gyro_x
    return true;
  }));
  expect_one_invalid(r, "bad_sample", "implausible=1");
  EXPECT_THAT(r.out, Not(HasSubstr("null")));
}

// The sensor's clock restarts from zero in the middle of a swing: that stride is invalid,
// and the later ones are the clean run's, in the new clock's time.
TEST_F(BadSensorData, TheSensorClockRestartingInTheCsv) {
  const Result r = run_csv(edit_csv([&](unsigned counter, auto& f) {
    if (counter >= k_bad_)
      f[0] = std::to_string(std::stod(f[0]) - t_bad_);
    return true;
  }));
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_THAT(r.err, HasSubstr("time_backwards=1")) << r.err;
  EXPECT_THAT(r.err, Not(HasSubstr("time_jumps"))) << r.err;
  const auto got = strides_of(r.out);
  ASSERT_EQ(got.size(), clean_.size()) << r.out;
  std::size_t invalid = 0, after = 0;
  for (std::size_t i = 0; i < got.size(); ++i) {
    if (!got[i]["valid"].get<bool>()) {
      ++invalid;
      // Its times are from both clocks: its swing is negative, too short as well.
      EXPECT_THAT(got[i]["reason"].get<std::string>(), HasSubstr("time_discontinuity"))
          << got[i].dump();
      continue;
    }
    const double t0 = clean_[i]["t_start_s"].get<double>();
    const double shift = t0 > t_bad_ ? t_bad_ : 0.0;  // the new clock after the restart
    after += shift > 0.0 ? 1 : 0;
    EXPECT_NEAR(got[i]["t_start_s"].get<double>(), t0 - shift, 1e-5) << got[i].dump();
    EXPECT_NEAR(got[i]["length_m"].get<double>(), clean_[i]["length_m"].get<double>(), 1e-3);
  }
  EXPECT_EQ(invalid, 1u) << r.out;
  EXPECT_GE(after, 2u);
}

}  // namespace
