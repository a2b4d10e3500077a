// The SocketCAN transport's logic that needs no CAN interface: runs on any host (also one whose
// kernel has no SocketCAN), under ASan + UBSan in CI. The real vcan tests are in
// test_socketcan_vcan.cpp (run by run-vcan-test.sh inside User-Mode Linux).
#include <linux/can/error.h>

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <cerrno>
#include <chrono>
#include <iostream>
#include <memory>
#include <stdexcept>
#include <string>
#include <vector>

#include <boost/asio/io_context.hpp>

#include "gaitd/drivers/socketcan.hpp"

namespace gaitd::drivers {
namespace {

using ::testing::HasSubstr;
using namespace std::chrono_literals;

TEST(Backoff, DoublesFrom100MsUpTo5s) {
  Backoff b;
  std::vector<long> got;
  for (int i = 0; i < 9; ++i)
    got.push_back(static_cast<long>(b.next().count()));
  EXPECT_EQ(got, (std::vector<long>{100, 200, 400, 800, 1600, 3200, 5000, 5000, 5000}));
  b.reset();
  EXPECT_EQ(b.next(), 100ms);
}

TEST(Backoff, FollowsItsSettings) {
  Backoff b({30ms, 100ms});
  EXPECT_EQ(b.next(), 30ms);
  EXPECT_EQ(b.next(), 60ms);
  EXPECT_EQ(b.next(), 100ms);
  EXPECT_EQ(b.next(), 100ms);
}

TEST(SocketCanSettings, DefaultsAreValid) {
  EXPECT_EQ(SocketCanSettings{}.validate(), "");
  EXPECT_EQ(SocketCanSenderSettings{}.validate(), "");
}

TEST(SocketCanSettings, SaysWhatIsWrong) {
  SocketCanSettings s;
  s.interface = "a-name-far-too-long";
  s.filters = {{0x800, 0x7FF, false}, {0x1FFFFFFF, 0x3FFFFFFF, true}};
  s.max_batch = 0;
  s.backoff = {0ms, 0ms};
  const std::string v = s.validate();
  EXPECT_THAT(v, HasSubstr("longer than 15 characters"));
  EXPECT_THAT(v, HasSubstr("filters[0]: id 0x800 does not fit 11 bits (set extended"));
  EXPECT_THAT(v, HasSubstr("filters[1]: mask 0x3FFFFFFF does not fit 29 bits"));
  EXPECT_THAT(v, HasSubstr("max_batch"));
  EXPECT_THAT(v, HasSubstr("backoff.initial"));

  SocketCanSettings many;
  many.filters.resize(513);
  EXPECT_THAT(many.validate(), HasSubstr("at most 512"));

  SocketCanSettings empty;
  empty.interface = "";
  EXPECT_THAT(empty.validate(), HasSubstr("interface: empty"));
  SocketCanSenderSettings slash;
  slash.interface = "../x";
  EXPECT_THAT(slash.validate(), HasSubstr("not a valid interface name"));
}

TEST(SocketCanSettings, InvalidSettingsThrowFromTheConstructor) {
  boost::asio::io_context io;
  SocketCanSettings s;
  s.interface = "";
  try {
    SocketCanReceiver r(io, s, {});
    FAIL() << "no exception";
  } catch (const std::invalid_argument& e) {
    EXPECT_THAT(e.what(), HasSubstr("interface: empty"));
  }
  SocketCanSenderSettings t;
  t.backoff = {5s, 1s};
  EXPECT_THROW(SocketCanSender(io, t), std::invalid_argument);
}

TEST(KernelFilters, ExcludeRtrAndTheOtherFormat) {
  const std::vector<CanIdFilter> in = {
      CanIdFilter::exact(0x123), CanIdFilter::exact(0x18FF1234, true), {0x100, 0x700, false}};
  const std::vector<can_filter> k = kernel_filters(in);
  ASSERT_EQ(k.size(), 3U);
  EXPECT_EQ(k[0].can_id, 0x123U);
  EXPECT_EQ(k[0].can_mask, 0x7FFU | CAN_EFF_FLAG | CAN_RTR_FLAG);
  EXPECT_EQ(k[1].can_id, 0x18FF1234U | CAN_EFF_FLAG);
  EXPECT_EQ(k[1].can_mask, CAN_EFF_MASK | CAN_EFF_FLAG | CAN_RTR_FLAG);
  EXPECT_EQ(k[2].can_id, 0x100U);
  EXPECT_EQ(k[2].can_mask, 0x700U | CAN_EFF_FLAG | CAN_RTR_FLAG);

  const std::vector<can_filter> all = kernel_filters({});
  ASSERT_EQ(all.size(), 1U);
  EXPECT_EQ(all[0].can_id, 0U);
  EXPECT_EQ(all[0].can_mask, CAN_RTR_FLAG);
}

TEST(KernelFilters, UserSpaceRuleMatchesTheKernelRule) {
  const std::vector<CanIdFilter> f = {{0x100, 0x700, false}, CanIdFilter::exact(0x1ABCDE, true)};
  const auto frame = [](std::uint32_t id, bool ext) {
    proto::CanFrame c;
    c.id = id;
    c.extended = ext;
    return c;
  };
  EXPECT_TRUE(passes(f, frame(0x100, false)));
  EXPECT_TRUE(passes(f, frame(0x1FF, false)));
  EXPECT_FALSE(passes(f, frame(0x200, false)));
  EXPECT_FALSE(passes(f, frame(0x100, true)));  // same bits, other format
  EXPECT_TRUE(passes(f, frame(0x1ABCDE, true)));
  EXPECT_FALSE(passes(f, frame(0x1ABCDF, true)));
  EXPECT_TRUE(passes({}, frame(0x7FF, false)));
  // The kernel rule, applied by hand to the kernel filters, agrees.
  const std::vector<can_filter> k = kernel_filters(f);
  for (std::uint32_t id : {0x0FFU, 0x100U, 0x180U, 0x1FFU, 0x200U, 0x7FFU}) {
    bool kernel = false;
    for (const can_filter& c : k)
      kernel = kernel || ((id & c.can_mask) == (c.can_id & c.can_mask));
    EXPECT_EQ(kernel, passes(f, frame(id, false))) << std::hex << id;
  }
}

TEST(KernelAbi, ClassicFramesRoundTrip) {
  proto::CanFrame f;
  f.id = 0x18FF1234;
  f.extended = true;
  f.len = 5;
  f.data = {1, 2, 3, 4, 5};
  const can_frame k = to_kernel_classic(f);
  EXPECT_EQ(k.can_id, 0x18FF1234U | CAN_EFF_FLAG);
  EXPECT_EQ(k.len, 5);
  const proto::CanFrame back = from_kernel(k, 12.5);
  EXPECT_EQ(back.id, f.id);
  EXPECT_TRUE(back.extended);
  EXPECT_FALSE(back.fd);
  EXPECT_EQ(back.len, 5);
  EXPECT_EQ(back.data, f.data);
  EXPECT_DOUBLE_EQ(back.t_s, 12.5);
}

TEST(KernelAbi, FdFramesRoundTrip) {
  proto::CanFrame f;
  f.id = 0x123;
  f.fd = true;
  f.len = 64;
  for (int i = 0; i < 64; ++i)
    f.data[static_cast<std::size_t>(i)] = static_cast<std::uint8_t>(0xA0 + i);
  const canfd_frame k = to_kernel_fd(f);
  EXPECT_EQ(k.can_id, 0x123U);
  EXPECT_EQ(k.len, 64);
  EXPECT_EQ(k.flags & CANFD_FDF, CANFD_FDF);
  const proto::CanFrame back = from_kernel(k, 1.0);
  EXPECT_TRUE(back.fd);
  EXPECT_FALSE(back.extended);
  EXPECT_EQ(back.len, 64);
  EXPECT_EQ(back.data, f.data);
}

TEST(KernelAbi, LengthsAreClamped) {
  can_frame k{};
  k.can_id = 0x1;
  k.len = 15;
  EXPECT_EQ(from_kernel(k, 0).len, 8);
  proto::CanFrame f;
  f.len = 40;
  EXPECT_EQ(to_kernel_classic(f).len, 8);
}

TEST(ErrorFrames, ClassifiedByTheIdentifierBits) {
  can_frame k{};
  k.can_id = CAN_ERR_FLAG | CAN_ERR_BUSOFF | CAN_ERR_CRTL | CAN_ERR_CNT;
  k.len = CAN_ERR_DLC;
  k.data[1] = CAN_ERR_CRTL_RX_PASSIVE | CAN_ERR_CRTL_TX_WARNING;
  k.data[6] = 97;
  k.data[7] = 130;
  const CanErrorFrame e = error_from_kernel(k, 3.0);
  EXPECT_EQ(e.classes, CAN_ERR_BUSOFF | CAN_ERR_CRTL | CAN_ERR_CNT);
  EXPECT_TRUE(e.has(CanErrorClass::kBusOff));
  EXPECT_TRUE(e.has(CanErrorClass::kController));
  EXPECT_TRUE(e.has(CanErrorClass::kErrorCounters));
  EXPECT_FALSE(e.has(CanErrorClass::kNoAck));
  EXPECT_FALSE(e.has(CanErrorClass::kRestarted));
  EXPECT_EQ(describe(e),
            "controller (tx-warning rx-passive), bus-off, error-counters (tx 97 rx 130)");
  EXPECT_DOUBLE_EQ(e.t_s, 3.0);

  CanErrorFrame p;
  p.classes = CAN_ERR_PROT | CAN_ERR_ACK | CAN_ERR_LOSTARB | CAN_ERR_RESTARTED;
  p.data[2] = CAN_ERR_PROT_FORM | CAN_ERR_PROT_STUFF;
  EXPECT_EQ(describe(p), "lost-arbitration, protocol (form stuff), no-ack, restarted");
  EXPECT_EQ(describe(CanErrorFrame{}), "no class");
}

TEST(ErrorFrames, ClassNames) {
  EXPECT_EQ(to_string(CanErrorClass::kTxTimeout), "tx-timeout");
  EXPECT_EQ(to_string(CanErrorClass::kTransceiver), "transceiver");
  EXPECT_EQ(to_string(CanErrorClass::kBusError), "bus-error");
}

TEST(LinkStates, ErrnoMeaning) {
  EXPECT_EQ(state_for_errno(ENETDOWN), LinkState::kDown);
  EXPECT_EQ(state_for_errno(ENODEV), LinkState::kAbsent);
  EXPECT_EQ(state_for_errno(ENXIO), LinkState::kAbsent);
  EXPECT_EQ(state_for_errno(EAFNOSUPPORT), LinkState::kAbsent);
  EXPECT_EQ(state_for_errno(EPERM), LinkState::kDown);
  EXPECT_EQ(to_string(LinkState::kOpening), "opening");
  EXPECT_EQ(to_string(LinkState::kUp), "up");
  EXPECT_EQ(to_string(LinkState::kDown), "down");
  EXPECT_EQ(to_string(LinkState::kAbsent), "absent");
}

// Runs `io` for about `d` (it always has work: the retry timer).
void run_for(boost::asio::io_context& io, std::chrono::milliseconds d) {
  const auto end = std::chrono::steady_clock::now() + d;
  while (std::chrono::steady_clock::now() < end) {
    io.restart();
    io.run_for(5ms);
  }
}

// On this host socket(PF_CAN) fails with EAFNOSUPPORT; on a host with SocketCAN the interface
// does not exist (ENODEV). Either way: absent, retried, never thrown.
constexpr const char* kMissing = "gaitdnosuch0";

TEST(SocketCanReceiver, MissingInterfaceIsAbsentAndRetriedWithoutThrowing) {
  boost::asio::io_context io;
  std::vector<LinkStateChange> states;
  int frames = 0;
  SocketCanSettings s;
  s.interface = kMissing;
  s.backoff = {10ms, 40ms};
  SocketCanReceiver r(
      io, s, [&](std::span<const proto::CanFrame> b) { frames += static_cast<int>(b.size()); },
      [&](const CanEvent& e) {
        if (const auto* c = std::get_if<LinkStateChange>(&e))
          states.push_back(*c);
      });
  EXPECT_EQ(r.state(), LinkState::kOpening);
  ASSERT_NO_THROW(r.start());
  ASSERT_EQ(states.size(), 2U);
  EXPECT_EQ(states[0].state, LinkState::kOpening);
  EXPECT_EQ(states[1].state, LinkState::kAbsent);
  EXPECT_TRUE(states[1].error == EAFNOSUPPORT || states[1].error == ENODEV) << states[1].error;
  EXPECT_THAT(states[1].message, HasSubstr(kMissing));
  EXPECT_EQ(states[1].retry_in, 10ms);
  EXPECT_EQ(r.state(), LinkState::kAbsent);
  std::cout << "host: " << states[1].message << "\n";

  ASSERT_NO_THROW(run_for(io, 250ms));  // 10 + 20 + 40 + 40 + ... ms: at least 5 retries
  EXPECT_GE(r.counters().reopen_attempts, 4U);
  EXPECT_EQ(r.counters().open_attempts, r.counters().reopen_attempts + 1);
  EXPECT_EQ(r.counters().opens, 0U);
  EXPECT_EQ(states.size(), 2U) << "the same failure is reported once";
  EXPECT_EQ(r.state(), LinkState::kAbsent);

  r.stop();
  const auto attempts = r.counters().open_attempts;
  run_for(io, 60ms);
  EXPECT_EQ(r.counters().open_attempts, attempts) << "no retry after stop()";
  EXPECT_EQ(frames, 0);
}

TEST(SocketCanReceiver, MayBeDestroyedFromItsOwnHandler) {
  boost::asio::io_context io;
  SocketCanSettings s;
  s.interface = kMissing;
  s.backoff = {5ms, 5ms};
  std::unique_ptr<SocketCanReceiver> r;
  int absent = 0;
  r = std::make_unique<SocketCanReceiver>(io, s, nullptr, [&](const CanEvent& e) {
    if (const auto* c = std::get_if<LinkStateChange>(&e); c && c->state == LinkState::kAbsent) {
      ++absent;
      r.reset();  // from within start(): the transport must survive its own destruction
    }
  });
  r->start();
  EXPECT_EQ(absent, 1);
  EXPECT_EQ(r, nullptr);
  run_for(io, 30ms);  // the retry timer was cancelled; nothing dangles
  EXPECT_EQ(absent, 1);
}

TEST(SocketCanSender, MissingInterfaceRefusesFramesAndRetries) {
  boost::asio::io_context io;
  SocketCanSenderSettings s;
  s.interface = kMissing;
  s.backoff = {10ms, 20ms};
  std::vector<LinkState> states;
  SocketCanSender tx(io, s, [&](const CanEvent& e) {
    if (const auto* c = std::get_if<LinkStateChange>(&e))
      states.push_back(c->state);
  });
  EXPECT_FALSE(tx.send(proto::CanFrame{})) << "not started";
  tx.start();
  EXPECT_EQ(tx.state(), LinkState::kAbsent);
  proto::CanFrame f;
  f.id = 0x123;
  f.len = 2;
  EXPECT_FALSE(tx.send(f));
  EXPECT_FALSE(tx.send_error_frame(CAN_ERR_BUSOFF));
  run_for(io, 100ms);
  EXPECT_GE(tx.counters().reopen_attempts, 3U);
  EXPECT_EQ(tx.counters().not_sent, 3U);
  EXPECT_EQ(tx.counters().frames, 0U);
  EXPECT_EQ(states, (std::vector<LinkState>{LinkState::kOpening, LinkState::kAbsent}));
}

TEST(SocketCanSender, RefusesInvalidFrames) {
  boost::asio::io_context io;
  SocketCanSenderSettings s;
  s.interface = kMissing;
  SocketCanSender tx(io, s);
  tx.start();
  proto::CanFrame wide;
  wide.id = 0x800;  // 12 bits, not extended
  EXPECT_FALSE(tx.send(wide));
  proto::CanFrame fd;
  fd.fd = true;  // the sender was not configured for FD
  fd.len = 12;
  EXPECT_FALSE(tx.send(fd));
  EXPECT_EQ(tx.counters().not_sent, 2U);
}

}  // namespace
}  // namespace gaitd::drivers
