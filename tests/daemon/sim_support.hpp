// Test helpers for the end-to-end tests that run gaitd-sim: a child process, the estimator
// over a list of raw samples, an offline CSV read back.
#pragma once

#include <fcntl.h>
#include <signal.h>
#include <spawn.h>
#include <sys/wait.h>
#include <unistd.h>

#include <filesystem>
#include <fstream>
#include <string>
#include <vector>

#include "gaitd/drivers/csv_sample_reader.hpp"
#include "gaitd/estimator/calibration.hpp"
#include "gaitd/estimator/stride_estimator.hpp"

extern char** environ;

namespace gaitd::testing {

// A child process (found on PATH); its stdout optionally to a file. Killed and waited for
// on destruction if still running.
class Child {
 public:
  // stderr_file: the same file as stdout_file shares it (both appended in order).
  explicit Child(std::vector<std::string> args, const std::string& stdout_file = {},
                 const std::string& stderr_file = {}) {
    posix_spawn_file_actions_t fa;
    posix_spawn_file_actions_init(&fa);
    if (!stdout_file.empty()) {
      posix_spawn_file_actions_addopen(&fa, 1, stdout_file.c_str(), O_WRONLY | O_CREAT | O_TRUNC,
                                       0644);
    }
    if (!stderr_file.empty() && stderr_file == stdout_file) {
      posix_spawn_file_actions_adddup2(&fa, 1, 2);
    } else if (!stderr_file.empty()) {
      posix_spawn_file_actions_addopen(&fa, 2, stderr_file.c_str(), O_WRONLY | O_CREAT | O_TRUNC,
                                       0644);
    }
    std::vector<char*> argv;
    for (std::string& a : args)
      argv.push_back(a.data());
    argv.push_back(nullptr);
    if (posix_spawnp(&pid_, argv[0], &fa, nullptr, argv.data(), environ) != 0)
      pid_ = -1;
    posix_spawn_file_actions_destroy(&fa);
  }
  ~Child() {
    if (pid_ > 0) {
      kill(pid_, SIGKILL);
      wait();
    }
  }
  Child(const Child&) = delete;
  Child& operator=(const Child&) = delete;

  bool started() const { return pid_ > 0 || exit_ >= 0; }
  bool running() {
    int status = 0;
    if (pid_ <= 0)
      return false;
    if (waitpid(pid_, &status, WNOHANG) != pid_)
      return true;
    pid_ = -1;
    exit_ = WIFEXITED(status) ? WEXITSTATUS(status) : 128;
    return false;
  }
  int wait() {  // the exit status (128: killed by a signal)
    if (pid_ > 0) {
      int status = 0;
      waitpid(pid_, &status, 0);
      pid_ = -1;
      exit_ = WIFEXITED(status) ? WEXITSTATUS(status) : 128;
    }
    return exit_;
  }
  void signal(int sig) {
    if (pid_ > 0)
      kill(pid_, sig);
  }
  pid_t pid() const { return pid_; }  // -1 once waited for

 private:
  pid_t pid_ = -1;
  int exit_ = -1;
};

// The estimator with its defaults at 200 Hz over raw samples and a calibration.
inline std::vector<est::StrideResult> strides_of(const std::vector<est::RawSample>& raw,
                                                 const est::CalibrationTable& table) {
  est::EstimatorSettings es;
  es.rate_hz = 200.0;
  est::StrideEstimator estimator(es);
  est::Calibrator cal(table);
  std::vector<est::StrideResult> out;
  for (const est::RawSample& r : raw) {
    const auto o = estimator.feed(cal.apply(r));
    out.insert(out.end(), o.strides.begin(), o.strides.end());
  }
  const auto o = estimator.finish();
  out.insert(out.end(), o.strides.begin(), o.strides.end());
  return out;
}

// Every sample of an offline CSV.
inline std::vector<est::RawSample> read_csv(const std::filesystem::path& p) {
  std::ifstream in(p);
  drivers::CsvSampleReader reader(in, p.string());
  std::vector<est::RawSample> out;
  est::RawSample r;
  while (reader.next(r))
    out.push_back(r);
  return out;
}

}  // namespace gaitd::testing
