#include "gaitd/estimator/types.hpp"

namespace gaitd::est {

std::string stride_reason_string(std::uint32_t reasons) {
  static constexpr struct {
    std::uint32_t bit;
    const char* word;
  } kWords[] = {
      {kTooLong, "too_long"},
      {kTooShort, "too_short"},
      {kSensorSaturated, "saturated"},
      {kSampleCounterGap, "counter_gap"},
      {kTemperatureOutOfRange, "temperature_out_of_range"},
      {kBadSample, "bad_sample"},
      {kTimeDiscontinuity, "time_discontinuity"},
      {kTemperatureUnknown, "temperature_unknown"},
  };
  std::string out;
  for (const auto& w : kWords) {
    if ((reasons & w.bit) != 0) {
      if (!out.empty())
        out += ',';
      out += w.word;
    }
  }
  return out;
}

std::string stride_note_string(std::uint32_t notes) {
  std::string out;
  if ((notes & kNoteGap) != 0)
    out += "gap";
  return out;
}

}  // namespace gaitd::est
