#include "daemon.hpp"

#include <spdlog/fmt/fmt.h>
#include <spdlog/spdlog.h>

#include <algorithm>
#include <cmath>
#include <csignal>
#include <cstdlib>
#include <fstream>
#include <iterator>
#include <stdexcept>
#include <thread>

#include "foot_flat_notice.hpp"
#include "gaitd/drivers/can_source.hpp"
#include "gaitd/drivers/sim_source.hpp"
#include "gaitd/proto/calibration_file.hpp"
#include "gaitd/proto/candump_log.hpp"

namespace gaitd::daemon {

namespace client = proto::client;
using Clock = std::chrono::steady_clock;

namespace {

double unix_now() {
  return std::chrono::duration<double>(std::chrono::system_clock::now().time_since_epoch()).count();
}

// Client text for the log: control bytes escaped, so that a request cannot forge log lines
// (a '\r') or send terminal escapes.
std::string log_safe(std::string_view text) {
  std::string out;
  for (const char ch : text) {
    const auto c = static_cast<unsigned char>(ch);
    if (c < 0x20 || c == 0x7f)
      out += fmt::format("\\x{:02x}", c);
    else
      out += ch;
  }
  return out;
}

constexpr auto kTick = std::chrono::milliseconds(100);  // state checks, flushes
constexpr auto kStatusEvery = std::chrono::seconds(5);  // systemd STATUS= lines
// DEVICE for a calibration warning or a notice that starts or ends at most this often per
// sensor (a temperature right at a table's end may cross it back and forth); tick() sends the
// last one.
constexpr auto kWarningsEvery = std::chrono::seconds(1);

// Why the calibration flags a sensor's samples (the state behind DEVICE "cal_warning").
enum class CalWarning { kNone, kBelow, kAbove, kUnknown };

}  // namespace

// One configured sensor: what follows its transport.
struct Daemon::Sensor {
  SensorConfig cfg;
  std::size_t index = 0;  // in sensors_
  est::Calibrator calibrator;
  est::StrideEstimator estimator;
  std::string calibration_file;  // "" when none (a unit conversion or the built-in table)
  std::size_t slot = 0;          // sources_[slot] feeds it
  std::string driver;
  drivers::LinkState link = drivers::LinkState::kOpening;
  std::string detail;
  client::DeviceState state = client::DeviceState::kReconnecting;
  bool have_sample = false;
  Clock::time_point last_sample{};
  bool ended = false;
  std::uint64_t samples = 0;
  std::uint64_t next_index = 0;
  std::string cal_source;  // DeviceInfo::cal_source: "file", "unit_conversion", ...
  std::optional<double> temp_c;
  bool temp_out_of_range_now = false;
  bool temp_unknown_now = false;
  CalWarning cal_warning = CalWarning::kNone;       // of the last sample
  CalWarning cal_warning_sent = CalWarning::kNone;  // in the last DEVICE sent to watchers
  // The notice "no foot-flat found" (foot_flat_notice.hpp, track_foot_flats()): the sample
  // time in motion without a foot-flat so far, s; the time of the sample before, s; the notice
  // on; on in the last DEVICE sent to watchers; when it last ended, how long it had lasted, s.
  double no_foot_flat_s = 0.0;
  double no_foot_flat_prev_t = std::nan("");
  bool no_foot_flat = false;
  bool no_foot_flat_sent = false;
  double no_foot_flat_lasted_s = 0.0;
  Clock::time_point warnings_sent_at{};      // the last DEVICE sent with either of them changed
  std::optional<std::string> latest_stride;  // the JSON object, for ?POLL
  std::unique_ptr<Recorder> recorder;

