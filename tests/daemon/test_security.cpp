// Issue 7, security (docs/security.md): who may reach gaitd's socket, what a client may do
// through it, and what the systemd units promise about both.
//
// gaitd runs as a child process with a simulated sensor. The tests that switch identity need
// root (the test suite runs as root): a forked child drops to nobody/nogroup (setgroups,
// setgid, setuid) before it connects, so that the kernel's permission check on the socket
// file is what decides, as for a lab user.
#include <fcntl.h>
#include <grp.h>
#include <poll.h>
#include <pwd.h>
#include <signal.h>
#include <spawn.h>
#include <sys/socket.h>
#include <sys/stat.h>
#include <sys/un.h>
#include <sys/wait.h>
#include <unistd.h>

#include <gtest/gtest.h>

#include <algorithm>
#include <cerrno>
#include <chrono>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <map>
#include <set>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include "gaitd_client.hpp"

namespace gaitd::testing {
namespace {

using namespace std::chrono_literals;
namespace fs = std::filesystem;

constexpr uid_t kNobody = 65534;
constexpr gid_t kNogroup = 65534;

std::string read_text(const std::string& path) {
  std::ifstream in(path);
  return {std::istreambuf_iterator<char>(in), {}};
}

// gaitd with its configuration in dir; log (stdout and stderr) in dir/gaitd.log. (Not
// sim_support.hpp's Child: the tests need gaitd's pid.) Killed and reaped at the end.
class Gaitd {
 public:
  Gaitd(const TempDir& dir, const std::string& config)
      : config_(dir / "gaitd.toml"), log_(dir / "gaitd.log") {
    write_file(config_, config);
    posix_spawn_file_actions_t fa;
    posix_spawn_file_actions_init(&fa);
    posix_spawn_file_actions_addopen(&fa, 1, log_.c_str(), O_WRONLY | O_CREAT | O_APPEND, 0644);
    posix_spawn_file_actions_adddup2(&fa, 1, 2);
    std::string exe = GAITD_EXE, opt = "--config";
    std::vector<char*> argv{exe.data(), opt.data(), config_.data(), nullptr};
    if (posix_spawn(&pid_, exe.c_str(), &fa, nullptr, argv.data(), environ) != 0)
      pid_ = -1;
    posix_spawn_file_actions_destroy(&fa);
  }
  ~Gaitd() {
    if (pid_ > 0) {
      ::kill(pid_, SIGKILL);
      wait();
    }
  }
  Gaitd(const Gaitd&) = delete;
  Gaitd& operator=(const Gaitd&) = delete;

  pid_t pid() const { return pid_; }
  bool running() {
    int status = 0;
    return pid_ > 0 && ::waitpid(pid_, &status, WNOHANG) == 0;
  }
  void signal(int sig) {
    if (pid_ > 0)
      ::kill(pid_, sig);
  }
  // The exit status (128: killed by a signal), at most 10 s after a SIGTERM, else SIGKILL.
  int wait() {
    if (pid_ <= 0)
      return -1;
    int status = 0;
    const auto end = Clock::now() + 10s;
    while (::waitpid(pid_, &status, WNOHANG) == 0) {
      if (Clock::now() > end)
        ::kill(pid_, SIGKILL);
      std::this_thread::sleep_for(10ms);
    }
    pid_ = -1;
    return WIFEXITED(status) ? WEXITSTATUS(status) : 128;
  }
  std::string log() const { return read_text(log_); }
  // Waits until the log contains text (gaitd logs unbuffered to stderr).
  bool log_has(const std::string& text, std::chrono::milliseconds timeout = 5s) const {
    const auto end = Clock::now() + timeout;
    while (Clock::now() < end) {
      if (log().find(text) != std::string::npos)
        return true;
      std::this_thread::sleep_for(20ms);
    }
    return log().find(text) != std::string::npos;
  }
  const std::string& config_path() const { return config_; }

