#include "gaitd/proto/dbc.hpp"

#include <algorithm>
#include <bit>
#include <bitset>
#include <charconv>
#include <cmath>
#include <optional>
#include <sstream>
#include <utility>

namespace gaitd::proto {
namespace {

constexpr std::string_view kIndependentSignals = "VECTOR__INDEPENDENT_SIG_MSG";
constexpr unsigned kMaxPayloadBits = 64 * 8;

bool is_ident_start(char c) {
  return (c >= 'A' && c <= 'Z') || (c >= 'a' && c <= 'z') || c == '_';
}
bool is_ident_char(char c) {
  return is_ident_start(c) || (c >= '0' && c <= '9');
}
bool is_space(char c) {
  return c == ' ' || c == '\t' || c == '\r' || c == '\v' || c == '\f';
}

bool valid_dlc(unsigned dlc) {
  return dlc <= 8 || dlc == 12 || dlc == 16 || dlc == 20 || dlc == 24 || dlc == 32 || dlc == 48 ||
         dlc == 64;
}

std::uint64_t low_mask(unsigned length) {
  return length >= 64 ? ~std::uint64_t{0} : (std::uint64_t{1} << length) - 1;
}

// The next bit of a signal after bit p, in the DBC numbering.
unsigned next_bit(unsigned p, DbcByteOrder order) {
  if (order == DbcByteOrder::kIntel)
    return p + 1;
  return p % 8 == 0 ? p + 15 : p - 1;
}

// A cursor over one line with the error reporting of the parser.
class LineReader {
 public:
  LineReader(std::string_view line, const std::string& source, std::size_t line_no)
      : s_(line), source_(source), line_no_(line_no) {}

  [[noreturn]] void fail(const std::string& what) const {
    throw ConfigError(source_, line_no_, what);
  }

  void skip_space() {
    while (pos_ < s_.size() && is_space(s_[pos_]))
      ++pos_;
  }
  bool at_end() {
    skip_space();
    return pos_ >= s_.size();
  }
  char peek() {
    skip_space();
    return pos_ < s_.size() ? s_[pos_] : '\0';
  }
  // What is left of the line, for messages.
  std::string rest() const {
    std::string r(s_.substr(std::min(pos_, s_.size())));
    while (!r.empty() && is_space(r.back()))
      r.pop_back();
    if (r.size() > 24)
      r = r.substr(0, 24) + "...";
    return r.empty() ? "end of line" : "\"" + r + "\"";
  }

  void expect(char c, const std::string& context) {
    skip_space();
    if (pos_ >= s_.size() || s_[pos_] != c)
      fail(context + ": expected '" + std::string(1, c) + "', found " + rest());
    ++pos_;
  }
  // The character right here, without skipping space (for "@1+").
  char take_char_here(const std::string& context, std::string_view allowed) {
    if (pos_ >= s_.size() || allowed.find(s_[pos_]) == std::string_view::npos) {
      fail(context + ": expected one of \"" + std::string(allowed) + "\", found " + rest());
    }
    return s_[pos_++];
  }

  std::string identifier(const std::string& context) {
    skip_space();
    const std::size_t start = pos_;
    if (pos_ < s_.size() && is_ident_start(s_[pos_])) {
      while (pos_ < s_.size() && is_ident_char(s_[pos_]))
        ++pos_;
    }
    if (pos_ == start)
      fail(context + ": expected a name, found " + rest());
    return std::string(s_.substr(start, pos_ - start));
  }

  std::uint64_t unsigned_number(const std::string& context) {
    skip_space();
    const std::size_t start = pos_;
    while (pos_ < s_.size() && s_[pos_] >= '0' && s_[pos_] <= '9')
      ++pos_;
    std::uint64_t v = 0;
    const char* first = s_.data() + start;
    const char* last = s_.data() + pos_;
    const auto [ptr, ec] = std::from_chars(first, last, v);
    if (start == pos_ || ec != std::errc() || ptr != last)
      fail(context + ": expected an unsigned integer, found " + rest_from(start));
    return v;
  }

  double real_number(const std::string& context) {
    skip_space();
    std::size_t start = pos_;
    if (pos_ < s_.size() && s_[pos_] == '+')
      start = ++pos_;
    while (pos_ < s_.size() &&
           ((s_[pos_] >= '0' && s_[pos_] <= '9') || s_[pos_] == '.' || s_[pos_] == 'e' ||
            s_[pos_] == 'E' || s_[pos_] == '-' || s_[pos_] == '+')) {
      ++pos_;
    }
    double v = 0.0;
    const char* first = s_.data() + start;
    const char* last = s_.data() + pos_;
    const auto [ptr, ec] = std::from_chars(first, last, v);
    if (start == pos_ || ec != std::errc() || ptr != last || !std::isfinite(v))
      fail(context + ": expected a number, found " + rest_from(start));
    return v;
  }

