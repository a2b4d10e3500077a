// SocketCAN transport on Boost.Asio (see socketcan.hpp).
//
// Reading: async_wait(wait_read) on a posix::stream_descriptor, then recvmmsg() without
// blocking until EAGAIN (up to kRecvBatch frames per system call: a saturated bus is 8,000
// frames/s), because the drop counter (SO_RXQ_OVFL) and the time stamp (SO_TIMESTAMPNS) come
// as ancillary data, which async_read cannot return. The descriptor is
// registered edge-triggered, so every wake reads until EAGAIN (yielding to other handlers with
// post() after a few batches, without waiting for a new edge).
//
// Link loss: the kernel reports ENETDOWN (link set down) or ENODEV (interface deleted) as a
// socket error, which wakes the wait and fails the next recvmsg; an interface deleted also
// unbinds the socket. Either way the socket is closed and reopened on a steady_timer with
// exponential backoff. bind() succeeds on a down interface, so an open also checks IFF_UP.
#include "gaitd/drivers/socketcan.hpp"

#include <linux/can/error.h>
#include <linux/can/raw.h>
#include <net/if.h>
#include <sys/ioctl.h>
#include <sys/socket.h>
#include <sys/uio.h>
#include <unistd.h>

#include <algorithm>
#include <array>
#include <cerrno>
#include <cstdio>
#include <cstring>
#include <ctime>
#include <stdexcept>
#include <utility>

#include <boost/asio/posix/stream_descriptor.hpp>
#include <boost/asio/post.hpp>
#include <boost/asio/steady_timer.hpp>

namespace gaitd::drivers {

namespace asio = boost::asio;

static_assert(CAN_ERR_TX_TIMEOUT == 1U << static_cast<unsigned>(CanErrorClass::kTxTimeout));
static_assert(CAN_ERR_LOSTARB == 1U << static_cast<unsigned>(CanErrorClass::kLostArbitration));
static_assert(CAN_ERR_CRTL == 1U << static_cast<unsigned>(CanErrorClass::kController));
static_assert(CAN_ERR_PROT == 1U << static_cast<unsigned>(CanErrorClass::kProtocol));
static_assert(CAN_ERR_TRX == 1U << static_cast<unsigned>(CanErrorClass::kTransceiver));
static_assert(CAN_ERR_ACK == 1U << static_cast<unsigned>(CanErrorClass::kNoAck));
static_assert(CAN_ERR_BUSOFF == 1U << static_cast<unsigned>(CanErrorClass::kBusOff));
static_assert(CAN_ERR_BUSERROR == 1U << static_cast<unsigned>(CanErrorClass::kBusError));
static_assert(CAN_ERR_RESTARTED == 1U << static_cast<unsigned>(CanErrorClass::kRestarted));
static_assert(CAN_ERR_CNT == 1U << static_cast<unsigned>(CanErrorClass::kErrorCounters));
static_assert(sizeof(can_frame) == CAN_MTU && sizeof(canfd_frame) == CANFD_MTU);

namespace {

constexpr std::size_t kMaxInterfaceName = IFNAMSIZ - 1;
constexpr std::size_t kBatchesPerWake = 4;  // then post() the rest, to let others run
constexpr std::size_t kRecvBatch = 32;      // messages per recvmmsg() at most
// Ancillary data of one message: its time stamp and the socket's drop counter.
constexpr std::size_t kControlBytes =
    CMSG_SPACE(sizeof(timespec)) + CMSG_SPACE(sizeof(std::uint32_t));

// Owns a file descriptor until it is released to the stream_descriptor.
class UniqueFd {
 public:
  UniqueFd() = default;
  explicit UniqueFd(int fd) : fd_(fd) {}
  ~UniqueFd() {
    if (fd_ >= 0)
      ::close(fd_);
  }
  UniqueFd(UniqueFd&& o) noexcept : fd_(std::exchange(o.fd_, -1)) {}
  UniqueFd& operator=(UniqueFd&& o) noexcept {
    if (this != &o) {
      UniqueFd old(std::move(*this));
      fd_ = std::exchange(o.fd_, -1);
    }
    return *this;
  }
  UniqueFd(const UniqueFd&) = delete;
  UniqueFd& operator=(const UniqueFd&) = delete;
  int get() const { return fd_; }
  int release() { return std::exchange(fd_, -1); }

