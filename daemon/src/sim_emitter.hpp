// gaitd-sim: the paper's simulated walk put on a wire in real time — on a CAN interface in
// the native protocol (classic or FD), on a serial device or a pseudo-terminal that it
// creates (native UART frame or Xsens Xbus), or into a candump log — with faults for tests.
#pragma once

#include <boost/asio/io_context.hpp>
#include <boost/asio/serial_port.hpp>
#include <boost/asio/steady_timer.hpp>
#include <chrono>
#include <cstdint>
#include <fstream>
#include <memory>
#include <optional>
#include <random>
#include <string>
#include <vector>

#include "gaitd/drivers/sim_unit.hpp"
#include "gaitd/drivers/socketcan.hpp"
#include "gaitd/proto/can_signal_decoder.hpp"
#include "gaitd/proto/native_can.hpp"

namespace gaitd::sim_tool {

struct SimSensorSpec {
  std::string name = "left_foot";
  int node = 0;
  double phase_offset_s = 0.0;  // delay of this foot's gait cycle, s
};

struct SimFaults {
  double drop = 0.0;                   // fraction of frames / messages not sent
  double corrupt = 0.0;                // fraction with one byte flipped
  double pause_at_s = -1.0;            // the units go silent at this time (s; < 0: never) ...
  double pause_for_s = 0.0;            // ... for this long (their counters keep counting)
  double restart_at_s = -1.0;          // the units restart: counters and clocks start again from 0
  double error_frame_at_s = -1.0;      // send one error frame at this time (CAN only)
  std::uint32_t error_classes = 0x40;  // its CAN_ERR_* class bits (0x40 = bus-off)
  std::uint64_t seed = 1;
};

struct SimOptions {
  std::vector<SimSensorSpec> sensors{SimSensorSpec{}};
  double duration_s = 30.0;
  double rate_hz = 200.0;
  double temp_c = 25.0;
  double stride_time_s = 1.32;
  double stride_length_m = 1.10;
  double heading_change_deg = 0.0;
  est::sim::ImuQuality quality = est::sim::ImuQuality::kNoiseless;
  std::uint64_t seed = 1;
  double speed = 1.0;  // 1 = real time; 0 = as fast as the outputs take it

  std::string can_interface;            // "" = no CAN output
  std::string can_protocol = "native";  // native | native-fd | xsens | j1939
  std::string can_mapping;              // xsens / j1939: the mapping file (proto/can/*.toml)
  std::string pty_link;                 // create a pseudo-terminal, link its slave here
  std::string serial_device;            // or write to this serial device
  unsigned baud = 115200;
  std::string serial_protocol = "native";   // native | xbus
  std::string candump_file;                 // write the CAN frames as a candump -L log
  std::string candump_interface = "vcan0";  // the interface name written into that log

  std::string truth_file;        // truth CSV (one per sensor: -NAME before the extension)
  std::string sensor_csv_file;   // the samples in counts, offline CSV (ditto)
  std::string calibration_file;  // the counts calibration (JSON, proto/calibration-file.md)
  std::vector<double> calibration_temps_c{25.0};
  double linger_s = 2.0;  // at the end, wait this long at most for a reader to drain the pty

  SimFaults faults;
};

struct SimStats {
  std::uint64_t samples = 0;  // per unit, summed
  std::uint64_t frames = 0;   // CAN frames / serial messages produced
  std::uint64_t sent = 0;     // of them, handed to the output
  std::uint64_t dropped = 0;  // dropped by the fault option
  std::uint64_t corrupted = 0;
  std::uint64_t not_sent = 0;  // the output refused (CAN queue full, pty buffer full)
  std::uint64_t paused = 0;    // samples not sent during the pause
  std::uint64_t error_frames = 0;
  std::uint64_t bytes = 0;  // serial bytes written
};

// A pseudo-terminal whose slave side is reachable at a stable path (a symbolic link).
class Pty {
 public:
  explicit Pty(const std::string& link);  // throws std::runtime_error
  ~Pty();
  Pty(const Pty&) = delete;
  Pty& operator=(const Pty&) = delete;
  // Writes all bytes (blocking = true) or what the buffer takes now; returns bytes written.
  std::size_t write(const std::uint8_t* data, std::size_t n, bool blocking);
  std::size_t unread() const;  // bytes the reader has not taken yet
  const std::string& slave_name() const { return slave_name_; }

 private:
  int master_ = -1, slave_ = -1;
  std::string link_, slave_name_;
};

class SimEmitter {
 public:
  // Builds the units and opens the outputs (throws std::runtime_error / invalid_argument
  // with a message naming what failed). run() sends everything, then returns.
  SimEmitter(boost::asio::io_context& io, const SimOptions& o);
  ~SimEmitter();
  void run();
  const SimStats& stats() const { return stats_; }
  std::string summary() const;

 private:
  void write_side_files() const;
  void tick(std::size_t k);
  void emit_can(std::size_t unit, std::size_t k, const est::RawSample& counts);
  void emit_serial(std::size_t unit, std::size_t k, const est::RawSample& counts);
  void write_serial(std::vector<std::uint8_t> bytes);
  bool fault_drop();
  void fault_corrupt(std::uint8_t* data, std::size_t n);
  void schedule(std::size_t k);

  boost::asio::io_context& io_;
  SimOptions o_;
  std::vector<std::unique_ptr<drivers::SimUnit>> units_;
  std::vector<proto::NativeCanEncoder> can_encoders_;
  std::optional<proto::CanSignalDecoder> mapped_;  // xsens / j1939: encodes through the DBC
  std::unique_ptr<drivers::SocketCanSender> can_;
  std::unique_ptr<Pty> pty_;
  std::unique_ptr<boost::asio::serial_port> serial_;
  std::ofstream candump_;
  boost::asio::steady_timer timer_;
  std::chrono::steady_clock::time_point wall0_;
  std::mt19937_64 fault_rng_;
  std::vector<proto::CanFrame> frames_;
  std::size_t n_samples_ = 0;
  SimStats stats_;
  bool error_frame_sent_ = false;
};

}  // namespace gaitd::sim_tool
