#include "sim_emitter.hpp"

#include <fcntl.h>
#include <pty.h>
#include <sys/ioctl.h>
#include <termios.h>
#include <unistd.h>

#include <boost/asio/write.hpp>
#include <cerrno>
#include <cmath>
#include <cstring>
#include <filesystem>
#include <sstream>
#include <stdexcept>
#include <thread>

#include "csv_output.hpp"
#include "gaitd/proto/calibration_file.hpp"
#include "gaitd/proto/candump_log.hpp"
#include "gaitd/proto/native_uart.hpp"
#include "gaitd/proto/xbus.hpp"

namespace gaitd::sim_tool {
namespace {

namespace sim = est::sim;

// "walk.csv" for one sensor; "walk-left_foot.csv" when there are several.
std::string per_sensor(const std::string& path, const std::string& name, bool several) {
  if (!several)
    return path;
  const std::filesystem::path p(path);
  return (p.parent_path() / (p.stem().string() + "-" + name + p.extension().string())).string();
}

}  // namespace

// ---- Pty -----------------------------------------------------------------------------

Pty::Pty(const std::string& link) : link_(link) {
  char name[256] = {};
  if (openpty(&master_, &slave_, name, nullptr, nullptr) != 0) {
    throw std::runtime_error(std::string("openpty: ") + std::strerror(errno));
  }
  slave_name_ = name;
  // Raw on the slave side before anything is written: the line discipline must pass every
  // byte value unchanged (no echo, no CR/LF mapping), also for bytes the reader takes later.
  termios t{};
  tcgetattr(slave_, &t);
  cfmakeraw(&t);
  tcsetattr(slave_, TCSANOW, &t);
  std::error_code ec;
  std::filesystem::remove(link_, ec);
  std::filesystem::create_symlink(slave_name_, link_, ec);
  if (ec)
    throw std::runtime_error(link_ + ": cannot create the link: " + ec.message());
}

Pty::~Pty() {
  std::error_code ec;
  std::filesystem::remove(link_, ec);
  if (slave_ >= 0)
    ::close(slave_);
  if (master_ >= 0)
    ::close(master_);
}

std::size_t Pty::write(const std::uint8_t* data, std::size_t n, bool blocking) {
  const int flags = fcntl(master_, F_GETFL);
  fcntl(master_, F_SETFL, blocking ? (flags & ~O_NONBLOCK) : (flags | O_NONBLOCK));
  std::size_t done = 0;
  while (done < n) {
    const ssize_t w = ::write(master_, data + done, n - done);
    if (w > 0) {
      done += static_cast<std::size_t>(w);
    } else if (w < 0 && errno == EINTR) {
      continue;
    } else {
      break;  // EAGAIN: the reader is not keeping up (or not there): the rest is lost
    }
  }
  return done;
}

std::size_t Pty::unread() const {
  // Bytes waiting for the reader, and bytes still on their way through the pty.
  int in_slave = 0, out_master = 0;
  if (ioctl(slave_, FIONREAD, &in_slave) != 0)
    in_slave = 0;
  if (ioctl(master_, TIOCOUTQ, &out_master) != 0)
    out_master = 0;
  return static_cast<std::size_t>(in_slave) + static_cast<std::size_t>(out_master);
}

// ---- SimEmitter ------------------------------------------------------------------------

SimEmitter::SimEmitter(boost::asio::io_context& io, const SimOptions& o)
    : io_(io), o_(o), timer_(io), fault_rng_(o.faults.seed) {
  if (o_.sensors.empty())
    throw std::invalid_argument("no sensors");
  for (std::size_t i = 0; i < o_.sensors.size(); ++i) {
    const SimSensorSpec& spec = o_.sensors[i];
    drivers::SimUnitSettings us;
    us.name = spec.name;
    us.node = spec.node;
    us.trajectory.rate_hz = o_.rate_hz;
    us.trajectory.duration_s = o_.duration_s;
    us.trajectory.stride_time_s = o_.stride_time_s;
    us.trajectory.stride_length_m = o_.stride_length_m;
    us.trajectory.heading_change_rad = o_.heading_change_deg * sim::kDeg;
    us.trajectory.phase_offset_s = spec.phase_offset_s;
    us.quality = o_.quality;
    us.temp_c = o_.temp_c;
    us.seed = o_.seed + i;  // each unit its own noise
    if (const std::string e = us.trajectory.validate(); !e.empty()) {
      throw std::invalid_argument("simulation: " + e);
    }
    units_.push_back(std::make_unique<drivers::SimUnit>(us));
    proto::NativeCanEncoderSettings es;
    es.node = static_cast<std::uint8_t>(spec.node);
    es.fd = o_.can_protocol == "native-fd";
    es.rate_hz = o_.rate_hz;
    can_encoders_.emplace_back(es);
  }
  n_samples_ = units_.front()->size();
  if (o_.can_protocol == "xsens" || o_.can_protocol == "j1939") {
    if (o_.can_mapping.empty())
      throw std::invalid_argument("--can-protocol " + o_.can_protocol + " needs --can-mapping");
    if (units_.size() > 1) {
      throw std::invalid_argument("--can-protocol " + o_.can_protocol +
                                  ": one unit per bus (the shipped mappings have fixed ids)");
    }
    mapped_.emplace(proto::CanSignalDecoder::load(o_.can_mapping));
  }
  write_side_files();

  if (!o_.can_interface.empty()) {
    drivers::SocketCanSenderSettings cs;
    cs.interface = o_.can_interface;
    cs.fd = o_.can_protocol == "native-fd";
    can_ = std::make_unique<drivers::SocketCanSender>(io_, cs);
    can_->start();
  }
  if (!o_.pty_link.empty())
    pty_ = std::make_unique<Pty>(o_.pty_link);
  if (!o_.serial_device.empty()) {
    serial_ = std::make_unique<boost::asio::serial_port>(io_);
    boost::system::error_code ec;
    serial_->open(o_.serial_device, ec);
    if (!ec)
      serial_->set_option(boost::asio::serial_port::baud_rate(o_.baud), ec);
    if (ec)
      throw std::runtime_error(o_.serial_device + ": " + ec.message());
  }
  if (!o_.candump_file.empty()) {
    candump_.open(o_.candump_file);
    if (!candump_)
      throw std::runtime_error(o_.candump_file + ": cannot open for writing");
  }
}

SimEmitter::~SimEmitter() = default;

void SimEmitter::write_side_files() const {
  const bool several = units_.size() > 1;
  for (const auto& u : units_) {
    const std::string& name = u->settings().name;
    if (!o_.truth_file.empty()) {
      std::ofstream f(per_sensor(o_.truth_file, name, several));
      offline::TruthCsvWriter w(f, "gaitd-sim truth of " + name);
      for (const sim::TruthSample& t : u->recording().truth)
        w.write(t);
      if (!f)
        throw std::runtime_error(o_.truth_file + ": write failed");
    }
    if (!o_.sensor_csv_file.empty()) {
      std::ofstream f(per_sensor(o_.sensor_csv_file, name, several));
      offline::SensorCsvWriter w(
          f, "gaitd-sim samples of " + name + " in ADC counts (calibration: --calibration-out)");
      for (std::size_t k = 0; k < u->size(); ++k)
        w.write(u->counts(k));
      if (!f)
        throw std::runtime_error(o_.sensor_csv_file + ": write failed");
    }
    if (!o_.calibration_file.empty()) {
      proto::CalibrationMeta meta;
      meta.sensor = name;
      meta.description = "gaitd-sim: true calibration of the simulated unit's ADC counts";
      meta.gyro_unit_note = "counts";
      meta.accel_unit_note = "counts";
      proto::save_calibration_file(per_sensor(o_.calibration_file, name, several),
                                   u->counts_table(o_.calibration_temps_c), meta);
    }
  }
}

bool SimEmitter::fault_drop() {
  if (o_.faults.drop <= 0.0)
    return false;
  return std::uniform_real_distribution<double>(0.0, 1.0)(fault_rng_) < o_.faults.drop;
}

void SimEmitter::fault_corrupt(std::uint8_t* data, std::size_t n) {
  if (o_.faults.corrupt <= 0.0 || n == 0)
    return;
  if (std::uniform_real_distribution<double>(0.0, 1.0)(fault_rng_) >= o_.faults.corrupt)
    return;
  const std::size_t i = std::uniform_int_distribution<std::size_t>(0, n - 1)(fault_rng_);
  data[i] ^= static_cast<std::uint8_t>(1u << (fault_rng_() % 8));
  ++stats_.corrupted;
}

void SimEmitter::emit_can(std::size_t unit, std::size_t k, const est::RawSample& counts) {
  frames_.clear();
  if (mapped_) {
    // An internally calibrated unit (Xsens, J1939): SI values through the DBC.
    est::RawSample phys = units_[unit]->physical(k);
    phys.counter = counts.counter;
    phys.t_s = counts.t_s;
    mapped_->encode(phys, frames_);
  } else {
    can_encoders_[unit].encode(counts, frames_);
  }
  for (proto::CanFrame& f : frames_) {
    ++stats_.frames;
    if (fault_drop()) {
      ++stats_.dropped;
      continue;
    }
    fault_corrupt(f.data.data(), f.len);
    if (candump_.is_open())
      candump_ << proto::format_candump_line(f, o_.candump_interface) << '\n';
    if (can_) {
      if (can_->send(f)) {
        ++stats_.sent;
      } else {
        ++stats_.not_sent;
      }
    } else {
      ++stats_.sent;
    }
  }
}

void SimEmitter::write_serial(std::vector<std::uint8_t> bytes) {
  ++stats_.frames;
  if (fault_drop()) {
    ++stats_.dropped;
    return;
  }
  fault_corrupt(bytes.data(), bytes.size());
  std::size_t n = bytes.size();
  if (pty_) {
    n = pty_->write(bytes.data(), bytes.size(), o_.speed <= 0.0);
  } else if (serial_) {
    boost::system::error_code ec;
    n = boost::asio::write(*serial_, boost::asio::buffer(bytes), ec);
  }
  stats_.bytes += n;
  if (n == bytes.size()) {
    ++stats_.sent;
  } else {
    ++stats_.not_sent;
  }
}

void SimEmitter::emit_serial(std::size_t unit, std::size_t k, const est::RawSample& counts) {
  if (o_.serial_protocol == "xbus") {
    const est::RawSample phys = units_[unit]->physical(k);
    proto::MtData2Sample m;
    m.packet_counter = static_cast<std::uint16_t>(counts.counter);
    m.sample_time_fine = static_cast<std::uint32_t>(
        static_cast<std::uint64_t>(std::llround(counts.t_s * 1e4)) & 0xFFFFFFFFu);
    m.has_temp = true;
    m.temp_c = o_.temp_c;
    m.gyro_rad_s = phys.gyro;
    m.accel_mps2 = phys.accel;
    write_serial(proto::encode_mtdata2(m, proto::XbusNumberFormat::kFloat32));
    return;
  }
  proto::NativeUartSample n = units_[unit]->native(k);
  n.counter = static_cast<std::uint16_t>(counts.counter);
  n.timestamp_us = static_cast<std::uint32_t>(
      static_cast<std::uint64_t>(std::llround(counts.t_s * 1e6)) & 0xFFFFFFFFu);
  write_serial(proto::encode_native_uart(n));
}

void SimEmitter::tick(std::size_t k) {
  const double t = static_cast<double>(k) / o_.rate_hz;
  const SimFaults& f = o_.faults;
  if (can_ && f.error_frame_at_s >= 0.0 && !error_frame_sent_ && t >= f.error_frame_at_s) {
    error_frame_sent_ = true;
    if (can_->send_error_frame(f.error_classes))
      ++stats_.error_frames;
  }
  const bool paused = f.pause_at_s >= 0.0 && t >= f.pause_at_s && t < f.pause_at_s + f.pause_for_s;
  // After a restart the units count and clock from zero again.
  const std::size_t k_restart =
      f.restart_at_s >= 0.0 ? static_cast<std::size_t>(std::llround(f.restart_at_s * o_.rate_hz))
                            : n_samples_;
  for (std::size_t u = 0; u < units_.size(); ++u) {
    ++stats_.samples;
    if (paused) {
      ++stats_.paused;
      continue;
    }
    est::RawSample c = units_[u]->counts(k);
    if (k >= k_restart) {
      c.counter = static_cast<std::uint32_t>((k - k_restart) & 0xFFFFu);
      c.t_s = static_cast<double>(k - k_restart) / o_.rate_hz;
    }
    if (can_ || candump_.is_open())
      emit_can(u, k, c);
    if ((pty_ || serial_) && u == 0)
      emit_serial(u, k, c);  // a UART carries one unit
  }
}

void SimEmitter::schedule(std::size_t k) {
  // Real time (or speed× real time): each sample at its own deadline from the start, so that
  // timer jitter does not accumulate; several samples per wake-up when late.
  while (k < n_samples_) {
    if (o_.speed > 0.0) {
      const auto due =
          wall0_ +
          std::chrono::duration_cast<std::chrono::steady_clock::duration>(
              std::chrono::duration<double>(static_cast<double>(k) / o_.rate_hz / o_.speed));
      if (due > std::chrono::steady_clock::now()) {
        timer_.expires_at(due);
        timer_.async_wait([this, k](const boost::system::error_code& ec) {
          if (!ec)
            schedule(k);
        });
        return;
      }
    }
    tick(k++);
  }
}

void SimEmitter::run() {
  wall0_ = std::chrono::steady_clock::now();
  schedule(0);
  io_.run();
  io_.restart();
  if (candump_.is_open())
    candump_.flush();
  // Give a reader the time to take what is still in the pseudo-terminal.
  if (pty_) {
    const auto end = std::chrono::steady_clock::now() +
                     std::chrono::duration_cast<std::chrono::steady_clock::duration>(
                         std::chrono::duration<double>(o_.linger_s));
    int quiet = 0;  // consecutive checks with nothing left
    while (quiet < 5 && std::chrono::steady_clock::now() < end) {
      quiet = pty_->unread() == 0 ? quiet + 1 : 0;
      std::this_thread::sleep_for(std::chrono::milliseconds(10));
    }
  }
  if (can_)
    can_->stop();
}

std::string SimEmitter::summary() const {
  std::ostringstream s;
  s << "gaitd-sim: " << units_.size() << " unit(s), " << n_samples_ << " samples each at "
    << o_.rate_hz << " Hz; " << stats_.frames << " frames/messages, " << stats_.sent << " sent, "
    << stats_.dropped << " dropped, " << stats_.corrupted << " corrupted, " << stats_.not_sent
    << " not sent (output full or down), " << stats_.paused << " samples paused";
  if (stats_.error_frames > 0)
    s << ", " << stats_.error_frames << " error frame(s)";
  if (stats_.bytes > 0)
    s << ", " << stats_.bytes << " serial bytes";
  if (can_) {
    s << "; CAN " << o_.can_interface << " " << drivers::to_string(can_->state());
  }
  return s.str();
}

}  // namespace gaitd::sim_tool