 private:
  int fd_ = -1;
};

struct OpenError {
  int error = 0;  // errno; 0: no error
  const char* step = "";
};

double seconds_of(const timespec& ts) {
  return static_cast<double>(ts.tv_sec) + 1e-9 * static_cast<double>(ts.tv_nsec);
}

double realtime_now() {
  timespec ts{};
  ::clock_gettime(CLOCK_REALTIME, &ts);
  return seconds_of(ts);
}

std::string errno_text(int error) {
  char buf[128];
  // GNU strerror_r: returns the message (which may or may not be in buf).
  return ::strerror_r(error, buf, sizeof buf);
}

// The interface's index, or -errno (-ENODEV: no such interface). From sysfs, because
// SIOCGIFINDEX on a missing name makes the kernel try to load a module "netdev-<name>" (a
// modprobe run per retry, for a process with CAP_NET_ADMIN); ioctl only without sysfs.
int interface_index(int fd, const std::string& name) {
  const std::string path = "/sys/class/net/" + name + "/ifindex";
  if (std::FILE* f = std::fopen(path.c_str(), "re")) {
    int index = 0;
    const bool ok = std::fscanf(f, "%d", &index) == 1 && index > 0;
    std::fclose(f);
    return ok ? index : -ENODEV;
  }
  if (errno == ENOENT && ::access("/sys/class/net", F_OK) == 0)
    return -ENODEV;
  ifreq ifr{};
  std::memcpy(ifr.ifr_name, name.data(), std::min(name.size(), kMaxInterfaceName));
  if (::ioctl(fd, SIOCGIFINDEX, &ifr) < 0)
    return -errno;
  return ifr.ifr_ifindex;
}

template <class T>
bool set_option(int fd, int level, int name, const T& value) {
  return ::setsockopt(fd, level, name, &value, sizeof value) == 0;
}

bool is_link_loss(int error) {
  return error == ENETDOWN || error == ENODEV || error == ENXIO;
}

std::string validate_interface(const std::string& name) {
  if (name.empty())
    return "interface: empty (e.g. \"can0\")\n";
  if (name.size() > kMaxInterfaceName)
    return "interface: \"" + name + "\" is longer than " + std::to_string(kMaxInterfaceName) +
           " characters\n";
  if (name.find_first_of("/ \t\n:") != std::string::npos || name == "." || name == "..")
    return "interface: \"" + name + "\" is not a valid interface name\n";
  return {};
}

std::string hex(std::uint32_t v) {
  char buf[16];
  std::snprintf(buf, sizeof buf, "0x%X", v);
  return buf;
}

// ---------------------------------------------------------------------------------------
// The part shared by receiver and sender: one CAN_RAW socket bound to one interface,
// reopened with backoff, its state reported as LinkStateChange events.
class SocketLink : public std::enable_shared_from_this<SocketLink> {
 public:
  using EventHandler = std::function<void(const CanEvent&)>;

  SocketLink(asio::io_context& io, std::string interface, BackoffSettings backoff,
             EventHandler on_event)
      : io_(io),
        desc_(io),
        timer_(io),
        interface_(std::move(interface)),
        backoff_(backoff),
        on_event_(std::move(on_event)) {}
  virtual ~SocketLink() = default;
  SocketLink(const SocketLink&) = delete;
  SocketLink& operator=(const SocketLink&) = delete;

  void start() {
    if (running_)
      return;
    auto keep = shared_from_this();  // a handler may destroy the owner
    running_ = true;
    state_ = LinkState::kOpening;
    reported_state_ = LinkState::kOpening;
    reported_error_ = 0;
    emit(LinkStateChange{LinkState::kOpening, 0, interface_ + ": opening", {}});
    if (running_)
      try_open(false);
  }

  void stop() {
    running_ = false;
    timer_.cancel();
    close();
  }

  LinkState state() const { return state_; }

 protected:
  // Socket options before bind(); false with `e` set on failure.
  virtual bool configure(int fd, OpenError& e) = 0;
  // The socket is bound and the link up; desc_ holds it.
  virtual void on_up() = 0;

  void emit(const CanEvent& event) {
    if (running_ && on_event_)
      on_event_(event);
  }

