// GaitEventFinder on strides whose events are known: three lobes of the medio-lateral rate
// (push-off, swing, the foot coming flat), in any mounting, with vibration at the contacts.
#include "gaitd/estimator/gait_events.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <random>
#include <vector>

#include <Eigen/Geometry>

namespace gaitd::est {
namespace {

constexpr double kPi = 3.141592653589793;

// A stride at `rate` Hz from t = 0: push-off lobe (+) on [0.05, 0.35] s peaking at 0.2 s,
// swing lobe (-) on [0.35, 0.8] s while the foot travels 1.2 m forward, landing lobe (+) on
// [0.8, 0.95] s, then still to 1.2 s. The rate is about the unit's axis `ml` (any direction),
// plus `vibration` rad/s alternating from sample to sample within 30 ms of the contacts.
struct Stride {
  double rate = 100.0;
  Eigen::Vector3d ml{0, 1, 0};
  double push_peak = 6.0, swing_peak = 5.0, landing_peak = 3.0;  // rad/s
  double vibration = 0.0;
};

GaitEventTimes find(const Stride& st, GaitEventFinder& f) {
  std::vector<double> ts;
  std::vector<Eigen::Vector3d> ws;
  std::vector<Eigen::Vector2d> p;
  const Eigen::Vector3d u = st.ml.normalized();
  const int n = static_cast<int>(1.2 * st.rate);
  for (int k = 0; k <= n; ++k) {
    const double t = k / st.rate;
    double w = 0.0;
    if (t >= 0.05 && t < 0.35)
      w = st.push_peak * std::sin(kPi * (t - 0.05) / 0.3);
    else if (t >= 0.35 && t < 0.8)
      w = -st.swing_peak * std::sin(kPi * (t - 0.35) / 0.45);
    else if (t >= 0.8 && t < 0.95)
      w = st.landing_peak * std::sin(kPi * (t - 0.8) / 0.15);
    const bool near_contact = std::abs(t - 0.35) < 0.03 || std::abs(t - 0.8) < 0.03;
    if (near_contact && std::abs(w) < st.vibration)
      w += (k % 2 == 0 ? 1.0 : -1.0) * st.vibration;
    double x = 0.0;  // the foot travels during the swing only
    if (t >= 0.35)
      x = t >= 0.8 ? 1.2 : 1.2 * (t - 0.35) / 0.45;
    ts.push_back(t);
    ws.push_back(w * u);
    p.emplace_back(x, 0.0);
  }
  return f.find(
      ts.size(), [&](std::size_t k) { return ts[k]; }, [&](std::size_t k) { return ws[k]; },
      [&](std::size_t k) { return p[k]; }, 0.0, 1.2);
}

TEST(GaitEventFinder, EventsOfAThreeLobeStride) {
  GaitEventFinder f;
  for (const double rate : {100.0, 204.8, 400.0}) {
    Stride st;
    st.rate = rate;
    const GaitEventTimes ev = find(st, f);
    // FC halfway from the push-off peak (0.2 s) to its end (0.35 s); IC at the swing's end.
    EXPECT_NEAR(ev.t_fc_s, 0.275, 0.002) << rate << " Hz";
    EXPECT_NEAR(ev.t_ic_s, 0.8, 0.002) << rate << " Hz";
  }
}

TEST(GaitEventFinder, AnyMountingAndEitherSign) {
  GaitEventFinder f;
  std::mt19937 rng(7);
  std::normal_distribution<double> g;
  for (int i = 0; i < 20; ++i) {
    Stride st;
    st.ml = Eigen::Vector3d(g(rng), g(rng), g(rng));
    const GaitEventTimes ev = find(st, f);
    EXPECT_NEAR(ev.t_fc_s, 0.275, 0.004) << st.ml.transpose();
    EXPECT_NEAR(ev.t_ic_s, 0.8, 0.002) << st.ml.transpose();
  }
}

// A push-off that turns the foot more than the swing, and a landing with almost no third
// lobe: the swing is still the lobe the foot travels in.
TEST(GaitEventFinder, AStrongPushOffAndAGentleLanding) {
  GaitEventFinder f;
  Stride st;
  st.push_peak = 12.0;
  st.landing_peak = 0.3;
  const GaitEventTimes ev = find(st, f);
  EXPECT_NEAR(ev.t_fc_s, 0.275, 0.002);
  EXPECT_NEAR(ev.t_ic_s, 0.8, 0.002);
}

// The unit vibrating on the shoe at the contacts (lobes of one sample): looked past.
TEST(GaitEventFinder, VibrationAtTheContactsIsLookedPast) {
  GaitEventFinder f;
  Stride st;
  st.vibration = 0.4;
  const GaitEventTimes ev = find(st, f);
  EXPECT_NEAR(ev.t_fc_s, 0.275, 0.02);
  EXPECT_NEAR(ev.t_ic_s, 0.8, 0.04);
}

TEST(GaitEventFinder, NoEventsWithoutAMotion) {
  GaitEventFinder f;
  auto time = [](std::size_t k) { return static_cast<double>(k) / 100.0; };
  auto still = [](std::size_t) { return Eigen::Vector2d(0.0, 0.0); };
  const GaitEventTimes ev = f.find(
      100, time, [](std::size_t) { return Eigen::Vector3d(0, 0, 0); }, still, 0.0, 1.0);
  EXPECT_TRUE(std::isnan(ev.t_fc_s));
  EXPECT_TRUE(std::isnan(ev.t_ic_s));
  const GaitEventTimes bad = f.find(
      100, time,
      [](std::size_t k) {
        return k == 0 ? Eigen::Vector3d(std::nan(""), 0, 0) : Eigen::Vector3d(0, 1, 0);
      },
      still, 0.0, 1.0);
  EXPECT_TRUE(std::isnan(bad.t_fc_s));
  EXPECT_TRUE(std::isnan(bad.t_ic_s));
}

}  // namespace
}  // namespace gaitd::est