  Sensor(SensorConfig c, const est::EstimatorSettings& es, est::CalibrationTable table)
      : cfg(std::move(c)), calibrator(std::move(table)), estimator(es) {}
};

// One transport: a bus with several sensors, or one sensor's line, replay or simulation.
struct Daemon::SourceSlot {
  std::unique_ptr<drivers::SampleSource> source;
  std::vector<std::size_t> sensors;  // channel → index in sensors_
  std::string interface;             // a CAN bus: its interface
  std::ofstream candump;             // a CAN bus with a recorded sensor: every frame, candump -L
  std::string candump_path;
  std::uint64_t drops_logged = 0;                         // counters().drops when last logged
  std::chrono::steady_clock::time_point drops_logged_at;  // epoch: never yet
};

Daemon::Daemon(boost::asio::io_context& io, DaemonOptions options, Config config)
    : io_(io),
      options_(std::move(options)),
      config_(std::move(config)),
      notifier_(io),
      store_lock_(config_.store_path),
      store_(config_.store_path),
      writer_(std::make_unique<StoreWriter>(io, config_.store_path)),
      signals_(io, SIGINT, SIGTERM, SIGHUP),
      timer_(io) {
  ClientServerSettings ss;
  ss.path = config_.socket_path;
  ss.mode = config_.socket_mode;
  ss.group = config_.socket_group;
  ss.adopt_fd = options_.listen_fd;
  ss.max_line_bytes = client::kMaxRequestBytes;
  ss.max_clients = config_.max_clients;
  ss.queue_bytes = config_.client_queue_bytes;
  ss.hard_queue_bytes = std::max<std::size_t>(4 * config_.client_queue_bytes, 1 << 20);
  ss.drop_limit = config_.client_drop_limit;
  // ATT is dropped first: past half the queue, so that STRIDE and DEVICE keep the other half.
  ss.telemetry_queue_bytes = config_.client_queue_bytes / 2;
  ss.dropped_line = [](const DropNotice& n) {
    return client::line(client::dropped(n.lines, n.telemetry, n.total));
  };
  ss.refusal_line = client::line(
      client::error("too many clients (limit " + std::to_string(config_.max_clients) + ")"));
  ClientServer::Handlers h;
  h.on_connect = [this](ClientServer::ClientId id) { on_connect(id); };
  h.on_line = [this](ClientServer::ClientId id, std::string_view l, LineStatus st) {
    on_line(id, l, st);
  };
  h.on_disconnect = [this](ClientServer::ClientId id, std::string_view why) {
    on_disconnect(id, why);
  };
  server_ = std::make_unique<ClientServer>(io_, ss, std::move(h));
  build_sensors();
}

Daemon::~Daemon() = default;

// What a source reports, routed to the sensors of its slot (channel i = its i-th sensor).
drivers::SampleSource::SampleHandler Daemon::sample_handler(std::size_t slot) {
  return [this, slot](std::size_t channel, const est::RawSample& raw) {
    const auto& list = sources_[slot]->sensors;
    if (channel < list.size())
      on_sample(*sensors_[list[channel]], raw);
  };
}

drivers::SampleSource::StateHandler Daemon::state_handler(std::size_t slot) {
  return [this, slot](drivers::LinkState st, const std::string& detail) {
    for (std::size_t i : sources_[slot]->sensors)
      on_link(*sensors_[i], st, detail);
  };
}

drivers::SampleSource::DoneHandler Daemon::done_handler(std::size_t slot) {
  return [this, slot](std::exception_ptr e) { on_source_done(slot, e); };
}

// The sensors and their sources, from config_. CAN sensors on one interface share a source
// (two feet on one bus), as do sensors replayed from one candump log.
void Daemon::build_sensors() {
  sensors_.clear();
  sources_.clear();
  std::map<std::string, std::size_t> shared;  // "can:can0" or "candump:file" → slot
  std::map<std::size_t, std::vector<drivers::CanSensorSpec>> can_specs;
  for (const SensorConfig& c : config_.sensors) {
    // The calibration: the file, else what the transport's units need.
    est::CalibrationTable table;
    std::string cal_file;
    std::optional<drivers::SimSourceSettings> sim;
    if (c.transport == Transport::kSim) {
      drivers::SimSourceSettings ss;
      ss.unit.name = c.name;
      ss.unit.node = c.node < 0 ? 0 : c.node;
      ss.unit.trajectory.rate_hz = c.rate_hz;
      ss.unit.trajectory.stride_length_m = c.sim.stride_length_m;
      ss.unit.trajectory.stride_time_s = c.sim.stride_time_s;
      ss.unit.trajectory.heading_change_rad = c.sim.heading_change_deg * est::kDegToRad;
      ss.unit.trajectory.phase_offset_s = c.sim.phase_offset_s;
      ss.unit.trajectory.duration_s = c.sim.duration_s > 0.0 ? c.sim.duration_s : 60.0;
      ss.unit.quality = c.sim.quality;
      ss.unit.temp_c = c.sim.temp_c;
      ss.unit.seed = c.sim.seed;
      ss.endless = c.sim.duration_s <= 0.0;
      ss.speed = c.speed > 0.0 ? c.speed : 1.0;
      sim = ss;
    }
    if (c.calibration_table) {
      table = *c.calibration_table;
      cal_file = c.calibration;
    } else if (c.transport == Transport::kReplay && c.format != "candump") {
      table = est::CalibrationTable::unit_conversion(c.gyro_raw_per_radps, c.accel_raw_per_mps2);
    } else if ((c.transport == Transport::kUart && c.protocol == "native") ||
               ((c.transport == Transport::kCan ||
                 (c.transport == Transport::kReplay && c.format == "candump")) &&
                c.mapping.empty())) {
      throw proto::ConfigError(config_.source, c.line,
                               "sensor " + c.name +
                                   ": the native protocol carries raw counts: a calibration "
                                   "file is needed (calibration = \"...\")");
    }
    auto sensor = std::make_unique<Sensor>(c, config_.estimator_for(c), table);
    sensor->index = sensors_.size();
    sensor->calibration_file = cal_file;
    // DeviceInfo::cal_source ("simulated" is set below, with the simulated unit's table).
    if (c.calibration_table)
      sensor->cal_source = "file";
    else if (c.transport == Transport::kReplay && c.format != "candump")
      sensor->cal_source = "unit_conversion";
    else
      sensor->cal_source = "identity";
    Sensor& s = *sensor;
    sensors_.push_back(std::move(sensor));
    s.estimator.set_early(early_watchers_ > 0);
    const std::size_t si = s.index;

    std::string key;
    if (c.transport == Transport::kCan)
      key = "can:" + c.interface;
    else if (c.transport == Transport::kReplay && c.format == "candump")
      key = "candump:" + c.file;
    if (!key.empty()) {
      auto it = shared.find(key);
      if (it == shared.end()) {
        it = shared.emplace(key, sources_.size()).first;
        sources_.push_back(std::make_unique<SourceSlot>());
      }
      s.slot = it->second;
      sources_[s.slot]->sensors.push_back(si);
      drivers::CanSensorSpec spec{c.name, c.node, c.mapping};
      can_specs[s.slot].push_back(spec);
      s.driver = c.mapping.empty() ? "native CAN v1 node " + std::to_string(c.node)
                                   : "DBC mapping " + c.mapping;
      continue;  // the bus source is made once all its sensors are known
    }
    s.slot = sources_.size();
    sources_.push_back(std::make_unique<SourceSlot>());
    SourceSlot& slot = *sources_.back();
    slot.sensors.push_back(si);
    switch (c.transport) {
      case Transport::kUart: {
        drivers::SerialSettings ser;
        ser.device = c.device;
        ser.baud = c.baud;
        slot.source = drivers::make_serial_source(
            io_, ser,
            c.protocol == "xbus" ? drivers::UartProtocol::kXbus : drivers::UartProtocol::kNative,
            sample_handler(s.slot), state_handler(s.slot));
        break;
      }
      case Transport::kReplay: {
        drivers::ReplaySettings rs;
        rs.speed = c.speed;
        slot.source = drivers::make_csv_replay_source(io_, c.file, drivers::CsvReaderSettings{}, rs,
                                                      sample_handler(s.slot), done_handler(s.slot));
        break;
      }
      case Transport::kSim: {
        auto src = std::make_unique<drivers::SimSource>(io_, *sim, sample_handler(s.slot),
                                                        done_handler(s.slot));
        if (!c.calibration_table) {
          s.calibrator = est::Calibrator(src->unit().counts_table(c.sim.calibration_temps_c));
          s.calibration_file.clear();
          s.cal_source = "simulated";
        }
        slot.source = std::move(src);
        break;
      }
      case Transport::kCan:
        break;  // above
    }
    s.driver = slot.source->describe();
  }
  // The shared sources.
  for (auto& [slot, specs] : can_specs) {
    SourceSlot& sl = *sources_[slot];
    const SensorConfig& first = sensors_[sl.sensors.front()]->cfg;
    try {
      if (first.transport == Transport::kCan) {
        drivers::SocketCanSettings cs;
        cs.interface = first.interface;
        cs.fd = first.fd;
        cs.receive_buffer_bytes = static_cast<int>(config_.can_receive_buffer_bytes);
        sl.interface = first.interface;
        sl.source = drivers::make_socketcan_source(
            io_, cs, specs, sample_handler(slot), state_handler(slot),
            [this, slot](const proto::CanFrame& f) {
              SourceSlot& s = *sources_[slot];
              if (s.candump.is_open())
                s.candump << proto::format_candump_line(f, s.interface) << '\n';
            });
      } else {
        drivers::ReplaySettings rs;
        rs.speed = first.speed;
        sl.source = drivers::make_candump_replay_source(io_, first.file, rs, specs,
                                                        sample_handler(slot), done_handler(slot));
      }
    } catch (const proto::ConfigError&) {
      throw;
    } catch (const std::exception& e) {
      throw proto::ConfigError(config_.source, first.line,
                               "sensor " + first.name + ": " + e.what());
    }
  }
  // Stride indices continue from the store; recordings start.
  for (auto& sp : sensors_) {
    Sensor& s = *sp;
    s.next_index = store_.next_stride_index(s.cfg.name);
    if (s.driver.empty() || s.cfg.transport == Transport::kCan ||
        (s.cfg.transport == Transport::kReplay && s.cfg.format == "candump")) {
      const std::string bus = sources_[s.slot]->source->describe();
      s.driver = s.driver + " on " + bus;
    }
  }
}

// record_dir/session<N>-<what>-<UTC start, to the second><ext>.
std::filesystem::path Daemon::recording_path(const std::string& what, const std::string& ext,
                                             double now_unix_s) const {
  std::string name = "session" + std::to_string(session_) + "-" + what + "-" +
                     client::iso_time(now_unix_s).substr(0, 19) + ext;
  std::replace(name.begin(), name.end(), ':', '-');  // no ':' in file names
  return std::filesystem::path(config_.record_dir) / name;
}

void Daemon::start_sensors() {
  const double now = unix_now();
  for (auto& sp : sensors_) {
    Sensor& s = *sp;
    if (!s.cfg.record)
      continue;
    std::vector<std::string> comments{
        "gaitd " + std::string(kRelease) + " raw recording of sensor " + s.cfg.name + ", session " +
            std::to_string(session_) + ", started " + client::iso_time(now),
        "driver: " + s.driver,
        "values in the sensor's own units, before calibration",
    };
    if (!s.calibration_file.empty()) {
      comments.push_back("analyse: gaitd-offline --input THIS_FILE --calibration " +
                         s.calibration_file);
    }
    try {
      const std::filesystem::path file = recording_path(s.cfg.name, ".csv", now);
      if (s.calibration_file.empty()) {
        // The table in use (the simulator's, or a unit conversion) goes alongside.
        std::filesystem::path cal = file;
        cal.replace_extension(".calibration.json");
        std::filesystem::create_directories(cal.parent_path());
        proto::CalibrationMeta meta;
        meta.sensor = s.cfg.name;
        meta.description = "written by gaitd: the table in use for this recording";
        proto::save_calibration_file(cal, s.calibrator.table(), meta);
        comments.push_back("analyse: gaitd-offline --input THIS_FILE --calibration " +
                           cal.string());
      }
      s.recorder = std::make_unique<Recorder>(file, comments);
      spdlog::info("{}: recording raw samples to {}", s.cfg.name, file.string());
    } catch (const std::exception& e) {
      spdlog::error("{}: no raw recording: {}", s.cfg.name, e.what());
    }
  }
  // A CAN bus with a recorded sensor: the bus's frames as a candump log as well (gaitd-offline
  // --candump analyses it again).
  for (auto& slot : sources_) {
    if (slot->interface.empty())
      continue;
    bool record = false;
    for (std::size_t i : slot->sensors)
      record = record || sensors_[i]->cfg.record;
    if (!record)
      continue;
    slot->candump_path = recording_path(slot->interface, ".log", now).string();
    std::error_code ec;
    std::filesystem::create_directories(config_.record_dir, ec);
    slot->candump.open(slot->candump_path, std::ios::out | std::ios::trunc);
    if (!slot->candump) {
      spdlog::error("{}: no candump recording: cannot create {}", slot->interface,
                    slot->candump_path);
      continue;
    }
    spdlog::info("{}: recording the bus to {}", slot->interface, slot->candump_path);
  }
  for (auto& slot : sources_) {
    if (slot->source)
      slot->source->start();
  }
  for (auto& sp : sensors_) {
    const est::CalibrationTable& t = sp->calibrator.table();
    const std::string cal =
        sp->calibration_file.empty()
            ? ""
            : fmt::format(", calibration {} ({} point{}, {:g} to {:g} °C)", sp->calibration_file,
                          t.points().size(), t.points().size() == 1 ? "" : "s", t.min_temp_c(),
                          t.max_temp_c());
    spdlog::info("{}: {} ({}), {} Hz{}", sp->cfg.name, to_string(sp->cfg.transport), sp->driver,
                 sp->cfg.rate_hz, cal);
  }
}

// The samples the detector still holds: a stride they complete is kept. The recording is
// flushed.
void Daemon::finish_sensor(Sensor& s) {
  const auto out = s.estimator.finish();
  for (const est::EarlyStride& e : out.early)
    on_early(s, e);
  for (const est::StrideResult& r : out.strides)
    on_stride(s, r);
  if (s.recorder)
    s.recorder->flush();
}

void Daemon::stop_sensors() {
  for (auto& slot : sources_) {
    if (slot->source)
      slot->source->stop();
  }
  for (auto& sp : sensors_)
    finish_sensor(*sp);
  for (auto& slot : sources_) {
    if (slot->candump.is_open())
      slot->candump.flush();
  }
}

void Daemon::start() {
  started_ = Clock::now();
  started_unix_s_ = unix_now();
  std::string config_text;
  {
    std::ifstream in(options_.config_path);
    config_text.assign(std::istreambuf_iterator<char>(in), {});
  }
  session_ = store_.begin_session(started_unix_s_, kRelease, config_.source, config_text);
  server_->start();
  start_sensors();
  wait_signal();
  last_status_ = Clock::now();
  timer_.expires_after(kTick);
  timer_.async_wait([this](const boost::system::error_code& ec) {
    if (!ec)
      tick();
  });
  spdlog::info("gaitd {} serving on {} (session {}, store {}, {} sensor{})", kRelease,
               server_->path(), session_, config_.store_path, sensors_.size(),
               sensors_.size() == 1 ? "" : "s");
  notifier_.ready(summary());
  notifier_.start_watchdog();
  arm_test_fault_hooks();
}

// A fault hook for the watchdog test (tests/daemon/test_reliability.cpp): compiled only when
// the build has BUILD_TESTING on (daemon/CMakeLists.txt defines GAITD_TEST_FAULT_HOOKS; never
// the release preset), and armed only when GAITD_TEST_STALL_MS is set in the environment.
// Then each SIGUSR2 runs a handler that blocks the io_context's thread for that long, as a
// hung handler would: no request, sample or WATCHDOG=1 ping is handled meanwhile.
void Daemon::arm_test_fault_hooks() {
#ifdef GAITD_TEST_FAULT_HOOKS
  const char* ms = std::getenv("GAITD_TEST_STALL_MS");
  if (ms == nullptr || *ms == '\0' || test_stall_signal_)
    return;
  test_stall_ = std::chrono::milliseconds(std::strtol(ms, nullptr, 10));
  if (test_stall_.count() <= 0)
    return;
  spdlog::warn("test fault hook armed: SIGUSR2 stalls the io_context for {} ms",
               test_stall_.count());
  test_stall_signal_ = std::make_unique<boost::asio::signal_set>(io_, SIGUSR2);
  wait_test_stall();
#endif
}

void Daemon::wait_test_stall() {
  test_stall_signal_->async_wait([this](const boost::system::error_code& ec, int) {
    if (ec)
      return;
    spdlog::warn("test fault hook: stalling the io_context for {} ms", test_stall_.count());
    std::this_thread::sleep_for(test_stall_);
    spdlog::warn("test fault hook: stall over");
    wait_test_stall();
  });
}

// SIGHUP reloads; SIGTERM and SIGINT stop.
void Daemon::wait_signal() {
  signals_.async_wait([this](const boost::system::error_code& ec, int sig) {
    if (ec)
      return;
    if (sig == SIGHUP) {
      reload();
      return;
    }
    stop(sig == SIGTERM ? "SIGTERM" : "SIGINT");
  });
}

void Daemon::stop(const std::string& why) {
  if (stopping_)
    return;
  stopping_ = true;
  spdlog::info("stopping ({})", why);
  notifier_.stopping("stopping (" + why + ")");
  signals_.cancel();
  timer_.cancel();
  if (test_stall_signal_)
    test_stall_signal_->cancel();
  notifier_.stop_watchdog();
  stop_sensors();
  sources_.clear();
  writer_->flush();  // the last strides committed and announced before SHUTDOWN
  try {
    store_.end_session(session_, unix_now());
  } catch (const StoreError& e) {
    spdlog::error("{}", e.what());
  }
  server_->stop(client::line(client::shutdown("gaitd stopping (" + why + ")")));
}

void Daemon::reload() {
  // Re-arm first: a second SIGHUP during the reload is handled after it.
  wait_signal();
  notifier_.reloading();
  spdlog::info("SIGHUP: reading {} again", options_.config_path);
  Config next;
  try {
    next = load_config(options_.config_path);
  } catch (const proto::FileError& e) {
    spdlog::error("reload failed, keeping the running configuration: {}", e.what());
    notifier_.ready(summary());
    return;
  }
  if (next.socket_path != config_.socket_path || next.store_path != config_.store_path)
    spdlog::warn("reload: the socket and the store stay as they are until a restart");
  next.socket_path = config_.socket_path;
  next.store_path = config_.store_path;
  stop_sensors();
  Config old = std::move(config_);
  config_ = std::move(next);
  try {
    sources_.clear();
    build_sensors();
  } catch (const std::exception& e) {
    spdlog::error("reload failed, going back to the running configuration: {}", e.what());
    config_ = std::move(old);
    sources_.clear();
    build_sensors();
  }
  if (auto lvl = spdlog::level::from_str(config_.log_level); true)
    spdlog::set_level(lvl);
  start_sensors();
  // Clients are told the new list of devices.
  const std::string devs = client::line(client::devices(all_devices()));
  server_->broadcast(devs, Priority::kStream, [this](ClientServer::ClientId id) {
    auto it = clients_.find(id);
    return it != clients_.end() && it->second.watch.enable;
  });
  update_watchers();
  spdlog::info("reloaded: {} sensor{}", sensors_.size(), sensors_.size() == 1 ? "" : "s");
  notifier_.ready(summary());
}

// --- the pipeline -------------------------------------------------------------------------

void Daemon::on_sample(Sensor& s, const est::RawSample& raw) {
  if (stopping_)
    return;
  ++s.samples;
  s.have_sample = true;
  s.last_sample = Clock::now();
  if (raw.has_temp)
    s.temp_c = raw.temp_c;
  if (s.recorder)
    s.recorder->write(raw);
  est::ImuSample cal = s.calibrator.apply(raw);
  s.temp_out_of_range_now = (cal.flags & est::kTempOutOfRange) != 0;
  s.temp_unknown_now = (cal.flags & est::kTempUnknown) != 0;
  if (s.temp_out_of_range_now) {
    s.cal_warning =
        raw.temp_c < s.calibrator.table().min_temp_c() ? CalWarning::kBelow : CalWarning::kAbove;
  } else {
    s.cal_warning = s.temp_unknown_now ? CalWarning::kUnknown : CalWarning::kNone;
  }
  if (s.cal_warning != s.cal_warning_sent)
    send_warnings(s, s.last_sample);
  if (!s.cfg.mounting.isIdentity()) {
    cal.omega_b = s.cfg.mounting * cal.omega_b;
    cal.f_b = s.cfg.mounting * cal.f_b;
  }
  const auto out = s.estimator.feed(cal);
  for (const est::EarlyStride& e : out.early)
    on_early(s, e);
  for (const est::StrideResult& r : out.strides)
    on_stride(s, r);
  track_foot_flats(s);
  if (attitude_watchers_ > 0)
    send_attitude(s);
  if (s.state != client::DeviceState::kStreaming)
    update_state(s, s.last_sample);
}

// The notice "no foot-flat found for 10 s of motion" (foot_flat_notice.hpp), per sample: the
// sample time the estimator spends not aligned is counted, each step up to max_sample_gap_s (a
// pause of the samples or a jump of the sensor's clock is not motion), from the first sample,
// or from the heel-off of a too_long motion (on_stride); a foot-flat (aligned again) ends it. A
// unit lying still is aligned: nothing is counted.
void Daemon::track_foot_flats(Sensor& s) {
  const double t = s.estimator.last_sample_t_s();
  if (s.estimator.aligned()) {
    if (s.no_foot_flat) {
      s.no_foot_flat = false;
      s.no_foot_flat_lasted_s = s.no_foot_flat_s;
    }
    s.no_foot_flat_s = 0.0;
  } else if (std::isfinite(t) && std::isfinite(s.no_foot_flat_prev_t)) {
    s.no_foot_flat_s +=
        std::clamp(t - s.no_foot_flat_prev_t, 0.0, s.estimator.settings().max_sample_gap_s);
    if (s.no_foot_flat_s >= foot_flat::kNoticeAfterS)
      s.no_foot_flat = true;
  }
  if (std::isfinite(t))
    s.no_foot_flat_prev_t = t;
  if (s.no_foot_flat != s.no_foot_flat_sent)
    send_warnings(s, s.last_sample);
}

// The early estimate of the stride that will take s.next_index, to watchers that want it.
// Not stored: it is a preview, superseded by the STRIDE (stored, then announced) that
// follows; like ATT it is telemetry, the first to go when a client's queue fills.
void Daemon::on_early(Sensor& s, const est::EarlyStride& e) {
  if (early_watchers_ == 0)
    return;  // made before the last watcher left
  client::EarlyRecord rec;
  rec.device = s.cfg.name;
  rec.index = s.next_index;
  rec.session = session_;
  rec.time_unix_s = unix_now();
  rec.early = e;
  server_->broadcast(client::early_line(rec), Priority::kTelemetry,
                     watching(s.cfg.name, &client::WatchState::early));
}

// The filter of a broadcast to the clients whose watch is on, has `what` on, and takes
// the device `name`.
std::function<bool(ClientServer::ClientId)> Daemon::watching(const std::string& name,
                                                             bool client::WatchState::*what) {
  return [this, &name, what](ClientServer::ClientId id) {
    auto it = clients_.find(id);
    if (it == clients_.end())
      return false;
    const client::WatchState& w = it->second.watch;
    return w.enable && w.*what && (!w.device || *w.device == name);
  };
}

// Persist, then announce: a client never sees a stride that a crash could lose. The commit
// (an fsync) happens on the writer's thread; the stride is announced when it is done.
void Daemon::on_stride(Sensor& s, const est::StrideResult& r) {
  // The motion without a foot-flat began at its heel-off (track_foot_flats() goes on from there).
  if ((r.reasons & est::kTooLong) != 0 && std::isfinite(r.swing_s))
    s.no_foot_flat_s = r.swing_s;
  client::StrideRecord rec;
  rec.device = s.cfg.name;
  rec.index = s.next_index;
  rec.session = session_;
  rec.time_unix_s = unix_now();
  rec.result = r;
  std::string text = client::stride_line(rec);
  StoredStride st;
  st.device = rec.device;
  st.index = rec.index;
  st.session = session_;
  st.time_unix_s = rec.time_unix_s;
  st.t_start_s = r.t_start_s;
  st.t_end_s = r.t_end_s;
  st.length_m = r.length_m;
  st.valid = r.valid();
  if (!st.valid)
    st.reason = est::stride_reason_string(r.reasons);
  st.samples_lost = r.samples_lost;
  if (r.notes != est::kNoteNone)
    st.notes = est::stride_note_string(r.notes);
  // A gait event not found (not finite) is NULL in the store as it is absent from the JSON.
  const auto event = [](double x) { return std::isfinite(x) ? x : StoredStride::kUnknown; };
  st.t_pre_ic_s = event(r.t_pre_ic_s);
  st.t_fc_s = event(r.t_fc_s);
  st.t_ic_s = event(r.t_ic_s);
  st.stride_time_s = event(r.stride_time_s);
  st.stance_time_s = event(r.stance_time_s);
  st.swing_time_s = event(r.swing_time_s);
  st.json = text.substr(0, text.size() - 1);
  // The index is taken now: a stride the store refuses leaves a gap in the indices.
  ++s.next_index;
  if (s.recorder)
    s.recorder->flush();
  std::string json = st.json;
  writer_->submit(
      std::move(st),
      [this, name = s.cfg.name, index = rec.index, text = std::move(text), json = std::move(json)](
          const StoreError* e) { announce_stride(name, index, text, json, e); });
}

void Daemon::announce_stride(const std::string& name, std::uint64_t index, const std::string& text,
                             const std::string& json, const StoreError* error) {
  if (error != nullptr) {
    // Not announced: what a client is told must be in the store.
    if (store_errors_++ % 100 == 0)
      spdlog::error("{}: stride {} not stored, not announced ({} so far): {}", name, index,
                    store_errors_, error->what());
    return;
  }
  if (Sensor* s = find_sensor(name))
    s->latest_stride = json;
  server_->broadcast(text, Priority::kStream, watching(name, &client::WatchState::strides));
}

// Per sample while someone watches attitude: the attitude itself (its Euler angles, which
// the estimator computes when asked) only when an ATT line is due.
void Daemon::send_attitude(Sensor& s) {
  if (!s.estimator.live_attitude_known())
    return;
  const double t_s = s.estimator.live_attitude_t_s();
  std::optional<std::string> text;
  for (auto& [id, c] : clients_) {
    const client::WatchState& w = c.watch;
    if (!w.enable || !w.attitude || (w.device && *w.device != s.cfg.name))
      continue;
    const double rate = std::min({w.rate_hz, s.cfg.rate_hz, config_.watch_rate_max_hz});
    auto it = c.last_att_t.find(s.index);
    if (it != c.last_att_t.end() && t_s - it->second < 1.0 / rate - 0.25 / s.cfg.rate_hz &&
        t_s >= it->second)
      continue;
    if (!text)
      text = client::att_line(att_record(s));
    c.last_att_t[s.index] = t_s;
    server_->send(id, *text, Priority::kTelemetry);
  }
}

void Daemon::on_link(Sensor& s, drivers::LinkState state, const std::string& detail) {
  if (state == drivers::LinkState::kUp && s.link == drivers::LinkState::kUp) {
    // The link stays up: a condition of the bus (CAN bus-off, error-passive) begins, or ends
    // with an empty detail. Told to the log and to clients, as a state change would be.
    if (detail == s.detail)
      return;
    if (detail.empty())
      spdlog::info("{}: {}: the bus is back to normal ({})", s.cfg.name, s.driver, s.detail);
    else
      spdlog::warn("{}: {}", s.cfg.name, detail);
    s.detail = detail;
    update_state(s, Clock::now(), true);
    return;
  }
  if (state != s.link) {
    if (state == drivers::LinkState::kUp)
      spdlog::info("{}: {} up", s.cfg.name, s.driver);
    else if (state == drivers::LinkState::kDown || state == drivers::LinkState::kAbsent)
      spdlog::warn("{}: {}: {}", s.cfg.name, drivers::to_string(state), detail);
  }
  s.link = state;
  // The detail says what went wrong; an open link needs none.
  s.detail = state == drivers::LinkState::kUp ? std::string() : detail;
  update_state(s, Clock::now());
}

void Daemon::on_source_done(std::size_t slot, std::exception_ptr e) {
  std::string why = "end of the replay";
  if (e) {
    try {
      std::rethrow_exception(e);
    } catch (const std::exception& x) {
      why = x.what();
    }
  }
  for (std::size_t i : sources_[slot]->sensors) {
    Sensor& s = *sensors_[i];
    if (e)
      spdlog::error("{}: {}", s.cfg.name, why);
    else
      spdlog::info("{}: {} ({} samples)", s.cfg.name, why, s.samples);
    finish_sensor(s);
    // Its last strides committed and announced before it is reported ended (a client may
    // then ask the store for the whole walk). Blocks for a commit, once per replay.
    writer_->flush();
    s.ended = true;
    s.detail = why;
    update_state(s, Clock::now());
  }
}

void Daemon::update_state(Sensor& s, Clock::time_point now, bool detail_changed) {
  using client::DeviceState;
  DeviceState st;
  const drivers::LinkState link =
      source_of(s) != nullptr ? source_of(s)->state() : drivers::LinkState::kDown;
  if (s.ended) {
    st = DeviceState::kEnded;
  } else if (link != drivers::LinkState::kUp && s.cfg.transport != Transport::kReplay &&
             s.cfg.transport != Transport::kSim) {
    st = DeviceState::kReconnecting;
  } else if (s.have_sample &&
             now - s.last_sample <= std::chrono::duration<double>(config_.stale_after_s)) {
    st = DeviceState::kStreaming;
  } else {
    st = s.have_sample ? DeviceState::kStale : DeviceState::kReconnecting;
    if (link == drivers::LinkState::kUp && !s.have_sample)
      st = DeviceState::kStale;
  }
  if (st == s.state && !detail_changed)
    return;
  if (st != s.state)
    spdlog::info("{}: {} -> {}", s.cfg.name, client::to_string(s.state), client::to_string(st));
  s.state = st;
  if (s.cal_warning != s.cal_warning_sent) {
    const client::DeviceInfo d = device_info(s);
    if (d.cal_warning.empty())
      spdlog::info("{}: calibration warning over", s.cfg.name);
    else
      spdlog::warn("{}: {}", s.cfg.name, d.cal_warning);
  }
  s.cal_warning_sent = s.cal_warning;
  if (s.no_foot_flat != s.no_foot_flat_sent) {
    if (s.no_foot_flat)
      spdlog::warn("{}: {}", s.cfg.name, foot_flat::device_notice());
    else
      spdlog::info("{}: a foot-flat found again, after {} of motion without one", s.cfg.name,
                   foot_flat::seconds(s.no_foot_flat_lasted_s));
  }
  s.no_foot_flat_sent = s.no_foot_flat;
  s.warnings_sent_at = now;
  const std::string text = client::line(client::device(device_info(s)));
  server_->broadcast(text, Priority::kStream, [this](ClientServer::ClientId id) {
    auto it = clients_.find(id);
    return it != clients_.end() && it->second.watch.enable;
  });
}

// A calibration warning or the notice started or ended: DEVICE to the watchers, at most every
// kWarningsEvery (tick() retries, so the last state is always sent).
void Daemon::send_warnings(Sensor& s, Clock::time_point now) {
  if (s.warnings_sent_at != Clock::time_point{} && now - s.warnings_sent_at < kWarningsEvery)
    return;
  update_state(s, now, true);
}

void Daemon::tick() {
  const auto now = Clock::now();
  for (auto& s : sensors_) {
    update_state(*s, now);
    if (s->cal_warning != s->cal_warning_sent || s->no_foot_flat != s->no_foot_flat_sent)
      send_warnings(*s, now);
    if (s->recorder)
      s->recorder->flush();
  }
  for (auto& slot : sources_) {
    if (slot->candump.is_open())
      slot->candump.flush();
    log_drops(*slot, now);
  }
  close_idle_clients(now);
  if (now - last_status_ >= kStatusEvery) {
    last_status_ = now;
    notifier_.status(summary());
  }
  timer_.expires_at(timer_.expiry() + kTick);
  timer_.async_wait([this](const boost::system::error_code& ec) {
    if (!ec)
      tick();
  });
}

// Frames the kernel dropped (a CAN socket's queue overflowed: gaitd did not read in time, or
// the bus carries more than the buffer holds): the first at once, then at most one line per
// kDropLogEvery with what was dropped meanwhile. Counted in DEVICE either way.
void Daemon::log_drops(SourceSlot& slot, Clock::time_point now) {
  constexpr auto kDropLogEvery = std::chrono::seconds(10);
  if (!slot.source)
    return;
  const std::uint64_t drops = slot.source->counters().drops;
  if (drops <= slot.drops_logged ||
      (slot.drops_logged_at != Clock::time_point{} && now - slot.drops_logged_at < kDropLogEvery))
    return;
  const std::uint64_t n = drops - slot.drops_logged;
  const std::string why =
      slot.drops_logged != 0
          ? std::string()
          : fmt::format(
                "; the socket's receive queue overflowed: gaitd did not read in time "
                "(reported at most every {} s)",
                kDropLogEvery.count());
  spdlog::warn("{}: the kernel dropped {} frame{} ({} since the start){}", slot.source->describe(),
               n, n == 1 ? "" : "s", drops, why);
  slot.drops_logged = drops;
  slot.drops_logged_at = now;
}

// Like gpsd's: a connection that neither asks nor watches holds a client slot for nothing (a
// crashed or stuck client, a port scanner). Watching clients may stay silent for ever.
void Daemon::close_idle_clients(Clock::time_point now) {
  if (config_.client_idle_timeout_s <= 0.0)
    return;
  const auto limit = std::chrono::duration<double>(config_.client_idle_timeout_s);
  std::vector<ClientServer::ClientId> idle;
  for (const auto& [id, c] : clients_) {
    if (!c.watch.enable && now - c.last_request > limit)
      idle.push_back(id);
  }
  for (const ClientServer::ClientId id : idle) {
    const std::string secs = fmt::format("{:g}", config_.client_idle_timeout_s);
    server_->close(id,
                   client::line(client::error("no request for " + secs +
                                              " s while not watching: closing the connection")),
                   "idle, no request for " + secs + " s");
  }
}

std::string Daemon::summary() const {
  std::size_t streaming = 0;
  std::uint64_t strides = 0;
  for (const auto& s : sensors_) {
    streaming += s->state == client::DeviceState::kStreaming ? 1 : 0;
    strides += s->estimator.counters().strides;
  }
  return std::to_string(streaming) + "/" + std::to_string(sensors_.size()) +
         " sensors streaming, " + std::to_string(strides) + " strides this session, " +
         std::to_string(server_->client_count()) + " clients";
}

client::DeviceInfo Daemon::device_info(const Sensor& s) const {
  client::DeviceInfo d;
  d.name = s.cfg.name;
  d.transport = std::string(to_string(s.cfg.transport));
  switch (s.cfg.transport) {
    case Transport::kCan:
      d.path = s.cfg.interface;
      break;
    case Transport::kUart:
      d.path = s.cfg.device;
      break;
    case Transport::kReplay:
      d.path = s.cfg.file;
      break;
    case Transport::kSim:
      break;
  }
  d.driver = s.driver;
  d.state = s.state;
  d.detail = s.detail;
  d.rate_hz = s.cfg.rate_hz;
  d.calibration = s.calibration_file;
  d.cal_source = s.cal_source;
  d.cal_min_c = s.calibrator.table().min_temp_c();
  d.cal_max_c = s.calibrator.table().max_temp_c();
  d.cal_points = s.calibrator.table().points().size();
  if (s.cfg.calibration_ranges && !s.calibration_file.empty()) {
    d.cal_gyro_range_dps = s.cfg.calibration_ranges->gyro_dps;
    d.cal_accel_range_g = s.cfg.calibration_ranges->accel_g;
  }
  d.temp_c = s.temp_c;
  d.temp_out_of_range_now = s.temp_out_of_range_now;
  d.temp_unknown_now = s.temp_unknown_now;
  d.cal_warning = client::calibration_warning(d);
  d.aligned = s.estimator.aligned();
  if (s.no_foot_flat)
    d.notice = foot_flat::device_notice();
  const drivers::SourceCounters sc =
      source_of(s) != nullptr ? source_of(s)->counters() : drivers::SourceCounters{};
  const est::EstimatorCounters& ec = s.estimator.counters();
  client::DeviceCounters& k = d.counters;
  k.frames = sc.frames;  // for a CAN bus: the bus's, shared by its sensors
  k.samples = s.samples;
  k.decode_errors = sc.decode_errors;
  k.drops = sc.drops;
  k.bus_errors = sc.bus_errors;
  k.counter_gaps = ec.counter_gaps;
  k.reopens = sc.reopens;
  k.strides = ec.strides;
  k.invalid_strides = ec.invalid_strides;
  k.saturated = ec.saturated;
  k.non_finite = ec.non_finite;
  k.implausible = ec.implausible;
  k.time_backwards = ec.time_backwards;
  k.time_jumps = ec.time_jumps;
  k.temp_out_of_range = ec.temp_out_of_range;
  k.temp_unknown = ec.temp_unknown;
  k.missing_channel = ec.missing_channel;
  k.too_long = ec.too_long;
  k.ignored_motions = ec.ignored_motions;
  return d;
}

// The sensor's transport; nullptr once the sources are gone (stopping, or a failed reload).
const drivers::SampleSource* Daemon::source_of(const Sensor& s) const {
  return s.slot < sources_.size() ? sources_[s.slot]->source.get() : nullptr;
}

std::vector<client::DeviceInfo> Daemon::all_devices() const {
  std::vector<client::DeviceInfo> v;
  for (const auto& s : sensors_)
    v.push_back(device_info(*s));
  return v;
}

client::AttRecord Daemon::att_record(const Sensor& s) const {
  const auto& live = s.estimator.live_attitude();
  client::AttRecord a;
  a.device = s.cfg.name;
  a.time_unix_s = unix_now();
  a.t_s = live.t_s;
  a.att = live.att;
  a.aligned = s.estimator.aligned();
  a.moving = live.moving;
  return a;
}

client::StatusInfo Daemon::status_info() const {
  client::StatusInfo st;
  st.release = kRelease;
  st.time_unix_s = unix_now();
  st.uptime_s = std::chrono::duration<double>(Clock::now() - started_).count();
  st.clients = server_->client_count();
  st.session = session_;
  st.store = config_.store_path;
  st.strides_stored = store_.stride_count();
  st.devices = all_devices();
  return st;
}

// --- clients ------------------------------------------------------------------------------

void Daemon::on_connect(ClientServer::ClientId id) {
  ClientState cs;
  cs.last_request = Clock::now();
  clients_[id] = std::move(cs);
  server_->send(id, client::line(client::version(kRelease)), Priority::kReply);
}

void Daemon::on_disconnect(ClientServer::ClientId id, std::string_view) {
  clients_.erase(id);
  update_watchers();
}

void Daemon::reply(ClientServer::ClientId id, const client::Json& j) {
  server_->send(id, client::line(j), Priority::kReply);
}

void Daemon::on_line(ClientServer::ClientId id, std::string_view line, LineStatus status) {
  if (auto it = clients_.find(id); it != clients_.end())
    it->second.last_request = Clock::now();
  if (status == LineStatus::kTooLong) {
    if (log_bad_request(id))
      spdlog::warn("client {}: request longer than {} bytes refused", id, client::kMaxRequestBytes);
    reply(id, client::error("request too long (limit " + std::to_string(client::kMaxRequestBytes) +
                            " bytes)"));
    return;
  }
  for (const auto& cmd : client::parse_request_line(line)) {
    if (const auto* err = std::get_if<client::RequestError>(&cmd)) {
      if (log_bad_request(id))
        spdlog::info("client {}: bad request: {}", id, log_safe(err->message));
      reply(id, client::error(err->message));
      continue;
    }
    handle(id, std::get<client::Request>(cmd));
    if (!server_->has_client(id))
      return;
  }
}

// Every bad request is answered with ERROR; the log gets the first kLoggedBadRequests of a
// client and then one in kBadRequestLogEvery, so a client sending garbage cannot flood it.
bool Daemon::log_bad_request(ClientServer::ClientId id) {
  constexpr std::uint64_t kLoggedBadRequests = 10, kBadRequestLogEvery = 1000;
  auto it = clients_.find(id);
  if (it == clients_.end())
    return false;
  const std::uint64_t n = ++it->second.bad_requests;
  if (n == kLoggedBadRequests + 1)
    spdlog::info("client {}: more bad requests, logging one in {}", id, kBadRequestLogEvery);
  return n <= kLoggedBadRequests || n % kBadRequestLogEvery == 0;
}

Daemon::Sensor* Daemon::find_sensor(const std::string& name) {
  for (auto& s : sensors_) {
    if (s->cfg.name == name)
      return s.get();
  }
  return nullptr;
}

void Daemon::update_watchers() {
  attitude_watchers_ = 0;
  early_watchers_ = 0;
  for (const auto& [id, c] : clients_) {
    attitude_watchers_ += c.watch.enable && c.watch.attitude ? 1 : 0;
    early_watchers_ += c.watch.enable && c.watch.early ? 1 : 0;
  }
  // Early estimates only while someone watches them (the strides are the same without).
  for (auto& sp : sensors_)
    sp->estimator.set_early(early_watchers_ > 0);
}

void Daemon::handle(ClientServer::ClientId id, const client::Request& r) {
  auto it = clients_.find(id);
  if (it == clients_.end())
    return;
  ClientState& cs = it->second;
  auto unknown_device = [this, id, &r](const std::string& name) {
    reply(id, client::error("?" + std::string(client::command_name(r)) + ": no such device \"" +
                            name + "\""));
  };
  std::visit(
      [&](const auto& q) {
        using T = std::decay_t<decltype(q)>;
        if constexpr (std::is_same_v<T, client::VersionReq>) {
          reply(id, client::version(kRelease));
        } else if constexpr (std::is_same_v<T, client::WatchReq>) {
          // "device": "" means every device again.
          if (q.device && !q.device->empty() && find_sensor(*q.device) == nullptr) {
            unknown_device(*q.device);
            return;
          }
          const bool was = cs.watch.enable;
          cs.watch = client::apply_watch(cs.watch, q);
          cs.last_att_t.clear();
          update_watchers();
          if (cs.watch.enable && !was)
            reply(id, client::devices(all_devices()));
          reply(id, client::watch(cs.watch));
        } else if constexpr (std::is_same_v<T, client::PollReq>) {
          std::vector<client::Json> strides, atts;
          std::size_t active = 0;
          for (auto& s : sensors_) {
            active += s->state == client::DeviceState::kStreaming ? 1 : 0;
            if (s->latest_stride)
              strides.push_back(client::Json::parse(*s->latest_stride, nullptr, false));
            if (s->estimator.live_attitude_known())
              atts.push_back(client::att(att_record(*s)));
          }
          reply(id, client::poll(unix_now(), active, std::move(strides), std::move(atts)));
        } else if constexpr (std::is_same_v<T, client::DevicesReq>) {
          reply(id, client::devices(all_devices()));
        } else if constexpr (std::is_same_v<T, client::DeviceReq>) {
          if (!q.device) {
            for (auto& s : sensors_)
              reply(id, client::device(device_info(*s)));
            return;
          }
          Sensor* s = find_sensor(*q.device);
          if (s == nullptr) {
            unknown_device(*q.device);
            return;
          }
          reply(id, client::device(device_info(*s)));
        } else if constexpr (std::is_same_v<T, client::StatusReq>) {
          reply(id, client::status(status_info()));
        } else if constexpr (std::is_same_v<T, client::StridesReq>) {
          // History may name a sensor no longer configured: no check of the name.
          bool more = false;
          std::vector<client::Json> list;
          try {
            for (const StoredStride& st : store_.strides(q.device, q.since, q.limit, &more))
              list.push_back(client::Json::parse(st.json, nullptr, false));
          } catch (const StoreError& e) {
            spdlog::error("{}", e.what());
            reply(id, client::error("the store could not be read"));
            return;
          }
          reply(id, client::strides_reply(q, std::move(list), more));
        }
      },
      r);
}

}  // namespace gaitd::daemon