  // The socket failed (read, write or open): close it, report, retry later.
  void lost(int error, const char* step) {
    close();
    const auto delay = backoff_.next();
    state_ = state_for_errno(error);
    if (state_ != reported_state_ || error != reported_error_) {
      reported_state_ = state_;
      reported_error_ = error;
      std::string text = interface_ + ": " + step + ": " + errno_text(error);
      if (error == EAFNOSUPPORT)
        text += " (this kernel has no SocketCAN)";
      emit(LinkStateChange{state_, error, std::move(text), delay});
    }
    if (!running_)
      return;
    timer_.expires_after(delay);
    timer_.async_wait(
        [self = shared_from_this(), gen = generation_](const boost::system::error_code& ec) {
          if (ec || !self->running_ || gen != self->generation_)
            return;
          self->try_open(true);
        });
  }

  bool is_open() const { return desc_.is_open(); }
  int fd() { return desc_.native_handle(); }

  asio::io_context& io_;
  asio::posix::stream_descriptor desc_;
  asio::steady_timer timer_;
  std::string interface_;
  bool running_ = false;
  std::uint64_t generation_ = 0;  // bumped at each open and close: stale handlers return
  std::uint64_t open_attempts_ = 0;
  std::uint64_t reopen_attempts_ = 0;
  std::uint64_t opens_ = 0;

 private:
  void close() {
    ++generation_;  // handlers of the closed socket must not touch its successor
    if (desc_.is_open()) {
      boost::system::error_code ignored;
      desc_.close(ignored);  // cancels the pending wait (operation_aborted)
    }
  }

  void try_open(bool reopen) {
    ++open_attempts_;
    if (reopen)
      ++reopen_attempts_;
    UniqueFd fd;
    const OpenError e = open_socket(fd);
    if (e.error != 0) {
      lost(e.error, e.step);
      return;
    }
    boost::system::error_code ec;
    desc_.assign(fd.get(), ec);
    if (ec) {
      lost(ec.value(), "assign");
      return;
    }
    fd.release();
    ++generation_;
    ++opens_;
    backoff_.reset();
    state_ = LinkState::kUp;
    reported_state_ = LinkState::kUp;
    reported_error_ = 0;
    emit(LinkStateChange{LinkState::kUp, 0, interface_ + ": up", {}});
    if (running_ && desc_.is_open())
      on_up();
  }

  OpenError open_socket(UniqueFd& out) {
    UniqueFd fd(::socket(PF_CAN, SOCK_RAW | SOCK_NONBLOCK | SOCK_CLOEXEC, CAN_RAW));
    if (fd.get() < 0)
      return {errno, "socket"};
    OpenError e;
    if (!configure(fd.get(), e))
      return e;
    ifreq ifr{};
    std::memcpy(ifr.ifr_name, interface_.data(), std::min(interface_.size(), kMaxInterfaceName));
    const int index = interface_index(fd.get(), interface_);
    if (index < 0)
      return {-index, "no such interface"};
    sockaddr_can addr{};
    addr.can_family = AF_CAN;
    addr.can_ifindex = index;
    // sockaddr_can -> sockaddr: the socket API's own convention.
    if (::bind(fd.get(), reinterpret_cast<const sockaddr*>(&addr), sizeof addr) < 0)
      return {errno, "bind"};
    if (::ioctl(fd.get(), SIOCGIFFLAGS, &ifr) < 0)
      return {errno, "interface flags"};
    if ((ifr.ifr_flags & IFF_UP) == 0)
      return {ENETDOWN, "interface is down"};
    out = std::move(fd);
    return {};
  }

