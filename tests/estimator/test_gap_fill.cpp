// The fill of a bridged gap's lost samples (gap_fill.hpp) on signals whose truth is known: a
// periodic one, whose previous cycle gives the lost samples back where the straight line does
// not, and the cases where the cycle cannot be used.
#include "gaitd/estimator/gap_fill.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <vector>

namespace gaitd::est {
namespace {

constexpr double kPi = 3.141592653589793;
constexpr double kRate = 200.0;
constexpr double kPeriod = 1.1025;  // s: 220.5 samples, so the cycles' samples do not line up

// A cycle of period kPeriod with sharp features (a rate peak of 6 rad/s, an impact of 8 m/s²,
// each some 50 ms wide), as a foot's; `drift` adds a slow trend so that consecutive cycles are not
// the same.
GapPoint signal_at(double t, double drift = 0.0) {
  const double ph = 2.0 * kPi * t / kPeriod, u = std::fmod(t, kPeriod);
  GapPoint p;
  p.t_s = t;
  p.omega_b =
      Eigen::Vector3d(0.3 * std::sin(ph), 6.0 * std::exp(-std::pow((u - 0.55) / 0.025, 2)) - 1.0,
                      0.2 * std::cos(2.0 * ph)) +
      Eigen::Vector3d::Constant(drift * t);
  p.f_b = Eigen::Vector3d(2.0 * std::sin(3.0 * ph), 0.5 * std::cos(ph),
                          9.81 + 8.0 * std::exp(-std::pow((u - 0.8) / 0.02, 2)));
  return p;
}

struct Case {
  std::vector<GapPoint> past;  // the samples before the gap, from t = 0
  std::vector<GapPoint> fit;   // the last 10 of them and the sample before the gap
  GapPoint b;                  // after the gap
  std::vector<GapPoint> truth, out;
};

// Samples at kRate from 0 to t_gap, then n lost, then the one after.
Case make_case(double t_gap, int n, double drift = 0.0) {
  Case c;
  const int k_gap = static_cast<int>(std::round(t_gap * kRate));
  for (int k = 0; k <= k_gap; ++k)
    c.past.push_back(signal_at(k / kRate, drift));
  for (int j = 1; j <= n; ++j) {
    c.truth.push_back(signal_at((k_gap + j) / kRate, drift));
    GapPoint p;
    p.t_s = (k_gap + j) / kRate;
    c.out.push_back(p);
  }
  c.b = signal_at((k_gap + n + 1) / kRate, drift);
  c.fit.assign(c.past.end() - 11, c.past.end());
  return c;
}

// The cycle read from the past samples by linear interpolation in time.
auto cycle_of(const std::vector<GapPoint>& past) {
  return [&past](double t, GapPoint& p) {
    if (past.empty() || t < past.front().t_s || t > past.back().t_s)
      return false;
    const auto k = static_cast<std::size_t>(std::min<double>(
        std::floor((t - past.front().t_s) * kRate), static_cast<double>(past.size() - 2)));
    const double w = (t - past[k].t_s) * kRate;
    p.t_s = t;
    p.omega_b = past[k].omega_b + w * (past[k + 1].omega_b - past[k].omega_b);
    p.f_b = past[k].f_b + w * (past[k + 1].f_b - past[k].f_b);
    return true;
  };
}

double worst_error(const std::vector<GapPoint>& out, const std::vector<GapPoint>& truth) {
  double e = 0.0;
  for (std::size_t j = 0; j < out.size(); ++j)
    e = std::max(
        {e, (out[j].omega_b - truth[j].omega_b).norm(), (out[j].f_b - truth[j].f_b).norm()});
  return e;
}

TEST(GapFill, TheLineMeetsTheSamplesAroundTheGap) {
  Case c = make_case(2.5, 9);
  fill_linear(c.fit.back(), c.b, c.out);
  for (std::size_t j = 0; j < c.out.size(); ++j) {
    const double s = static_cast<double>(j + 1) / 10.0;
    EXPECT_NEAR(
        (c.out[j].omega_b - (c.fit.back().omega_b + s * (c.b.omega_b - c.fit.back().omega_b)))
            .norm(),
        0.0, 1e-12);
    EXPECT_NEAR((c.out[j].f_b - (c.fit.back().f_b + s * (c.b.f_b - c.fit.back().f_b))).norm(), 0.0,
                1e-12);
  }
}

TEST(GapFill, ThePreviousCycleGivesThePeakBack) {
  // 45 ms lost across the rate's peak (t = 0.55 s into the cycle) and across the impact
  // (0.8 s): the line misses them by rad/s and m/s²; the cycle does not, but for reading it
  // between its samples (linear interpolation: up to h²/8 |f''| = 0.13 m/s² at the impact).
  for (const double t_gap : {2 * kPeriod + 0.528, 2 * kPeriod + 0.778}) {
    for (const double drift : {0.0, 0.05}) {
      Case c = make_case(t_gap, 9, drift);
      std::vector<GapPoint> line = c.out;
      fill_linear(c.fit.back(), c.b, line);
      const bool used = fill_from_cycle(cycle_of(c.past), c.fit, c.b,
                                        CycleFit{kPeriod * 1.07, 1.0 / kRate}, c.out);
      EXPECT_TRUE(used) << t_gap;
      const double e_line = worst_error(line, c.truth), e_cycle = worst_error(c.out, c.truth);
      EXPECT_GT(e_line, 1.0) << t_gap;
      EXPECT_LT(e_cycle, 0.2) << t_gap << " drift " << drift;
      EXPECT_LT(e_cycle, 0.1 * e_line) << t_gap << " drift " << drift;
    }
  }
}

TEST(GapFill, WithoutACycleItIsTheLine) {
  Case c = make_case(2.73, 9);
  std::vector<GapPoint> line = c.out;
  fill_linear(c.fit.back(), c.b, line);
  auto same_as_line = [&](const char* what) {
    for (std::size_t j = 0; j < c.out.size(); ++j) {
      EXPECT_EQ(c.out[j].omega_b, line[j].omega_b) << what;
      EXPECT_EQ(c.out[j].f_b, line[j].f_b) << what;
    }
  };
  // No period known.
  EXPECT_FALSE(fill_from_cycle(cycle_of(c.past), c.fit, c.b, CycleFit{0.0, 1.0 / kRate}, c.out));
  same_as_line("no period");
  // A period no cycle has (a first stride that began with a long rest).
  EXPECT_FALSE(fill_from_cycle(cycle_of(c.past), c.fit, c.b, CycleFit{1e9, 1.0 / kRate}, c.out));
  same_as_line("a period of 1e9 s");
  // The cycle does not reach back one period (the first stride).
  const std::vector<GapPoint> short_past(c.past.end() - 100, c.past.end());
  EXPECT_FALSE(
      fill_from_cycle(cycle_of(short_past), c.fit, c.b, CycleFit{kPeriod, 1.0 / kRate}, c.out));
  same_as_line("short cycle");
  // Too few samples to fit.
  const std::vector<GapPoint> two(c.fit.end() - 2, c.fit.end());
  EXPECT_FALSE(fill_from_cycle(cycle_of(c.past), two, c.b, CycleFit{kPeriod, 1.0 / kRate}, c.out));
  same_as_line("two fit samples");
  // A cycle that is not finite (a bad sample in it) is not used, and nothing is NaN.
  std::vector<GapPoint> bad = c.past;
  for (GapPoint& p : bad)
    p.f_b.x() = std::numeric_limits<double>::quiet_NaN();
  EXPECT_FALSE(fill_from_cycle(cycle_of(bad), c.fit, c.b, CycleFit{kPeriod, 1.0 / kRate}, c.out));
  same_as_line("not finite");
}

}  // namespace
}  // namespace gaitd::est
