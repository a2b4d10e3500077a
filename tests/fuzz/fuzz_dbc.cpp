// The DBC parser (proto/can/mappings.md, "The DBC subset") on arbitrary text.
//
// Asserts: only ConfigError escapes (anything else aborts the fuzzer); a parsed DBC is within
// the documented subset (ids, DLCs, signal lengths, bits inside the 64-byte payload); every
// signal's extract → insert → extract round trip is stable on a payload from the input, and
// the value encode → decode round trip is exact for plain integer signals.
#include <algorithm>
#include <cmath>
#include <cstdint>
#include <set>
#include <string_view>
#include <vector>

#include "fuzz_support.hpp"
#include "gaitd/proto/dbc.hpp"

using namespace gaitd;
using namespace gaitd::proto;

namespace {

bool valid_dlc(unsigned dlc) {
  static const std::set<unsigned> kFd{12, 16, 20, 24, 32, 48, 64};
  return dlc <= 8 || kFd.count(dlc) != 0;
}

void check_signal(const DbcSignal& s, const std::uint8_t* data, std::size_t size) {
  FUZZ_CHECK(s.length >= 1 && s.length <= 64);
  if (s.value_type == DbcValueType::kFloat32)
    FUZZ_CHECK(s.length == 32);
  if (s.value_type == DbcValueType::kFloat64)
    FUZZ_CHECK(s.length == 64);
  const std::vector<unsigned> bits = s.bit_positions();
  FUZZ_CHECK(bits.size() == s.length);
  for (unsigned b : bits)
    FUZZ_CHECK(b < 64 * 8);
  FUZZ_CHECK(std::set<unsigned>(bits.begin(), bits.end()).size() == bits.size());

  // A payload from the input bytes (repeated), so the round trips see varied bit patterns.
  std::array<std::uint8_t, 64> payload{};
  for (std::size_t i = 0; i < payload.size() && size > 0; ++i)
    payload[i] = data[(i * 7 + s.start_bit) % size];
  const std::uint64_t mask = s.length == 64 ? ~0ull : (1ull << s.length) - 1;
  const std::uint64_t raw = s.extract(payload);
  FUZZ_CHECK((raw & ~mask) == 0);
  std::array<std::uint8_t, 64> copy{};
  s.insert(copy, raw);
  FUZZ_CHECK(s.extract(copy) == raw);
  // insert touches only the signal's own bits.
  std::array<std::uint8_t, 64> ones;
  ones.fill(0xFF);
  s.insert(ones, 0);
  std::size_t cleared = 0;
  for (std::size_t i = 0; i < ones.size(); ++i)
    cleared += static_cast<std::size_t>(__builtin_popcount(static_cast<unsigned>(~ones[i] & 0xFF)));
  FUZZ_CHECK(cleared == s.length);

  if (s.value_type == DbcValueType::kInteger && s.factor == 1.0 && s.offset == 0.0 &&
      s.length <= 52) {
    const double v = s.decode(payload);
    FUZZ_CHECK(std::isfinite(v));
    FUZZ_CHECK(s.encode(v) == raw);
  }
  if (s.value_type != DbcValueType::kInteger && s.factor == 1.0 && s.offset == 0.0) {
    const double v = s.raw_value(raw);
    if (std::isfinite(v))
      FUZZ_CHECK(s.raw_value(s.encode(v)) == v);
  }
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string_view text(reinterpret_cast<const char*>(data), size);
  Dbc dbc;
  try {
    dbc = parse_dbc(text, "fuzz.dbc");
  } catch (const ConfigError& e) {
    FUZZ_CHECK(std::string_view(e.what()).substr(0, 8) == "fuzz.dbc");
    FUZZ_CHECK(std::string_view(e.what()).find('\n') == std::string_view::npos);
    return 0;
  }
  for (const DbcMessage& m : dbc.messages) {
    FUZZ_CHECK(m.extended ? m.id <= 0x1FFFFFFF : m.id <= 0x7FF);
    FUZZ_CHECK(valid_dlc(m.dlc));
    FUZZ_CHECK(dbc.message(m.id, m.extended) != nullptr);
    for (const DbcSignal& s : m.signals) {
      check_signal(s, data, size);
      FUZZ_CHECK(m.signal(s.name) != nullptr);
    }
  }
  return 0;
}