 private:
  std::string config_, log_;
  pid_t pid_ = -1;
};

std::string sim_config(const std::string& socket, const std::string& store,
                       const std::string& extra_daemon = "") {
  return "[daemon]\nsocket = \"" + socket + "\"\nstore = \"" + store +
         "\"\nlog_level = \"info\"\n" + extra_daemon +
         "\n[[sensor]]\nname = \"left_foot\"\ntransport = \"sim\"\nspeed = 4\n";
}

// Waits for the socket file (gaitd binds before it listens; a connect then succeeds or waits
// in the backlog, so one successful connect as root means it is ready).
bool wait_listening(const std::string& path, std::chrono::milliseconds timeout = 10s) {
  try {
    Client c(path, timeout);
    return c.next("VERSION", timeout).has_value();
  } catch (const std::exception&) {
    return false;
  }
}

// The group the tests give the socket: an existing group that is neither root's nor
// nogroup. Debian has "users" (100); "dialout" (20) otherwise.
std::optional<std::pair<std::string, gid_t>> allowed_group() {
  for (const char* name : {"users", "dialout", "plugdev"}) {
    if (const group* g = ::getgrnam(name); g != nullptr && g->gr_gid != 0 && g->gr_gid != kNogroup)
      return std::make_pair(std::string(name), g->gr_gid);
  }
  return std::nullopt;
}

// Whether every folder from / down to dir lets "others" through (execute bit): else an
// unprivileged client could not reach any socket inside, whatever the socket's mode.
bool traversable_by_others(const fs::path& dir) {
  fs::path p;
  for (const auto& part : fs::absolute(dir)) {
    p /= part;
    struct stat st {};
    if (::stat(p.c_str(), &st) != 0 || (st.st_mode & S_IXOTH) == 0)
      return false;
  }
  return true;
}

// What a client running as another identity saw.
struct ConnectResult {
  int connect_errno = -1;  // 0: connected
  bool got_version = false;
  pid_t pid = 0;
};

// Forks a child that takes the identity (supplementary groups, gid, uid: in that order, the
// only order that works), connects to path and reads the first line (VERSION). Only
// async-signal-safe calls between fork and _exit.
ConnectResult connect_as(const std::string& path, uid_t uid, gid_t gid,
                         const std::vector<gid_t>& groups) {
  int pipefd[2];
  if (::pipe(pipefd) != 0)
    return {};
  sockaddr_un addr{};
  addr.sun_family = AF_UNIX;
  std::memcpy(addr.sun_path, path.c_str(), path.size() + 1);
  const pid_t pid = ::fork();
  if (pid == 0) {
    ::close(pipefd[0]);
    int report[2] = {-1, 0};  // connect errno, got VERSION
    if (::setgroups(groups.size(), groups.data()) != 0 || ::setgid(gid) != 0 ||
        ::setuid(uid) != 0 || ::getuid() != uid || ::geteuid() != uid) {
      report[0] = -2;  // could not switch
    } else {
      const int fd = ::socket(AF_UNIX, SOCK_STREAM | SOCK_CLOEXEC, 0);
      if (::connect(fd, reinterpret_cast<const sockaddr*>(&addr), sizeof addr) != 0) {
        report[0] = errno;
      } else {
        report[0] = 0;
        char buf[512];
        std::size_t got = 0;
        pollfd p{fd, POLLIN, 0};
        // Up to 5 s for the VERSION line.
        for (int i = 0; i < 50 && got < sizeof buf; ++i) {
          if (::poll(&p, 1, 100) <= 0)
            continue;
          const ssize_t n = ::read(fd, buf + got, sizeof buf - got);
          if (n <= 0)
            break;
          got += static_cast<std::size_t>(n);
          if (std::memchr(buf, '\n', got) != nullptr)
            break;
        }
        const char kVersion[] = "{\"class\":\"VERSION\"";
        report[1] =
            got >= sizeof kVersion - 1 && std::memcmp(buf, kVersion, sizeof kVersion - 1) == 0;
      }
      ::close(fd);
    }
    (void)!::write(pipefd[1], report, sizeof report);
    ::_exit(0);
  }
  ::close(pipefd[1]);
  ConnectResult r;
  r.pid = pid;
  int report[2] = {-1, 0};
  if (pid > 0) {
    pollfd p{pipefd[0], POLLIN, 0};
    if (::poll(&p, 1, 10000) == 1 && ::read(pipefd[0], report, sizeof report) == sizeof report) {
      r.connect_errno = report[0];
      r.got_version = report[1] != 0;
    }
    ::kill(pid, SIGKILL);  // a no-op once it has exited
    ::waitpid(pid, nullptr, 0);
  }
  ::close(pipefd[0]);
  return r;
}

// A runtime directory as systemd's RuntimeDirectory=gaitd makes it under a temporary folder:
// 0755, owned by gaitd's user (here the test's, root): only gaitd writes in it.
class SocketDirTest : public ::testing::Test {
 protected:
  void SetUp() override {
    if (::geteuid() != 0)
      GTEST_SKIP() << "needs root, to give the socket a group and to switch identity";
    group_ = allowed_group();
    if (!group_)
      GTEST_SKIP() << "no group users/dialout/plugdev on this host";
    fs::permissions(dir_.path(), fs::perms(0755));
    if (!traversable_by_others(dir_.path()))
      GTEST_SKIP() << dir_.path() << " is not traversable by others (TMPDIR?)";
    run_ = dir_.path() / "run";
    fs::create_directory(run_);
    fs::permissions(run_, fs::perms(0755));
    socket_ = (run_ / "gaitd.sock").string();
  }

