// For tests of gaitd-offline run as a process (GAITD_OFFLINE_EXE, set by the test target):
// the tool's run with a shell word list, and its refusal of a bad command line.
#pragma once

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <string>
#include <utility>
#include <vector>

#include "tool_test.hpp"

namespace gaitd::test {

class OfflineToolTest : public ToolTest {
 protected:
  using ToolTest::ToolTest;

  // Runs gaitd-offline with args (a shell word list), its stdin from stdin_from if given,
  // capturing stdout and stderr.
  ToolResult run(const std::string& args, const std::string& stdin_from = "") const {
    std::string cmd = std::string("'") + GAITD_OFFLINE_EXE + "' " + args;
    if (!stdin_from.empty())
      cmd += " <'" + stdin_from + "'";
    return run_shell(cmd);
  }

  // Each (arguments, message) refused as a usage error: exit status 2 and one line on stderr,
  // "gaitd-offline: error: ..." holding the message.
  void expect_refused(const std::vector<std::pair<std::string, std::string>>& cases) const {
    for (const auto& [args, message] : cases) {
      const ToolResult r = run(args);
      EXPECT_EQ(r.exit_code, 2) << args;
      EXPECT_THAT(r.err, ::testing::HasSubstr(message)) << args;
      EXPECT_THAT(r.err, ::testing::StartsWith("gaitd-offline: error: ")) << args;
      EXPECT_EQ(lines_of(r.err).size(), 1u) << args << "\n" << r.err;
    }
  }
};

}  // namespace gaitd::test
