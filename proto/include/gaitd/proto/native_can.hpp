// gaitd's own CAN protocol, version 1: the codec. The protocol is specified in
// proto/can/native-can-v1.md and described for CAN tools in proto/can/gaitd-native-v1.dbc.
//
// Each sensor has a node id n (0..15) and owns the 11-bit ids 0x100 + 0x10·n + k:
//   k = 0  gyro frame    (8 bytes)  gyro x, y, z int16 LE (counts), sample counter u16 LE
//   k = 1  accel frame   (8 bytes)  accel x, y, z int16 LE (counts), the same counter
//   k = 2  status frame  (8 bytes)  temperature int16 LE (0.01 °C, 0x8000 = none), status
//                                   bits u8, protocol version u8, sample rate u16 LE (Hz),
//                                   counter u16 LE of the sample that follows
//   k = 3  FD sample     (20 bytes, CAN FD)  gyro, accel, counter, temperature, status
//                                   bits, version and rate of one sample in one frame
//   k = 4..15 reserved
//
// Counts are the sensor's raw output; their meaning is the calibration file's
// (proto/calibration-file.md), so a decoded RawSample carries counts as doubles.
#pragma once

#include <array>
#include <cstddef>
#include <cstdint>
#include <string>
#include <vector>

#include "gaitd/estimator/types.hpp"
#include "gaitd/proto/can_frame.hpp"

namespace gaitd::proto {

inline constexpr std::uint8_t kNativeCanVersion = 1;
inline constexpr std::uint32_t kNativeCanBaseId = 0x100;  // node 0's gyro frame
inline constexpr std::uint32_t kNativeCanNodeStride = 0x10;
inline constexpr unsigned kNativeCanNodes = 16;               // node ids 0..15
inline constexpr std::uint8_t kNativeClassicLength = 8;       // gyro, accel and status frames
inline constexpr std::uint8_t kNativeFdLength = 20;           // FD sample frame (a valid FD length)
inline constexpr std::int16_t kNativeNoTemperature = -32768;  // 0x8000: no temperature
inline constexpr std::int16_t kNativeFullScale = 32767;       // |count| >= this reads as saturated

enum class NativeFrameKind : std::uint8_t {
  kGyro = 0,
  kAccel = 1,
  kStatus = 2,
  kFdSample = 3,
};

// Status bits (status frame byte 2, FD sample byte 16). Bits 2..7 are reserved: sent as 0,
// ignored by receivers.
enum NativeStatusBit : std::uint8_t {
  kNativeGyroSaturated = 1u << 0,   // a gyro channel was over its range
  kNativeAccelSaturated = 1u << 1,  // an accelerometer channel was over its range
};

// The identifier of a node's frame. node < 16.
constexpr std::uint32_t native_can_id(std::uint8_t node, NativeFrameKind kind) {
  return kNativeCanBaseId + kNativeCanNodeStride * node + static_cast<std::uint32_t>(kind);
}

// One sample as the sensor sends it.
struct NativeSample {
  std::uint16_t counter = 0;            // increments by one per sample, wraps 65535 → 0
  std::array<std::int16_t, 3> gyro{};   // counts, x y z
  std::array<std::int16_t, 3> accel{};  // counts, x y z
};

// The contents of a status frame (and the status part of an FD sample frame).
struct NativeStatus {
  std::int16_t temp_centi_c = kNativeNoTemperature;  // 0.01 °C; kNativeNoTemperature = none
  std::uint8_t bits = 0;                             // NativeStatusBit
  std::uint8_t version = kNativeCanVersion;
  std::uint16_t rate_hz = 0;  // nominal sample rate, Hz (100..1000); 0 = not stated
  std::uint16_t counter = 0;  // status frame only: counter of the sample that follows it
};

// Frames of the protocol; t_s becomes CanFrame::t_s. node < 16.
CanFrame encode_native_gyro(std::uint8_t node, const NativeSample& s, double t_s = 0.0);
CanFrame encode_native_accel(std::uint8_t node, const NativeSample& s, double t_s = 0.0);
CanFrame encode_native_status(std::uint8_t node, const NativeStatus& st, double t_s = 0.0);
CanFrame encode_native_fd(std::uint8_t node, const NativeSample& s, const NativeStatus& st,
                          double t_s = 0.0);

// A value rounded to the nearest count and clamped to −32768..32767; *clipped (when given)
// is set to true when the value was clamped (NaN gives 0 and counts as clipped).
std::int16_t native_counts(double value, bool* clipped = nullptr);

// ── Encoder ────────────────────────────────────────────────────────────────────────────

struct NativeCanEncoderSettings {
  std::uint8_t node = 0;      // 0..15
  bool fd = false;            // one FD sample frame per sample instead of gyro + accel frames
  double rate_hz = 200.0;     // the nominal rate written into the status frames, 100..1000 Hz
  unsigned status_every = 0;  // samples between status frames; 0 = rate / 10 (10 Hz)

