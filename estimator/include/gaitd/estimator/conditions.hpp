// What its samples say about a stride (or a foot-flat, or the shuffles folded into a stride)
// without stopping the estimator: the StrideReason bits that make it invalid, the StrideNote
// bits that do not, and the samples lost in bridged gaps (types.hpp).
#pragma once

#include <cstdint>

#include "gaitd/estimator/types.hpp"

namespace gaitd::est {

struct Conditions {
  std::uint32_t reasons = kStrideValid;  // StrideReason bits
  std::uint32_t notes = kNoteNone;       // StrideNote bits
  std::uint32_t lost = 0;                // samples lost in bridged gaps (ImuSample::lost)

  // The stride reasons a sample's flags (SampleFlag bits) imply.
  static std::uint32_t reasons_of(std::uint32_t flags) {
    if (flags == kSampleOk)
      return 0;
    std::uint32_t r = 0;
    if ((flags & kSaturated) != 0)
      r |= kSensorSaturated;
    if ((flags & (kCounterGap | kGap)) == kCounterGap)  // a counter gap not bridged
      r |= kSampleCounterGap;
    if ((flags & kTempOutOfRange) != 0)
      r |= kTemperatureOutOfRange;
    if ((flags & kTempUnknown) != 0)
      r |= kTemperatureUnknown;
    if ((flags & (kNonFinite | kMissingChannel | kImplausible)) != 0)
      r |= kBadSample;
    if ((flags & (kTimeBackwards | kTimeJump)) != 0)
      r |= kTimeDiscontinuity;
    return r;
  }

  // One more sample.
  void add(const ImuSample& s) {
    reasons |= reasons_of(s.flags);
    if ((s.flags & kGap) != 0) {
      notes |= kNoteGap;
      lost += s.lost;
    }
  }
  // The samples of another span too: the bits of both, the lost samples of both added.
  Conditions& operator|=(const Conditions& o) {
    reasons |= o.reasons;
    notes |= o.notes;
    lost += o.lost;
    return *this;
  }
  friend Conditions operator|(Conditions a, const Conditions& b) { return a |= b; }

  // Into a StrideResult or an EarlyStride (reasons, notes, samples_lost).
  template <class Stride>
  void write_to(Stride& r) const {
    r.reasons = reasons;
    r.notes = notes;
    r.samples_lost = lost;
  }
};

}  // namespace gaitd::est
