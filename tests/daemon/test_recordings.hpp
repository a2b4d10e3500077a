// Recordings made up for tests, in gaitd's own CSV (docs/offline-csv.md).
#pragma once

#include <cmath>
#include <sstream>
#include <string>

namespace gaitd::test {

// A unit at 200 Hz (rad/s, m/s²): still for still_s, then turning at 3 rad/s about its Y axis
// for spin_s (the foot-flat detector sees motion all along: no foot-flat), then still_after_s
// still again.
inline std::string spinning_csv(double still_s, double spin_s, double still_after_s) {
  std::ostringstream o;
  o << "time_s,gyro_x,gyro_y,gyro_z,acc_x,acc_y,acc_z\n";
  const int n = static_cast<int>(std::lround((still_s + spin_s + still_after_s) * 200.0));
  for (int k = 0; k < n; ++k) {
    const double t = k / 200.0;
    const bool spin = t >= still_s && t < still_s + spin_s;
    o << t << ",0," << (spin ? 3 : 0) << ",0,0,0,9.81\n";
  }
  return o.str();
}

}  // namespace gaitd::test
