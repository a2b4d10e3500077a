// SocketCAN transport on Boost.Asio: a receiver that delivers proto::CanFrame batches and
// events, and a sender for the simulator and the tests. Both own one CAN_RAW socket, run on
// the caller's io_context (no threads of their own), never throw from it, and keep trying to
// reopen their interface with exponential backoff when it is down, missing or deleted.
//
// Tests: tests/vcan/ runs them against a real vcan interface (inside User-Mode Linux when the
// host kernel has no SocketCAN); docs/testing-vcan.md says how.
//
// The only structures laid over bytes are the kernel's own struct can_frame / canfd_frame /
// can_filter (the SocketCAN ABI); everything past this header sees proto::CanFrame.
#pragma once

#include <linux/can.h>

#include <array>
#include <chrono>
#include <cstddef>
#include <cstdint>
#include <functional>
#include <memory>
#include <span>
#include <string>
#include <string_view>
#include <variant>
#include <vector>

#include <boost/asio/io_context.hpp>

#include "gaitd/drivers/link_state.hpp"
#include "gaitd/proto/can_frame.hpp"

namespace gaitd::drivers {

// ---------------------------------------------------------------------------------------
// Settings

// One receive filter: a data frame passes when (frame id & mask) == (id & mask) and its
// format (11-bit standard or 29-bit extended) is the filter's. Remote (RTR) frames never pass.
struct CanIdFilter {
  std::uint32_t id = 0;
  std::uint32_t mask = CAN_SFF_MASK;  // 0x7FF: this id only (use CAN_EFF_MASK when extended)
  bool extended = false;

  static CanIdFilter exact(std::uint32_t id, bool extended = false) {
    return {id, extended ? CAN_EFF_MASK : CAN_SFF_MASK, extended};
  }
};

struct SocketCanSettings {
  std::string interface = "can0";  // e.g. "can0", "vcan0"; at most 15 characters
  // Kernel filters (CAN_RAW_FILTER), at most 512. Empty: every data frame, both formats.
  std::vector<CanIdFilter> filters;
  bool fd = false;  // also receive CAN FD frames (CAN_RAW_FD_FRAMES); the link needs mtu 72
  // Error frames (CAN_RAW_ERR_FILTER): counted by class and reported as CanErrorFrame events.
  bool error_frames = true;
  std::uint32_t error_classes = CAN_ERR_MASK;  // which CAN_ERR_* classes (linux/can/error.h)
  int receive_buffer_bytes = 0;  // SO_RCVBUF (the kernel doubles it); 0: the kernel's default
  std::size_t max_batch = 64;    // frames per callback at most
  BackoffSettings backoff;
  // Empty when valid; otherwise every problem, in words, one per line.
  std::string validate() const;
};

struct SocketCanSenderSettings {
  std::string interface = "can0";
  bool fd = false;  // allow CAN FD frames (CAN_RAW_FD_FRAMES); the link needs mtu 72
  BackoffSettings backoff;
  std::string validate() const;  // empty when valid, else every problem, one per line
};

// ---------------------------------------------------------------------------------------
// Events

// The link as the transport sees it: LinkState (link_state.hpp).
struct LinkStateChange {
  LinkState state = LinkState::kOpening;
  int error = 0;                          // errno of the failure; 0 for kOpening and kUp
  std::string message;                    // e.g. "vcan0: bind: No such device"
  std::chrono::milliseconds retry_in{0};  // when the next open is tried (kDown, kAbsent)
};

// Error frame classes: bit i of the error frame's identifier is class i (linux/can/error.h).
enum class CanErrorClass : std::uint8_t {
  kTxTimeout = 0,        // CAN_ERR_TX_TIMEOUT
  kLostArbitration = 1,  // CAN_ERR_LOSTARB, bit in data[0]
  kController = 2,       // CAN_ERR_CRTL, data[1]: CAN_ERR_CRTL_* (warning, passive, overflow)
  kProtocol = 3,         // CAN_ERR_PROT, data[2] type, data[3] location
  kTransceiver = 4,      // CAN_ERR_TRX, data[4]
  kNoAck = 5,            // CAN_ERR_ACK
  kBusOff = 6,           // CAN_ERR_BUSOFF
  kBusError = 7,         // CAN_ERR_BUSERROR
  kRestarted = 8,        // CAN_ERR_RESTARTED
  kErrorCounters = 9,    // CAN_ERR_CNT, data[6] tx / data[7] rx error counter
};
inline constexpr std::size_t kCanErrorClassCount = 10;
std::string_view to_string(CanErrorClass c);

struct CanErrorFrame {
  std::uint32_t classes = 0;           // CAN_ERR_* class bits (the identifier without flags)
  std::array<std::uint8_t, 8> data{};  // details, by class (see CanErrorClass)
  double t_s = 0.0;                    // receive time stamp, s (CLOCK_REALTIME)
  bool has(CanErrorClass c) const { return (classes >> static_cast<unsigned>(c)) & 1U; }
};
// "bus-off, controller problem (rx-passive)": for logs.
std::string describe(const CanErrorFrame& e);

// Frames the kernel dropped because the socket's receive queue was full (SO_RXQ_OVFL),
// since the previous report; reported before the first frame received after the drop.
struct KernelDrops {
  std::uint32_t count = 0;
  double t_s = 0.0;  // time stamp of the frame that carried the report, s
};

using CanEvent = std::variant<LinkStateChange, CanErrorFrame, KernelDrops>;

// ---------------------------------------------------------------------------------------
// Counters (totals since construction, over every socket opened)

struct SocketCanCounters {
  std::uint64_t frames = 0;        // data frames delivered (classic + FD)
  std::uint64_t fd_frames = 0;     // of which CAN FD
  std::uint64_t bytes = 0;         // payload bytes delivered
  std::uint64_t kernel_drops = 0;  // SO_RXQ_OVFL: frames lost in the kernel's queue
  std::uint64_t error_frames = 0;  // error frames received (one may carry several classes)
  std::array<std::uint64_t, kCanErrorClassCount> error_classes{};  // index: CanErrorClass
  // Received but not delivered: RTR frames, an FD frame without `fd`, a bad length, an id
  // outside the filters. (Frames the kernel filters out are not seen, so not counted.)
  std::uint64_t unexpected = 0;
  std::uint64_t open_attempts = 0;    // every open tried, the first included
  std::uint64_t reopen_attempts = 0;  // opens tried after a failure or a lost interface
  std::uint64_t opens = 0;            // opens that succeeded (state became kUp)
  std::uint64_t read_errors = 0;      // reads that failed and closed the socket

