#include "settings_check.hpp"

#include "offline_options.hpp"

namespace gaitd::offline {

std::string one_line(std::string text) {
  while (!text.empty() && text.back() == '\n')
    text.pop_back();
  for (std::size_t pos; (pos = text.find('\n')) != std::string::npos;)
    text.replace(pos, 1, "; ");
  return text;
}

void check_settings(const est::EstimatorSettings& settings) {
  const std::string problems = settings.validate();
  if (!problems.empty())
    throw UsageError("estimator settings: " + one_line(problems));
}

}  // namespace gaitd::offline
