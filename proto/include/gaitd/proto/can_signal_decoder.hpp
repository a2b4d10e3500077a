// A DBC-driven CAN decoder: a DBC file (gaitd/proto/dbc.hpp) plus a mapping file that names
// the signals carrying gyro x/y/z, accel x/y/z and, optionally, temperature, a sample
// counter and a sample time. The mapping is a small TOML file per protocol, specified in
// proto/can/mappings.md; gaitd ships mappings for its native protocol, the Xsens MTi-600
// CAN output and SAE J1939 ARI/ACCS in proto/can/.
//
//   format = "gaitd-can-mapping"
//   version = 1
//   dbc = "xsens-mti600.dbc"            # relative to the mapping file
//   [gyro]
//   x = "RateOfTurn.gyrX"               # "Message.Signal"; "-Message.Signal" negates
//   y = "RateOfTurn.gyrY"
//   z = "RateOfTurn.gyrZ"
//   unit = "rad/s"                      # the unit of the DBC's physical value (default: the
//                                       # DBC signal's unit); gaitd converts it to SI
//   [accel] ... unit = "m/s^2"
//   [temperature] signal = "Temperature.temp"
//   [counter] signal = "GroupCounter.counter"
//   [time] signal = "SampleTime.timeFine"
//   [j1939] source_address = 0x80       # match 29-bit ids by PGN (and this source address)
//
// Samples come out in SI (rad/s, m/s², °C, s; the calibration is then the identity) or, for
// signals whose unit is "counts", as raw counts. Errors in the mapping throw ConfigError
// naming the mapping file, the line and the key: "xsens.toml:7: gyro.x: message RateOfTurn
// has no signal gyrQ".
#pragma once

#include <array>
#include <cstddef>
#include <cstdint>
#include <filesystem>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "gaitd/estimator/types.hpp"
#include "gaitd/proto/can_frame.hpp"
#include "gaitd/proto/dbc.hpp"
#include "gaitd/proto/errors.hpp"
#include "gaitd/proto/native_can.hpp"

namespace gaitd::proto {

inline constexpr std::string_view kCanMappingFormat = "gaitd-can-mapping";
inline constexpr int kCanMappingVersion = 1;

// "Message.Signal" as written in the mapping, with where it was written.
struct CanSignalRef {
  std::string message;
  std::string signal;
  bool negate = false;   // written as "-Message.Signal"
  std::string key;       // the mapping key, e.g. "gyro.x" or "counter.signals[1]"
  std::size_t line = 0;  // its line in the mapping file (0 = unknown)
};

// A parsed mapping file, not yet checked against its DBC (CanSignalDecoder does that).
struct CanMapping {
  std::string source;         // the mapping file's name, for messages
  std::filesystem::path dbc;  // the DBC file, resolved against the mapping file's folder
  std::size_t dbc_line = 0;
  std::string description;
  std::array<CanSignalRef, 3> gyro;  // x, y, z
  std::string gyro_unit;             // empty: the DBC signal's unit
  std::size_t gyro_unit_line = 0;
  std::array<CanSignalRef, 3> accel;
  std::string accel_unit;
  std::size_t accel_unit_line = 0;
  std::optional<CanSignalRef> temperature;
  std::string temperature_unit;
  std::size_t temperature_unit_line = 0;
  std::vector<CanSignalRef> counters;  // the sample counter, at most one signal per message
  std::optional<CanSignalRef> time;    // the sensor's sample time
  std::string time_unit;
  std::size_t time_unit_line = 0;
  double rate_hz = 0.0;  // > 0: times from the counter and this nominal rate (SampleClock)
  std::size_t rate_line = 0;
  bool j1939 = false;  // [j1939] present: match 29-bit ids by PGN
  std::size_t j1939_line = 0;
  std::optional<std::uint8_t> source_address;  // and only this source address
  std::size_t source_address_line = 0;
};

// Parses a mapping document; source_name names it in messages, base_dir is the folder the
// `dbc` path is relative to. Throws ConfigError ("m.toml:4: gyro.q: unknown key ...").
CanMapping parse_can_mapping(std::string_view text, std::string_view source_name,
                             const std::filesystem::path& base_dir = {});

// Reads and parses a mapping file; throws ConfigError (also when it cannot be read).
CanMapping load_can_mapping(const std::filesystem::path& path);

struct CanSignalDecoderSettings {
  double temperature_timeout_s = 5.0;  // temperature unknown after this long without one, s
  SampleClockSettings clock;           // for mappings with [time] rate_hz

