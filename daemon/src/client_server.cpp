#include "client_server.hpp"

#include <fcntl.h>
#include <grp.h>
#include <sys/socket.h>
#include <sys/stat.h>
#include <sys/un.h>
#include <unistd.h>

#include <algorithm>
#include <array>
#include <cerrno>
#include <cstring>
#include <deque>
#include <filesystem>
#include <stdexcept>
#include <utility>

#include <spdlog/fmt/fmt.h>
#include <spdlog/spdlog.h>
#include <boost/asio/post.hpp>
#include <boost/asio/write.hpp>

namespace gaitd::daemon {

namespace {

using Socket = boost::asio::local::stream_protocol::socket;
using LinePtr = std::shared_ptr<const std::string>;

// Buffers per gather write: enough to empty a queue of short lines in few system calls.
constexpr std::size_t kMaxGather = 64;
// Pause before accepting again after EMFILE / ENFILE / ENOBUFS / ENOMEM (else a busy loop).
constexpr std::chrono::milliseconds kAcceptRetry{100};

std::string errno_text(int err) {
  return std::strerror(err);
}

LinePtr make_line(std::string_view text) {
  std::string s;
  s.reserve(text.size() + 1);
  s.append(text);
  if (s.empty() || s.back() != '\n')
    s.push_back('\n');
  return std::make_shared<const std::string>(std::move(s));
}

// Whether a server accepts connections on the socket file at path. A non-blocking connect
// succeeds, or gives EAGAIN when that server's backlog is full; a stale file gives
// ECONNREFUSED.
bool someone_listening(const std::string& path) {
  const int fd = ::socket(AF_UNIX, SOCK_STREAM | SOCK_NONBLOCK | SOCK_CLOEXEC, 0);
  if (fd < 0)
    throw std::runtime_error(fmt::format("{}: socket: {}", path, errno_text(errno)));
  sockaddr_un addr{};
  addr.sun_family = AF_UNIX;
  std::memcpy(addr.sun_path, path.c_str(), path.size() + 1);
  const int rc = ::connect(fd, reinterpret_cast<const sockaddr*>(&addr), sizeof addr);
  const int err = errno;
  ::close(fd);
  if (rc == 0 || err == EAGAIN || err == EINPROGRESS)
    return true;
  if (err == ECONNREFUSED || err == ENOENT)
    return false;
  throw std::runtime_error(
      fmt::format("{}: cannot check the existing socket: connect: {}", path, errno_text(err)));
}

}  // namespace

struct ClientServer::Client {
  Client(Socket s, boost::asio::io_context& io) : socket(std::move(s)), close_timer(io) {}

  ClientId id = 0;
  Socket socket;
  boost::asio::steady_timer close_timer;
  pid_t pid = 0;
  uid_t uid = static_cast<uid_t>(-1);
  gid_t gid = static_cast<gid_t>(-1);

  // Reading. partial holds at most max_line_bytes + 1 bytes (a trailing '\r' may follow).
  std::array<char, 8192> read_buf{};
  std::string partial;
  bool discarding = false;  // inside a too-long line: skip up to the next '\n'

  // Writing. queue.front() .. queue[in_flight - 1] are being written.
  std::deque<LinePtr> queue;
  std::vector<boost::asio::const_buffer> gather;
  std::size_t in_flight = 0;
  std::size_t queued_bytes = 0;
  bool writing = false;

  bool open = true;        // in clients_: reads, accepts lines
  bool closed = false;     // socket closed; late handlers do nothing
  bool connected = false;  // counted as a client (false: refused for max_clients)