  Backoff backoff_;
  EventHandler on_event_;
  LinkState state_ = LinkState::kOpening;
  LinkState reported_state_ = LinkState::kOpening;
  int reported_error_ = 0;
};

}  // namespace

// ---------------------------------------------------------------------------------------
// Settings, conversions, classification

std::string SocketCanSettings::validate() const {
  std::string out = validate_interface(interface);
  if (filters.size() > CAN_RAW_FILTER_MAX)
    out += "filters: " + std::to_string(filters.size()) + " given, the kernel takes at most " +
           std::to_string(CAN_RAW_FILTER_MAX) + "\n";
  for (std::size_t i = 0; i < filters.size(); ++i) {
    const CanIdFilter& f = filters[i];
    const std::uint32_t bits = f.extended ? CAN_EFF_MASK : CAN_SFF_MASK;
    const char* width = f.extended ? "29" : "11";
    if ((f.id & ~bits) != 0)
      out += "filters[" + std::to_string(i) + "]: id " + hex(f.id) + " does not fit " + width +
             " bits" + (f.extended ? "" : " (set extended for a 29-bit id)") + "\n";
    if ((f.mask & ~bits) != 0)
      out += "filters[" + std::to_string(i) + "]: mask " + hex(f.mask) + " does not fit " + width +
             " bits\n";
  }
  if ((error_classes & ~CAN_ERR_MASK) != 0)
    out += "error_classes: " + hex(error_classes) + " has bits outside CAN_ERR_MASK\n";
  if (receive_buffer_bytes < 0)
    out += "receive_buffer_bytes: must be >= 0 (0: the kernel's default)\n";
  if (max_batch == 0)
    out += "max_batch: must be >= 1\n";
  out += backoff.validate();
  return out;
}

std::string SocketCanSenderSettings::validate() const {
  return validate_interface(interface) + backoff.validate();
}

std::vector<can_filter> kernel_filters(std::span<const CanIdFilter> filters) {
  std::vector<can_filter> out;
  if (filters.empty()) {
    out.push_back({0, CAN_RTR_FLAG});  // every non-RTR frame, both formats
    return out;
  }
  out.reserve(filters.size());
  for (const CanIdFilter& f : filters) {
    can_filter k{};
    if (f.extended) {
      k.can_id = (f.id & CAN_EFF_MASK) | CAN_EFF_FLAG;
      k.can_mask = (f.mask & CAN_EFF_MASK) | CAN_EFF_FLAG | CAN_RTR_FLAG;
    } else {
      k.can_id = f.id & CAN_SFF_MASK;
      k.can_mask = (f.mask & CAN_SFF_MASK) | CAN_EFF_FLAG | CAN_RTR_FLAG;
    }
    out.push_back(k);
  }
  return out;
}

bool passes(std::span<const CanIdFilter> filters, const proto::CanFrame& f) {
  if (filters.empty())
    return true;
  return std::any_of(filters.begin(), filters.end(), [&](const CanIdFilter& c) {
    return c.extended == f.extended && ((f.id ^ c.id) & c.mask) == 0;
  });
}

proto::CanFrame from_kernel(const can_frame& k, double t_s) {
  proto::CanFrame f;
  f.extended = (k.can_id & CAN_EFF_FLAG) != 0;
  f.id = k.can_id & (f.extended ? CAN_EFF_MASK : CAN_SFF_MASK);
  f.fd = false;
  f.len = std::min<std::uint8_t>(k.len, CAN_MAX_DLEN);
  std::copy_n(k.data, f.len, f.data.begin());
  f.t_s = t_s;
  return f;
}

proto::CanFrame from_kernel(const canfd_frame& k, double t_s) {
  proto::CanFrame f;
  f.extended = (k.can_id & CAN_EFF_FLAG) != 0;
  f.id = k.can_id & (f.extended ? CAN_EFF_MASK : CAN_SFF_MASK);
  f.fd = true;
  f.len = std::min<std::uint8_t>(k.len, CANFD_MAX_DLEN);
  std::copy_n(k.data, f.len, f.data.begin());
  f.t_s = t_s;
  return f;
}

can_frame to_kernel_classic(const proto::CanFrame& f) {
  can_frame k{};
  k.can_id = f.extended ? ((f.id & CAN_EFF_MASK) | CAN_EFF_FLAG) : (f.id & CAN_SFF_MASK);
  k.len = std::min<std::uint8_t>(f.len, CAN_MAX_DLEN);
  std::copy_n(f.data.begin(), k.len, k.data);
  return k;
}

canfd_frame to_kernel_fd(const proto::CanFrame& f) {
  canfd_frame k{};
  k.can_id = f.extended ? ((f.id & CAN_EFF_MASK) | CAN_EFF_FLAG) : (f.id & CAN_SFF_MASK);
  k.len = std::min<std::uint8_t>(f.len, CANFD_MAX_DLEN);
  k.flags = CANFD_FDF;
  std::copy_n(f.data.begin(), k.len, k.data);
  return k;
}

CanErrorFrame error_from_kernel(const can_frame& k, double t_s) {
  CanErrorFrame e;
  e.classes = k.can_id & CAN_ERR_MASK;
  std::copy_n(k.data, e.data.size(), e.data.begin());
  e.t_s = t_s;
  return e;
}

LinkState state_for_errno(int error) {
  switch (error) {
    case ENODEV:
    case ENXIO:
    case EAFNOSUPPORT:
    case EPROTONOSUPPORT:
      return LinkState::kAbsent;
    default:
      return LinkState::kDown;
  }
}

std::string_view to_string(CanErrorClass c) {
  switch (c) {
    case CanErrorClass::kTxTimeout:
      return "tx-timeout";
    case CanErrorClass::kLostArbitration:
      return "lost-arbitration";
    case CanErrorClass::kController:
      return "controller";
    case CanErrorClass::kProtocol:
      return "protocol";
    case CanErrorClass::kTransceiver:
      return "transceiver";
    case CanErrorClass::kNoAck:
      return "no-ack";
    case CanErrorClass::kBusOff:
      return "bus-off";
    case CanErrorClass::kBusError:
      return "bus-error";
    case CanErrorClass::kRestarted:
      return "restarted";
    case CanErrorClass::kErrorCounters:
      return "error-counters";
  }
  return "?";
}

std::string describe(const CanErrorFrame& e) {
  struct Bit {
    std::uint8_t bit;
    const char* name;
  };
  static constexpr Bit kController[] = {{CAN_ERR_CRTL_RX_OVERFLOW, "rx-overflow"},
                                        {CAN_ERR_CRTL_TX_OVERFLOW, "tx-overflow"},
                                        {CAN_ERR_CRTL_RX_WARNING, "rx-warning"},
                                        {CAN_ERR_CRTL_TX_WARNING, "tx-warning"},
                                        {CAN_ERR_CRTL_RX_PASSIVE, "rx-passive"},
                                        {CAN_ERR_CRTL_TX_PASSIVE, "tx-passive"},
                                        {CAN_ERR_CRTL_ACTIVE, "active"}};
  static constexpr Bit kProtocol[] = {
      {CAN_ERR_PROT_BIT, "bit"},       {CAN_ERR_PROT_FORM, "form"},
      {CAN_ERR_PROT_STUFF, "stuff"},   {CAN_ERR_PROT_BIT0, "bit0"},
      {CAN_ERR_PROT_BIT1, "bit1"},     {CAN_ERR_PROT_OVERLOAD, "overload"},
      {CAN_ERR_PROT_ACTIVE, "active"}, {CAN_ERR_PROT_TX, "tx"}};
  auto bits = [](std::uint8_t value, std::span<const Bit> table) {
    std::string s;
    for (const Bit& b : table)
      if ((value & b.bit) != 0)
        s += std::string(s.empty() ? "" : " ") + b.name;
    return s;
  };
  std::string out;
  for (std::size_t i = 0; i < kCanErrorClassCount; ++i) {
    const auto c = static_cast<CanErrorClass>(i);
    if (!e.has(c))
      continue;
    if (!out.empty())
      out += ", ";
    out += to_string(c);
    std::string detail;
    if (c == CanErrorClass::kController)
      detail = bits(e.data[1], kController);
    else if (c == CanErrorClass::kProtocol)
      detail = bits(e.data[2], kProtocol);
    else if (c == CanErrorClass::kErrorCounters)
      detail = "tx " + std::to_string(e.data[6]) + " rx " + std::to_string(e.data[7]);
    if (!detail.empty())
      out += " (" + detail + ")";
  }
  return out.empty() ? "no class" : out;
}

// ---------------------------------------------------------------------------------------
// Receiver

class SocketCanReceiver::Impl final : public SocketLink {
 public:
  Impl(asio::io_context& io, SocketCanSettings s, FrameHandler on_frames, EventHandler on_event)
      : SocketLink(io, s.interface, s.backoff, std::move(on_event)),
        s_(std::move(s)),
        on_frames_(std::move(on_frames)) {
    batch_.reserve(s_.max_batch);
  }

