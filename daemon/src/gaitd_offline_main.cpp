// gaitd-offline: the estimator on a recorded CSV file, a candump log of CAN frames, or the
// paper's simulated walk.
// See `gaitd-offline --help` and docs/offline-csv.md.
#include <exception>
#include <iostream>

#include "gaitd/proto/errors.hpp"
#include "offline_options.hpp"
#include "run_candump.hpp"
#include "run_recording.hpp"
#include "run_simulation.hpp"

int main(int argc, char** argv) {
  namespace off = gaitd::offline;
  std::ios::sync_with_stdio(false);
  int exit_code = 0;
  const auto options = off::parse_command_line(argc, argv, std::cout, std::cerr, &exit_code);
  if (!options)
    return exit_code;
  try {
    if (options->simulate)
      return off::run_simulation(*options, std::cerr);
    return options->candump.empty() ? off::run_recording(*options, std::cerr)
                                    : off::run_candump(*options, std::cerr);
  } catch (const gaitd::proto::FileError& e) {
    std::cerr << "gaitd-offline: error: " << e.what() << '\n';
    return 2;
  } catch (const off::UsageError& e) {
    std::cerr << "gaitd-offline: error: " << e.what() << '\n';
    return 2;
  } catch (const std::exception& e) {
    std::cerr << "gaitd-offline: internal error: " << e.what() << '\n';
    return 1;
  }
}