  std::uint64_t sent_lines = 0;
  std::uint64_t dropped_lines = 0;
  std::uint64_t dropped_telemetry = 0;
  std::uint64_t missed_since_notice = 0;
  std::uint64_t telemetry_since_notice = 0;
  // Stream and telemetry lines dropped since the client last read (a write completed). Not
  // reset by a line accepted: a client that never reads, watching ATT and strides, would
  // otherwise stay connected while its strides trickle into the room ATT leaves.
  std::uint64_t missed_in_a_row = 0;
};

ClientServer::ClientServer(boost::asio::io_context& io, ClientServerSettings settings,
                           Handlers handlers)
    : io_(io),
      settings_(std::move(settings)),
      handlers_(std::move(handlers)),
      path_(settings_.path),
      acceptor_(io),
      accept_retry_(io) {
  try {
    open_listener();
  } catch (...) {
    unlink_socket_file();
    throw;
  }
}

ClientServer::~ClientServer() {
  life_.reset();  // pending handlers see it and return
  boost::system::error_code ignored;
  accept_retry_.cancel();
  acceptor_.close(ignored);
  for (auto* set : {&clients_, &closing_}) {
    for (auto& [id, c] : *set) {
      c->open = false;
      c->closed = true;
      c->close_timer.cancel();
      c->socket.close(ignored);
    }
    set->clear();
  }
  unlink_socket_file();
}

void ClientServer::open_listener() {
  if (settings_.adopt_fd >= 0) {
    const int fd = settings_.adopt_fd;
    int value = 0;
    socklen_t len = sizeof value;
    if (::getsockopt(fd, SOL_SOCKET, SO_DOMAIN, &value, &len) != 0)
      throw std::runtime_error(fmt::format("adopted socket (fd {}): {}", fd, errno_text(errno)));
    if (value != AF_UNIX)
      throw std::runtime_error(fmt::format("adopted socket (fd {}) is not a Unix socket", fd));
    len = sizeof value;
    if (::getsockopt(fd, SOL_SOCKET, SO_TYPE, &value, &len) != 0 || value != SOCK_STREAM)
      throw std::runtime_error(fmt::format("adopted socket (fd {}) is not a stream socket", fd));
    len = sizeof value;
    if (::getsockopt(fd, SOL_SOCKET, SO_ACCEPTCONN, &value, &len) != 0 || value == 0)
      throw std::runtime_error(fmt::format("adopted socket (fd {}) is not listening", fd));
    ::fcntl(fd, F_SETFD, FD_CLOEXEC);
    boost::system::error_code ec;
    acceptor_.assign(boost::asio::local::stream_protocol(), fd, ec);
    if (ec)
      throw std::runtime_error(fmt::format("adopted socket (fd {}): {}", fd, ec.message()));
    const auto local = acceptor_.local_endpoint(ec);
    if (!ec && !local.path().empty())
      path_ = local.path();
    spdlog::info("listening on {} (socket from systemd, fd {})", path_, fd);
    return;
  }

  const std::string& path = path_;
  if (path.empty())
    throw std::runtime_error("socket path is empty");
  if (path.size() >= sizeof(sockaddr_un::sun_path))
    throw std::runtime_error(fmt::format("{}: socket path longer than {} bytes", path,
                                         sizeof(sockaddr_un::sun_path) - 1));
  std::filesystem::path dir = std::filesystem::path(path).parent_path();
  if (dir.empty())
    dir = ".";
  struct stat st {};
  const bool dir_found = ::stat(dir.c_str(), &st) == 0;
  if (!dir_found || !S_ISDIR(st.st_mode)) {
    const std::string why = dir_found ? "not a directory" : errno_text(errno);
    throw std::runtime_error(fmt::format(
        "{}: directory {}: {} (gaitd does not create it; systemd's RuntimeDirectory= does)", path,
        dir.string(), why));
  }
  if (::lstat(path.c_str(), &st) == 0) {
    if (!S_ISSOCK(st.st_mode))
      throw std::runtime_error(fmt::format("{}: exists and is not a socket", path));
    if (someone_listening(path))
      throw std::runtime_error(fmt::format("another gaitd is listening on {}", path));
    if (::unlink(path.c_str()) != 0 && errno != ENOENT)
      throw std::runtime_error(
          fmt::format("{}: cannot remove the stale socket: {}", path, errno_text(errno)));
    spdlog::info("removed stale socket {}", path);
  }

  const int fd = ::socket(AF_UNIX, SOCK_STREAM | SOCK_CLOEXEC, 0);
  if (fd < 0)
    throw std::runtime_error(fmt::format("{}: socket: {}", path, errno_text(errno)));
  boost::system::error_code ec;
  acceptor_.assign(boost::asio::local::stream_protocol(), fd, ec);
  if (ec) {
    ::close(fd);
    throw std::runtime_error(fmt::format("{}: {}", path, ec.message()));
  }
  sockaddr_un addr{};
  addr.sun_family = AF_UNIX;
  std::memcpy(addr.sun_path, path.c_str(), path.size() + 1);
  // The socket file is created with its mode (through the umask, gaitd has one thread), not
  // chmod-ed by path afterwards: a path can be swapped for a symbolic link in between.
  const mode_t old_mask = ::umask(static_cast<mode_t>(~settings_.mode & 0777));
  const int bound = ::bind(fd, reinterpret_cast<const sockaddr*>(&addr), sizeof addr);
  const int bind_errno = errno;
  ::umask(old_mask);
  if (bound != 0)
    throw std::runtime_error(fmt::format("{}: bind: {}", path, errno_text(bind_errno)));
  own_file_ = true;
  const bool have_file = ::lstat(path.c_str(), &st) == 0;
  if (have_file) {
    file_dev_ = st.st_dev;
    file_ino_ = st.st_ino;
  }
  if (!have_file || !S_ISSOCK(st.st_mode) ||
      (st.st_mode & 07777) != static_cast<mode_t>(settings_.mode)) {
    throw std::runtime_error(
        fmt::format("{}: not the socket just bound with mode {:04o}", path, settings_.mode));
  }
  if (!settings_.group.empty()) {
    group gr{};
    group* found = nullptr;
    std::vector<char> buf(16384);
    int rc = 0;
    // ERANGE: a group with many members; grow the buffer (up to 16 MiB).
    while ((rc = ::getgrnam_r(settings_.group.c_str(), &gr, buf.data(), buf.size(), &found)) ==
               ERANGE &&
           buf.size() < (std::size_t{16} << 20)) {
      buf.resize(buf.size() * 4);
    }
    if (rc != 0)
      throw std::runtime_error(
          fmt::format("{}: group {}: {}", path, settings_.group, errno_text(rc)));
    if (found == nullptr)
      throw std::runtime_error(fmt::format("{}: unknown group {}", path, settings_.group));
    // The daemon's own group needs no chown (which the service's system-call filter refuses).
    // lchown: never through a symbolic link put in the socket's place.
    if (gr.gr_gid != ::getegid() && ::lchown(path.c_str(), static_cast<uid_t>(-1), gr.gr_gid) != 0)
      throw std::runtime_error(
          fmt::format("{}: chown to group {}: {}", path, settings_.group, errno_text(errno)));
  }
  if (::listen(fd, settings_.backlog) != 0)
    throw std::runtime_error(fmt::format("{}: listen: {}", path, errno_text(errno)));
  spdlog::info("listening on {} (mode {:04o}{}{})", path, settings_.mode,
               settings_.group.empty() ? "" : ", group ", settings_.group);
}

void ClientServer::start() {
  if (accepting_ || stopped_)
    return;
  accepting_ = true;
  do_accept();
}

void ClientServer::do_accept() {
  acceptor_.async_accept([this, life = std::weak_ptr<int>(life_)](boost::system::error_code ec,
                                                                  Socket socket) {
    if (life.expired() || !accepting_)
      return;
    if (!ec) {
      on_accepted(std::move(socket));
      if (accepting_)
        do_accept();
      return;
    }
    if (ec == boost::asio::error::operation_aborted)
      return;
    const int err = ec.value();
    if (err == EMFILE || err == ENFILE || err == ENOBUFS || err == ENOMEM) {
      spdlog::warn("{}: accept: {}; retrying in {} ms", path_, ec.message(), kAcceptRetry.count());
      accept_retry_.expires_after(kAcceptRetry);
      accept_retry_.async_wait([this, life](boost::system::error_code wait_ec) {
        if (life.expired() || wait_ec || !accepting_)
          return;
        do_accept();
      });
      return;
    }
    spdlog::warn("{}: accept: {}", path_, ec.message());  // e.g. ECONNABORTED
    do_accept();
  });
}

void ClientServer::on_accepted(Socket socket) {
  const int fd = socket.native_handle();
  ::fcntl(fd, F_SETFD, FD_CLOEXEC);
  auto c = std::make_shared<Client>(std::move(socket), io_);
  c->id = next_id_++;
  ucred cred{};
  socklen_t len = sizeof cred;
  if (::getsockopt(fd, SOL_SOCKET, SO_PEERCRED, &cred, &len) == 0) {
    c->pid = cred.pid;
    c->uid = cred.uid;
    c->gid = cred.gid;
  }
  if (clients_.size() >= settings_.max_clients) {
    spdlog::warn("refused a connection (pid {}, uid {}): {} clients already (max_clients)", c->pid,
                 c->uid, clients_.size());
    c->open = false;
    start_close(c, settings_.refusal_line);
    return;
  }
  c->connected = true;
  clients_.emplace(c->id, c);
  spdlog::info("client {} connected (pid {}, uid {}, gid {})", c->id, c->pid, c->uid, c->gid);
  if (handlers_.on_connect)
    handlers_.on_connect(c->id);
  if (c->open)
    do_read(c);
}

void ClientServer::do_read(const ClientPtr& c) {
  c->socket.async_read_some(
      boost::asio::buffer(c->read_buf),
      [this, c, life = std::weak_ptr<int>(life_)](boost::system::error_code ec, std::size_t n) {
        if (life.expired() || !c->open)
          return;
        if (ec) {
          drop_client(c,
                      ec == boost::asio::error::eof ? std::string("closed by client")
                                                    : "read error: " + ec.message(),
                      false);
          return;
        }
        on_read(c, n);
        if (c->open)
          do_read(c);
      });
}

void ClientServer::on_read(const ClientPtr& c, std::size_t n) {
  const std::size_t max = settings_.max_line_bytes;
  auto deliver = [&](std::string_view line, LineStatus status) {
    if (handlers_.on_line)
      handlers_.on_line(c->id, line, status);
  };
  std::string_view data(c->read_buf.data(), n);
  while (!data.empty() && c->open) {
    const std::size_t nl = data.find('\n');
    const bool complete = nl != std::string_view::npos;
    const std::string_view seg = data.substr(0, nl);
    data = complete ? data.substr(nl + 1) : std::string_view{};
    if (c->discarding) {
      c->discarding = !complete;
      continue;
    }
    if (!complete) {
      // Too long even if the next byte were the '\r' of "\r\n": say so now, keep nothing.
      if (c->partial.size() + seg.size() > max + 1) {
        c->partial.clear();
        c->discarding = true;
        deliver({}, LineStatus::kTooLong);
      } else {
        c->partial.append(seg);
      }
      continue;
    }
    std::string_view line = seg;
    if (!c->partial.empty()) {
      if (c->partial.size() + seg.size() <= max + 1) {
        c->partial.append(seg);
        line = c->partial;
      } else {
        line = {};  // over the limit either way; the content does not matter
        c->partial.clear();
        deliver({}, LineStatus::kTooLong);
        continue;
      }
    }
    if (!line.empty() && line.back() == '\r')
      line.remove_suffix(1);
    if (line.size() > max) {
      deliver({}, LineStatus::kTooLong);
    } else {
      deliver(line, LineStatus::kOk);
    }
    c->partial.clear();
  }
}

bool ClientServer::send(ClientId id, std::string line, Priority priority) {
  const auto it = clients_.find(id);
  if (it == clients_.end())
    return false;
  const ClientPtr c = it->second;
  if (line.empty() || line.back() != '\n')
    line.push_back('\n');
  return enqueue(c, std::make_shared<const std::string>(std::move(line)), priority);
}

void ClientServer::broadcast(std::string_view line, Priority priority,
                             const std::function<bool(ClientId)>& filter) {
  LinePtr shared;
  for (auto it = clients_.begin(); it != clients_.end();) {
    const ClientPtr c = it->second;
    ++it;  // enqueue may remove c from clients_
    if (filter && !filter(c->id))
      continue;
    if (!shared)
      shared = make_line(line);
    enqueue(c, shared, priority);
  }
}

bool ClientServer::enqueue(const ClientPtr& c, LinePtr line, Priority priority) {
  if (priority == Priority::kReply)
    return enqueue_reply(c, std::move(line));
  const bool telemetry = priority == Priority::kTelemetry;
  const std::size_t limit = telemetry
                                ? std::min(settings_.telemetry_queue_bytes, settings_.queue_bytes)
                                : settings_.queue_bytes;
  if (c->queued_bytes + line->size() > limit) {
    if (c->missed_since_notice == 0)
      spdlog::debug("client {}: queue full ({} bytes), dropping {} lines", c->id, c->queued_bytes,
                    telemetry ? "telemetry" : "stream");
    ++c->dropped_lines;
    ++c->missed_since_notice;
    if (telemetry) {
      ++c->dropped_telemetry;
      ++c->telemetry_since_notice;
    }
    ++c->missed_in_a_row;
    if (c->missed_in_a_row > settings_.drop_limit)
      drop_client(c, fmt::format("not reading, {} lines dropped", c->missed_in_a_row), true);
    return false;
  }
  if (c->missed_since_notice > 0) {
    queue_dropped_notice(c);  // in the gap's place, before this line
    if (!c->open)
      return false;
  }
  return enqueue_reply(c, std::move(line));
}

bool ClientServer::enqueue_reply(const ClientPtr& c, LinePtr line) {
  if (c->queued_bytes + line->size() > settings_.hard_queue_bytes) {
    drop_client(c,
                fmt::format("not reading, {} bytes queued, {} lines dropped", c->queued_bytes,
                            c->dropped_lines),
                true);
    return false;
  }
  c->queued_bytes += line->size();
  c->queue.push_back(std::move(line));
  if (!c->writing)
    do_write(c);
  return true;
}

void ClientServer::queue_dropped_notice(const ClientPtr& c) {
  const DropNotice notice{c->missed_since_notice, c->telemetry_since_notice, c->dropped_lines};
  c->missed_since_notice = 0;
  c->telemetry_since_notice = 0;
  if (!settings_.dropped_line)
    return;
  enqueue_reply(c, make_line(settings_.dropped_line(notice)));
}

void ClientServer::do_write(const ClientPtr& c) {
  if (c->closed || c->queue.empty())
    return;
  c->gather.clear();
  const std::size_t n = std::min(c->queue.size(), kMaxGather);
  for (std::size_t i = 0; i < n; ++i)
    c->gather.push_back(boost::asio::buffer(*c->queue[i]));
  c->in_flight = n;
  c->writing = true;
  boost::asio::async_write(
      c->socket, c->gather,
      [this, c, life = std::weak_ptr<int>(life_)](boost::system::error_code ec, std::size_t) {
        if (life.expired() || c->closed)
          return;
        c->writing = false;
        if (ec) {
          if (c->open) {
            drop_client(
                c,
                ec == boost::asio::error::broken_pipe || ec == boost::asio::error::connection_reset
                    ? "closed by client (" + ec.message() + ")"
                    : "write error: " + ec.message(),
                false);
          } else {
            finish_close(c);
          }
          return;
        }
        on_written(c, c->in_flight);
      });
}

void ClientServer::on_written(const ClientPtr& c, std::size_t buffers) {
  c->missed_in_a_row = 0;  // it reads
  for (std::size_t i = 0; i < buffers; ++i) {
    c->queued_bytes -= c->queue.front()->size();
    c->queue.pop_front();
    ++c->sent_lines;
  }
  c->in_flight = 0;
  if (c->queue.empty()) {
    if (!c->open) {
      finish_close(c);
      return;
    }
    if (c->missed_since_notice > 0)
      queue_dropped_notice(c);  // the queue drained: the client has room again
    return;
  }
  do_write(c);
}

void ClientServer::close(ClientId id, std::string_view last_line, std::string_view reason) {
  const auto it = clients_.find(id);
  if (it == clients_.end())
    return;
  const ClientPtr c = it->second;
  clients_.erase(it);
  c->open = false;
  spdlog::info("client {} (pid {}) disconnected: {}", c->id, c->pid, reason);
  post_disconnect(c->id, std::string(reason));
  start_close(c, last_line);
}

void ClientServer::start_close(const ClientPtr& c, std::string_view last_line) {
  closing_.emplace(c->id, c);
  if (!last_line.empty()) {
    // Past the limits on purpose: one more line, and the timer bounds the wait.
    LinePtr line = make_line(last_line);
    c->queued_bytes += line->size();
    c->queue.push_back(std::move(line));
  }
  if (c->queue.empty() && !c->writing) {
    finish_close(c);
    return;
  }
  if (!c->writing)
    do_write(c);
  c->close_timer.expires_after(settings_.close_timeout);
  c->close_timer.async_wait(
      [this, c, life = std::weak_ptr<int>(life_)](boost::system::error_code ec) {
        if (life.expired() || ec || c->closed)
          return;
        spdlog::debug("client {}: last line not written within {} ms", c->id,
                      settings_.close_timeout.count());
        finish_close(c);
      });
}

void ClientServer::finish_close(const ClientPtr& c) {
  if (c->closed)
    return;
  const ClientPtr keep = c;  // c may be the element erased below
  keep->closed = true;
  keep->close_timer.cancel();
  // Read what the client sent and we will not handle: closing a Unix socket with unread data
  // makes the peer's reads fail with ECONNRESET instead of reaching EOF after our last line.
  const int fd = keep->socket.native_handle();
  for (int i = 0; i < 16; ++i) {
    if (::recv(fd, keep->read_buf.data(), keep->read_buf.size(), MSG_DONTWAIT) <= 0)
      break;
  }
  boost::system::error_code ignored;
  keep->socket.shutdown(Socket::shutdown_both, ignored);
  keep->socket.close(ignored);
  closing_.erase(keep->id);
}

void ClientServer::drop_client(const ClientPtr& c, std::string reason, bool warn) {
  if (!c->open)
    return;
  const ClientPtr keep = c;  // c may be the element erased below
  keep->open = false;
  keep->closed = true;
  clients_.erase(keep->id);
  if (warn) {
    spdlog::warn("client {} (pid {}) disconnected: {}", keep->id, keep->pid, reason);
  } else {
    spdlog::info("client {} (pid {}) disconnected: {}", keep->id, keep->pid, reason);
  }
  boost::system::error_code ignored;
  keep->close_timer.cancel();
  keep->socket.close(ignored);
  post_disconnect(keep->id, std::move(reason));
}

void ClientServer::post_disconnect(ClientId id, std::string reason) {
  if (!handlers_.on_disconnect)
    return;
  boost::asio::post(io_, [this, id, reason = std::move(reason), life = std::weak_ptr<int>(life_)] {
    if (life.expired() || !handlers_.on_disconnect)
      return;
    handlers_.on_disconnect(id, reason);
  });
}

void ClientServer::stop(std::string_view last_line) {
  if (stopped_)
    return;
  stopped_ = true;
  accepting_ = false;
  boost::system::error_code ignored;
  accept_retry_.cancel();
  acceptor_.close(ignored);
  std::vector<ClientId> ids;
  ids.reserve(clients_.size());
  for (const auto& [id, c] : clients_)
    ids.push_back(id);
  for (const ClientId id : ids)
    close(id, last_line, "server stopping");
  unlink_socket_file();
  spdlog::info("stopped listening on {}", path_);
}

std::vector<ClientInfo> ClientServer::clients() const {
  std::vector<ClientInfo> out;
  out.reserve(clients_.size());
  for (const auto& [id, c] : clients_) {
    out.push_back({id, c->pid, c->uid, c->gid, c->sent_lines, c->dropped_lines,
                   c->dropped_telemetry, c->queued_bytes});
  }
  return out;
}

void ClientServer::unlink_socket_file() {
  if (!own_file_)
    return;
  own_file_ = false;
  // Only the file we bound: a newer gaitd may have replaced it meanwhile.
  struct stat st {};
  if (::lstat(path_.c_str(), &st) == 0 && S_ISSOCK(st.st_mode) && st.st_dev == file_dev_ &&
      st.st_ino == file_ino_) {
    ::unlink(path_.c_str());
  }
}

}  // namespace gaitd::daemon