  const SocketCanSettings& settings() const { return s_; }
  const SocketCanCounters& counters() {
    c_.open_attempts = open_attempts_;
    c_.reopen_attempts = reopen_attempts_;
    c_.opens = opens_;
    return c_;
  }

 private:
  bool configure(int fd, OpenError& e) override {
    const int one = 1;
    if (s_.fd && !set_option(fd, SOL_CAN_RAW, CAN_RAW_FD_FRAMES, one))
      return fail(e, "CAN_RAW_FD_FRAMES");
    const std::vector<can_filter> f = kernel_filters(s_.filters);
    if (::setsockopt(fd, SOL_CAN_RAW, CAN_RAW_FILTER, f.data(),
                     static_cast<socklen_t>(f.size() * sizeof(can_filter))) != 0)
      return fail(e, "CAN_RAW_FILTER");
    const can_err_mask_t err_mask = s_.error_frames ? (s_.error_classes & CAN_ERR_MASK) : 0U;
    if (!set_option(fd, SOL_CAN_RAW, CAN_RAW_ERR_FILTER, err_mask))
      return fail(e, "CAN_RAW_ERR_FILTER");
    if (!set_option(fd, SOL_SOCKET, SO_RXQ_OVFL, one))
      return fail(e, "SO_RXQ_OVFL");
    if (!set_option(fd, SOL_SOCKET, SO_TIMESTAMPNS, one))
      return fail(e, "SO_TIMESTAMPNS");
    if (s_.receive_buffer_bytes > 0 &&
        !set_option(fd, SOL_SOCKET, SO_RCVBUF, s_.receive_buffer_bytes))
      return fail(e, "SO_RCVBUF");
    return true;
  }

