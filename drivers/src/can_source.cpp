#include "gaitd/drivers/can_source.hpp"

#include <linux/can/error.h>

#include <cmath>
#include <optional>
#include <stdexcept>

#include "gaitd/proto/can_signal_decoder.hpp"
#include "gaitd/proto/native_can.hpp"

namespace gaitd::drivers {
namespace {

// The decoders of one bus: one native decoder for every native node, one signal decoder per
// mapped sensor; every frame goes to each of them (each counts what is not its own).
class CanDemux {
 public:
  CanDemux(const std::vector<CanSensorSpec>& sensors, SampleSource::SampleHandler on_sample)
      : on_sample_(std::move(on_sample)) {
    proto::NativeCanDecoderSettings ns;
    ns.nodes.clear();
    for (std::size_t i = 0; i < sensors.size(); ++i) {
      const CanSensorSpec& s = sensors[i];
      if (!s.mapping.empty()) {
        mapped_.push_back({i, proto::CanSignalDecoder::load(s.mapping)});
        continue;
      }
      if (s.node < 0 || s.node >= static_cast<int>(proto::kNativeCanNodes)) {
        throw std::invalid_argument(s.name + ": native node id " + std::to_string(s.node) +
                                    " out of range 0..15");
      }
      ns.nodes.push_back(static_cast<std::uint8_t>(s.node));
      channel_of_node_[static_cast<std::size_t>(s.node)] = i;
    }
    if (!ns.nodes.empty())
      native_.emplace(ns);  // throws for a node given twice
  }

  void feed(const proto::CanFrame& f) {
    ++frames_;
    if (native_) {
      node_out_.clear();
      native_->feed(f, node_out_);
      for (const proto::NodeSample& s : node_out_)
        emit(channel_of_node_[s.node], s.sample);
    }
    for (Mapped& m : mapped_) {
      raw_out_.clear();
      m.decoder.feed(f, raw_out_);
      for (const est::RawSample& s : raw_out_)
        emit(m.channel, s);
    }
  }

  void flush() {
    if (native_) {
      node_out_.clear();
      native_->flush(node_out_);
      for (const proto::NodeSample& s : node_out_)
        emit(channel_of_node_[s.node], s.sample);
    }
    for (Mapped& m : mapped_) {
      raw_out_.clear();
      m.decoder.flush(raw_out_);
      for (const est::RawSample& s : raw_out_)
        emit(m.channel, s);
    }
  }

  // Frames, samples, gaps and decoding problems over every decoder.
  SourceCounters counters() const {
    SourceCounters c;
    c.frames = frames_;
    c.samples = samples_;
    c.counter_gaps = gaps_;
    if (native_) {
      for (std::uint8_t node : native_->settings().nodes) {
        const auto& n = native_->counters(node);
        c.decode_errors +=
            n.bad_length + n.bad_version + n.unknown_ids + n.missing_gyro + n.missing_accel;
      }
    }
    for (const Mapped& m : mapped_) {
      const auto& k = m.decoder.counters();
      c.decode_errors += k.bad_length + k.missing_gyro + k.missing_accel + k.not_available;
    }
    return c;
  }

 private:
  struct Mapped {
    std::size_t channel;
    proto::CanSignalDecoder decoder;
  };
  void emit(std::size_t channel, const est::RawSample& s) {
    ++samples_;
    if ((s.flags & est::kCounterGap) != 0)
      ++gaps_;
    on_sample_(channel, s);
  }

