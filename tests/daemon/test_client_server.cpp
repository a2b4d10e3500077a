// The client server on real Unix sockets in a temporary directory: the io_context runs in the
// test thread (pump()), the clients are plain non-blocking POSIX sockets read between polls.
// SIGPIPE is left at its default on purpose: a write to a vanished client that raised it
// would kill the test (the server relies on Asio's MSG_NOSIGNAL).
#include "client_server.hpp"

#include <fcntl.h>
#include <grp.h>
#include <gtest/gtest.h>
#include <sys/socket.h>
#include <sys/stat.h>
#include <sys/un.h>
#include <unistd.h>

#include <atomic>
#include <cerrno>
#include <chrono>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <memory>
#include <random>
#include <stdexcept>
#include <string>
#include <thread>
#include <tuple>
#include <vector>

#include <boost/asio/io_context.hpp>

namespace gaitd::daemon {
namespace {

using namespace std::chrono_literals;
namespace fs = std::filesystem;
using ClientId = ClientServer::ClientId;

sockaddr_un unix_address(const std::string& path) {
  sockaddr_un addr{};
  addr.sun_family = AF_UNIX;
  std::memcpy(addr.sun_path, path.c_str(), path.size() + 1);
  return addr;
}

// A listening (or, with listen_too false, only bound) socket made by the test.
int bound_socket(const std::string& path, bool listen_too) {
  const int fd = ::socket(AF_UNIX, SOCK_STREAM | SOCK_CLOEXEC, 0);
  if (fd < 0)
    throw std::runtime_error("socket");
  const sockaddr_un addr = unix_address(path);
  if (::bind(fd, reinterpret_cast<const sockaddr*>(&addr), sizeof addr) != 0)
    throw std::runtime_error("bind " + path + ": " + std::strerror(errno));
  if (listen_too && ::listen(fd, 8) != 0)
    throw std::runtime_error("listen");
  return fd;
}

// A client: connects (blocking; the kernel completes it from the backlog), then non-blocking.
class TestClient {
 public:
  explicit TestClient(const std::string& path, int rcvbuf = 0) {
    fd_ = ::socket(AF_UNIX, SOCK_STREAM | SOCK_CLOEXEC, 0);
    if (fd_ < 0)
      throw std::runtime_error("socket");
    if (rcvbuf > 0)
      ::setsockopt(fd_, SOL_SOCKET, SO_RCVBUF, &rcvbuf, sizeof rcvbuf);
    const sockaddr_un addr = unix_address(path);
    if (::connect(fd_, reinterpret_cast<const sockaddr*>(&addr), sizeof addr) != 0) {
      const int err = errno;
      ::close(fd_);
      throw std::runtime_error("connect " + path + ": " + std::strerror(err));
    }
    ::fcntl(fd_, F_SETFL, ::fcntl(fd_, F_GETFL) | O_NONBLOCK);
  }
  ~TestClient() { close(); }
  TestClient(const TestClient&) = delete;
  TestClient& operator=(const TestClient&) = delete;

  void close() {
    if (fd_ >= 0)
      ::close(fd_);
    fd_ = -1;
  }
  // Writes what the socket takes now; returns the bytes written.
  std::size_t write_some(std::string_view data) {
    const ssize_t n = ::send(fd_, data.data(), data.size(), MSG_NOSIGNAL);
    return n > 0 ? static_cast<std::size_t>(n) : 0;
  }
  // Reads everything available; complete lines go to lines().
  void read_available() {
    if (fd_ < 0 || eof_)
      return;
    char buf[65536];
    while (true) {
      const ssize_t n = ::recv(fd_, buf, sizeof buf, 0);
      if (n > 0) {
        partial_.append(buf, static_cast<std::size_t>(n));
        continue;
      }
      if (n == 0 || (errno != EAGAIN && errno != EINTR)) {
        eof_ = true;
        error_ = n == 0 ? 0 : errno;
      }
      if (n < 0 && errno == EINTR)
        continue;
      break;
    }
    std::size_t start = 0;
    for (std::size_t nl; (nl = partial_.find('\n', start)) != std::string::npos; start = nl + 1)
      lines_.push_back(partial_.substr(start, nl - start));
    partial_.erase(0, start);
  }
  bool eof() const { return eof_; }
  int error() const { return error_; }  // errno when the stream ended with an error
  std::vector<std::string>& lines() { return lines_; }
  const std::string& partial() const { return partial_; }