  static bool fail(OpenError& e, const char* step) {
    e = {errno, step};
    return false;
  }

  void on_up() override {
    last_drop_count_ = 0;  // SO_RXQ_OVFL counts per socket
    arm();
  }

  void arm() {
    desc_.async_wait(
        asio::posix::stream_descriptor::wait_read,
        [self = shared_from_this(), gen = generation_](const boost::system::error_code& ec) {
          auto& me = static_cast<Impl&>(*self);
          if (ec == asio::error::operation_aborted || !me.running_ || gen != me.generation_)
            return;
          if (ec) {
            ++me.c_.read_errors;
            me.lost(ec.value(), "wait");
            return;
          }
          me.read_available();
        });
  }

  // Reads until EAGAIN (then waits again) or until kBatchesPerWake batches (then posts).
  void read_available() {
    const std::uint64_t gen = generation_;
    const std::size_t limit = kBatchesPerWake * s_.max_batch;
    for (std::size_t n = 0; n < limit;) {
      const int r = read_some(gen);
      if (!running_ || gen != generation_)
        return;     // stopped, or lost and closed, from a handler or read_some()
      if (r < 0) {  // EAGAIN
        flush();
        if (running_ && gen == generation_)
          arm();
        return;
      }
      n += static_cast<std::size_t>(r);
    }
    flush();
    if (running_ && gen == generation_)
      asio::post(io_, [self = shared_from_this(), gen] {
        auto& me = static_cast<Impl&>(*self);
        if (me.running_ && gen == me.generation_)
          me.read_available();
      });
  }

  // One recvmmsg of up to kRecvBatch messages, each handled in order: the count read, or -1
  // when nothing is queued (EAGAIN). A link loss closes the socket, and a handler may stop
  // the receiver: the caller sees the generation change (the rest of the batch is dropped
  // with the socket).
  int read_some(std::uint64_t gen) {
    for (std::size_t i = 0; i < kRecvBatch; ++i) {
      rx_iov_[i] = iovec{&rx_frames_[i], sizeof(canfd_frame)};
      rx_msgs_[i] = mmsghdr{};
      msghdr& m = rx_msgs_[i].msg_hdr;
      m.msg_iov = &rx_iov_[i];
      m.msg_iovlen = 1;
      m.msg_control = rx_control_[i].bytes;
      m.msg_controllen = kControlBytes;
    }
    int n;
    do {
      n = ::recvmmsg(fd(), rx_msgs_.data(), kRecvBatch, MSG_DONTWAIT, nullptr);
    } while (n < 0 && errno == EINTR);
    if (n < 0) {
      const int error = errno;
      if (error == EAGAIN)  // == EWOULDBLOCK on Linux
        return -1;
      flush();
      ++c_.read_errors;
      lost(error, "read");
      return 0;
    }
    for (int i = 0; i < n && running_ && gen == generation_; ++i) {
      const auto u = static_cast<std::size_t>(i);
      handle_message(rx_frames_[u], rx_msgs_[u].msg_hdr, rx_msgs_[u].msg_len);
    }
    return n;
  }

