// Shared helpers of the libFuzzer targets (tests/fuzz/README.md).
#pragma once

#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>

#include "gaitd/estimator/calibration.hpp"
#include "gaitd/estimator/types.hpp"

// A property that must hold for every input: a failure is a bug, so it aborts (libFuzzer
// saves the input as a crash). Unlike assert(), it is not compiled out by NDEBUG.
#define FUZZ_CHECK(cond)                                                                 \
  do {                                                                                   \
    if (!(cond)) {                                                                       \
      std::fprintf(stderr, "%s:%d: fuzz check failed: %s\n", __FILE__, __LINE__, #cond); \
      std::abort();                                                                      \
    }                                                                                    \
  } while (0)

namespace gaitd::fuzz {

// A file of the source tree (shipped DBCs, mappings), read once at start-up.
inline std::filesystem::path source_path(const std::string& relative) {
  return std::filesystem::path(GAITD_SOURCE_DIR) / relative;
}

inline std::string read_text(const std::filesystem::path& p) {
  std::ifstream in(p, std::ios::binary);
  std::ostringstream s;
  s << in.rdbuf();
  return s.str();
}

// A decoded sample is either finite, or the calibration stage flags it kNonFinite (the
// estimator then leaves it out): a NaN must never reach the estimator unflagged.
inline void check_sample(const est::RawSample& s) {
  const bool finite = std::isfinite(s.t_s) && s.gyro.allFinite() && s.accel.allFinite();
  if (finite)
    return;
  est::Calibrator cal;
  FUZZ_CHECK((cal.apply(s).flags & est::kNonFinite) != 0);
}

}  // namespace gaitd::fuzz
