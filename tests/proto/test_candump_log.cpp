#include "gaitd/proto/candump_log.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <charconv>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <random>
#include <sstream>
#include <string>
#include <vector>

#include "gaitd/proto/errors.hpp"
#include "pieces_buf.hpp"

namespace gaitd::proto {
namespace {

TEST(CandumpLog, ParsesClassicExtendedFdAndErrorFrames) {
  auto a = parse_candump_line("(1436509052.249713) vcan0 123#DEADBEEF", "x.log", 1);
  ASSERT_TRUE(a);
  EXPECT_EQ(a->iface, "vcan0");
  EXPECT_EQ(a->frame.id, 0x123u);
  EXPECT_FALSE(a->frame.extended);
  EXPECT_FALSE(a->frame.fd);
  ASSERT_EQ(a->frame.len, 4);
  EXPECT_EQ(a->frame.data[0], 0xDE);
  EXPECT_EQ(a->frame.data[3], 0xEF);
  EXPECT_NEAR(a->frame.t_s, 1436509052.249713, 1e-6);

  auto b = parse_candump_line("(0.5) can0 18F02A11#0011223344556677", "x.log", 2);
  ASSERT_TRUE(b);
  EXPECT_TRUE(b->frame.extended);
  EXPECT_EQ(b->frame.id, 0x18F02A11u);
  EXPECT_EQ(b->frame.len, 8);

  auto c = parse_candump_line("(1.000000) vcan0 180##1000102030405060708090A0B0C0D0E0F10111213",
                              "x.log", 3);
  ASSERT_TRUE(c);
  EXPECT_TRUE(c->frame.fd);
  EXPECT_EQ(c->frame.len, 20);
  EXPECT_EQ(c->frame.data[19], 0x13);

  auto e = parse_candump_line("(2.0) vcan0 20000040#0000000000000000", "x.log", 4);
  ASSERT_TRUE(e);
  EXPECT_TRUE(e->error_frame);
  EXPECT_EQ(e->frame.id, 0x40u);  // CAN_ERR_BUSOFF

  auto r = parse_candump_line("(2.0) vcan0 123#R", "x.log", 5);
  ASSERT_TRUE(r);
  EXPECT_TRUE(r->remote);

  EXPECT_FALSE(parse_candump_line("", "x.log", 6));
  EXPECT_FALSE(parse_candump_line("   # comment", "x.log", 7));
  // Trailing fields (candump -x direction etc.) are ignored.
  EXPECT_TRUE(parse_candump_line("(1.0) vcan0 001#00 R", "x.log", 8));
}

TEST(CandumpLog, FormatRoundTrips) {
  CanFrame f;
  f.id = 0x7FF;
  f.len = 8;
  for (int i = 0; i < 8; ++i)
    f.data[i] = static_cast<std::uint8_t>(0x11 * i);
  f.t_s = 12.5;
  EXPECT_EQ(format_candump_line(f, "vcan0"), "(12.500000) vcan0 7FF#0011223344556677");
  std::mt19937 rng(3);
  for (int i = 0; i < 500; ++i) {
    CanFrame g;
    g.extended = rng() % 2;
    g.fd = rng() % 2;
    g.id = g.extended ? rng() & 0x1FFFFFFF : rng() & 0x7FF;
    static const std::uint8_t kFdLens[] = {0, 1, 5, 8, 12, 16, 20, 24, 32, 48, 64};
    g.len = g.fd ? kFdLens[rng() % 11] : static_cast<std::uint8_t>(rng() % 9);
    for (int k = 0; k < g.len; ++k)
      g.data[k] = static_cast<std::uint8_t>(rng());
    g.t_s = 1e9 + (rng() % 1000000) * 1e-6;
    const auto back = parse_candump_line(format_candump_line(g, "can1"), "r.log", 1);
    ASSERT_TRUE(back);
    EXPECT_EQ(back->frame.id, g.id);
    EXPECT_EQ(back->frame.extended, g.extended);
    EXPECT_EQ(back->frame.fd, g.fd);
    ASSERT_EQ(back->frame.len, g.len);
    EXPECT_TRUE(std::equal(g.data.begin(), g.data.begin() + g.len, back->frame.data.begin()));
    EXPECT_NEAR(back->frame.t_s, g.t_s, 1e-6);
  }
}

TEST(CandumpLog, ErrorsNameFileAndLine) {
  const char* bad[] = {
      "vcan0 123#00",                          // no time stamp
      "(1.0 vcan0 123#00",                     // no ')'
      "(abc) vcan0 123#00",                    // bad time
      "(1.0) vcan0",                           // no frame
      "(1.0) vcan0 12#00",                     // id length
      "(1.0) vcan0 12G#00",                    // id digit
      "(1.0) vcan0 800#00",                    // standard id too large
      "(1.0) vcan0 123#0",                     // odd data
      "(1.0) vcan0 123#001122334455667788",    // 9 bytes classic
      "(1.0) vcan0 123##1001122334455667788",  // 9 bytes FD: not a valid length
      "(1.0) vcan0 123#ZZ",                    // bad data digit
      "(1.0) vcan0 123",                       // no '#'
  };
  for (const char* line : bad) {
    try {
      parse_candump_line(line, "walk.log", 17);
      ADD_FAILURE() << "accepted: " << line;
    } catch (const InputError& e) {
      EXPECT_EQ(std::string(e.what()).rfind("walk.log:17: ", 0), 0u) << e.what();
    }
  }
}

TEST(CandumpLog, ReaderCountsLines) {
  std::istringstream in(
      "# header\n(1.0) vcan0 100#01\n\n(2.0) vcan0 101#0203\n(3.0) vcan0 1X1#00\n");
  CandumpReader r(in, "t.log");
  CandumpRecord rec;
  ASSERT_TRUE(r.next(rec));
  EXPECT_EQ(rec.frame.id, 0x100u);
  ASSERT_TRUE(r.next(rec));
  EXPECT_EQ(rec.frame.len, 2);
  EXPECT_EQ(r.line(), 4u);
  try {
    r.next(rec);
    ADD_FAILURE();
  } catch (const InputError& e) {
    EXPECT_EQ(e.line(), 5u);
  }
}

// The time stamp is read exactly as std::from_chars reads it, by the fast path or not:
// candump's own six decimals, more digits than a double holds, exponents, signs.
TEST(CandumpLog, TimeStampsAreReadExactlyAsFromCharsReadsThem) {
  std::mt19937_64 rng(11);
  std::uniform_real_distribution<double> secs(0.0, 2e9);
  std::uniform_int_distribution<int> kind(0, 5), prec(0, 20), e10(-30, 30);
  char text[128];
  for (int i = 0; i < 100000; ++i) {
    const double x = secs(rng);
    switch (kind(rng)) {
      case 0:
        std::snprintf(text, sizeof text, "%.6f", x);
        break;
      case 1:
        std::snprintf(text, sizeof text, "%.*f", prec(rng), x);
        break;
      case 2:
        std::snprintf(text, sizeof text, "%.*e", prec(rng), x * 1e-9);
        break;
      case 3:
        std::snprintf(text, sizeof text, "%.3fe%d", x * 1e-9, e10(rng));
        break;
      case 4:
        std::snprintf(text, sizeof text, "-%.*g", prec(rng) + 1, x);
        break;
      default:
        std::snprintf(text, sizeof text, "%.0f.%.0f", x, x);  // 20 and more digits
        break;
    }
    double want = 0.0;
    const auto r = std::from_chars(text, text + std::strlen(text), want);
    ASSERT_EQ(r.ptr, text + std::strlen(text)) << text;
    const std::string line = std::string("(") + text + ") vcan0 123#00";
    if (!std::isfinite(want)) {
      EXPECT_THROW(parse_candump_line(line, "t.log", 1), InputError) << text;
      continue;
    }
    const auto rec = parse_candump_line(line, "t.log", 1);
    ASSERT_TRUE(rec) << text;
    ASSERT_EQ(rec->frame.t_s, want) << text;  // to the bit
  }
}

// A record read in place over the last one keeps nothing of it.
TEST(CandumpLog, ARecordReadInPlaceKeepsNothingOfTheLastOne) {
  CandumpRecord rec;
  ASSERT_TRUE(
      parse_candump_line("(1.0) can0 20000040##100112233445566778899AABB", "t.log", 1, rec));
  EXPECT_TRUE(rec.error_frame && rec.frame.fd && rec.frame.extended);
  ASSERT_TRUE(parse_candump_line("(2.0) vcan0 123#R", "t.log", 2, rec));
  EXPECT_TRUE(rec.remote);
  ASSERT_TRUE(parse_candump_line("(3.0) x 7FF#01", "t.log", 3, rec));
  const auto fresh = parse_candump_line("(3.0) x 7FF#01", "t.log", 3);
  ASSERT_TRUE(fresh);
  EXPECT_EQ(rec.iface, "x");
  EXPECT_FALSE(rec.error_frame || rec.remote || rec.frame.fd || rec.frame.extended);
  EXPECT_EQ(rec.frame.len, 1);
  EXPECT_EQ(rec.frame.data, fresh->frame.data);  // the old payload's bytes are gone
  EXPECT_FALSE(parse_candump_line("  # comment", "t.log", 4, rec));
  EXPECT_EQ(rec.frame.id, 0x7FFu);  // unchanged by a comment
}

// The reader gives the records parse_candump_line gives line by line, whatever pieces the
// log comes in, and a read that fails is an error at the line it stops in.
TEST(CandumpLog, ReaderReadsTheSameRecordsWhateverPiecesTheLogComesIn) {
  std::string log = "# recorded\n";
  std::vector<double> times;
  for (int i = 0; i < 20000; ++i) {
    CanFrame f;
    f.id = 0x100u + static_cast<unsigned>(i % 3);
    f.len = static_cast<std::uint8_t>(i % 9);
    for (std::uint8_t b = 0; b < f.len; ++b)
      f.data[b] = static_cast<std::uint8_t>(i + b);
    f.t_s = 1436509052.0 + 0.0025 * i;
    log += format_candump_line(f, i % 2 == 0 ? "vcan0" : "can12") + (i % 7 == 0 ? "\r\n" : "\n");
    if (i % 1000 == 0)
      log += "\n";
  }
  std::vector<CandumpRecord> want;
  {
    std::istringstream in(log);
    std::size_t n = 0;
    for (std::string line; std::getline(in, line);) {
      if (auto r = parse_candump_line(line, "t.log", ++n))
        want.push_back(*r);
    }
  }
  ASSERT_EQ(want.size(), 20000u);
  for (const std::vector<std::size_t>& pieces :
       {std::vector<std::size_t>{1}, {37}, {65536}, {5, 100000, 1}}) {
    test::PiecesBuf buf(log, pieces);
    std::istream in(&buf);
    CandumpReader reader(in, "t.log");
    CandumpRecord rec;
    std::size_t n = 0;
    while (reader.next(rec)) {
      ASSERT_LT(n, want.size());
      EXPECT_EQ(rec.frame.t_s, want[n].frame.t_s);
      EXPECT_EQ(rec.frame.id, want[n].frame.id);
      EXPECT_EQ(rec.frame.len, want[n].frame.len);
      EXPECT_EQ(rec.frame.data, want[n].frame.data);
      EXPECT_EQ(rec.iface, want[n].iface);
      ++n;
    }
    EXPECT_EQ(n, want.size());
  }
  test::PiecesBuf failing(log, {4096}, 100000);
  std::istream in(&failing);
  CandumpReader reader(in, "t.log");
  CandumpRecord rec;
  const std::size_t lines_before =
      static_cast<std::size_t>(std::count(log.begin(), log.begin() + 100000, '\n'));
  try {
    while (reader.next(rec)) {
    }
    ADD_FAILURE() << "no error";
  } catch (const InputError& e) {
    EXPECT_EQ(e.detail(), "read error");
    EXPECT_EQ(e.line(), lines_before + 1);
  }
}

}  // namespace
}  // namespace gaitd::proto