  std::uint64_t errors_of(CanErrorClass c) const {
    return error_classes[static_cast<std::size_t>(c)];
  }
};

struct SocketCanSenderCounters {
  std::uint64_t frames = 0;        // frames the kernel accepted
  std::uint64_t bytes = 0;         // their payload bytes
  std::uint64_t error_frames = 0;  // error frames the kernel accepted
  std::uint64_t not_sent = 0;      // send() refused: link not up, queue full, bad frame
  std::uint64_t open_attempts = 0;
  std::uint64_t reopen_attempts = 0;
  std::uint64_t opens = 0;
  std::uint64_t write_errors = 0;  // writes that failed and closed the socket
};

// ---------------------------------------------------------------------------------------
// The transports

class SocketCanReceiver {
 public:
  // A batch of data frames, in arrival order; valid during the call only.
  using FrameHandler = std::function<void(std::span<const proto::CanFrame>)>;
  using EventHandler = std::function<void(const CanEvent&)>;

  // Throws std::invalid_argument with settings.validate()'s words. Opens nothing yet.
  // Handlers run on `io` (or within start()); they may call stop() and may destroy the
  // receiver; no handler runs after stop(). `io` must outlive the receiver.
  SocketCanReceiver(boost::asio::io_context& io, SocketCanSettings settings, FrameHandler on_frames,
                    EventHandler on_event = {});
  ~SocketCanReceiver();  // stop()
  SocketCanReceiver(const SocketCanReceiver&) = delete;
  SocketCanReceiver& operator=(const SocketCanReceiver&) = delete;

  // Reports kOpening and tries the first open at once, so that frames sent after start()
  // returns are received when the interface is up; on failure reports kDown / kAbsent and
  // retries on the io_context. Frames, errors and drops are delivered while `io` runs.
  void start();
  void stop();  // closes the socket and cancels the retry timer; idempotent

  LinkState state() const;
  const SocketCanCounters& counters() const;
  const SocketCanSettings& settings() const;

  class Impl;

 private:
  std::shared_ptr<Impl> impl_;
};

class SocketCanSender {
 public:
  using EventHandler = std::function<void(const CanEvent&)>;  // LinkStateChange only

  // Throws std::invalid_argument with settings.validate()'s words. Opens nothing yet.
  SocketCanSender(boost::asio::io_context& io, SocketCanSenderSettings settings,
                  EventHandler on_event = {});
  ~SocketCanSender();
  SocketCanSender(const SocketCanSender&) = delete;
  SocketCanSender& operator=(const SocketCanSender&) = delete;

  void start();  // opens at once (see SocketCanReceiver::start); retries on the io_context
  void stop();

  // Writes one frame now, without blocking. true: the kernel took it. false: not up, the
  // queue was full, or the frame is invalid (len > 8 classic / 64 FD, FD without `fd`,
  // id too wide); counted in not_sent. A lost interface closes the socket and reopens later.
  bool send(const proto::CanFrame& frame);
  // An error frame (CAN_ERR_FLAG | classes, 8 data bytes), for tests and the simulator: a
  // virtual CAN interface (vcan) passes it to every receiver whose error filter has the class.
  bool send_error_frame(std::uint32_t classes, const std::array<std::uint8_t, 8>& data = {});

  LinkState state() const;
  const SocketCanSenderCounters& counters() const;

  class Impl;

 private:
  std::shared_ptr<Impl> impl_;
};

// ---------------------------------------------------------------------------------------
// Building blocks, public for the host-side tests

// The CAN_RAW_FILTER list for `filters` (precondition: valid, see SocketCanSettings). Every
// entry excludes RTR frames and the other id format; empty input: all data frames.
std::vector<can_filter> kernel_filters(std::span<const CanIdFilter> filters);
// Whether a frame passes `filters` (the same rule, in user space); empty: every frame.
bool passes(std::span<const CanIdFilter> filters, const proto::CanFrame& f);

// Kernel ABI <-> proto::CanFrame. from_kernel: precondition, not an error frame.
proto::CanFrame from_kernel(const can_frame& k, double t_s);
proto::CanFrame from_kernel(const canfd_frame& k, double t_s);    // fd = true
can_frame to_kernel_classic(const proto::CanFrame& f);            // precondition: len <= 8
canfd_frame to_kernel_fd(const proto::CanFrame& f);               // precondition: len <= 64
CanErrorFrame error_from_kernel(const can_frame& k, double t_s);  // can_id has CAN_ERR_FLAG

// What an open / read / write failure means for the link: kDown or kAbsent.
LinkState state_for_errno(int error);

}  // namespace gaitd::drivers