  std::string validate() const;  // empty when usable, else what is wrong, in words
};

// Turns RawSamples whose channels are counts (as the simulator writes them) into frames:
// a status frame before the first sample and then every status_every samples, and per
// sample either the gyro and accel frames or one FD frame. Channels are rounded and clamped
// to int16 (a clamped channel sets its saturated status bit: in the FD frame of that sample,
// and in the next status frame); the counter is RawSample::counter mod 65536; the
// temperature is RawSample::temp_c when has_temp. Every frame gets t_s = RawSample::t_s.
class NativeCanEncoder {
 public:
  explicit NativeCanEncoder(NativeCanEncoderSettings settings = {});  // std::invalid_argument

  // Appends the frames of one sample to out; returns how many.
  std::size_t encode(const est::RawSample& sample, std::vector<CanFrame>& out);

 private:
  NativeCanEncoderSettings s_;
  unsigned status_every_ = 20;
  unsigned since_status_ = 0;
  bool first_ = true;
  std::uint8_t latched_bits_ = 0;  // saturation since the last status frame
};

// ── Sample clock ───────────────────────────────────────────────────────────────────────

struct SampleClockSettings {
  double smoothing = 1.0 / 2048.0;  // weight of one sample's receive time in the offset (0, 1]
  unsigned settle_samples = 200;    // after anchoring: follow the earliest receive time
  double max_step = 0.5;          // largest offset change per sample, in sample periods (0, 1)
  double resync_s = 0.25;         // re-anchor when a receive time is this far off, s

  std::string validate() const;
};

// Sample times from an unwrapped sample index k and the nominal period, anchored to the
// frames' receive times:  t_k = offset + k·T.  For settle_samples after anchoring the offset
// takes the earliest t_rx − k·T seen (frames are delayed, never early, and the first one
// may have been late); then it follows t_rx − k·T with an exponential filter of weight
// `smoothing`, its per-sample change limited to ±max_step·T. The estimator integrates over
// these steps, so the filter is slow: receive jitter J moves a step by about J·smoothing
// (10 ms of jitter: 5 µs, 0.1 % of a 200 Hz period), and a sensor clock off its nominal rate
// by r is followed with a lag of r·T/smoothing (1 %: 0.1 s). A receive time that disagrees
// by more than resync_s — after a bus outage or a sensor restart — re-anchors (offset =
// t_rx − k·T, counted); only then can a time go backwards.
class SampleClock {
 public:
  explicit SampleClock(SampleClockSettings settings = {});  // std::invalid_argument

  // The time of sample k (strictly increasing k between resets), received at t_rx_s, with
  // the nominal period period_s > 0. The first call, and a call with a new period, anchor.
  double time(std::int64_t k, double t_rx_s, double period_s);

  void reset() { anchored_ = false; }
  std::uint64_t resyncs() const { return resyncs_; }  // re-anchorings after the first

 private:
  SampleClockSettings s_;
  bool anchored_ = false;
  double offset_ = 0.0;
  double period_ = 0.0;
  unsigned settling_ = 0;
  std::uint64_t resyncs_ = 0;
};

// ── Decoder ────────────────────────────────────────────────────────────────────────────

enum class NativeTimeSource : std::uint8_t {
  kSampleClock,  // counter × nominal rate anchored to receive times (SampleClock)
  kReceiveTime,  // the receive time of the sample's later frame
};

struct NativeCanDecoderSettings {
  std::vector<std::uint8_t> nodes{0};  // node ids to decode, 0..15, each once
  NativeTimeSource time_source = NativeTimeSource::kSampleClock;
  double rate_hz = 0.0;           // nominal rate; 0 = the rate the status frames state
  std::size_t max_pending = 4;    // half samples waiting for their other frame, per node, 1..64
  double status_timeout_s = 1.0;  // temperature unknown after this long without status, s
  SampleClockSettings clock;