  std::string quoted(const std::string& context) {
    skip_space();
    if (pos_ >= s_.size() || s_[pos_] != '"')
      fail(context + ": expected a quoted string, found " + rest());
    ++pos_;
    std::string out;
    while (pos_ < s_.size() && s_[pos_] != '"') {
      if (s_[pos_] == '\\' && pos_ + 1 < s_.size())
        ++pos_;
      out += s_[pos_++];
    }
    if (pos_ >= s_.size())
      fail(context + ": the quoted string is not closed on this line");
    ++pos_;
    return out;
  }

  // A token up to the next space or ':' (for the multiplexer indicator).
  std::string token() {
    skip_space();
    const std::size_t start = pos_;
    while (pos_ < s_.size() && !is_space(s_[pos_]) && s_[pos_] != ':')
      ++pos_;
    return std::string(s_.substr(start, pos_ - start));
  }

  void expect_end(const std::string& context) {
    if (!at_end())
      fail(context + ": unexpected " + rest() + " at the end of the line");
  }

 private:
  std::string rest_from(std::size_t start) {
    pos_ = start;
    return rest();
  }

  std::string_view s_;
  std::size_t pos_ = 0;
  const std::string& source_;
  std::size_t line_no_;
};

std::string bit_range_text(const DbcSignal& s) {
  const std::vector<unsigned> bits = s.bit_positions();
  const auto [lo, hi] = std::minmax_element(bits.begin(), bits.end());
  return "bits " + std::to_string(*lo) + ".." + std::to_string(*hi);
}

class DbcParser {
 public:
  explicit DbcParser(std::string source) { dbc_.source = std::move(source); }

  Dbc parse(std::string_view text) {
    std::size_t line_no = 0;
    std::size_t pos = 0;
    while (pos <= text.size()) {
      std::size_t end = text.find('\n', pos);
      if (end == std::string_view::npos)
        end = text.size();
      ++line_no;
      line(text.substr(pos, end - pos), line_no);
      pos = end + 1;
    }
    if (in_string_) {
      throw ConfigError(dbc_.source, string_line_,
                        "a quoted string that starts here is never closed");
    }
    for (const PendingValueType& v : value_types_)
      apply_value_type(v);
    return std::move(dbc_);
  }

 private:
  struct PendingValueType {
    std::uint64_t raw_id;
    std::string signal;
    unsigned type;
    std::size_t line;
  };

  void line(std::string_view text, std::size_t line_no) {
    if (in_string_) {
      track_quotes(text, line_no);
      return;
    }
    LineReader r(text, dbc_.source, line_no);
    if (r.at_end())
      return;  // a blank line does not end a BO_ block
    if (!is_ident_start(r.peek())) {
      open_ = Open::kNone;
      track_quotes(text, line_no);
      return;
    }
    LineReader probe = r;
    const std::string keyword = probe.identifier("statement");
    if (keyword == "BO_") {
      message(probe, line_no);
    } else if (keyword == "SG_") {
      signal(probe, line_no);
    } else if (keyword == "SIG_VALTYPE_") {
      open_ = Open::kNone;
      value_type(probe, line_no);
    } else {
      open_ = Open::kNone;
      track_quotes(text, line_no);
    }
  }

  // Follows quoted strings of skipped statements, which may span lines (CM_ comments).
  void track_quotes(std::string_view text, std::size_t line_no) {
    for (std::size_t i = 0; i < text.size(); ++i) {
      if (text[i] == '\\' && in_string_) {
        ++i;
      } else if (text[i] == '"') {
        in_string_ = !in_string_;
        if (in_string_)
          string_line_ = line_no;
      }
    }
  }

