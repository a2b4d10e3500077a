// The daemon's client server: a Unix stream socket on the daemon's io_context, lines in and
// lines out, protocol-agnostic (the JSON protocol lives above it).
//
// Single-threaded: every member is called from the io_context's thread, every handler runs
// there, nothing blocks it. Each client has a bounded write queue of shared line buffers, so a
// slow or stalled client never delays the pipeline or the other clients:
// - kStream lines (STRIDE, DEVICE pushes) are dropped while the client's queue holds more than
//   queue_bytes; kTelemetry lines (ATT) already past telemetry_queue_bytes (less), so that a
//   client falling behind loses telemetry first and keeps the rest of the room for the lines
//   that matter. The client later gets dropped_line(notice) in their place, and is
//   disconnected once it has missed more than drop_limit lines in a row, reading nothing in
//   between.
// - kReply lines are never dropped; one that would take the queue past hard_queue_bytes
//   disconnects the client (it sends requests but does not read).
//
// SIGPIPE: Asio sends with MSG_NOSIGNAL on Linux (boost/asio/detail/impl/socket_ops.ipp), so a
// client that went away gives EPIPE here, not a signal. The daemon should still ignore SIGPIPE
// for its other descriptors.
#pragma once

#include <sys/types.h>

#include <chrono>
#include <cstddef>
#include <cstdint>
#include <functional>
#include <map>
#include <memory>
#include <string>
#include <string_view>
#include <vector>

#include <boost/asio/io_context.hpp>
#include <boost/asio/local/stream_protocol.hpp>
#include <boost/asio/steady_timer.hpp>

namespace gaitd::daemon {

struct DropNotice {
  std::uint64_t lines = 0;      // stream and telemetry lines missed since the last notice
  std::uint64_t telemetry = 0;  // of them, telemetry lines
  std::uint64_t total = 0;      // lines missed since connect
};

struct ClientServerSettings {
  std::string path = "/run/gaitd/gaitd.sock";
  unsigned mode = 0660;  // chmod of the socket file after bind
  std::string group;     // "": leave the group; else chown the socket file to it (must exist)
  // >= 0: an already listening socket (systemd socket activation, sd_listen_fds): used as is,
  // never bound, chmod-ed or unlinked; path() then reports its bound address.
  int adopt_fd = -1;
  // Longer request lines: on_line(id, "", LineStatus::kTooLong) once, as soon as the limit is
  // passed (without waiting for the newline), then the rest of that line is discarded.
  std::size_t max_line_bytes = 4096;
  std::size_t max_clients = 256;                   // beyond: refusal_line, then closed (logged)
  std::size_t queue_bytes = 256 * 1024;            // soft limit: stream lines past it are dropped
  std::size_t telemetry_queue_bytes = 128 * 1024;  // telemetry lines past it are dropped
  std::size_t hard_queue_bytes = 1024 * 1024;      // a reply line past it disconnects the client
  // A client that has missed more than this many stream and telemetry lines in a row, without
  // reading any of its queue in between, is disconnected.
  std::uint64_t drop_limit = 10000;
  // The notice queued for a client that missed lines, in the gap's place: before the first
  // stream or telemetry line accepted after the gap, or when its queue has drained. Must end
  // with "\n". Empty function: no notice.
  std::function<std::string(const DropNotice&)> dropped_line;
  std::string refusal_line;  // sent to a connection refused for max_clients ("" = none)
  // How long close() / stop() wait for the last line to be written before closing anyway.
  std::chrono::milliseconds close_timeout{1000};
  int backlog = 64;  // listen(2)
};

enum class LineStatus { kOk, kTooLong };

// kReply: never dropped (only the hard limit applies); kStream: may be dropped past
// queue_bytes; kTelemetry: dropped first, past telemetry_queue_bytes.
enum class Priority { kReply, kStream, kTelemetry };

struct ClientInfo {
  std::uint64_t id = 0;
  pid_t pid = 0;  // SO_PEERCRED at accept
  uid_t uid = 0;
  gid_t gid = 0;
  std::uint64_t sent_lines = 0;         // written to the socket
  std::uint64_t dropped_lines = 0;      // stream and telemetry lines dropped since connect
  std::uint64_t dropped_telemetry = 0;  // of them, telemetry lines
  std::size_t queued_bytes = 0;         // queued or being written
};

class ClientServer {
 public:
  using ClientId = std::uint64_t;  // from 1, never reused within one ClientServer
  // All run on the io_context. They may call any member of the server (send, close, stop...).
  struct Handlers {
    std::function<void(ClientId)> on_connect;  // e.g. send VERSION
    // One request line without "\n" and a trailing "\r" (empty lines included).
    std::function<void(ClientId, std::string_view line, LineStatus)> on_line;
    // Once per connected client, whoever closed it; posted, so never from inside send(),
    // broadcast(), close() or stop(). Not called for clients still open when the server is
    // destroyed.
    std::function<void(ClientId, std::string_view reason)> on_disconnect;
  };