  SampleSource::SampleHandler on_sample_;
  std::optional<proto::NativeCanDecoder> native_;
  std::array<std::size_t, proto::kNativeCanNodes> channel_of_node_{};
  std::vector<Mapped> mapped_;
  std::vector<proto::NodeSample> node_out_;
  std::vector<est::RawSample> raw_out_;
  std::uint64_t frames_ = 0, samples_ = 0, gaps_ = 0;
};

std::string names_of(const std::vector<CanSensorSpec>& sensors) {
  std::string n;
  for (const CanSensorSpec& s : sensors)
    n += (n.empty() ? "" : ", ") + s.name;
  return n;
}

class SocketCanSource final : public SampleSource {
 public:
  SocketCanSource(boost::asio::io_context& io, const SocketCanSettings& can,
                  const std::vector<CanSensorSpec>& sensors, SampleHandler on_sample,
                  StateHandler on_state, CanFrameHandler on_frame)
      : demux_(sensors, std::move(on_sample)),
        what_("CAN " + can.interface + " (" + names_of(sensors) + ")"),
        on_frame_(std::move(on_frame)),
        rx_(
            io, can,
            [this](std::span<const proto::CanFrame> frames) {
              for (proto::CanFrame f : frames) {
                // Receive times at candump's resolution (1 µs): a candump log of the bus
                // then reproduces the decoded samples exactly (SampleClock uses them).
                f.t_s = std::round(f.t_s * 1e6) / 1e6;
                if (on_frame_)
                  on_frame_(f);
                demux_.feed(f);
              }
            },
            [this, on_state = std::move(on_state), iface = can.interface](const CanEvent& e) {
              if (!on_state)
                return;
              if (const auto* s = std::get_if<LinkStateChange>(&e); s != nullptr) {
                bus_condition_.clear();  // a new socket: the controller starts afresh
                // An open link has no detail: a detail with kUp is a condition of the bus.
                on_state(s->state, s->state == LinkState::kUp ? std::string() : s->message);
              } else if (const auto* f = std::get_if<CanErrorFrame>(&e); f != nullptr) {
                // Bus-off and error-passive are told (the link stays up, with this detail)
                // when they begin and when they end; other error frames only count.
                const std::optional<std::string> c = bus_condition(*f, iface);
                if (c && *c != bus_condition_) {
                  bus_condition_ = *c;
                  on_state(LinkState::kUp, *c);
                }
              }
            }) {}
  void start() override { rx_.start(); }
  void stop() override { rx_.stop(); }
  LinkState state() const override { return rx_.state(); }
  SourceCounters counters() const override {
    SourceCounters c = demux_.counters();
    c.drops = rx_.counters().kernel_drops;
    c.reopens = rx_.counters().reopen_attempts;
    c.bus_errors = rx_.counters().error_frames;
    return c;
  }
  std::string describe() const override { return what_; }

 private:
  // The bus condition an error frame starts ("vcan0: bus-off"), "" for one that ends it
  // (restarted, back to error-active), nothing for the others.
  static std::optional<std::string> bus_condition(const CanErrorFrame& f,
                                                  const std::string& iface) {
    constexpr std::uint8_t kPassive = CAN_ERR_CRTL_RX_PASSIVE | CAN_ERR_CRTL_TX_PASSIVE;
    if (f.has(CanErrorClass::kBusOff))
      return iface + ": bus-off (" + drivers::describe(f) + ")";
    if (f.has(CanErrorClass::kController) && (f.data[1] & kPassive) != 0)
      return iface + ": error-passive (" + drivers::describe(f) + ")";
    if (f.has(CanErrorClass::kRestarted) ||
        (f.has(CanErrorClass::kController) && (f.data[1] & CAN_ERR_CRTL_ACTIVE) != 0))
      return "";
    return std::nullopt;
  }

  CanDemux demux_;
  std::string what_;
  CanFrameHandler on_frame_;
  std::string bus_condition_;  // told to on_state; "" while the bus is fine
  SocketCanReceiver rx_;       // last: its handlers use the members above
};

class CandumpSource final : public SampleSource {
 public:
  CandumpSource(boost::asio::io_context& io, const std::string& path, const ReplaySettings& r,
                const std::vector<CanSensorSpec>& sensors, SampleHandler on_sample,
                DoneHandler on_done)
      : demux_(sensors, std::move(on_sample)),
        what_("replay " + path + " (candump log: " + names_of(sensors) + ")"),
        replay_(
            io, path, r,
            [this](const proto::CandumpRecord& rec) {
              if (!rec.error_frame && !rec.remote)
                demux_.feed(rec.frame);
            },
            [this, done = std::move(on_done)](std::exception_ptr e) {
              demux_.flush();
              if (done)
                done(e);
            }) {}
  void start() override { replay_.start(); }
  void stop() override { replay_.stop(); }
  LinkState state() const override {
    return replay_.counters().finished ? LinkState::kDown : LinkState::kUp;
  }
  SourceCounters counters() const override { return demux_.counters(); }
  std::string describe() const override { return what_; }

 private:
  CanDemux demux_;
  std::string what_;
  CandumpReplay replay_;
};

}  // namespace

std::unique_ptr<SampleSource> make_socketcan_source(boost::asio::io_context& io,
                                                    const SocketCanSettings& can,
                                                    const std::vector<CanSensorSpec>& sensors,
                                                    SampleSource::SampleHandler on_sample,
                                                    SampleSource::StateHandler on_state,
                                                    CanFrameHandler on_frame) {
  return std::make_unique<SocketCanSource>(io, can, sensors, std::move(on_sample),
                                           std::move(on_state), std::move(on_frame));
}

std::unique_ptr<SampleSource> make_candump_replay_source(boost::asio::io_context& io,
                                                         const std::string& path,
                                                         const ReplaySettings& replay,
                                                         const std::vector<CanSensorSpec>& sensors,
                                                         SampleSource::SampleHandler on_sample,
                                                         SampleSource::DoneHandler on_done) {
  return std::make_unique<CandumpSource>(io, path, replay, sensors, std::move(on_sample),
                                         std::move(on_done));
}

}  // namespace gaitd::drivers
