// The DBC subset (proto/can/mappings.md): the shipped files parse, Intel and Motorola signals
// of odd lengths and offsets decode to hand-computed values, and every mistake is reported
// with the file and line.
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <array>
#include <cstdint>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <random>
#include <string>
#include <vector>

#include "gaitd/proto/dbc.hpp"

namespace gaitd::proto {
namespace {

using ::testing::AllOf;
using ::testing::HasSubstr;
using ::testing::StartsWith;

const std::filesystem::path kCanDir = std::filesystem::path(GAITD_SOURCE_DIR) / "proto" / "can";

// A DBC header of five lines; `body` starts on line 6.
std::string dbc_text(const std::string& body) {
  return "VERSION \"\"\n\nBS_:\n\nBU_: A B\n" + body;
}

std::string error_of(const std::string& text) {
  try {
    parse_dbc(text, "t.dbc");
  } catch (const ConfigError& e) {
    return e.what();
  }
  ADD_FAILURE() << "no ConfigError for:\n" << text;
  return {};
}

DbcSignal one_signal(const std::string& sg_line, unsigned dlc = 8) {
  const Dbc d =
      parse_dbc(dbc_text("BO_ 1 M: " + std::to_string(dlc) + " A\n" + sg_line + "\n"), "t.dbc");
  EXPECT_EQ(d.messages.size(), 1u);
  EXPECT_EQ(d.messages.at(0).signals.size(), 1u);
  return d.messages.at(0).signals.at(0);
}

TEST(Dbc, ShippedNativeFileHasFourMessagesPerNode) {
  const Dbc d = load_dbc_file(kCanDir / "gaitd-native-v1.dbc");
  ASSERT_EQ(d.messages.size(), 64u);
  for (unsigned n = 0; n < 16; ++n) {
    const DbcMessage* gyro = d.message("Gyro_N" + std::to_string(n));
    const DbcMessage* fd = d.message("Sample_N" + std::to_string(n));
    ASSERT_NE(gyro, nullptr);
    ASSERT_NE(fd, nullptr);
    EXPECT_EQ(gyro->id, 0x100u + 0x10u * n);
    EXPECT_FALSE(gyro->extended);
    EXPECT_EQ(gyro->dlc, 8u);
    EXPECT_EQ(fd->id, 0x103u + 0x10u * n);
    EXPECT_EQ(fd->dlc, 20u);
    EXPECT_EQ(fd->signals.size(), 12u);
  }
  const DbcSignal* t = d.message("Status_N0")->signal("Temperature");
  ASSERT_NE(t, nullptr);
  EXPECT_TRUE(t->is_signed);
  EXPECT_EQ(t->order, DbcByteOrder::kIntel);
  EXPECT_DOUBLE_EQ(t->factor, 0.01);
  EXPECT_EQ(t->unit, "degC");
  EXPECT_EQ(t->receivers, std::vector<std::string>{"gaitd"});
}

TEST(Dbc, ShippedXsensAndJ1939Files) {
  const Dbc x = load_dbc_file(kCanDir / "xsens-mti600.dbc");
  ASSERT_EQ(x.messages.size(), 5u);
  const DbcMessage* rot = x.message(0x32, false);
  ASSERT_NE(rot, nullptr);
  EXPECT_EQ(rot->name, "RateOfTurn");
  EXPECT_EQ(rot->signal("gyrY")->order, DbcByteOrder::kMotorola);
  EXPECT_EQ(rot->signal("gyrY")->start_bit, 23u);
  EXPECT_DOUBLE_EQ(rot->signal("gyrY")->factor, 1.0 / 512.0);
  EXPECT_DOUBLE_EQ(x.message("Acceleration")->signal("accZ")->factor, 1.0 / 256.0);
  EXPECT_EQ(x.message("SampleTime")->id, 0x005u);
  EXPECT_EQ(x.message("GroupCounter")->id, 0x006u);
  EXPECT_EQ(x.message("Temperature")->id, 0x051u);

  const Dbc j = load_dbc_file(kCanDir / "j1939-ari-accs.dbc");
  ASSERT_EQ(j.messages.size(), 2u);
  const DbcMessage* ari = j.message("ARI");
  ASSERT_NE(ari, nullptr);
  EXPECT_TRUE(ari->extended);
  EXPECT_EQ(ari->id, 0x0CF02A80u);  // priority 3, PGN 0xF02A, source address 0x80
  EXPECT_EQ((ari->id >> 8) & 0x3FFFFu, 61482u);
  EXPECT_EQ((j.message("ACCS")->id >> 8) & 0x3FFFFu, 61485u);
  EXPECT_DOUBLE_EQ(ari->signal("YawRate")->offset, -250.0);
  EXPECT_EQ(j.message(0x0CF02A80u, true), ari);
  EXPECT_EQ(j.message(0x0CF02A80u, false), nullptr);
}

TEST(Dbc, IntelTwelveBitsAtAnOddOffset) {
  const DbcSignal s = one_signal(" SG_ S : 3|12@1+ (0.5,-100) [0|0] \"\" B");
  // Bits 3..7 of byte 0 (0xA8 >> 3 = 0b10101) and bits 0..6 of byte 1 (0x5F).
  const std::array<std::uint8_t, 8> data = {0xA8, 0xDF, 0, 0, 0, 0, 0, 0};
  EXPECT_EQ(s.extract(data), 21u + (0x5Fu << 5));  // 3061; bit 15 (0x80) is not ours
  EXPECT_DOUBLE_EQ(s.decode(data), 3061 * 0.5 - 100.0);
}

TEST(Dbc, MotorolaTwelveBitsStartingMidByte) {
  const DbcSignal s = one_signal(" SG_ S : 13|12@0- (1,0) [0|0] \"\" B");
  EXPECT_EQ(s.bit_positions(),
            (std::vector<unsigned>{13, 12, 11, 10, 9, 8, 23, 22, 21, 20, 19, 18}));
  // byte 1 = 0x2D: bits 5..0 = 101101; byte 2 = 0xF3: bits 7..2 = 111100 (bits 1, 0 not ours).
  const std::array<std::uint8_t, 8> data = {0xFF, 0xED, 0xF3, 0, 0, 0, 0, 0};
  EXPECT_EQ(s.extract(data), 0b101101111100u);  // 2940
  EXPECT_DOUBLE_EQ(s.decode(data), 2940.0 - 4096.0);
}

TEST(Dbc, MotorolaAcrossThreeBytes) {
  const DbcSignal s = one_signal(" SG_ S : 4|20@0+ (1,0) [0|0] \"\" B");
  const std::vector<unsigned> bits = s.bit_positions();
  ASSERT_EQ(bits.size(), 20u);
  EXPECT_EQ(bits.front(), 4u);
  EXPECT_EQ(bits[5], 15u);
  EXPECT_EQ(bits[13], 23u);
  EXPECT_EQ(bits.back(), 17u);
  // Bits 4..0 of byte 0, all of byte 1, bits 7..1 of byte 2.
  const std::array<std::uint8_t, 8> data = {0x15, 0xC3, 0x5B, 0, 0, 0, 0, 0};
  const std::uint64_t expected = (0x15u << 15) | (0xC3u << 7) | (0x5Bu >> 1);
  EXPECT_EQ(s.extract(data), expected);
}

TEST(Dbc, BigEndianSixteenBitsAsXsensSendsThem) {
  const DbcSignal s = one_signal(" SG_ S : 7|16@0- (0.001953125,0) [0|0] \"rad/s\" B");
  const std::array<std::uint8_t, 8> data = {0xFC, 0x18, 0, 0, 0, 0, 0, 0};  // 0xFC18 = -1000
  EXPECT_DOUBLE_EQ(s.decode(data), -1000.0 / 512.0);
}

TEST(Dbc, SignedUnsignedFactorOffset) {
  const std::array<std::uint8_t, 8> ff = {0xFF, 0xFF, 0xFF, 0xFF, 0xFF, 0xFF, 0xFF, 0xFF};
  EXPECT_DOUBLE_EQ(one_signal(" SG_ S : 0|8@1- (1,0) [0|0] \"\" B").decode(ff), -1.0);
  EXPECT_DOUBLE_EQ(one_signal(" SG_ S : 0|8@1+ (1,0) [0|0] \"\" B").decode(ff), 255.0);
  EXPECT_DOUBLE_EQ(one_signal(" SG_ S : 0|1@1- (1,0) [0|0] \"\" B").decode(ff), -1.0);
  EXPECT_DOUBLE_EQ(one_signal(" SG_ S : 0|64@1- (1,0) [0|0] \"\" B").decode(ff), -1.0);
  EXPECT_DOUBLE_EQ(one_signal(" SG_ S : 0|64@1+ (1,0) [0|0] \"\" B").decode(ff),
                   18446744073709551615.0);
  // J1939 style: u16, 1/128 per bit, offset -250: raw 32000 = 0.0.
  const std::array<std::uint8_t, 8> zero_rate = {0x00, 0x7D, 0, 0, 0, 0, 0, 0};
  EXPECT_DOUBLE_EQ(
      one_signal(" SG_ S : 0|16@1+ (0.0078125,-250) [-250|251.99] \"deg/s\" B").decode(zero_rate),
      0.0);
  // Exponent notation as Vector writes it.
  EXPECT_DOUBLE_EQ(one_signal(" SG_ S : 0|16@1+ (1E-005,+2) [-1.5e+2|1E3] \"\" B").factor, 1e-5);
}

TEST(Dbc, FloatSignalsFromSigValtype) {
  const Dbc d = parse_dbc(dbc_text("BO_ 2 F: 8 A\n SG_ V : 0|32@1- (1,0) [0|0] \"\" B\n"
                                   " SG_ W : 32|32@1- (2,0) [0|0] \"\" B\n\n"
                                   "SIG_VALTYPE_ 2 V : 1;\nSIG_VALTYPE_ 2 W : 1 ;\n"),
                          "t.dbc");
  const DbcMessage& m = d.messages.at(0);
  EXPECT_EQ(m.signal("V")->value_type, DbcValueType::kFloat32);
  std::array<std::uint8_t, 8> data{};
  m.signal("V")->insert(data, m.signal("V")->encode(-1.25));
  m.signal("W")->insert(data, m.signal("W")->encode(3.0));
  EXPECT_EQ(data[3], 0xBF);  // -1.25f = 0xBFA00000, little-endian
  EXPECT_EQ(data[2], 0xA0);
  EXPECT_DOUBLE_EQ(m.signal("V")->decode(data), -1.25);
  EXPECT_DOUBLE_EQ(m.signal("W")->decode(data), 3.0);
}

TEST(Dbc, ExtendedIdsUseBit31) {
  const Dbc d = parse_dbc(dbc_text("BO_ 2566844926 E: 8 A\nBO_ 2047 S: 8 A\n"), "t.dbc");
  ASSERT_EQ(d.messages.size(), 2u);
  EXPECT_TRUE(d.messages[0].extended);
  EXPECT_EQ(d.messages[0].id, 0x18FEF1FEu);
  EXPECT_FALSE(d.messages[1].extended);
  EXPECT_EQ(d.messages[1].id, 0x7FFu);
}

TEST(Dbc, InsertExtractRoundTripsAndLeavesOtherBitsAlone) {
  std::mt19937_64 rng(20240502);
  for (int trial = 0; trial < 2000; ++trial) {
    DbcSignal s;
    s.length = 1 + static_cast<unsigned>(rng() % 64);
    s.order = (rng() & 1) != 0 ? DbcByteOrder::kIntel : DbcByteOrder::kMotorola;
    // A start bit that keeps the signal inside 16 bytes.
    for (;;) {
      s.start_bit = static_cast<unsigned>(rng() % 128);
      bool inside = true;
      for (const unsigned b : s.bit_positions())
        inside = inside && b < 128;
      if (inside)
        break;
    }
    std::array<std::uint8_t, 16> data{};
    for (auto& b : data)
      b = static_cast<std::uint8_t>(rng());
    const std::array<std::uint8_t, 16> before = data;
    const std::uint64_t mask = s.length == 64 ? ~0ull : (1ull << s.length) - 1;
    const std::uint64_t v = rng() & mask;
    s.insert(data, v);
    ASSERT_EQ(s.extract(data), v) << "length " << s.length << " start " << s.start_bit;
    std::array<std::uint8_t, 16> restored = data;
    s.insert(restored, s.extract(before));
    ASSERT_EQ(restored, before);
  }
}

TEST(Dbc, EncodeRoundsAndClamps) {
  const DbcSignal s = one_signal(" SG_ S : 0|8@1- (0.5,10) [0|0] \"\" B");
  EXPECT_EQ(s.encode(10.0), 0u);
  EXPECT_EQ(s.encode(11.0), 2u);
  EXPECT_EQ(s.encode(9.5), 0xFFu);      // -1
  EXPECT_EQ(s.encode(1000.0), 0x7Fu);   // clamped to 127
  EXPECT_EQ(s.encode(-1000.0), 0x80u);  // clamped to -128
  const DbcSignal u = one_signal(" SG_ S : 0|12@1+ (1,0) [0|0] \"\" B");
  EXPECT_EQ(u.encode(-3.0), 0u);
  EXPECT_EQ(u.encode(5000.0), 0xFFFu);
}

TEST(Dbc, SkipsOtherStatementsIncludingMultiLineStrings) {
  const std::string text = dbc_text(
      "BO_ 3221225472 VECTOR__INDEPENDENT_SIG_MSG: 0 Vector__XXX\n"  // 6
      " SG_ Loose : 0|8@1+ (1,0) [0|0] \"\" Vector__XXX\n"           // 7
      "\n"
      "BO_ 16 M: 8 A\n"                       // 9
      " SG_ S : 0|8@1+ (1,0) [0|0] \"\" B\n"  // 10
      "\n"
      "CM_ SG_ 16 S \"a comment that runs on\n"        // 12
      " SG_ Fake : 0|0@1+ (1,0) [0|0] \"\" B\n"        // 13: inside the string
      "BO_ 17 Fake: 99 A\n"                            // 14: inside the string
      "and ends here with an escaped \\\" quote\";\n"  // 15
      "BA_DEF_ BO_ \"GenMsgCycleTime\" INT 0 10000;\n"
      "VAL_ 16 S 0 \"off\" 1 \"on\" ;\n"
      "SG_MUL_VAL_ 16 S S 0-0;\n"
      "BO_TX_BU_ 16 : A,B;\n");
  const Dbc d = parse_dbc(text, "t.dbc");
  ASSERT_EQ(d.messages.size(), 1u);
  EXPECT_EQ(d.messages[0].name, "M");
  EXPECT_EQ(d.messages[0].line, 9u);
  EXPECT_EQ(d.messages[0].signals.at(0).line, 10u);
}

TEST(Dbc, ReceiversAndSpacing) {
  const DbcSignal s = one_signal(" SG_ S:0|8@1+(1,0)[0|255]\"km/h\" A, B,C");
  EXPECT_EQ(s.receivers, (std::vector<std::string>{"A", "B", "C"}));
  EXPECT_EQ(s.unit, "km/h");
  EXPECT_DOUBLE_EQ(s.maximum, 255.0);
}

TEST(Dbc, ErrorsNameFileAndLine) {
  const std::string bo = "BO_ 1 M: 8 A\n";  // line 6
  EXPECT_THAT(error_of(dbc_text(bo + " SG_ S : 0|0@1+ (1,0) [0|0] \"\" B\n")),
              StartsWith("t.dbc:7: SG_ length 0 out of range 1..64"));
  EXPECT_THAT(error_of(dbc_text(bo + " SG_ S : 0|65@1+ (1,0) [0|0] \"\" B\n")),
              StartsWith("t.dbc:7: SG_ length 65 out of range 1..64"));
  EXPECT_THAT(error_of(dbc_text(bo + " SG_ S : 60|8@1+ (1,0) [0|0] \"\" B\n")),
              AllOf(StartsWith("t.dbc:7: SG_ S: 8-bit Intel signal starting at bit 60"),
                    HasSubstr("extends past the DLC (8 bytes)")));
  // Motorola: start 3, 8 bits -> bits 3..0 of byte 0 and 15..12 of byte 1: fine in 2 bytes,
  // past the DLC of a 1-byte message.
  EXPECT_THAT(error_of(dbc_text("BO_ 1 M: 1 A\n SG_ S : 3|8@0+ (1,0) [0|0] \"\" B\n")),
              AllOf(StartsWith("t.dbc:7: SG_ S: 8-bit Motorola signal"),
                    HasSubstr("past the DLC (1 bytes)")));
  EXPECT_THAT(error_of(dbc_text(bo + " SG_ S : 0|8@1+ (1,0) [0|0] \"\" B\n"
                                     " SG_ T : 7|4@1+ (1,0) [0|0] \"\" B\n")),
              StartsWith("t.dbc:8: SG_ T (bits 7..10) overlaps S (bits 0..7, line 7)"));
  EXPECT_THAT(error_of(dbc_text(bo + " SG_ S : 0|8@1+ (1,0) [0|0] \"\" B\n"
                                     " SG_ S : 8|8@1+ (1,0) [0|0] \"\" B\n")),
              StartsWith("t.dbc:8: SG_ S: M already has a signal of this name"));
  EXPECT_THAT(error_of(dbc_text(bo + " SG_ S m1 : 0|8@1+ (1,0) [0|0] \"\" B\n")),
              StartsWith("t.dbc:7: SG_ S: multiplexed signals are not supported"));
  EXPECT_THAT(error_of(dbc_text(bo + " SG_ S M : 0|8@1+ (1,0) [0|0] \"\" B\n")),
              HasSubstr("multiplexer indicator \"M\""));
  EXPECT_THAT(error_of(dbc_text(bo + " SG_ S : 0-8@1+ (1,0) [0|0] \"\" B\n")),
              StartsWith("t.dbc:7: SG_ S: expected '|', found \"-8@1+"));
  EXPECT_THAT(error_of(dbc_text(bo + " SG_ S : 0|8@2+ (1,0) [0|0] \"\" B\n")),
              StartsWith("t.dbc:7: SG_ S byte order: expected one of \"01\""));
  EXPECT_THAT(error_of(dbc_text(bo + " SG_ S : 0|8@1+ (1;0) [0|0] \"\" B\n")),
              StartsWith("t.dbc:7: SG_ S: expected ',', found \";0)"));
  EXPECT_THAT(error_of(dbc_text(bo + " SG_ S : 0|8@1+ (1,x) [0|0] \"\" B\n")),
              StartsWith("t.dbc:7: SG_ S offset: expected a number, found \"x)"));
  EXPECT_THAT(error_of(dbc_text(bo + " SG_ S : 0|8@1+ (0,0) [0|0] \"\" B\n")),
              StartsWith("t.dbc:7: SG_ S: factor 0"));
  EXPECT_THAT(error_of(dbc_text(bo + " SG_ S : 0|8@1+ (1,0) [0|0] \"unit B\n")),
              StartsWith("t.dbc:7: SG_ S unit: the quoted string is not closed"));
  EXPECT_THAT(error_of(dbc_text(bo + " SG_ S : 0|8@1+ (1,0) [0|0] \"\"\n")),
              StartsWith("t.dbc:7: SG_ S receiver: expected a name"));
  EXPECT_THAT(error_of(dbc_text(bo + " SG_ S : 0|8@1+ (1,0) [0|0] \"\" B extra\n")),
              StartsWith("t.dbc:7: SG_ S: unexpected \"extra\" at the end of the line"));
  EXPECT_THAT(error_of(dbc_text("CM_ \"x\";\n SG_ S : 0|8@1+ (1,0) [0|0] \"\" B\n")),
              StartsWith("t.dbc:7: SG_ outside a BO_ block"));
  EXPECT_THAT(error_of(dbc_text("BO_ 1 M 8 A\n")),
              StartsWith("t.dbc:6: BO_ M: expected ':', found \"8 A\""));
  EXPECT_THAT(error_of(dbc_text("BO_ 1 M: 9 A\n")),
              StartsWith("t.dbc:6: BO_ M: DLC 9 is not a CAN payload length"));
  EXPECT_THAT(error_of(dbc_text("BO_ 2048 M: 8 A\n")),
              StartsWith("t.dbc:6: BO_ M: standard id 0x800 has more than 11 bits"));
  EXPECT_THAT(error_of(dbc_text("BO_ x M: 8 A\n")),
              StartsWith("t.dbc:6: BO_ id: expected an unsigned integer"));
  EXPECT_THAT(error_of(dbc_text("BO_ 1 M: 8 A\nBO_ 1 N: 8 A\n")),
              StartsWith("t.dbc:7: BO_ N: id 0x1 is already used by M at line 6"));
  EXPECT_THAT(error_of(dbc_text("BO_ 1 M: 8 A\nBO_ 2 M: 8 A\n")),
              StartsWith("t.dbc:7: BO_ M: a message of this name is already defined at line 6"));
  EXPECT_THAT(error_of(dbc_text("CM_ \"never closed;\n\n")),
              StartsWith("t.dbc:6: a quoted string that starts here is never closed"));
  EXPECT_THAT(
      error_of(dbc_text(bo + " SG_ S : 0|8@1+ (1,0) [0|0] \"\" B\nSIG_VALTYPE_ 1 S : 1;\n")),
      StartsWith("t.dbc:8: SIG_VALTYPE_ S: a float signal must be 32 bits long"));
  EXPECT_THAT(error_of(dbc_text(bo + "SIG_VALTYPE_ 1 Q : 1;\n")),
              StartsWith("t.dbc:7: SIG_VALTYPE_ Q: message M has no signal Q"));
}

TEST(Dbc, MissingFileIsAConfigError) {
  try {
    load_dbc_file("/nonexistent/x.dbc");
    FAIL() << "no error";
  } catch (const ConfigError& e) {
    EXPECT_STREQ(e.what(), "/nonexistent/x.dbc: cannot open the DBC file");
  }
}

// Random edits of a shipped file: parsing either succeeds or throws ConfigError.
TEST(Dbc, MutatedFilesNeverCrash) {
  std::ifstream in(kCanDir / "xsens-mti600.dbc");
  const std::string text((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  ASSERT_FALSE(text.empty());
  std::mt19937_64 rng(7);
  const std::string alphabet = " |@+-()[]\":,.01789eE_SGBO\n\t";
  int errors = 0;
  for (int trial = 0; trial < 400; ++trial) {
    std::string t = text;
    const int edits = 1 + static_cast<int>(rng() % 4);
    for (int e = 0; e < edits; ++e) {
      const std::size_t at = rng() % t.size();
      t[at] = alphabet[rng() % alphabet.size()];
    }
    try {
      parse_dbc(t, "m.dbc");
    } catch (const ConfigError& e) {
      EXPECT_THAT(e.what(), StartsWith("m.dbc"));
      ++errors;
    }
  }
  EXPECT_GT(errors, 0);
}

}  // namespace
}  // namespace gaitd::proto