  std::string validate() const;
};

struct CanSignalDecoderCounters {
  std::uint64_t frames = 0;         // every frame fed
  std::uint64_t matched = 0;        // frames of a mapped message
  std::uint64_t samples = 0;        // samples emitted
  std::uint64_t missing_gyro = 0;   // samples emitted without (all of) their gyro signals
  std::uint64_t missing_accel = 0;  // samples emitted without (all of) their accel signals
  std::uint64_t counter_gaps = 0;   // samples flagged kCounterGap
  std::uint64_t skipped = 0;        // counter values that never arrived
  std::uint64_t unknown_ids = 0;    // frames of no mapped message (or another source address)
  std::uint64_t bad_length = 0;     // frames shorter than their message's DLC
  std::uint64_t duplicates = 0;     // a message twice for one counter value
  std::uint64_t not_available = 0;  // J1939 "error" / "not available" values in a channel
  std::uint64_t saturated = 0;      // samples flagged kSaturated
  std::uint64_t time_missing = 0;   // samples whose time message did not arrive (extrapolated)
  std::uint64_t time_resyncs = 0;   // SampleClock re-anchorings
};

// Decodes the frames of one sensor into RawSamples, as its mapping says. An incremental
// parser over frames: feed() each received frame in receive order. Bad frames are counted,
// never thrown. How frames are grouped into samples is described in proto/can/mappings.md
// ("Assembling samples").
class CanSignalDecoder {
 public:
  // Checks the mapping against the DBC; throws ConfigError naming the mapping file, line and
  // key of the first problem (an unknown message or signal, a unit that does not fit, ...).
  CanSignalDecoder(const Dbc& dbc, const CanMapping& mapping,
                   CanSignalDecoderSettings settings = {});

  // Loads a mapping file and the DBC it names; throws ConfigError.
  static CanSignalDecoder load(const std::filesystem::path& mapping_file,
                               CanSignalDecoderSettings settings = {});

  // Appends the sample this frame completes, if any, to out; returns how many (0 or 1).
  std::size_t feed(const CanFrame& frame, std::vector<est::RawSample>& out);

  // Emits the sample being assembled, if any (end of a recording); returns how many.
  std::size_t flush(std::vector<est::RawSample>& out);

  // The inverse, for simulators and tests: the frames of this mapping that decode into
  // `sample` (gyro and accel in SI, or counts where the mapping says so; temp_c when
  // has_temp; counter; t_s for the time signal), header messages first, then the sample's
  // data messages, then the others (temperature). Appends to out; returns how many.
  std::size_t encode(const est::RawSample& sample, std::vector<CanFrame>& out) const;

  const CanSignalDecoderCounters& counters() const { return counters_; }
  // Gyro and accel come out in rad/s and m/s² (false: at least one of them is in counts).
  bool physical_units() const { return physical_; }
  const std::string& source() const { return source_; }

 private:
  enum class Role : std::uint8_t { kGyro, kAccel, kTemperature, kCounter, kTime };
  struct Use {
    Role role = Role::kGyro;
    std::size_t axis = 0;    // gyro / accel axis 0..2
    std::size_t signal = 0;  // index into the slot's message.signals
    double scale = 1.0;      // DBC physical value → output unit (sign included)
  };
  struct Slot {
    DbcMessage message;  // a copy: the decoder does not depend on the Dbc's lifetime
    std::size_t index = 0;
    bool required = false;  // carries gyro or accel signals: part of every sample
    bool header = false;    // carries the counter or time, outside the sample messages
    std::vector<Use> uses;
  };
  struct Group {
    bool active = false;
    std::uint32_t present = 0;  // bit per required slot
    bool has_counter = false;
    std::uint64_t counter = 0;
    std::array<double, 3> gyro{};
    std::array<double, 3> accel{};
    std::uint8_t gyro_axes = 0;  // bit per axis received and valid
    std::uint8_t accel_axes = 0;
    bool saturated = false;
    double t_rx = 0.0;
  };

  void build(const Dbc& dbc, const CanMapping& mapping);
  const Slot* slot_for(const CanFrame& frame) const;
  void on_frame(const Slot& slot, const CanFrame& frame, std::vector<est::RawSample>& out,
                std::size_t& emitted);
  void latch(const Slot& slot, const CanFrame& frame);
  void finish(std::vector<est::RawSample>& out, std::size_t& emitted);
  std::uint64_t counter_mask() const;
  bool not_available(const DbcSignal& signal, std::uint64_t bits) const;

  std::string source_;
  CanSignalDecoderSettings s_;
  std::vector<Slot> slots_;
  std::uint32_t required_mask_ = 0;
  bool j1939_ = false;
  std::optional<std::uint8_t> source_address_;
  bool physical_ = true;
  bool has_time_signal_ = false;
  double rate_hz_ = 0.0;
  unsigned counter_bits_ = 0;

  Group group_;
  // Latched values of header and temperature messages.
  bool header_counter_fresh_ = false;
  std::uint64_t header_counter_ = 0;
  bool time_fresh_ = false;
  double time_s_ = 0.0;
  bool time_unwrap_started_ = false;
  std::uint64_t time_last_bits_ = 0;
  double time_unwrapped_raw_ = 0.0;
  bool have_temp_ = false;
  double temp_c_ = 0.0;
  double temp_t_rx_ = 0.0;
  // Continuity of the output.
  bool have_last_counter_ = false;
  std::uint64_t last_counter_ = 0;
  bool clock_started_ = false;
  std::uint64_t clock_last_counter_ = 0;
  std::int64_t clock_index_ = 0;
  bool have_last_time_ = false;
  double last_time_ = 0.0;
  double last_dt_ = 0.0;
  std::array<double, 3> hold_gyro_{};
  std::array<double, 3> hold_accel_{};
  SampleClock clock_;
  CanSignalDecoderCounters counters_;
};

}  // namespace gaitd::proto
