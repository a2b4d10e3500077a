// The notify protocol sender (daemon/src/notify.cpp) against a socket of the test's own: it
// never blocks, whether or not the service manager reads, and a state that a full queue
// refused is sent with the next message.
#include <gtest/gtest.h>

#include <sys/socket.h>
#include <sys/un.h>
#include <sys/wait.h>
#include <unistd.h>

#include <boost/asio/io_context.hpp>
#include <chrono>
#include <csignal>
#include <cstdlib>
#include <cstring>
#include <optional>
#include <string>
#include <thread>
#include <vector>

#include "gaitd_client.hpp"
#include "notify.hpp"

namespace gaitd::daemon {
namespace {

using namespace std::chrono_literals;
using gaitd::testing::NotifySocket;
using gaitd::testing::TempDir;

// NOTIFY_SOCKET set for one scope.
class NotifyEnv {
 public:
  explicit NotifyEnv(const std::string& address) { setenv("NOTIFY_SOCKET", address.c_str(), 1); }
  ~NotifyEnv() { unsetenv("NOTIFY_SOCKET"); }
  NotifyEnv(const NotifyEnv&) = delete;
  NotifyEnv& operator=(const NotifyEnv&) = delete;
};

// Every message waiting on the socket.
std::vector<std::string> drain(NotifySocket& s) {
  std::vector<std::string> out;
  while (auto m = s.recv(50ms))
    out.push_back(*m);
  return out;
}

// A manager that never reads: the queue fills, and the sender goes on at once (a child
// process does the sending, so that a sender that blocked fails the test instead of hanging
// it).
TEST(Notifier, NeverBlocksWhenTheManagerDoesNotRead) {
  TempDir dir;
  NotifySocket manager(dir / "notify.sock");
  NotifyEnv env(dir / "notify.sock");
  const pid_t pid = ::fork();
  ASSERT_GE(pid, 0);
  if (pid == 0) {
    boost::asio::io_context io;
    Notifier n(io);
    for (int i = 0; i < 2000; ++i)
      n.status("status " + std::to_string(i));
    n.stopping("stopping");
    ::_exit(n.dropped() > 0 ? 0 : 3);
  }
  int status = 0;
  bool exited = false;
  for (int i = 0; i < 200 && !exited; ++i) {  // up to 20 s
    exited = ::waitpid(pid, &status, WNOHANG) == pid;
    if (!exited)
      std::this_thread::sleep_for(100ms);
  }
  if (!exited) {
    ::kill(pid, SIGKILL);
    ::waitpid(pid, &status, 0);
  }
  ASSERT_TRUE(exited) << "the sender blocked on a full notify socket";
  ASSERT_TRUE(WIFEXITED(status));
  EXPECT_EQ(WEXITSTATUS(status), 0) << "no message was dropped: the queue never filled";
  const std::vector<std::string> got = drain(manager);
  ASSERT_FALSE(got.empty());
  EXPECT_EQ(got.front(), "STATUS=status 0");  // what fitted in the queue, in order
  EXPECT_LT(got.size(), 2000u);
}

// READY=1 refused by a full queue reaches the manager with the next message; the STATUS
// lines in between are lost, the state is not.
TEST(Notifier, AStateTheFullQueueRefusedGoesWithTheNextMessage) {
  TempDir dir;
  NotifySocket manager(dir / "notify.sock");
  NotifyEnv env(dir / "notify.sock");
  boost::asio::io_context io;
  Notifier n(io);
  ASSERT_TRUE(n.enabled());
  for (int i = 0; i < 100000 && n.dropped() == 0; ++i)
    n.status("filling " + std::to_string(i));
  ASSERT_GT(n.dropped(), 0u);
  const std::uint64_t before = n.dropped();
  n.ready("serving");
  EXPECT_EQ(n.dropped(), before + 1);
  const std::vector<std::string> old = drain(manager);
  for (const std::string& m : old)
    EXPECT_EQ(m.find("READY=1"), std::string::npos) << m;
  n.status("serving 2 sensors");
  const std::vector<std::string> got = drain(manager);
  ASSERT_EQ(got.size(), 1u);
  EXPECT_EQ(got[0], "READY=1\nSTATUS=serving 2 sensors");
  n.status("again");  // sent once only
  const std::vector<std::string> next = drain(manager);
  ASSERT_EQ(next.size(), 1u);
  EXPECT_EQ(next[0], "STATUS=again");
}

// NOTIFY_SOCKET may name a socket in the abstract namespace ('@' for the leading NUL).
TEST(Notifier, SendsToAnAbstractSocket) {
  const std::string name = "gaitd-test-notify-" + std::to_string(::getpid());
  const int fd = ::socket(AF_UNIX, SOCK_DGRAM | SOCK_CLOEXEC, 0);
  ASSERT_GE(fd, 0);
  sockaddr_un a{};
  a.sun_family = AF_UNIX;
  std::memcpy(a.sun_path + 1, name.data(), name.size());
  const auto len = static_cast<socklen_t>(offsetof(sockaddr_un, sun_path) + 1 + name.size());
  ASSERT_EQ(::bind(fd, reinterpret_cast<sockaddr*>(&a), len), 0) << std::strerror(errno);
  {
    NotifyEnv env("@" + name);
    boost::asio::io_context io;
    Notifier n(io);
    n.ready("up");
    EXPECT_EQ(n.dropped(), 0u);
  }
  char buf[256];
  const ssize_t got = ::recv(fd, buf, sizeof(buf), MSG_DONTWAIT);
  ::close(fd);
  ASSERT_GT(got, 0);
  EXPECT_EQ(std::string(buf, static_cast<std::size_t>(got)), "READY=1\nSTATUS=up");
}

}  // namespace
}  // namespace gaitd::daemon