  void message(LineReader& r, std::size_t line_no) {
    const std::uint64_t raw_id = r.unsigned_number("BO_ id");
    DbcMessage m;
    m.line = line_no;
    m.name = r.identifier("BO_ name");
    r.expect(':', "BO_ " + m.name);
    const std::uint64_t dlc = r.unsigned_number("BO_ " + m.name + " DLC");
    m.sender = r.identifier("BO_ " + m.name + " sender");
    r.expect_end("BO_ " + m.name);
    if (m.name == kIndependentSignals) {
      open_ = Open::kIgnored;  // Vector's holder of unattached signals (id 0xC0000000)
      return;
    }
    if (raw_id > 0xFFFFFFFFu)
      r.fail("BO_ " + m.name + ": id " + std::to_string(raw_id) + " out of range");
    m.extended = (raw_id & 0x80000000u) != 0;
    m.id = static_cast<std::uint32_t>(raw_id & 0x7FFFFFFFu);
    if (m.extended && m.id > 0x1FFFFFFFu) {
      r.fail("BO_ " + m.name + ": extended id " + hex(m.id) + " has more than 29 bits");
    }
    if (!m.extended && m.id > 0x7FFu) {
      r.fail("BO_ " + m.name + ": standard id " + hex(m.id) +
             " has more than 11 bits (set bit 31 for a 29-bit id)");
    }
    if (dlc > 64 || !valid_dlc(static_cast<unsigned>(dlc))) {
      r.fail("BO_ " + m.name + ": DLC " + std::to_string(dlc) +
             " is not a CAN payload length (0..8, 12, 16, 20, 24, 32, 48 or 64 bytes)");
    }
    m.dlc = static_cast<unsigned>(dlc);
    for (const DbcMessage& other : dbc_.messages) {
      if (other.name == m.name) {
        r.fail("BO_ " + m.name + ": a message of this name is already defined at line " +
               std::to_string(other.line));
      }
      if (other.id == m.id && other.extended == m.extended) {
        r.fail("BO_ " + m.name + ": id " + hex(m.id) + " is already used by " + other.name +
               " at line " + std::to_string(other.line));
      }
    }
    dbc_.messages.push_back(std::move(m));
    open_ = Open::kMessage;
  }

  void signal(LineReader& r, std::size_t line_no) {
    if (open_ == Open::kNone)
      r.fail("SG_ outside a BO_ block (a SG_ line must follow its BO_ line)");
    DbcSignal s;
    s.line = line_no;
    s.name = r.identifier("SG_ name");
    const std::string ctx = "SG_ " + s.name;
    if (r.peek() != ':') {
      const std::string mux = r.token();
      if (mux == "M" || (!mux.empty() && mux[0] == 'm')) {
        r.fail(ctx + ": multiplexed signals are not supported (multiplexer indicator \"" + mux +
               "\")");
      }
      r.fail(ctx + ": expected ':' after the signal name, found \"" + mux + "\"");
    }
    r.expect(':', ctx);
    const std::uint64_t start = r.unsigned_number(ctx + " start bit");
    r.expect('|', ctx);
    const std::uint64_t length = r.unsigned_number(ctx + " length");
    r.expect('@', ctx);
    const char order = r.take_char_here(ctx + " byte order", "01");
    const char sign = r.take_char_here(ctx + " value type", "+-");
    r.expect('(', ctx);
    s.factor = r.real_number(ctx + " factor");
    r.expect(',', ctx);
    s.offset = r.real_number(ctx + " offset");
    r.expect(')', ctx);
    r.expect('[', ctx);
    s.minimum = r.real_number(ctx + " minimum");
    r.expect('|', ctx);
    s.maximum = r.real_number(ctx + " maximum");
    r.expect(']', ctx);
    s.unit = r.quoted(ctx + " unit");
    s.receivers.push_back(r.identifier(ctx + " receiver"));
    while (r.peek() == ',') {
      r.expect(',', ctx);
      s.receivers.push_back(r.identifier(ctx + " receiver"));
    }
    r.expect_end(ctx);

    if (length < 1 || length > 64)
      r.fail("SG_ length " + std::to_string(length) + " out of range 1..64");
    if (start >= kMaxPayloadBits)
      r.fail(ctx + ": start bit " + std::to_string(start) + " out of range 0..511");
    if (s.factor == 0.0)
      r.fail(ctx + ": factor 0 (every raw value would decode to the offset)");
    s.start_bit = static_cast<unsigned>(start);
    s.length = static_cast<unsigned>(length);
    s.order = order == '1' ? DbcByteOrder::kIntel : DbcByteOrder::kMotorola;
    s.is_signed = sign == '-';

    if (open_ == Open::kIgnored)
      return;
    DbcMessage& m = dbc_.messages.back();
    check_placement(r, m, s);
    m.signals.push_back(std::move(s));
  }