 private:
  int fd_ = -1;
  bool eof_ = false;
  int error_ = 0;
  std::string partial_;
  std::vector<std::string> lines_;
};

// "DROPPED lines total", with " telemetry N" when some of them were telemetry lines.
std::string dropped_notice(const DropNotice& n) {
  return "DROPPED " + std::to_string(n.lines) + " " + std::to_string(n.total) +
         (n.telemetry > 0 ? " telemetry " + std::to_string(n.telemetry) : std::string()) + "\n";
}

class ClientServerTest : public ::testing::Test {
 protected:
  void SetUp() override {
    static std::atomic<int> counter{0};
    std::random_device rd;
    dir_ = fs::temp_directory_path() / ("gaitd-server-" + std::to_string(::getpid()) + "-" +
                                        std::to_string(counter++) + "-" + std::to_string(rd()));
    fs::create_directories(dir_);
  }
  void TearDown() override {
    server_.reset();
    io_.restart();
    io_.poll();
    std::error_code ec;
    fs::remove_all(dir_, ec);
  }

  std::string sock_path() const { return (dir_ / "gaitd.sock").string(); }

  ClientServerSettings settings() const {
    ClientServerSettings s;
    s.path = sock_path();
    s.dropped_line = dropped_notice;
    return s;
  }

  // Records every event; on_connect sends "VERSION"; on_line echoes "echo:LINE" when echo_.
  ClientServer::Handlers handlers() {
    ClientServer::Handlers h;
    h.on_connect = [this](ClientId id) {
      connected_.push_back(id);
      server_->send(id, "VERSION\n", Priority::kReply);
    };
    h.on_line = [this](ClientId id, std::string_view line, LineStatus status) {
      lines_.emplace_back(id, std::string(line), status);
      if (on_line_)
        on_line_(id, line, status);
    };
    h.on_disconnect = [this](ClientId id, std::string_view reason) {
      disconnects_.emplace_back(id, std::string(reason));
    };
    return h;
  }

  void make_server(ClientServerSettings s) {
    server_ = std::make_unique<ClientServer>(io_, std::move(s), handlers());
    server_->start();
  }

  void echo_lines() {
    on_line_ = [this](ClientId id, std::string_view line, LineStatus status) {
      server_->send(id, (status == LineStatus::kOk ? "echo:" : "toolong:") + std::string(line),
                    Priority::kReply);
    };
  }

  // Runs the io_context until pred() holds or the timeout passes.
  template <class P>
  bool pump(P pred, std::chrono::milliseconds timeout = 5000ms) {
    const auto end = std::chrono::steady_clock::now() + timeout;
    while (!pred()) {
      if (std::chrono::steady_clock::now() > end)
        return false;
      if (io_.stopped())
        io_.restart();
      if (io_.poll() == 0)
        std::this_thread::sleep_for(100us);
    }
    return true;
  }
  void pump_for(std::chrono::milliseconds t) {
    const auto end = std::chrono::steady_clock::now() + t;
    pump([&] { return std::chrono::steady_clock::now() > end; }, t + 1000ms);
  }

  // Until the client has n lines; false on timeout.
  bool lines_arrive(TestClient& c, std::size_t n) {
    return pump([&] {
      c.read_available();
      return c.lines().size() >= n;
    });
  }
  bool eof_arrives(TestClient& c) {
    return pump([&] {
      c.read_available();
      return c.eof();
    });
  }

  const ClientInfo* info(ClientId id) {
    infos_ = server_->clients();
    for (const auto& i : infos_)
      if (i.id == id)
        return &i;
    return nullptr;
  }

