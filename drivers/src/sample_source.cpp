#include "gaitd/drivers/sample_source.hpp"

#include <variant>

#include "gaitd/proto/native_uart.hpp"
#include "gaitd/proto/xbus.hpp"

namespace gaitd::drivers {
namespace {

class SerialSource final : public SampleSource {
 public:
  SerialSource(boost::asio::io_context& io, const SerialSettings& s, UartProtocol p,
               SampleHandler on_sample, StateHandler on_state)
      : protocol_(p),
        on_sample_(std::move(on_sample)),
        port_(
            io, s, [this](std::span<const std::uint8_t> bytes) { on_bytes(bytes); },
            [this, user = std::move(on_state)](LinkState st, const std::string& detail) {
              if (st == LinkState::kUp && ups_++ > 0) {
                // A new connection: a frame cut by the unplug must not join the next one.
                std::visit([](auto& d) { d.reset(); }, decoder_);
              }
              if (user)  // an open link has no detail (see StateHandler)
                user(st, st == LinkState::kUp ? std::string() : detail);
            }) {
    if (p == UartProtocol::kXbus)
      decoder_ = proto::XbusDecoder{};
  }
  void start() override { port_.start(); }
  void stop() override { port_.stop(); }
  LinkState state() const override { return port_.state(); }
  SourceCounters counters() const override {
    SourceCounters c;
    std::visit(
        [&c](const auto& d) {
          const auto& k = d.counters();
          c.samples = k.samples;
          c.counter_gaps = k.counter_gaps;
          c.decode_errors = k.bytes_skipped;
          if constexpr (std::is_same_v<std::decay_t<decltype(d)>, proto::XbusDecoder>) {
            c.frames = k.messages_ok;
          } else {
            c.frames = k.frames_ok;
          }
        },
        decoder_);
    c.reopens = port_.counters().opens > 0 ? port_.counters().opens - 1 : 0;
    return c;
  }
  std::string describe() const override {
    return "serial " + port_.settings().device +
           (protocol_ == UartProtocol::kXbus ? " (Xsens Xbus)" : " (native UART v1)");
  }

 private:
  void on_bytes(std::span<const std::uint8_t> bytes) {
    std::visit(
        [&](auto& d) { d.feed(bytes, [this](const est::RawSample& s) { on_sample_(0, s); }); },
        decoder_);
  }

  UartProtocol protocol_;
  SampleHandler on_sample_;
  std::variant<proto::NativeUartDecoder, proto::XbusDecoder> decoder_;
  std::uint64_t ups_ = 0;
  SerialByteSource port_;  // last: its handlers use the members above
};

class CsvReplaySource final : public SampleSource {
 public:
  CsvReplaySource(boost::asio::io_context& io, const std::string& path,
                  const CsvReaderSettings& csv, const ReplaySettings& replay,
                  SampleHandler on_sample, DoneHandler on_done)
      : path_(path),
        replay_(
            io, path, csv, replay,
            [this, h = std::move(on_sample)](const est::RawSample& s) {
              ++samples_;
              if ((s.flags & est::kCounterGap) != 0)
                ++gaps_;
              h(0, s);
            },
            [this, d = std::move(on_done)](std::exception_ptr e) {
              if (e)
                ++errors_;
              if (d)
                d(e);
            }) {}
  void start() override { replay_.start(); }
  void stop() override { replay_.stop(); }
  LinkState state() const override {
    return replay_.counters().finished ? LinkState::kDown : LinkState::kUp;
  }
  SourceCounters counters() const override {
    SourceCounters c;
    c.frames = samples_;
    c.samples = samples_;
    c.counter_gaps = gaps_;
    c.decode_errors = errors_;
    return c;
  }
  std::string describe() const override { return "replay " + path_ + " (offline CSV)"; }

 private:
  std::string path_;
  std::uint64_t samples_ = 0, gaps_ = 0, errors_ = 0;
  CsvReplay replay_;
};

}  // namespace

std::unique_ptr<SampleSource> make_serial_source(boost::asio::io_context& io,
                                                 const SerialSettings& serial,
                                                 UartProtocol protocol,
                                                 SampleSource::SampleHandler on_sample,
                                                 SampleSource::StateHandler on_state) {
  return std::make_unique<SerialSource>(io, serial, protocol, std::move(on_sample),
                                        std::move(on_state));
}

std::unique_ptr<SampleSource> make_csv_replay_source(boost::asio::io_context& io,
                                                     const std::string& path,
                                                     const CsvReaderSettings& csv,
                                                     const ReplaySettings& replay,
                                                     SampleSource::SampleHandler on_sample,
                                                     SampleSource::DoneHandler on_done) {
  return std::make_unique<CsvReplaySource>(io, path, csv, replay, std::move(on_sample),
                                           std::move(on_done));
}

}  // namespace gaitd::drivers