  // One message read: its drop report, then the frame it carries.
  void handle_message(const canfd_frame& k, msghdr& msg, std::size_t size) {
    double t_s = 0.0;
    bool have_drops = false;
    std::uint32_t drops_total = 0;
    for (cmsghdr* c = CMSG_FIRSTHDR(&msg); c != nullptr; c = CMSG_NXTHDR(&msg, c)) {
      if (c->cmsg_level != SOL_SOCKET)
        continue;
      if (c->cmsg_type == SCM_TIMESTAMPNS && c->cmsg_len >= CMSG_LEN(sizeof(timespec))) {
        timespec ts{};
        std::memcpy(&ts, CMSG_DATA(c), sizeof ts);
        t_s = seconds_of(ts);
      } else if (c->cmsg_type == SO_RXQ_OVFL && c->cmsg_len >= CMSG_LEN(sizeof drops_total)) {
        std::memcpy(&drops_total, CMSG_DATA(c), sizeof drops_total);
        have_drops = true;
      }
    }
    if (t_s == 0.0)
      t_s = realtime_now();
    if (have_drops && drops_total != last_drop_count_) {
      const std::uint32_t delta = drops_total - last_drop_count_;  // modulo 2^32
      last_drop_count_ = drops_total;
      c_.kernel_drops += delta;
      flush();
      emit(KernelDrops{delta, t_s});
      if (!running_)
        return;
    }

    if ((msg.msg_flags & MSG_TRUNC) != 0) {
      ++c_.unexpected;
      return;
    }
    if (size == CAN_MTU) {
      can_frame classic{};
      std::memcpy(&classic, &k, sizeof classic);  // the kernel wrote a struct can_frame
      if ((classic.can_id & CAN_ERR_FLAG) != 0) {
        handle_error_frame(error_from_kernel(classic, t_s));
        return;
      }
      if ((classic.can_id & CAN_RTR_FLAG) != 0 || classic.len > CAN_MAX_DLEN) {
        ++c_.unexpected;
        return;
      }
      deliver(from_kernel(classic, t_s));
    } else if (size == CANFD_MTU && s_.fd) {
      if ((k.can_id & (CAN_ERR_FLAG | CAN_RTR_FLAG)) != 0 || k.len > CANFD_MAX_DLEN) {
        ++c_.unexpected;
        return;
      }
      deliver(from_kernel(k, t_s));
    } else {
      ++c_.unexpected;
    }
  }

  void deliver(const proto::CanFrame& f) {
    if (!passes(s_.filters, f)) {
      ++c_.unexpected;
      return;
    }
    ++c_.frames;
    if (f.fd)
      ++c_.fd_frames;
    c_.bytes += f.len;
    batch_.push_back(f);
    if (batch_.size() >= s_.max_batch)
      flush();
  }

  void handle_error_frame(const CanErrorFrame& e) {
    ++c_.error_frames;
    for (std::size_t i = 0; i < kCanErrorClassCount; ++i)
      if (e.has(static_cast<CanErrorClass>(i)))
        ++c_.error_classes[i];
    flush();  // keep the order of frames and events
    emit(e);
  }

  void flush() {
    if (batch_.empty())
      return;
    if (running_ && on_frames_) {
      // Delivered from a copy: the handler may stop (or destroy) the receiver.
      std::vector<proto::CanFrame> out;
      out.swap(batch_);
      batch_.reserve(s_.max_batch);
      on_frames_(std::span<const proto::CanFrame>(out));
    } else {
      batch_.clear();
    }
  }

  SocketCanSettings s_;
  FrameHandler on_frames_;
  SocketCanCounters c_;
  std::vector<proto::CanFrame> batch_;
  std::uint32_t last_drop_count_ = 0;
  // recvmmsg's buffers, kept between calls.
  struct Control {
    alignas(cmsghdr) char bytes[kControlBytes];
  };
  std::array<canfd_frame, kRecvBatch> rx_frames_{};
  std::array<iovec, kRecvBatch> rx_iov_{};
  std::array<mmsghdr, kRecvBatch> rx_msgs_{};
  std::array<Control, kRecvBatch> rx_control_{};
};

namespace {
SocketCanSettings checked(SocketCanSettings s) {
  if (const std::string problems = s.validate(); !problems.empty())
    throw std::invalid_argument("SocketCAN receiver settings:\n" + problems);
  return s;
}
SocketCanSenderSettings checked(SocketCanSenderSettings s) {
  if (const std::string problems = s.validate(); !problems.empty())
    throw std::invalid_argument("SocketCAN sender settings:\n" + problems);
  return s;
}
}  // namespace

SocketCanReceiver::SocketCanReceiver(asio::io_context& io, SocketCanSettings settings,
                                     FrameHandler on_frames, EventHandler on_event)
    : impl_(std::make_shared<Impl>(io, checked(std::move(settings)), std::move(on_frames),
                                   std::move(on_event))) {}

SocketCanReceiver::~SocketCanReceiver() {
  impl_->stop();
}

void SocketCanReceiver::start() {
  auto keep = impl_;  // the receiver may be destroyed by a handler run within start()
  keep->start();
}
void SocketCanReceiver::stop() {
  impl_->stop();
}
LinkState SocketCanReceiver::state() const {
  return impl_->state();
}
const SocketCanCounters& SocketCanReceiver::counters() const {
  return impl_->counters();
}
const SocketCanSettings& SocketCanReceiver::settings() const {
  return impl_->settings();
}

// ---------------------------------------------------------------------------------------
// Sender

class SocketCanSender::Impl final : public SocketLink {
 public:
  Impl(asio::io_context& io, SocketCanSenderSettings s, EventHandler on_event)
      : SocketLink(io, s.interface, s.backoff, std::move(on_event)), s_(std::move(s)) {}