  TempDir dir_;
  fs::path run_;
  std::string socket_;
  std::optional<std::pair<std::string, gid_t>> group_;
};

TEST_F(SocketDirTest, SocketIs0660WithTheConfiguredGroupInADirectoryOnlyGaitdWrites) {
  Gaitd g(dir_, sim_config(socket_, dir_ / "gaitd.db",
                           "socket_mode = \"0660\"\nsocket_group = \"" + group_->first + "\"\n"));
  ASSERT_TRUE(wait_listening(socket_)) << g.log();
  struct stat st {};
  ASSERT_EQ(::lstat(socket_.c_str(), &st), 0);
  EXPECT_TRUE(S_ISSOCK(st.st_mode));
  EXPECT_EQ(st.st_mode & 07777, 0660u) << std::oct << (st.st_mode & 07777);
  EXPECT_EQ(st.st_uid, ::geteuid());  // gaitd's user
  EXPECT_EQ(st.st_gid, group_->second) << "socket group, want " << group_->first;
  // The folder: gaitd's, written by nobody else (no group or other write bit, no sticky
  // sharing), so nobody can replace the socket with one of their own.
  struct stat dst {};
  ASSERT_EQ(::stat(run_.c_str(), &dst), 0);
  EXPECT_EQ(dst.st_uid, ::geteuid());
  EXPECT_EQ(dst.st_mode & 0022, 0u) << std::oct << (dst.st_mode & 07777);
  EXPECT_TRUE(g.log_has("listening on " + socket_ + " (mode 0660, group " + group_->first + ")"))
      << g.log();

  // The mode is what is configured, not the umask's: 0600 shuts the group out too.
  g.signal(SIGTERM);
  ASSERT_EQ(g.wait(), 0) << g.log();
  EXPECT_NE(::lstat(socket_.c_str(), &st), 0) << "socket file left behind";
  Gaitd g2(dir_, sim_config(socket_, dir_ / "gaitd.db", "socket_mode = \"0600\"\n"));
  ASSERT_TRUE(wait_listening(socket_)) << g2.log();
  ASSERT_EQ(::lstat(socket_.c_str(), &st), 0);
  EXPECT_EQ(st.st_mode & 07777, 0600u) << std::oct << (st.st_mode & 07777);
  const ConnectResult member = connect_as(socket_, kNobody, kNogroup, {group_->second});
  EXPECT_EQ(member.connect_errno, EACCES) << std::strerror(member.connect_errno);
}

TEST_F(SocketDirTest, OnlyMembersOfTheSocketGroupConnectAndTheirCredentialsAreLogged) {
  Gaitd g(dir_, sim_config(socket_, dir_ / "gaitd.db",
                           "socket_mode = \"0660\"\nsocket_group = \"" + group_->first + "\"\n"));
  ASSERT_TRUE(wait_listening(socket_)) << g.log();

  // nobody:nogroup with no supplementary group: the kernel refuses (write permission on the
  // socket file is needed to connect), gaitd never sees the attempt.
  const ConnectResult outsider = connect_as(socket_, kNobody, kNogroup, {});
  ASSERT_NE(outsider.connect_errno, -2) << "could not switch to nobody:nogroup";
  EXPECT_EQ(outsider.connect_errno, EACCES) << std::strerror(outsider.connect_errno);
  EXPECT_FALSE(outsider.got_version);

  // nobody:nogroup with the socket's group as a supplementary group (a lab user after
  // `usermod -aG gaitd`): connects and is served.
  const ConnectResult member = connect_as(socket_, kNobody, kNogroup, {group_->second});
  ASSERT_NE(member.connect_errno, -2);
  EXPECT_EQ(member.connect_errno, 0) << std::strerror(member.connect_errno);
  EXPECT_TRUE(member.got_version);
  // SO_PEERCRED: the client's pid, uid and (primary) gid are in gaitd's log.
  EXPECT_TRUE(g.log_has("connected (pid " + std::to_string(member.pid) + ", uid 65534, gid 65534)"))
      << g.log();

  // The group as primary group: the same.
  const ConnectResult primary = connect_as(socket_, kNobody, group_->second, {});
  EXPECT_EQ(primary.connect_errno, 0) << std::strerror(primary.connect_errno);
  EXPECT_TRUE(primary.got_version);
  EXPECT_TRUE(g.log_has("connected (pid " + std::to_string(primary.pid) + ", uid 65534, gid " +
                        std::to_string(group_->second) + ")"))
      << g.log();

  // The refused attempt left no trace in gaitd (the kernel refused it) and gaitd serves on.
  EXPECT_EQ(g.log().find("pid " + std::to_string(outsider.pid)), std::string::npos) << g.log();
  EXPECT_TRUE(g.running());
}

// ---- Requests ------------------------------------------------------------------------------

// The inodes of the sockets gaitd holds, and of every Unix socket of this network namespace.
std::set<std::string> socket_inodes_of(pid_t pid) {
  std::set<std::string> out;
  std::error_code ec;
  for (const auto& e : fs::directory_iterator("/proc/" + std::to_string(pid) + "/fd", ec)) {
    std::error_code ec2;
    const std::string target = fs::read_symlink(e.path(), ec2).string();
    if (!ec2 && target.rfind("socket:[", 0) == 0)
      out.insert(target.substr(8, target.size() - 9));
  }
  return out;
}

std::set<std::string> unix_socket_inodes() {
  std::set<std::string> out;
  std::ifstream in("/proc/net/unix");
  std::string line;
  std::getline(in, line);  // header: Num RefCount Protocol Flags Type St Inode Path
  while (std::getline(in, line)) {
    std::istringstream f(line);
    std::string num, ref, proto, flags, type, st, inode;
    if (f >> num >> ref >> proto >> flags >> type >> st >> inode)
      out.insert(inode);
  }
  return out;
}

// name -> (size, mtime) of every file under dir.
std::map<std::string, std::pair<std::uintmax_t, fs::file_time_type>> files_in(const fs::path& d) {
  std::map<std::string, std::pair<std::uintmax_t, fs::file_time_type>> out;
  for (const auto& e : fs::recursive_directory_iterator(d)) {
    const auto rel = fs::relative(e.path(), d).string();
    out[rel] = {e.is_regular_file() ? e.file_size() : 0, e.last_write_time()};
  }
  return out;
}

// Every request of the protocol, with every key, hostile values among them, and the commands
// a client might hope for (configuration, recording, shutdown): afterwards the configuration
// is as it was, no file appeared, vanished or changed but the store's, and every socket
// gaitd holds is a Unix socket.
TEST(Security, NoRequestWritesFilesChangesConfigurationOrOpensANetworkSocket) {
  TempDir dir;
  const std::string sock = dir / "gaitd.sock";
  Gaitd g(dir, sim_config(sock, dir / "gaitd.db", "record_dir = \"" + dir / "rec" + "\"\n"));
  Client c(sock);
  ASSERT_TRUE(c.next("VERSION")) << g.log();
  c.send("?WATCH={\"enable\":true};\n");
  ASSERT_TRUE(c.next("STRIDE", 15s)) << g.log();  // the store has a stride
  c.send("?WATCH={\"enable\":false};\n");
  ASSERT_TRUE(c.next("WATCH"));
  std::this_thread::sleep_for(200ms);

  const std::string config_before = read_text(g.config_path());
  const auto config_mtime = fs::last_write_time(g.config_path());
  const auto files_before = files_in(dir.path());
  const std::string store_files[] = {"gaitd.db", "gaitd.db-wal", "gaitd.db-shm", "gaitd.log"};

  // Each request and the classes of its replies, in order (streamed STRIDE/ATT/DEVICE
  // objects in between are skipped).
  using V = std::vector<std::string>;
  const std::vector<std::pair<std::string, V>> requests = {
      {"?VERSION;", {"VERSION"}},
      {"?WATCH={\"enable\":true,\"strides\":true,\"attitude\":true,\"rate\":1e300,"
       "\"device\":\"left_foot\"};",
       {"DEVICES", "WATCH"}},
      {"?WATCH={\"device\":\"../../../etc/passwd\"};", {"ERROR"}},
      {"?WATCH={\"device\":\"\"};", {"WATCH"}},
      {"?WATCH={\"enable\":false};", {"WATCH"}},
      {"?POLL;", {"POLL"}},
      {"?DEVICES;", {"DEVICES"}},
      {"?DEVICE;", {"DEVICE"}},
      {"?DEVICE={\"device\":\"left_foot\"};", {"DEVICE"}},
      {"?DEVICE={\"device\":\"/dev/ttyUSB0\"};", {"ERROR"}},
      {"?STATUS;", {"STATUS"}},
      {"?STRIDES;", {"STRIDES"}},
      {"?STRIDES={\"device\":\"left_foot\",\"since\":0,\"limit\":1000};", {"STRIDES"}},
      {"?STRIDES={\"device\":\"x'; DROP TABLE strides; --\"};", {"STRIDES"}},
      {"?STRIDES={\"device\":\"a\\\"); ATTACH DATABASE '/tmp/gaitd-evil' AS x; --\"};",
       {"STRIDES"}},
      {"?STRIDES={\"since\":18446744073709551615};", {"STRIDES"}},
      // Commands and keys gaitd does not have: each an ERROR.
      {"?CONFIG={\"store\":\"/tmp/gaitd-evil.db\"};", {"ERROR"}},
      {"?SET={\"socket_mode\":\"0666\"};", {"ERROR"}},
      {"?RELOAD;", {"ERROR"}},
      {"?RECORD={\"file\":\"/tmp/gaitd-evil.csv\"};", {"ERROR"}},
      {"?SHUTDOWN;", {"ERROR"}},
      {"?QUIT;", {"ERROR"}},
      {"?CONNECT={\"host\":\"127.0.0.1\",\"port\":80};", {"ERROR"}},
      {"?WATCH={\"enable\":true,\"file\":\"/tmp/gaitd-evil\"};", {"ERROR"}},
      {"?DEVICES={\"device\":\"left_foot\",\"record\":true};", {"ERROR"}},
      {"?STATUS={\"log_level\":\"trace\"};", {"ERROR"}},
  };
  for (const auto& [request, expected] : requests) {
    c.send(request + "\n");
    V got;
    while (got.size() < expected.size()) {
      auto j = c.object(10s);
      ASSERT_TRUE(j) << request << ": no answer; log:\n" << g.log();
      const std::string cls = (*j)["class"];
      const bool streamed =
          cls == "STRIDE" || cls == "ATT" || (cls == "DEVICE" && expected[0] != "DEVICE");
      if (streamed)
        continue;
      got.push_back(cls);
    }
    EXPECT_EQ(got, expected) << request;
  }
  EXPECT_TRUE(g.running()) << g.log();

  // gaitd holds Unix sockets only (its listener and this client), nothing else.
  const auto held = socket_inodes_of(g.pid());
  const auto unix_inodes = unix_socket_inodes();
  EXPECT_GE(held.size(), 2u);
  for (const std::string& inode : held)
    EXPECT_TRUE(unix_inodes.contains(inode))
        << "gaitd holds a socket that is not AF_UNIX: " << inode;

  // Nothing written but the store (and gaitd's log); the configuration untouched.
  EXPECT_EQ(read_text(g.config_path()), config_before);
  EXPECT_EQ(fs::last_write_time(g.config_path()), config_mtime);
  const auto files_after = files_in(dir.path());
  std::set<std::string> names_before, names_after;
  for (const auto& [n, v] : files_before)
    names_before.insert(n);
  for (const auto& [n, v] : files_after)
    names_after.insert(n);
  EXPECT_EQ(names_after, names_before);
  for (const auto& [name, v] : files_after) {
    if (std::find(std::begin(store_files), std::end(store_files), name) != std::end(store_files))
      continue;
    const auto it = files_before.find(name);
    if (it != files_before.end()) {
      EXPECT_EQ(v, it->second) << name << " changed";
    }
  }
  for (const char* f : {"/tmp/gaitd-evil.db", "/tmp/gaitd-evil.csv", "/tmp/gaitd-evil"})
    EXPECT_FALSE(fs::exists(f)) << f;
  // The store still has every stride (the "DROP TABLE" was a device name, bound as text).
  Client c2(sock);
  ASSERT_TRUE(c2.next("VERSION"));
  c2.send("?STATUS;\n");
  auto st = c2.next("STATUS");
  ASSERT_TRUE(st);
  EXPECT_GE((*st)["strides_stored"].get<int>(), 1);

  g.signal(SIGTERM);
  EXPECT_EQ(g.wait(), 0) << g.log();
}

// ---- The units -----------------------------------------------------------------------------

// The [Section] Key=Value lines of a unit file (comments dropped; repeated keys kept).
std::multimap<std::string, std::string> unit_settings(const std::string& path) {
  std::multimap<std::string, std::string> out;
  std::ifstream in(path);
  std::string line;
  while (std::getline(in, line)) {
    if (line.empty() || line[0] == '#' || line[0] == ';' || line[0] == '[')
      continue;
    const auto eq = line.find('=');
    if (eq != std::string::npos)
      out.emplace(line.substr(0, eq), line.substr(eq + 1));
  }
  return out;
}

std::vector<std::string> values(const std::multimap<std::string, std::string>& m,
                                const std::string& key) {
  std::vector<std::string> v;
  auto [a, b] = m.equal_range(key);
  for (auto it = a; it != b; ++it)
    v.push_back(it->second);
  return v;
}

// The socket's mode, group and folder as the shipped units make them, and the daemon's
// privileges: none.
TEST(Security, UnitsPutTheSocketInARuntimeDirectoryOnlyGaitdWritesAndGrantNoCapability) {
  const std::string src = GAITD_SOURCE_DIR;
  const auto svc = unit_settings(src + "/systemd/gaitd.service");
  const auto sock = unit_settings(src + "/systemd/gaitd.socket");
  ASSERT_FALSE(svc.empty());
  ASSERT_FALSE(sock.empty());
  using V = std::vector<std::string>;
  // /run/gaitd: made by systemd for user gaitd, 0755 (only gaitd and root write in it).
  EXPECT_EQ(values(svc, "User"), V{"gaitd"});
  EXPECT_EQ(values(svc, "RuntimeDirectory"), V{"gaitd"});
  EXPECT_EQ(values(svc, "RuntimeDirectoryMode"), V{"0755"});
  // The socket in it: 0660, gaitd:gaitd.
  EXPECT_EQ(values(sock, "ListenStream"), V{"/run/gaitd/gaitd.sock"});
  EXPECT_EQ(values(sock, "SocketMode"), V{"0660"});
  EXPECT_EQ(values(sock, "SocketUser"), V{"gaitd"});
  EXPECT_EQ(values(sock, "SocketGroup"), V{"gaitd"});
  EXPECT_EQ(values(sock, "DirectoryMode"), V{"0755"});
  // The configuration's default is the same path, and mode 0660.
  const std::string conf = read_text(src + "/systemd/gaitd.toml");
  EXPECT_NE(conf.find("#socket = \"/run/gaitd/gaitd.sock\""), std::string::npos);
  EXPECT_NE(conf.find("#socket_mode = \"0660\""), std::string::npos);
  // No capability at run time, no way to gain one, no IP sockets.
  EXPECT_EQ(values(svc, "CapabilityBoundingSet"), V{""});
  EXPECT_EQ(values(svc, "AmbientCapabilities"), V{""});
  EXPECT_EQ(values(svc, "NoNewPrivileges"), V{"yes"});
  EXPECT_EQ(values(svc, "RestrictAddressFamilies"), V{"AF_UNIX AF_CAN"});
  EXPECT_EQ(values(svc, "IPAddressDeny"), V{"any"});
  EXPECT_EQ(values(svc, "ProtectSystem"), V{"strict"});
  EXPECT_TRUE(values(svc, "ReadWritePaths").empty());  // state and runtime directories only
}

}  // namespace
}  // namespace gaitd::testing