  // The signal lies inside the DLC and does not overlap another one, and its name is new.
  static void check_placement(LineReader& r, const DbcMessage& m, const DbcSignal& s) {
    const std::string ctx = "SG_ " + s.name;
    if (m.signal(s.name) != nullptr)
      r.fail(ctx + ": " + m.name + " already has a signal of this name");
    const unsigned limit = m.dlc * 8;
    unsigned p = s.start_bit;
    std::bitset<kMaxPayloadBits> mine;
    for (unsigned i = 0; i < s.length; ++i) {
      if (p >= limit) {
        r.fail(ctx + ": " + std::to_string(s.length) + "-bit " +
               (s.order == DbcByteOrder::kIntel ? "Intel" : "Motorola") +
               " signal starting at bit " + std::to_string(s.start_bit) +
               " extends past the DLC (" + std::to_string(m.dlc) + " bytes) of " + m.name);
      }
      mine.set(p);
      if (i + 1 < s.length) {
        // A Motorola signal running off the first byte's low end wraps into the next byte;
        // one running off byte 0's high end (an Intel start near 511) is caught above.
        p = next_bit(p, s.order);
      }
    }
    for (const DbcSignal& other : m.signals) {
      std::bitset<kMaxPayloadBits> theirs;
      for (const unsigned b : other.bit_positions())
        theirs.set(b);
      if ((mine & theirs).any()) {
        r.fail(ctx + " (" + bit_range_text(s) + ") overlaps " + other.name + " (" +
               bit_range_text(other) + ", line " + std::to_string(other.line) + ")");
      }
    }
  }

  // SIG_VALTYPE_ <id> <signal> : <1|2> ;
  void value_type(LineReader& r, std::size_t line_no) {
    PendingValueType v;
    v.line = line_no;
    v.raw_id = r.unsigned_number("SIG_VALTYPE_ id");
    v.signal = r.identifier("SIG_VALTYPE_ signal");
    r.expect(':', "SIG_VALTYPE_ " + v.signal);
    const std::uint64_t type = r.unsigned_number("SIG_VALTYPE_ " + v.signal + " type");
    r.expect(';', "SIG_VALTYPE_ " + v.signal);
    r.expect_end("SIG_VALTYPE_ " + v.signal);
    if (type > 2) {
      r.fail("SIG_VALTYPE_ " + v.signal + ": type " + std::to_string(type) +
             " (expected 0 integer, 1 float or 2 double)");
    }
    v.type = static_cast<unsigned>(type);
    value_types_.push_back(std::move(v));
  }

  void apply_value_type(const PendingValueType& v) {
    const auto fail = [&](const std::string& what) {
      throw ConfigError(dbc_.source, v.line, "SIG_VALTYPE_ " + v.signal + ": " + what);
    };
    const bool extended = (v.raw_id & 0x80000000u) != 0;
    const auto id = static_cast<std::uint32_t>(v.raw_id & 0x7FFFFFFFu);
    for (DbcMessage& m : dbc_.messages) {
      if (m.id != id || m.extended != extended)
        continue;
      for (DbcSignal& s : m.signals) {
        if (s.name != v.signal)
          continue;
        if (v.type == 0) {
          s.value_type = DbcValueType::kInteger;
        } else if (v.type == 1) {
          if (s.length != 32)
            fail("a float signal must be 32 bits long, " + s.name + " has " +
                 std::to_string(s.length));
          s.value_type = DbcValueType::kFloat32;
        } else {
          if (s.length != 64)
            fail("a double signal must be 64 bits long, " + s.name + " has " +
                 std::to_string(s.length));
          s.value_type = DbcValueType::kFloat64;
        }
        return;
      }
      fail("message " + m.name + " has no signal " + v.signal);
    }
    if (v.raw_id == 0xC0000000u)
      return;  // an unattached signal
    fail("no message with id " + std::to_string(v.raw_id));
  }

  static std::string hex(std::uint32_t v) {
    std::ostringstream s;
    s << "0x" << std::hex << std::uppercase << v;
    return s.str();
  }

  enum class Open { kNone, kMessage, kIgnored };

