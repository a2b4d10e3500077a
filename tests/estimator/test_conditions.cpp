// Conditions: what a stride's samples say about it (reasons, notes, lost samples).
#include "gaitd/estimator/conditions.hpp"

#include <gtest/gtest.h>

namespace gaitd::est {
namespace {

ImuSample flagged(std::uint32_t flags, std::uint32_t lost = 0) {
  ImuSample s;
  s.flags = flags;
  s.lost = lost;
  return s;
}

TEST(Conditions, ReasonsOfSampleFlags) {
  EXPECT_EQ(Conditions::reasons_of(kSampleOk), 0u);
  EXPECT_EQ(Conditions::reasons_of(kSaturated), kSensorSaturated);
  EXPECT_EQ(Conditions::reasons_of(kTempOutOfRange | kTempUnknown),
            kTemperatureOutOfRange | kTemperatureUnknown);
  for (const std::uint32_t bad : {kNonFinite, kMissingChannel, kImplausible})
    EXPECT_EQ(Conditions::reasons_of(bad), kBadSample) << bad;
  EXPECT_EQ(Conditions::reasons_of(kTimeBackwards), kTimeDiscontinuity);
  EXPECT_EQ(Conditions::reasons_of(kTimeJump), kTimeDiscontinuity);
  // A counter gap makes the stride invalid unless it was bridged (kGap: only a note).
  EXPECT_EQ(Conditions::reasons_of(kCounterGap), kSampleCounterGap);
  EXPECT_EQ(Conditions::reasons_of(kCounterGap | kGap), 0u);
  EXPECT_EQ(Conditions::reasons_of(kGap), 0u);
}

TEST(Conditions, SamplesAddReasonsNotesAndLostSamples) {
  Conditions c;
  c.add(flagged(kSampleOk));
  EXPECT_EQ(c.reasons, kStrideValid);
  EXPECT_EQ(c.notes, kNoteNone);
  EXPECT_EQ(c.lost, 0u);
  c.add(flagged(kGap, 3));
  c.add(flagged(kGap | kCounterGap, 2));
  EXPECT_EQ(c.reasons, kStrideValid);
  EXPECT_EQ(c.notes, kNoteGap);
  EXPECT_EQ(c.lost, 5u);
  // lost counts only with kGap (the estimator's sample check sets both).
  c.add(flagged(kSaturated, 7));
  EXPECT_EQ(c.reasons, kSensorSaturated);
  EXPECT_EQ(c.lost, 5u);
}

TEST(Conditions, UnionKeepsBothBitsAndAddsLostSamples) {
  Conditions a;
  a.add(flagged(kGap, 4));
  Conditions b;
  b.add(flagged(kTimeJump));
  b.add(flagged(kGap, 1));
  const Conditions u = a | b;
  EXPECT_EQ(u.reasons, kTimeDiscontinuity);
  EXPECT_EQ(u.notes, kNoteGap);
  EXPECT_EQ(u.lost, 5u);
  a |= Conditions{};
  EXPECT_EQ(a.lost, 4u);
  EXPECT_EQ(a.reasons, kStrideValid);

  StrideResult r;
  u.write_to(r);
  EXPECT_FALSE(r.valid());
  EXPECT_EQ(r.reasons, kTimeDiscontinuity);
  EXPECT_EQ(r.notes, kNoteGap);
  EXPECT_EQ(r.samples_lost, 5u);
  EarlyStride e;
  a.write_to(e);
  EXPECT_TRUE(e.valid());
  EXPECT_EQ(e.samples_lost, 4u);
}

}  // namespace
}  // namespace gaitd::est
