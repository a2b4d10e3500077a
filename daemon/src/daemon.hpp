// gaitd: one io_context; one pipeline per configured sensor (transport → decoder →
// temperature-indexed calibration → mounting → estimator); every stride committed to the
// store, then announced to the clients that watch it (proto/client-protocol.md); the state
// of every sensor followed and pushed as DEVICE objects; systemd told through sd_notify.
#pragma once

#include <boost/asio/io_context.hpp>
#include <boost/asio/signal_set.hpp>
#include <boost/asio/steady_timer.hpp>
#include <chrono>
#include <cstdint>
#include <filesystem>
#include <map>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "client_server.hpp"
#include "config.hpp"
#include "gaitd/drivers/sample_source.hpp"
#include "gaitd/estimator/calibration.hpp"
#include "gaitd/estimator/stride_estimator.hpp"
#include "gaitd/proto/client_protocol.hpp"
#include "notify.hpp"
#include "recorder.hpp"
#include "store.hpp"
#include "store_writer.hpp"

namespace gaitd::daemon {

inline constexpr const char* kRelease = GAITD_RELEASE;

struct DaemonOptions {
  std::string config_path;  // for SIGHUP: read again
  int listen_fd = -1;       // a socket passed by systemd (sd_listen_fds), or -1
};

class Daemon {
 public:
  // Opens the store and the socket (throws StoreError / std::runtime_error naming what
  // failed) and builds the sensors (throws proto::ConfigError for one that cannot be used).
  Daemon(boost::asio::io_context& io, DaemonOptions options, Config config);
  ~Daemon();

  // Starts the sensors, the server, the timers and the signal handling; tells systemd READY.
  void start();
  // Stops cleanly: the sensors closed, the recordings flushed, the session ended in the
  // store, clients sent SHUTDOWN; io.run() then returns once the last lines are written.
  void stop(const std::string& why);
  // SIGHUP: reads the configuration again; on success reopens the sensors with it (the
  // socket and the store stay: changing them needs a restart). On error keeps running as is.
  void reload();

  std::int64_t session() const { return session_; }

 private:
  struct Sensor;
  struct SourceSlot;
  struct ClientState {
    proto::client::WatchState watch;
    std::map<std::size_t, double> last_att_t;  // per sensor: sensor time of the last ATT sent
    std::uint64_t bad_requests = 0;            // answered with ERROR, for the log's rate limit
    std::chrono::steady_clock::time_point last_request;  // connect, or the last request line
  };

  drivers::SampleSource::SampleHandler sample_handler(std::size_t slot);
  drivers::SampleSource::StateHandler state_handler(std::size_t slot);
  drivers::SampleSource::DoneHandler done_handler(std::size_t slot);
  void build_sensors();
  std::filesystem::path recording_path(const std::string& what, const std::string& ext,
                                       double now_unix_s) const;
  void finish_sensor(Sensor& s);
  void start_sensors();
  void stop_sensors();
  void on_sample(Sensor& s, const est::RawSample& raw);
  void on_stride(Sensor& s, const est::StrideResult& r);
  void on_early(Sensor& s, const est::EarlyStride& e);
  std::function<bool(ClientServer::ClientId)> watching(const std::string& name,
                                                       bool proto::client::WatchState::*what);
  void announce_stride(const std::string& name, std::uint64_t index, const std::string& text,
                       const std::string& json, const StoreError* error);
  void send_attitude(Sensor& s);
  void on_link(Sensor& s, drivers::LinkState state, const std::string& detail);
  void on_source_done(std::size_t slot, std::exception_ptr e);
  void tick();
  void close_idle_clients(std::chrono::steady_clock::time_point now);
  void log_drops(SourceSlot& slot, std::chrono::steady_clock::time_point now);
  // Pushes DEVICE to watchers when the state changes, or when detail_changed.
  void update_state(Sensor& s, std::chrono::steady_clock::time_point now,
                    bool detail_changed = false);
  // Pushes DEVICE when the sensor's calibration warning or its notice started or ended
  // (rate-limited).
  void send_warnings(Sensor& s, std::chrono::steady_clock::time_point now);
  // Per sample: the notice "no foot-flat found" (foot_flat_notice.hpp) starts or ends.
  void track_foot_flats(Sensor& s);
  void wait_signal();
  void arm_test_fault_hooks();
  void wait_test_stall();
  const drivers::SampleSource* source_of(const Sensor& s) const;
  proto::client::DeviceInfo device_info(const Sensor& s) const;
  std::vector<proto::client::DeviceInfo> all_devices() const;
  proto::client::AttRecord att_record(const Sensor& s) const;
  proto::client::StatusInfo status_info() const;
  std::string summary() const;

  void on_connect(ClientServer::ClientId id);
  void on_line(ClientServer::ClientId id, std::string_view line, LineStatus status);
  void on_disconnect(ClientServer::ClientId id, std::string_view reason);
  void handle(ClientServer::ClientId id, const proto::client::Request& r);
  void reply(ClientServer::ClientId id, const proto::client::Json& j);
  void update_watchers();
  bool log_bad_request(ClientServer::ClientId id);
  Sensor* find_sensor(const std::string& name);

  boost::asio::io_context& io_;
  DaemonOptions options_;
  Config config_;
  Notifier notifier_;
  StoreLock store_lock_;  // taken before the store is opened: one gaitd per store
  Store store_;           // reads, sessions; the strides are written by writer_
  std::unique_ptr<StoreWriter> writer_;
  std::unique_ptr<ClientServer> server_;
  std::int64_t session_ = 0;
  double started_unix_s_ = 0.0;
  std::chrono::steady_clock::time_point started_;

  std::vector<std::unique_ptr<Sensor>> sensors_;
  std::vector<std::unique_ptr<SourceSlot>> sources_;
  std::map<ClientServer::ClientId, ClientState> clients_;
  std::size_t attitude_watchers_ = 0;
  std::size_t early_watchers_ = 0;
  std::uint64_t store_errors_ = 0;

  boost::asio::signal_set signals_;
  // Test builds only (GAITD_TEST_FAULT_HOOKS, see arm_test_fault_hooks()): SIGUSR2 stalls the
  // io_context. Declared in every build so that the class has one layout.
  std::unique_ptr<boost::asio::signal_set> test_stall_signal_;
  std::chrono::milliseconds test_stall_{0};
  boost::asio::steady_timer timer_;
  std::chrono::steady_clock::time_point last_status_;
  bool stopping_ = false;
};

}  // namespace gaitd::daemon
