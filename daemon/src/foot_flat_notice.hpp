// A unit that moves but shows no foot-flat (issue 26): the rule and the words that gaitd's
// DEVICE "notice" (daemon.cpp) and gaitd-offline's summary (offline_pipeline.cpp) share.
//
// A stride runs from one foot-flat to the next, and the estimator aligns at a foot-flat. A unit
// whose foot-flats the detector cannot see therefore gives no stride at all, or one too_long
// stride and then nothing. The estimator shows it: it is not aligned
// (StrideEstimator::aligned()) from its first sample until its first foot-flat, and again from
// the end of a too_long motion (which began at that stride's t_heel_off_s) until the next
// foot-flat. While it is not aligned, the detector has not seen min_still_s (50 ms) of
// stillness: the unit moved, as the detector sees it. The rule: kNoticeAfterS of sample time
// counted like that, from the first sample or from the heel-off of the too_long motion, with no
// foot-flat.
//
// It cannot fire for a unit lying still: its first foot-flat is found within min_still_s, and
// the estimator stays aligned, in that foot-flat, however long the unit lies there. What does
// fire besides a walk: a unit at rest whose calibration leaves a gyro bias of tens of °/s (the
// detector sees motion there too, and no stride can be measured either).
#pragma once

#include <cstdio>
#include <string>

namespace gaitd::foot_flat {

// Sample time in motion without a foot-flat, s, after which gaitd shows its notice and
// gaitd-offline's summary says so.
inline constexpr double kNoticeAfterS = 10.0;

// What it means, and where that is explained.
inline constexpr const char* kCause =
    "the detector cannot see this unit's foot-flats (see docs/estimator.md, 'The adaptive "
    "foot-flat threshold')";

// s as words: "10 s", "14.2 s" (one decimal, none when it is zero).
inline std::string seconds(double s) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.1f", s);
  std::string t = buf;
  if (t.size() > 2 && t.compare(t.size() - 2, 2, ".0") == 0)
    t.resize(t.size() - 2);
  return t + " s";
}

// gaitd's DEVICE "notice" while it holds. The words depend on the state only (not on how long
// it has lasted), so that a change of the words is a change of the state.
inline std::string device_notice() {
  return "no foot-flat found for " + seconds(kNoticeAfterS) + " of motion: " + kCause +
         "; strides cannot be measured";
}

}  // namespace gaitd::foot_flat