  std::string validate() const;
};

// A decoded sample and the node it came from.
struct NodeSample {
  std::uint8_t node = 0;
  est::RawSample sample;  // counts; counter = the wire counter; flags as in the spec
};

struct NativeCanNodeCounters {
  std::uint64_t frames = 0;            // frames in the node's id block
  std::uint64_t samples = 0;           // samples emitted
  std::uint64_t missing_gyro = 0;      // samples emitted without their gyro frame
  std::uint64_t missing_accel = 0;     // samples emitted without their accel frame
  std::uint64_t counter_gaps = 0;      // samples flagged kCounterGap
  std::uint64_t skipped = 0;           // counter values that never arrived at all
  std::uint64_t unknown_ids = 0;       // frames at a reserved id of the block (k = 4..15)
  std::uint64_t bad_length = 0;        // frames too short for their kind
  std::uint64_t bad_version = 0;       // status / FD frames of another protocol version (dropped)
  std::uint64_t duplicates = 0;        // a channel's frame for a counter already received
  std::uint64_t stale = 0;             // frames of a counter already emitted (late)
  std::uint64_t restarts = 0;          // counter jumped back: the sensor restarted
  std::uint64_t status_frames = 0;     // status frames used
  std::uint64_t status_saturated = 0;  // status frames with a saturated bit set
  std::uint64_t saturated = 0;         // samples flagged kSaturated
  std::uint64_t time_resyncs = 0;      // SampleClock re-anchorings
};

// Pairs the gyro and accel frames of each counter value into one RawSample per node. An
// incremental parser over frames: feed() each received frame, in receive order; samples come
// out in counter order. Memory is bounded (max_pending half samples per node). Bad frames
// are counted, never thrown.
class NativeCanDecoder {
 public:
  explicit NativeCanDecoder(NativeCanDecoderSettings settings = {});  // std::invalid_argument

  // Appends the samples this frame completes (0, 1 or more) to out; returns how many.
  std::size_t feed(const CanFrame& frame, std::vector<NodeSample>& out);

  // Emits every half sample still waiting (end of a recording); returns how many.
  std::size_t flush(std::vector<NodeSample>& out);

  const NativeCanDecoderSettings& settings() const { return s_; }
  // Counters of a configured node; std::out_of_range for another node.
  const NativeCanNodeCounters& counters(std::uint8_t node) const;
  std::uint64_t frames() const { return frames_; }            // every frame fed
  std::uint64_t unknown_ids() const { return unknown_ids_; }  // frames of no configured node

 private:
  struct Pending {
    std::int64_t index = 0;  // unwrapped counter
    bool has_gyro = false;
    bool has_accel = false;
    std::array<std::int16_t, 3> gyro{};
    std::array<std::int16_t, 3> accel{};
    double t_rx = 0.0;  // receive time of its latest frame
    bool fd = false;    // from an FD frame: status below is this sample's own
    NativeStatus fd_status;
  };
  struct Node {
    std::uint8_t id = 0;
    NativeCanNodeCounters counters;
    std::vector<Pending> pending;    // sorted by index, at most max_pending
    bool seen = false;               // any counter seen since start / restart
    std::int64_t ref_index = 0;      // newest index seen (unwrapping reference)
    std::int64_t latest_gyro = -1;   // newest index with a gyro frame
    std::int64_t latest_accel = -1;  // newest index with an accel frame
    bool emitted_any = false;
    std::int64_t last_emitted = -1;
    bool restart_gap = false;           // flag the next sample kCounterGap (after a restart)
    std::array<double, 3> hold_gyro{};  // last received gyro counts (for missing frames)
    std::array<double, 3> hold_accel{};
    bool have_status = false;
    NativeStatus status;
    double status_t_rx = 0.0;
    SampleClock clock;
  };

  Node* node_for(std::uint8_t id);
  void on_status(Node& n, const CanFrame& f);
  void on_half(Node& n, const CanFrame& f, NativeFrameKind kind, std::vector<NodeSample>& out,
               std::size_t& emitted);
  void on_fd(Node& n, const CanFrame& f, std::vector<NodeSample>& out, std::size_t& emitted);
  // The unwrapped index of a wire counter; false when the frame is stale (counted).
  bool place(Node& n, std::uint16_t counter, std::int64_t& index, std::vector<NodeSample>& out,
             std::size_t& emitted);
  // The waiting entry of an index, made when new; nullptr when it is stale (counted).
  Pending* find_or_make(Node& n, std::int64_t index, std::vector<NodeSample>& out,
                        std::size_t& emitted);
  void resolve(Node& n, std::vector<NodeSample>& out, std::size_t& emitted);
  void emit(Node& n, const Pending& p, std::vector<NodeSample>& out);

  NativeCanDecoderSettings s_;
  std::vector<Node> nodes_;
  std::uint64_t frames_ = 0;
  std::uint64_t unknown_ids_ = 0;
};

}  // namespace gaitd::proto
