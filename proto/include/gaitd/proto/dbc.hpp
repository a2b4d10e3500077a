// A DBC file reduced to what a signal decoder needs: its messages (BO_) and their signals
// (SG_), plus the value types of IEEE-float signals (SIG_VALTYPE_). Everything else in a DBC
// (VERSION, NS_, BS_, BU_, CM_, BA_DEF_, BA_, VAL_, VAL_TABLE_, ...) is skipped, including
// quoted strings that run over several lines. The BO_ and SG_ lines are read strictly; the
// subset and the checks are described in proto/can/mappings.md ("The DBC subset").
//
//   BO_ <id> <name>: <dlc> <sender>
//   SG_ <name> : <start>|<length>@<0|1><+|-> (<factor>,<offset>) [<min>|<max>] "<unit>" <rx>
//
// Bit 31 of a BO_ id marks a 29-bit (extended) id. Byte order @1 is Intel (little-endian,
// start = least significant bit), @0 is Motorola (big-endian, start = most significant bit in
// the DBC's "sawtooth" numbering: bit b is bit b % 8 of byte b / 8, and the bit after bit 8k
// is bit 8k + 15). Multiplexed signals (M, m<n>) are rejected.
//
// Errors throw ConfigError naming the file and line: "xsens.dbc:12: SG_ length 0 out of range
// 1..64".
#pragma once

#include <cstddef>
#include <cstdint>
#include <filesystem>
#include <span>
#include <string>
#include <string_view>
#include <vector>

#include "gaitd/proto/errors.hpp"

namespace gaitd::proto {

enum class DbcByteOrder : std::uint8_t {
  kIntel,     // @1: little-endian
  kMotorola,  // @0: big-endian
};

enum class DbcValueType : std::uint8_t {
  kInteger,  // the default: a two's-complement (-) or unsigned (+) integer
  kFloat32,  // SIG_VALTYPE_ ... : 1  (length 32)
  kFloat64,  // SIG_VALTYPE_ ... : 2  (length 64)
};

struct DbcSignal {
  std::string name;
  unsigned start_bit = 0;  // as written: Intel = LSB, Motorola = MSB (sawtooth numbering)
  unsigned length = 1;     // bits, 1..64
  DbcByteOrder order = DbcByteOrder::kIntel;
  bool is_signed = false;
  DbcValueType value_type = DbcValueType::kInteger;
  double factor = 1.0;  // physical = raw · factor + offset
  double offset = 0.0;
  double minimum = 0.0;  // [min|max] in physical units; min >= max means "not given"
  double maximum = 0.0;
  std::string unit;  // as written, may be empty
  std::vector<std::string> receivers;
  std::size_t line = 0;  // line of the SG_ in the DBC file

  bool has_range() const { return minimum < maximum; }

  // The bit positions the signal occupies (DBC numbering, bit b = bit b % 8 of byte b / 8),
  // most significant first for Motorola, least significant first for Intel.
  std::vector<unsigned> bit_positions() const;

  // The signal's bits as an unsigned integer (the low `length` bits). Bits beyond data are
  // read as zero; a decoder checks the frame length first.
  std::uint64_t extract(std::span<const std::uint8_t> data) const;

  // The raw number those bits stand for: sign-extended when signed, the IEEE value for float
  // signals.
  double raw_value(std::uint64_t bits) const;

  // raw_value(extract(data)) · factor + offset.
  double decode(std::span<const std::uint8_t> data) const;

  // Writes the low `length` bits of `bits` into data, leaving the other bits alone. Bits
  // beyond data are dropped.
  void insert(std::span<std::uint8_t> data, std::uint64_t bits) const;

  // The bits for a physical value: (value − offset) / factor rounded to the nearest integer
  // and clamped to the raw range (or converted to float for float signals).
  std::uint64_t encode(double physical) const;
};

struct DbcMessage {
  std::uint32_t id = 0;   // 11-bit or 29-bit identifier, without the DBC's bit 31
  bool extended = false;  // 29-bit identifier (bit 31 was set in the DBC)
  std::string name;
  unsigned dlc = 0;  // payload length in bytes: 0..8, or 12, 16, 20, 24, 32, 48, 64 (CAN FD)
  std::string sender;
  std::vector<DbcSignal> signals;
  std::size_t line = 0;  // line of the BO_

  const DbcSignal* signal(std::string_view signal_name) const;  // nullptr when absent
};

struct Dbc {
  std::string source;  // the file name, for messages
  std::vector<DbcMessage> messages;

  const DbcMessage* message(std::string_view name) const;            // nullptr when absent
  const DbcMessage* message(std::uint32_t id, bool extended) const;  // nullptr when absent
};

// Parses DBC text; source_name names it in error messages. Throws ConfigError.
Dbc parse_dbc(std::string_view text, std::string_view source_name);

// Reads and parses a DBC file; throws ConfigError (also when it cannot be read).
Dbc load_dbc_file(const std::filesystem::path& path);

}  // namespace gaitd::proto