  fs::path dir_;
  boost::asio::io_context io_;
  std::unique_ptr<ClientServer> server_;
  std::function<void(ClientId, std::string_view, LineStatus)> on_line_;
  std::vector<ClientId> connected_;
  std::vector<std::tuple<ClientId, std::string, LineStatus>> lines_;
  std::vector<std::pair<ClientId, std::string>> disconnects_;
  std::vector<ClientInfo> infos_;
};

TEST_F(ClientServerTest, ConnectGetsOnConnectReplyAndPeerCredentials) {
  make_server(settings());
  TestClient c(sock_path());
  ASSERT_TRUE(lines_arrive(c, 1));
  EXPECT_EQ(c.lines(), std::vector<std::string>{"VERSION"});
  ASSERT_EQ(connected_.size(), 1u);
  ASSERT_TRUE(pump([&] { return info(connected_[0]) && info(connected_[0])->sent_lines == 1; }));
  const ClientInfo* i = info(connected_[0]);
  EXPECT_EQ(i->pid, ::getpid());
  EXPECT_EQ(i->uid, ::geteuid());
  EXPECT_EQ(i->gid, ::getegid());
  EXPECT_EQ(i->queued_bytes, 0u);
  EXPECT_EQ(server_->client_count(), 1u);

  c.close();
  ASSERT_TRUE(pump([&] { return !disconnects_.empty(); }));
  EXPECT_EQ(disconnects_[0].first, connected_[0]);
  EXPECT_EQ(disconnects_[0].second, "closed by client");
  EXPECT_EQ(server_->client_count(), 0u);
}

TEST_F(ClientServerTest, SplitsLinesWithinAndAcrossWritesAndStripsCR) {
  make_server(settings());
  echo_lines();
  TestClient c(sock_path());
  ASSERT_TRUE(lines_arrive(c, 1));  // VERSION
  ASSERT_EQ(c.write_some("one\ntwo\r\nthr"), 12u);
  ASSERT_TRUE(pump([&] { return lines_.size() == 2; }));
  pump_for(20ms);
  EXPECT_EQ(lines_.size(), 2u);  // "thr" waits for its newline
  ASSERT_EQ(c.write_some("ee\n\n?POLL;\r"), 11u);
  ASSERT_TRUE(pump([&] { return lines_.size() == 4; }));
  ASSERT_EQ(c.write_some("\n"), 1u);
  ASSERT_TRUE(lines_arrive(c, 6));
  EXPECT_EQ(c.lines(), (std::vector<std::string>{"VERSION", "echo:one", "echo:two", "echo:three",
                                                 "echo:", "echo:?POLL;"}));
  for (const auto& [id, line, status] : lines_)
    EXPECT_EQ(status, LineStatus::kOk) << line;
}

TEST_F(ClientServerTest, TooLongLinesAreReportedOnceAndTheConnectionGoesOn) {
  make_server(settings());  // max_line_bytes 4096
  echo_lines();
  TestClient c(sock_path());
  ASSERT_TRUE(lines_arrive(c, 1));
  // At the limit: 4096 bytes, with "\n", with "\r\n", and the "\r" arriving alone.
  const std::string at_limit(4096, 'a');
  for (const std::string& chunk : {at_limit + "\n", at_limit + "\r\n", at_limit + "\r"}) {
    std::size_t off = 0;
    ASSERT_TRUE(pump([&] {
      off += c.write_some(std::string_view(chunk).substr(off));
      return off == chunk.size();
    }));
  }
  ASSERT_TRUE(pump([&] { return lines_.size() == 2; }));
  pump_for(20ms);
  ASSERT_EQ(c.write_some("\n"), 1u);
  ASSERT_TRUE(pump([&] { return lines_.size() == 3; }));
  for (const auto& [id, line, status] : lines_) {
    EXPECT_EQ(status, LineStatus::kOk);
    EXPECT_EQ(line, at_limit);
  }
  // One byte over, then a normal line.
  lines_.clear();
  const std::string over = std::string(4097, 'b') + "\nping\n";
  std::size_t off = 0;
  ASSERT_TRUE(pump([&] {
    off += c.write_some(std::string_view(over).substr(off));
    return off == over.size() && lines_.size() == 2;
  }));
  EXPECT_EQ(std::get<2>(lines_[0]), LineStatus::kTooLong);
  EXPECT_EQ(std::get<1>(lines_[0]), "");
  EXPECT_EQ(std::get<1>(lines_[1]), "ping");
  EXPECT_EQ(std::get<2>(lines_[1]), LineStatus::kOk);

  // 1 MB without a newline: kTooLong arrives before the newline does, exactly once.
  lines_.clear();
  const std::string huge(1 << 20, 'x');
  off = 0;
  ASSERT_TRUE(pump([&] {
    off += c.write_some(std::string_view(huge).substr(off));
    return off == huge.size();
  }));
  ASSERT_TRUE(pump([&] { return !lines_.empty(); }));
  pump_for(50ms);  // the rest of the megabyte is read and discarded
  ASSERT_EQ(lines_.size(), 1u);
  EXPECT_EQ(std::get<2>(lines_[0]), LineStatus::kTooLong);
  ASSERT_EQ(c.write_some("\nnext\n"), 6u);
  ASSERT_TRUE(pump([&] { return lines_.size() == 2; }));
  EXPECT_EQ(std::get<1>(lines_[1]), "next");
  EXPECT_EQ(std::get<2>(lines_[1]), LineStatus::kOk);
  ASSERT_TRUE(lines_arrive(c, 8));
  EXPECT_EQ(c.lines()[4], "toolong:");
  EXPECT_EQ(c.lines()[5], "echo:ping");
  EXPECT_EQ(c.lines()[6], "toolong:");
  EXPECT_EQ(c.lines()[7], "echo:next");
  pump_for(20ms);
  EXPECT_EQ(lines_.size(), 2u);
}

TEST_F(ClientServerTest, RefusesConnectionsBeyondMaxClients) {
  auto s = settings();
  s.max_clients = 2;
  s.refusal_line = "BUSY";
  make_server(s);
  TestClient a(sock_path()), b(sock_path());
  ASSERT_TRUE(lines_arrive(a, 1));
  ASSERT_TRUE(lines_arrive(b, 1));
  TestClient refused(sock_path());
  ASSERT_TRUE(eof_arrives(refused));
  EXPECT_EQ(refused.lines(), std::vector<std::string>{"BUSY"});
  EXPECT_EQ(refused.error(), 0);  // a clean EOF after the line
  EXPECT_EQ(connected_.size(), 2u);
  EXPECT_EQ(server_->client_count(), 2u);
  EXPECT_TRUE(disconnects_.empty());  // never a client

  a.close();
  ASSERT_TRUE(pump([&] { return disconnects_.size() == 1; }));
  TestClient d(sock_path());
  ASSERT_TRUE(lines_arrive(d, 1));
  EXPECT_EQ(d.lines(), std::vector<std::string>{"VERSION"});
  EXPECT_EQ(connected_.size(), 3u);
}

TEST_F(ClientServerTest, StalledClientDoesNotDelayAHealthyOne) {
  auto s = settings();
  s.queue_bytes = 64 * 1024;
  s.drop_limit = 2000;
  make_server(s);
  TestClient stalled(sock_path(), 4096);  // never reads until the end
  ASSERT_TRUE(pump([&] { return connected_.size() == 1; }));
  TestClient healthy(sock_path());
  ASSERT_TRUE(lines_arrive(healthy, 1));
  ASSERT_EQ(connected_.size(), 2u);
  const ClientId stalled_id = connected_[0], healthy_id = connected_[1];

  // As fast as the healthy client reads: the next batch whenever its queue is short.
  constexpr int kLines = 20000;
  int produced = 0;
  const auto t0 = std::chrono::steady_clock::now();
  ASSERT_TRUE(pump(
      [&] {
        const ClientInfo* h = info(healthy_id);
        if (h == nullptr)
          return true;  // fails below
        for (int i = 0; i < 50 && produced < kLines && h->queued_bytes < 32 * 1024; ++i) {
          server_->broadcast(
              R"({"class":"ATT","device":"left_foot","n":)" + std::to_string(produced++) + "}\n",
              Priority::kStream, {});
        }
        healthy.read_available();
        return healthy.lines().size() >= kLines + 1;
      },
      10000ms));
  const auto elapsed = std::chrono::steady_clock::now() - t0;
  ASSERT_NE(info(healthy_id), nullptr);
  EXPECT_EQ(info(healthy_id)->dropped_lines, 0u);
  ASSERT_EQ(healthy.lines().size(), kLines + 1u);
  for (int i = 0; i < kLines; ++i) {
    ASSERT_EQ(healthy.lines()[i + 1u],
              R"({"class":"ATT","device":"left_foot","n":)" + std::to_string(i) + "}");
  }
  EXPECT_LT(elapsed, 5s);

  // The stalled one missed more than drop_limit lines in a row and was disconnected.
  EXPECT_EQ(info(stalled_id), nullptr);
  ASSERT_TRUE(pump([&] { return !disconnects_.empty(); }));
  ASSERT_EQ(disconnects_.size(), 1u);
  EXPECT_EQ(disconnects_[0].first, stalled_id);
  EXPECT_EQ(disconnects_[0].second, "not reading, 2001 lines dropped");
  // What it got before that is in order, without gaps, and then the stream ends.
  ASSERT_TRUE(eof_arrives(stalled));
  ASSERT_GT(stalled.lines().size(), 1u);
  EXPECT_LT(stalled.lines().size(), static_cast<std::size_t>(kLines));
  EXPECT_EQ(stalled.lines()[0], "VERSION");
  for (std::size_t i = 1; i < stalled.lines().size(); ++i) {
    ASSERT_EQ(stalled.lines()[i],
              R"({"class":"ATT","device":"left_foot","n":)" + std::to_string(i - 1) + "}");
  }
}

TEST_F(ClientServerTest, DroppedNoticeArrivesOnceTheClientDrains) {
  auto s = settings();
  s.queue_bytes = 16 * 1024;
  s.drop_limit = 100000;
  make_server(s);
  TestClient slow(sock_path());
  ASSERT_TRUE(lines_arrive(slow, 1));
  const ClientId id = connected_[0];
  constexpr int kLines = 20000;
  for (int i = 0; i < kLines; ++i)
    server_->broadcast("line " + std::to_string(i) + "\n", Priority::kStream, {});
  ASSERT_NE(info(id), nullptr);
  const std::uint64_t dropped = info(id)->dropped_lines;
  ASSERT_GT(dropped, 0u);
  ASSERT_LT(dropped, static_cast<std::uint64_t>(kLines));

  // Reading everything: the accepted lines in order, then the notice.
  const std::size_t accepted = kLines - dropped;
  ASSERT_TRUE(lines_arrive(slow, 1 + accepted + 1));
  for (std::size_t i = 0; i < accepted; ++i)
    ASSERT_EQ(slow.lines()[1 + i], "line " + std::to_string(i));
  EXPECT_EQ(slow.lines()[1 + accepted],
            "DROPPED " + std::to_string(dropped) + " " + std::to_string(dropped));
  server_->broadcast("after", Priority::kStream, {});
  ASSERT_TRUE(lines_arrive(slow, 1 + accepted + 2));
  EXPECT_EQ(slow.lines().back(), "after");
  ASSERT_NE(info(id), nullptr);
  EXPECT_EQ(info(id)->dropped_lines, dropped);
}

TEST_F(ClientServerTest, DroppedNoticeTakesTheGapsPlaceWhenRoomReturns) {
  auto s = settings();
  s.queue_bytes = 4096;
  make_server(s);
  TestClient slow(sock_path());
  ASSERT_TRUE(lines_arrive(slow, 1));
  const ClientId id = connected_[0];
  // Fill the socket and the queue, and miss some.
  int n = 0;
  while (info(id) != nullptr && info(id)->dropped_lines < 5)
    server_->broadcast("a" + std::to_string(n++), Priority::kStream, {});
  // Read until the queue has room again, then one more line: it follows the notice.
  ASSERT_NE(info(id), nullptr);
  ASSERT_TRUE(pump([&] {
    slow.read_available();
    return info(id)->queued_bytes < 1024;
  }));
  ASSERT_TRUE(server_->send(id, "marker", Priority::kStream));
  ASSERT_TRUE(pump([&] {
    slow.read_available();
    return !slow.lines().empty() && slow.lines().back() == "marker";
  }));
  const auto& got = slow.lines();
  ASSERT_GE(got.size(), 3u);
  EXPECT_EQ(got[got.size() - 2], "DROPPED 5 5");
  EXPECT_EQ(got[got.size() - 3], "a" + std::to_string(n - 6));  // the last accepted one
}

// A client behind on telemetry (ATT) loses telemetry first: once its queue holds more than
// telemetry_queue_bytes, telemetry is dropped and stream lines (STRIDE) still go in, up to
// queue_bytes. The notice says how many of the missed lines were telemetry.
TEST_F(ClientServerTest, TelemetryIsDroppedBeforeStreamLines) {
  auto s = settings();
  s.queue_bytes = 16 * 1024;
  s.telemetry_queue_bytes = 8 * 1024;
  s.drop_limit = 1000000;
  make_server(s);
  TestClient slow(sock_path(), 4096);  // reads only at the end
  ASSERT_TRUE(lines_arrive(slow, 1));
  const ClientId id = connected_[0];
  const std::string att = "att " + std::string(90, 'a');  // 95 bytes with its "\n"
  const std::string stride = "stride " + std::string(88, 's');
  // Fill the socket's buffers with telemetry until the queue itself grows.
  int att_sent = 0;
  while (info(id)->queued_bytes == 0 && att_sent < 100000) {
    ASSERT_TRUE(server_->send(id, att, Priority::kTelemetry));
    ++att_sent;
  }
  ASSERT_LT(att_sent, 100000) << "the socket never filled";
  // Interleaved 20 : 1, as ATT and STRIDE are: every stride is accepted until the queue is
  // full, telemetry stops at its own limit.
  int strides_accepted = 0, atts_dropped = 0, atts_accepted_late = 0;
  for (int i = 0; i < 2000; ++i) {
    if (i % 20 == 0) {
      if (!server_->send(id, stride + " " + std::to_string(i), Priority::kStream))
        break;
      ++strides_accepted;
      continue;
    }
    if (server_->send(id, att, Priority::kTelemetry)) {
      ++atts_accepted_late;
      EXPECT_LE(info(id)->queued_bytes, s.telemetry_queue_bytes);
    } else {
      ++atts_dropped;
    }
  }
  ASSERT_NE(info(id), nullptr);
  const ClientInfo ci = *info(id);  // a copy: info() refreshes what it points into
  // Strides went in after telemetry stopped: the half above telemetry_queue_bytes holds them,
  // each after a DROPPED notice for the telemetry missed before it (notices are never
  // dropped, and may pass queue_bytes by their own size).
  constexpr std::size_t kNotice = 40;  // "DROPPED 20 1232 telemetry 19\n" and longer
  EXPECT_GE(strides_accepted, static_cast<int>((16 - 8) * 1024 / (100 + kNotice)) - 1);
  EXPECT_GT(atts_dropped, 0);
  EXPECT_GT(ci.queued_bytes, s.telemetry_queue_bytes);
  EXPECT_LE(ci.queued_bytes, s.queue_bytes + kNotice);
  // Every line dropped so far was telemetry (the last stride refused aside).
  EXPECT_EQ(ci.dropped_telemetry, static_cast<std::uint64_t>(atts_dropped));
  EXPECT_GE(ci.dropped_lines, ci.dropped_telemetry);
  EXPECT_LE(ci.dropped_lines, ci.dropped_telemetry + 1);

  // Reading it all: every accepted stride arrives, and the notices count the telemetry.
  ASSERT_TRUE(pump([&] {
    slow.read_available();
    return info(id)->queued_bytes == 0 && !slow.lines().empty() &&
           slow.lines().back().rfind("DROPPED", 0) == 0;
  }));
  int strides_got = 0;
  std::uint64_t missed = 0, missed_telemetry = 0, total = 0;
  for (const std::string& l : slow.lines()) {
    strides_got += l.rfind("stride ", 0) == 0 ? 1 : 0;
    unsigned long long n = 0, t = 0, k = 0;
    const int got = std::sscanf(l.c_str(), "DROPPED %llu %llu telemetry %llu", &n, &t, &k);
    if (got >= 2) {
      missed += n;
      missed_telemetry += got == 3 ? k : 0;
      total = t;
    }
  }
  EXPECT_EQ(strides_got, strides_accepted);
  EXPECT_EQ(missed, ci.dropped_lines);
  EXPECT_EQ(missed_telemetry, ci.dropped_telemetry);
  EXPECT_EQ(total, ci.dropped_lines);
}

TEST_F(ClientServerTest, ReplyPastTheHardLimitDisconnects) {
  auto s = settings();
  s.queue_bytes = 16 * 1024;
  s.hard_queue_bytes = 64 * 1024;
  make_server(s);
  TestClient c(sock_path());
  ASSERT_TRUE(lines_arrive(c, 1));
  const ClientId id = connected_[0];
  const std::string reply(1023, 'r');
  int sent = 0;
  while (sent < 10000 && server_->send(id, reply, Priority::kReply))
    ++sent;
  ASSERT_LT(sent, 10000);  // the kernel's buffer plus 64 KiB, not more
  EXPECT_FALSE(server_->has_client(id));
  EXPECT_FALSE(server_->send(id, "x", Priority::kReply));
  ASSERT_TRUE(pump([&] { return !disconnects_.empty(); }));
  EXPECT_EQ(disconnects_[0].second.rfind("not reading, ", 0), 0u) << disconnects_[0].second;
}

TEST_F(ClientServerTest, StaleSocketIsReplacedLiveOneRefused) {
  ::close(bound_socket(sock_path(), false));  // a file nobody listens on
  ASSERT_TRUE(fs::is_socket(sock_path()));
  make_server(settings());
  {
    TestClient c(sock_path());
    ASSERT_TRUE(lines_arrive(c, 1));
  }
  try {
    ClientServer second(io_, settings(), {});
    FAIL() << "a second server on a live socket";
  } catch (const std::runtime_error& e) {
    EXPECT_EQ(std::string(e.what()), "another gaitd is listening on " + sock_path());
  }
  // The first server still has its file.
  TestClient c2(sock_path());
  ASSERT_TRUE(lines_arrive(c2, 1));
  EXPECT_EQ(c2.lines()[0], "VERSION");
}

TEST_F(ClientServerTest, RefusesAPathThatIsNoSocketAndAMissingDirectory) {
  auto s = settings();
  s.path = (dir_ / "plain").string();
  std::ofstream(s.path) << "x";
  try {
    ClientServer server(io_, s, {});
    FAIL();
  } catch (const std::runtime_error& e) {
    EXPECT_EQ(std::string(e.what()), s.path + ": exists and is not a socket");
  }
  EXPECT_TRUE(fs::is_regular_file(s.path));

  s.path = (dir_ / "missing" / "gaitd.sock").string();
  try {
    ClientServer server(io_, s, {});
    FAIL();
  } catch (const std::runtime_error& e) {
    const std::string what = e.what();
    EXPECT_NE(what.find("directory " + (dir_ / "missing").string()), std::string::npos) << what;
    EXPECT_NE(what.find("No such file or directory"), std::string::npos) << what;
  }
}

TEST_F(ClientServerTest, AppliesModeAndGroup) {
  auto s = settings();
  s.mode = 0660;
  const group* own = ::getgrgid(::getgid());
  ASSERT_NE(own, nullptr);
  s.group = own->gr_name;
  make_server(s);
  struct stat st {};
  ASSERT_EQ(::stat(sock_path().c_str(), &st), 0);
  EXPECT_TRUE(S_ISSOCK(st.st_mode));
  EXPECT_EQ(st.st_mode & 07777, 0660u);
  EXPECT_EQ(st.st_gid, ::getgid());
  server_.reset();
  EXPECT_FALSE(fs::exists(sock_path()));  // ours: removed

  s.mode = 0600;
  s.group.clear();
  make_server(s);
  ASSERT_EQ(::stat(sock_path().c_str(), &st), 0);
  EXPECT_EQ(st.st_mode & 07777, 0600u);
  server_.reset();

  s.group = "gaitd-no-such-group-42";
  try {
    ClientServer server(io_, s, {});
    FAIL();
  } catch (const std::runtime_error& e) {
    EXPECT_EQ(std::string(e.what()), sock_path() + ": unknown group gaitd-no-such-group-42");
  }
  EXPECT_FALSE(fs::exists(sock_path()));  // nothing left behind
}

TEST_F(ClientServerTest, AdoptsAListeningSocket) {
  const std::string path = (dir_ / "activated.sock").string();
  const int fd = bound_socket(path, true);
  auto s = settings();
  s.path = "/nonexistent/gaitd.sock";  // not used
  s.adopt_fd = fd;
  make_server(s);  // owns fd now
  EXPECT_EQ(server_->path(), path);
  echo_lines();
  TestClient c(path);
  ASSERT_TRUE(lines_arrive(c, 1));
  ASSERT_EQ(c.write_some("hi\n"), 3u);
  ASSERT_TRUE(lines_arrive(c, 2));
  EXPECT_EQ(c.lines()[1], "echo:hi");
  server_->stop("BYE");
  ASSERT_TRUE(eof_arrives(c));
  EXPECT_EQ(c.lines().back(), "BYE");
  server_.reset();
  EXPECT_TRUE(fs::is_socket(path));  // systemd's, not ours to remove

  // A socket that is not listening is refused.
  const int unlistened = bound_socket((dir_ / "b.sock").string(), false);
  s.adopt_fd = unlistened;
  EXPECT_THROW(ClientServer(io_, s, {}), std::runtime_error);
  ::close(unlistened);
}

TEST_F(ClientServerTest, StopSendsTheLastLineToAllAndRemovesTheFile) {
  auto s = settings();
  s.close_timeout = 300ms;
  s.queue_bytes = 16 * 1024;
  make_server(s);
  std::vector<std::unique_ptr<TestClient>> cs;
  for (int i = 0; i < 3; ++i) {
    cs.push_back(std::make_unique<TestClient>(sock_path()));
    ASSERT_TRUE(lines_arrive(*cs.back(), 1));
  }
  // A fourth that never reads, its queue full: stop() must not wait longer than close_timeout.
  TestClient stalled(sock_path());
  ASSERT_TRUE(pump([&] { return connected_.size() == 4; }));
  const std::string fill(999, 'f');
  ASSERT_TRUE(pump([&] {  // the io_context runs meanwhile: the kernel's buffer fills too
    server_->send(connected_[3], fill, Priority::kStream);
    return info(connected_[3]) == nullptr || info(connected_[3])->dropped_lines > 100;
  }));
  ASSERT_NE(info(connected_[3]), nullptr);

  server_->stop("SHUTDOWN");
  EXPECT_EQ(server_->client_count(), 0u);
  EXPECT_FALSE(fs::exists(sock_path()));
  EXPECT_THROW(TestClient late(sock_path()), std::runtime_error);
  const auto t0 = std::chrono::steady_clock::now();
  io_.restart();
  io_.run_for(3s);  // returns when the last close is done
  const auto elapsed = std::chrono::steady_clock::now() - t0;
  EXPECT_GE(elapsed, 250ms);  // the stalled client's close waited for the timeout
  EXPECT_LT(elapsed, 1s);
  for (auto& c : cs) {
    ASSERT_TRUE(eof_arrives(*c));
    EXPECT_EQ(c->lines(), (std::vector<std::string>{"VERSION", "SHUTDOWN"}));
  }
  ASSERT_EQ(disconnects_.size(), 4u);
  for (const auto& [id, reason] : disconnects_)
    EXPECT_EQ(reason, "server stopping");
  server_.reset();
}

TEST_F(ClientServerTest, BroadcastHonoursTheFilter) {
  make_server(settings());
  std::vector<std::unique_ptr<TestClient>> cs;
  for (int i = 0; i < 3; ++i) {
    cs.push_back(std::make_unique<TestClient>(sock_path()));
    ASSERT_TRUE(lines_arrive(*cs.back(), 1));
  }
  const ClientId middle = connected_[1];
  server_->broadcast("odd", Priority::kStream, [&](ClientId id) { return id != middle; });
  server_->broadcast("all\n", Priority::kReply, {});
  for (int i = 0; i < 3; ++i)
    ASSERT_TRUE(lines_arrive(*cs[i], i == 1 ? 2 : 3));
  pump_for(20ms);
  for (auto& c : cs)
    c->read_available();
  EXPECT_EQ(cs[0]->lines(), (std::vector<std::string>{"VERSION", "odd", "all"}));
  EXPECT_EQ(cs[1]->lines(), (std::vector<std::string>{"VERSION", "all"}));
  EXPECT_EQ(cs[2]->lines(), (std::vector<std::string>{"VERSION", "odd", "all"}));
}

TEST_F(ClientServerTest, CloseWritesTheLastLineFirst) {
  make_server(settings());
  on_line_ = [this](ClientId id, std::string_view line, LineStatus) {
    if (line == "quit") {
      server_->send(id, "ok", Priority::kReply);
      server_->close(id, "BYE");
      EXPECT_FALSE(server_->send(id, "late", Priority::kReply));
    }
  };
  TestClient c(sock_path());
  ASSERT_TRUE(lines_arrive(c, 1));
  ASSERT_EQ(c.write_some("quit\nignored\n"), 13u);
  ASSERT_TRUE(eof_arrives(c));
  EXPECT_EQ(c.lines(), (std::vector<std::string>{"VERSION", "ok", "BYE"}));
  EXPECT_EQ(c.error(), 0);
  ASSERT_TRUE(pump([&] { return !disconnects_.empty(); }));
  EXPECT_EQ(disconnects_[0].second, "closed by server");
  EXPECT_EQ(lines_.size(), 1u);  // nothing read after close()
}

TEST_F(ClientServerTest, VanishedClientGivesADisconnectNotASignal) {
  make_server(settings());
  {
    TestClient c(sock_path());  // connected in the backlog, gone before accept
  }
  ASSERT_TRUE(pump([&] { return !disconnects_.empty(); }));  // VERSION hit EPIPE, or EOF
  EXPECT_EQ(disconnects_[0].second.rfind("closed by client", 0), 0u) << disconnects_[0].second;
  EXPECT_EQ(server_->client_count(), 0u);
}

TEST_F(ClientServerTest, DestroyingTheServerWithWorkPendingIsSafe) {
  auto s = settings();
  s.queue_bytes = 16 * 1024;
  make_server(s);
  TestClient a(sock_path()), b(sock_path());
  ASSERT_TRUE(pump([&] { return connected_.size() == 2; }));
  for (int i = 0; i < 5000; ++i)
    server_->broadcast("data", Priority::kStream, {});
  server_->close(connected_[0], "BYE");
  server_.reset();  // writes, reads, a close timer and an on_disconnect still pending
  io_.restart();
  io_.run_for(200ms);
  EXPECT_TRUE(disconnects_.empty());  // not called after the server is gone
  EXPECT_TRUE(eof_arrives(a));
  EXPECT_TRUE(eof_arrives(b));
  EXPECT_FALSE(fs::exists(sock_path()));
}

}  // namespace
}  // namespace gaitd::daemon