  const SocketCanSenderCounters& counters() {
    c_.open_attempts = open_attempts_;
    c_.reopen_attempts = reopen_attempts_;
    c_.opens = opens_;
    return c_;
  }

  bool send(const proto::CanFrame& f) {
    const std::uint32_t bits = f.extended ? CAN_EFF_MASK : CAN_SFF_MASK;
    const bool valid =
        (f.id & ~bits) == 0 && (f.fd ? (s_.fd && f.len <= CANFD_MAX_DLEN) : f.len <= CAN_MAX_DLEN);
    if (!valid) {
      ++c_.not_sent;
      return false;
    }
    if (f.fd) {
      const canfd_frame k = to_kernel_fd(f);
      return write_frame(&k, sizeof k, f.len, false);
    }
    const can_frame k = to_kernel_classic(f);
    return write_frame(&k, sizeof k, f.len, false);
  }

  bool send_error_frame(std::uint32_t classes, const std::array<std::uint8_t, 8>& data) {
    can_frame k{};
    k.can_id = CAN_ERR_FLAG | (classes & CAN_ERR_MASK);
    k.len = CAN_ERR_DLC;
    std::copy(data.begin(), data.end(), k.data);
    return write_frame(&k, sizeof k, 0, true);
  }

 private:
  bool configure(int fd, OpenError& e) override {
    const int one = 1;
    if (s_.fd && !set_option(fd, SOL_CAN_RAW, CAN_RAW_FD_FRAMES, one)) {
      e = {errno, "CAN_RAW_FD_FRAMES"};
      return false;
    }
    // A sender reads nothing: no receive filter, so that no frame queues up on it.
    if (::setsockopt(fd, SOL_CAN_RAW, CAN_RAW_FILTER, nullptr, 0) != 0) {
      e = {errno, "CAN_RAW_FILTER"};
      return false;
    }
    return true;
  }

  void on_up() override {}

  bool write_frame(const void* k, std::size_t size, std::size_t payload, bool error_frame) {
    if (!running_ || !is_open()) {
      ++c_.not_sent;
      return false;
    }
    ssize_t n;
    do {
      n = ::write(fd(), k, size);
    } while (n < 0 && errno == EINTR);
    if (n == static_cast<ssize_t>(size)) {
      if (error_frame) {
        ++c_.error_frames;
      } else {
        ++c_.frames;
        c_.bytes += payload;
      }
      return true;
    }
    const int error = n < 0 ? errno : EIO;
    ++c_.not_sent;
    if (is_link_loss(error)) {
      auto keep = shared_from_this();  // lost() may run a handler that destroys the owner
      ++c_.write_errors;
      lost(error, "write");
    }
    return false;  // EAGAIN / ENOBUFS (queue full), EINVAL (e.g. FD frame on mtu 16): kept
  }

  SocketCanSenderSettings s_;
  SocketCanSenderCounters c_;
};

SocketCanSender::SocketCanSender(asio::io_context& io, SocketCanSenderSettings settings,
                                 EventHandler on_event)
    : impl_(std::make_shared<Impl>(io, checked(std::move(settings)), std::move(on_event))) {}

SocketCanSender::~SocketCanSender() {
  impl_->stop();
}

void SocketCanSender::start() {
  auto keep = impl_;
  keep->start();
}
void SocketCanSender::stop() {
  impl_->stop();
}
bool SocketCanSender::send(const proto::CanFrame& frame) {
  auto keep = impl_;
  return keep->send(frame);
}
bool SocketCanSender::send_error_frame(std::uint32_t classes,
                                       const std::array<std::uint8_t, 8>& data) {
  auto keep = impl_;
  return keep->send_error_frame(classes, data);
}
LinkState SocketCanSender::state() const {
  return impl_->state();
}
const SocketCanSenderCounters& SocketCanSender::counters() const {
  return impl_->counters();
}

}  // namespace gaitd::drivers