  // Binds, chmods, chowns and listens (or checks the adopted socket). Throws
  // std::runtime_error naming the path and the reason: another server answering on the path,
  // a missing directory, a file that is not a socket, bind/chmod/chown/listen failures.
  ClientServer(boost::asio::io_context& io, ClientServerSettings settings, Handlers handlers);
  ~ClientServer();  // closes everything at once; unlinks the socket file if ours
  ClientServer(const ClientServer&) = delete;
  ClientServer& operator=(const ClientServer&) = delete;

  void start();  // start accepting (connections before it wait in the backlog)

  // Queues one line ("\n" appended when missing). False when dropped (kStream or kTelemetry
  // over its limit), when it disconnected the client, or when there is no such (open) client.
  bool send(ClientId id, std::string line, Priority priority);
  // The same line to every client that filter accepts (empty filter: all), one shared buffer.
  // filter must not call into the server.
  void broadcast(std::string_view line, Priority priority,
                 const std::function<bool(ClientId)>& filter = {});
  // Queues last_line (may be empty), stops reading, closes once it is written (at most
  // close_timeout). The client is gone from clients() at once; on_disconnect follows.
  void close(ClientId id, std::string_view last_line, std::string_view reason = "closed by server");
  // Stops accepting, close()s every client with last_line, unlinks the socket file if ours.
  // The io_context runs out of work once the last lines are written (at most close_timeout).
  void stop(std::string_view last_line);

  std::size_t client_count() const { return clients_.size(); }
  std::vector<ClientInfo> clients() const;
  bool has_client(ClientId id) const { return clients_.contains(id); }
  const std::string& path() const { return path_; }

 private:
  struct Client;
  using ClientPtr = std::shared_ptr<Client>;

  void open_listener();
  void do_accept();
  void on_accepted(boost::asio::local::stream_protocol::socket socket);
  void do_read(const ClientPtr& c);
  void on_read(const ClientPtr& c, std::size_t n);
  // false when the line disconnected the client.
  bool enqueue(const ClientPtr& c, std::shared_ptr<const std::string> line, Priority priority);
  bool enqueue_reply(const ClientPtr& c, std::shared_ptr<const std::string> line);
  void queue_dropped_notice(const ClientPtr& c);
  void do_write(const ClientPtr& c);
  void on_written(const ClientPtr& c, std::size_t buffers);
  // Queues last_line and closes the socket once it is written (or close_timeout passed).
  void start_close(const ClientPtr& c, std::string_view last_line);
  void finish_close(const ClientPtr& c);
  // Removes an open client at once (error, EOF, not reading): logs and posts on_disconnect.
  void drop_client(const ClientPtr& c, std::string reason, bool warn);
  void post_disconnect(ClientId id, std::string reason);
  void unlink_socket_file();

  boost::asio::io_context& io_;
  ClientServerSettings settings_;
  Handlers handlers_;
  std::string path_;
  boost::asio::local::stream_protocol::acceptor acceptor_;
  boost::asio::steady_timer accept_retry_;
  std::map<ClientId, ClientPtr> clients_;  // open clients
  std::map<ClientId, ClientPtr> closing_;  // writing their last line, and refused connections
  ClientId next_id_ = 1;
  bool accepting_ = false;
  bool stopped_ = false;
  bool own_file_ = false;  // we bound path_: unlink it when done (if still the same inode)
  dev_t file_dev_ = 0;
  ino_t file_ino_ = 0;
  // Handlers hold a weak_ptr to this: after the server is gone they do nothing.
  std::shared_ptr<int> life_ = std::make_shared<int>(0);
};

}  // namespace gaitd::daemon
