// The serial transport on pseudo-terminals: bytes arrive, an unplugged device is reported
// down and reopened with backoff when it comes back.
#include "gaitd/drivers/serial_port.hpp"

#include <gtest/gtest.h>
#include <unistd.h>

#include <boost/asio/io_context.hpp>
#include <chrono>
#include <vector>

#include "pty_pair.hpp"

namespace gaitd::drivers {
namespace {

using namespace std::chrono_literals;

std::filesystem::path temp_link(const char* name) {
  return std::filesystem::temp_directory_path() /
         (std::string(name) + "-" + std::to_string(::getpid()));
}

// Runs io until pred() or the timeout; true when pred() held.
template <class P>
bool run_until(boost::asio::io_context& io, P pred, std::chrono::milliseconds timeout = 3000ms) {
  const auto end = std::chrono::steady_clock::now() + timeout;
  while (!pred() && std::chrono::steady_clock::now() < end) {
    io.restart();
    io.run_for(5ms);
  }
  return pred();
}

TEST(SerialByteSource, ReadsBytesFromAPseudoTerminal) {
  testing::PtyDevice dev(temp_link("gaitd-tty-a"));
  boost::asio::io_context io;
  std::vector<std::uint8_t> got;
  SerialByteSource src(io, {dev.path().string(), 460800, {}}, [&](std::span<const std::uint8_t> b) {
    got.insert(got.end(), b.begin(), b.end());
  });
  src.start();
  ASSERT_TRUE(run_until(io, [&] { return src.state() == LinkState::kUp; }));
  std::vector<std::uint8_t> sent(10000);
  for (std::size_t i = 0; i < sent.size(); ++i)
    sent[i] = static_cast<std::uint8_t>(i * 7 + 3);
  dev.write(sent);
  ASSERT_TRUE(run_until(io, [&] { return got.size() >= sent.size(); }));
  EXPECT_EQ(got, sent);  // raw mode: every byte value passes unchanged (no CR/LF mapping)
  EXPECT_EQ(src.counters().bytes, sent.size());
  EXPECT_EQ(src.counters().opens, 1u);
  src.stop();
}

TEST(SerialByteSource, ReopensWhenTheDeviceComesBack) {
  testing::PtyDevice dev(temp_link("gaitd-tty-b"));
  boost::asio::io_context io;
  std::vector<LinkState> states;
  std::size_t bytes = 0;
  SerialSettings s{dev.path().string(), 115200, {20ms, 200ms}};
  SerialByteSource src(
      io, s, [&](std::span<const std::uint8_t> b) { bytes += b.size(); },
      [&](LinkState st, const std::string&) { states.push_back(st); });
  src.start();
  ASSERT_TRUE(run_until(io, [&] { return src.state() == LinkState::kUp; }));
  const std::uint8_t hello[] = {1, 2, 3};
  dev.write(hello);
  ASSERT_TRUE(run_until(io, [&] { return bytes == 3; }));

  dev.unplug();  // USB unplug: reads fail (down), then the path dangles (absent)
  ASSERT_TRUE(run_until(io, [&] { return src.state() != LinkState::kUp; }));
  // It keeps trying while the device is absent, and does not throw or stop.
  ASSERT_TRUE(run_until(io, [&] { return src.counters().open_failures >= 2; }));
  EXPECT_EQ(src.state(), LinkState::kAbsent);

  dev.plug();  // a new device behind the same path
  ASSERT_TRUE(run_until(io, [&] { return src.state() == LinkState::kUp; }));
  dev.write(hello);
  ASSERT_TRUE(run_until(io, [&] { return bytes == 6; }));
  EXPECT_EQ(src.counters().opens, 2u);
  EXPECT_GE(src.counters().read_errors, 1u);
  ASSERT_GE(states.size(), 3u);
  EXPECT_EQ(states.front(), LinkState::kUp);
  src.stop();
}

TEST(SerialByteSource, AMissingDeviceIsRetriedNotFatal) {
  boost::asio::io_context io;
  SerialByteSource src(io, {"/nonexistent/gaitd-tty", 115200, {10ms, 50ms}},
                       [](std::span<const std::uint8_t>) {});
  src.start();
  ASSERT_TRUE(run_until(io, [&] { return src.counters().open_failures >= 3; }));
  EXPECT_EQ(src.state(), LinkState::kAbsent);
  src.stop();
}

}  // namespace
}  // namespace gaitd::drivers
