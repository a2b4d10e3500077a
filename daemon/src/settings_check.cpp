#include "settings_check.hpp"

#include <cstddef>
#include <string_view>

#include "offline_options.hpp"

namespace gaitd::offline {

std::string one_line(std::string text) {
  while (!text.empty() && text.back() == '\n')
    text.pop_back();
  for (std::size_t pos; (pos = text.find('\n')) != std::string::npos;)
    text.replace(pos, 1, "; ");
  return text;
}

namespace {

// The options of gaitd-offline that set an estimator setting, by the setting's name in
// EstimatorSettings::validate()'s words (offline_options.cpp).
constexpr struct {
  const char* key;
  const char* option;
} kOptions[] = {
    {"min_still_s", "--min-still"},
    {"preroll_s", "--preroll"},
    {"end_still_s", "--end-still"},
    {"early_still_s", "--early-still"},
    {"min_motion_s", "--min-motion"},
    {"min_swing_s", "--min-swing"},
    {"max_swing_s", "--max-swing"},
    {"max_sample_gap_s", "--max-gap"},
    {"settle_s", "--settle"},
    {"gravity_mps2", "--gravity"},
    {"gyro_bias_sd_radps", "--gyro-bias-sd"},
    {"end_tilt_sd_rad", "--end-tilt-sd"},
    {"stance_gravity_tau_s", "--stance-gravity-tau"},
    {"stance_bias_min_s", "--stance-bias-min"},
    {"stance_bias_max_sd_radps", "--stance-bias-max-sd"},
    {"stance_bias_gain", "--stance-bias-gain"},
    {"rest_bias_window_s", "--rest-bias-window"},
    {"rest_bias_max_sd_radps", "--rest-bias-max-sd"},
    {"rest_bias_max_radps", "--rest-bias-max-rate"},
    {"rest_bias_max_tilt_rad", "--rest-bias-max-tilt"},
};

bool word_char(char c) {
  return (c >= 'a' && c <= 'z') || (c >= '0' && c <= '9') || c == '_';
}

}  // namespace

std::string with_option_names(std::string text) {
  for (const auto& [key, option] : kOptions) {
    const std::string_view k(key);
    for (std::size_t pos = text.find(k); pos != std::string::npos; pos = text.find(k, pos)) {
      const bool whole = (pos == 0 || !word_char(text[pos - 1])) &&
                         (pos + k.size() == text.size() || !word_char(text[pos + k.size()]));
      if (!whole) {
        pos += k.size();
        continue;
      }
      text.replace(pos, k.size(), option);
      pos += std::string_view(option).size();
    }
  }
  return text;
}

void check_settings(const est::EstimatorSettings& settings) {
  const std::string problems = settings.validate();
  if (!problems.empty())
    throw UsageError("estimator settings: " + with_option_names(one_line(problems)));
}

}  // namespace gaitd::offline