  Dbc dbc_;
  Open open_ = Open::kNone;
  bool in_string_ = false;
  std::size_t string_line_ = 0;
  std::vector<PendingValueType> value_types_;
};

}  // namespace

std::vector<unsigned> DbcSignal::bit_positions() const {
  std::vector<unsigned> out;
  out.reserve(length);
  unsigned p = start_bit;
  for (unsigned i = 0; i < length; ++i) {
    out.push_back(p);
    p = next_bit(p, order);
  }
  return out;
}

std::uint64_t DbcSignal::extract(std::span<const std::uint8_t> data) const {
  std::uint64_t v = 0;
  unsigned p = start_bit;
  for (unsigned i = 0; i < length; ++i) {
    const std::size_t byte = p / 8;
    const std::uint64_t bit = byte < data.size() ? (data[byte] >> (p % 8)) & 1u : 0u;
    if (order == DbcByteOrder::kIntel)
      v |= bit << i;
    else
      v = (v << 1) | bit;
    p = next_bit(p, order);
  }
  return v;
}

double DbcSignal::raw_value(std::uint64_t bits) const {
  bits &= low_mask(length);
  switch (value_type) {
    case DbcValueType::kFloat32:
      return static_cast<double>(std::bit_cast<float>(static_cast<std::uint32_t>(bits)));
    case DbcValueType::kFloat64:
      return std::bit_cast<double>(bits);
    case DbcValueType::kInteger:
      break;
  }
  if (is_signed && length < 64 && ((bits >> (length - 1)) & 1u) != 0)
    bits |= ~low_mask(length);
  if (is_signed)
    return static_cast<double>(static_cast<std::int64_t>(bits));
  return static_cast<double>(bits);
}

double DbcSignal::decode(std::span<const std::uint8_t> data) const {
  return raw_value(extract(data)) * factor + offset;
}

void DbcSignal::insert(std::span<std::uint8_t> data, std::uint64_t bits) const {
  unsigned p = start_bit;
  for (unsigned i = 0; i < length; ++i) {
    const unsigned shift = order == DbcByteOrder::kIntel ? i : length - 1 - i;
    const std::size_t byte = p / 8;
    if (byte < data.size()) {
      const auto mask = static_cast<std::uint8_t>(1u << (p % 8));
      if (((bits >> shift) & 1u) != 0)
        data[byte] = static_cast<std::uint8_t>(data[byte] | mask);
      else
        data[byte] = static_cast<std::uint8_t>(data[byte] & ~mask);
    }
    p = next_bit(p, order);
  }
}

std::uint64_t DbcSignal::encode(double physical) const {
  const double raw = (physical - offset) / factor;
  switch (value_type) {
    case DbcValueType::kFloat32:
      return std::bit_cast<std::uint32_t>(static_cast<float>(raw));
    case DbcValueType::kFloat64:
      return std::bit_cast<std::uint64_t>(raw);
    case DbcValueType::kInteger:
      break;
  }
  const double r = std::isnan(raw) ? 0.0 : std::nearbyint(raw);
  if (is_signed) {
    const double lo = -std::ldexp(1.0, static_cast<int>(length) - 1);
    const double hi = std::ldexp(1.0, static_cast<int>(length) - 1);  // exclusive
    std::int64_t v = 0;
    if (r <= lo)
      v = length >= 64 ? INT64_MIN : -(std::int64_t{1} << (length - 1));
    else if (r >= hi)
      v = length >= 64 ? INT64_MAX : (std::int64_t{1} << (length - 1)) - 1;
    else
      v = static_cast<std::int64_t>(r);
    return static_cast<std::uint64_t>(v) & low_mask(length);
  }
  const double hi = std::ldexp(1.0, static_cast<int>(length));  // exclusive
  if (r <= 0.0)
    return 0;
  if (r >= hi)
    return low_mask(length);
  return static_cast<std::uint64_t>(r);
}

const DbcSignal* DbcMessage::signal(std::string_view signal_name) const {
  for (const DbcSignal& s : signals) {
    if (s.name == signal_name)
      return &s;
  }
  return nullptr;
}

const DbcMessage* Dbc::message(std::string_view name) const {
  for (const DbcMessage& m : messages) {
    if (m.name == name)
      return &m;
  }
  return nullptr;
}

const DbcMessage* Dbc::message(std::uint32_t id, bool extended) const {
  for (const DbcMessage& m : messages) {
    if (m.id == id && m.extended == extended)
      return &m;
  }
  return nullptr;
}

Dbc parse_dbc(std::string_view text, std::string_view source_name) {
  return DbcParser(std::string(source_name)).parse(text);
}

Dbc load_dbc_file(const std::filesystem::path& path) {
  const std::string text = read_config_file(path, "DBC");
  return parse_dbc(text, path.string());
}

}  // namespace gaitd::proto
