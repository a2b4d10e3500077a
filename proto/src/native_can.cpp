#include "gaitd/proto/native_can.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <stdexcept>
#include <utility>

namespace gaitd::proto {
namespace {

// Frames of a counter this far behind the newest one emitted are late copies (counted as
// stale); further behind, the sensor has restarted its counter.
constexpr std::int64_t kStaleWindow = 256;

void put_u16(CanFrame& f, std::size_t at, std::uint16_t v) {
  f.data[at] = static_cast<std::uint8_t>(v & 0xFFu);
  f.data[at + 1] = static_cast<std::uint8_t>(v >> 8);
}
void put_i16(CanFrame& f, std::size_t at, std::int16_t v) {
  put_u16(f, at, static_cast<std::uint16_t>(v));
}
std::uint16_t get_u16(const CanFrame& f, std::size_t at) {
  return static_cast<std::uint16_t>(f.data[at] | (f.data[at + 1] << 8));
}
std::int16_t get_i16(const CanFrame& f, std::size_t at) {
  return static_cast<std::int16_t>(get_u16(f, at));
}

CanFrame frame(std::uint8_t node, NativeFrameKind kind, std::uint8_t len, double t_s) {
  CanFrame f;
  f.id = native_can_id(node, kind);
  f.len = len;
  f.fd = len > 8;
  f.t_s = t_s;
  return f;
}

void put_triple(CanFrame& f, std::size_t at, const std::array<std::int16_t, 3>& v) {
  for (std::size_t i = 0; i < 3; ++i)
    put_i16(f, at + 2 * i, v[i]);
}
std::array<std::int16_t, 3> get_triple(const CanFrame& f, std::size_t at) {
  return {get_i16(f, at), get_i16(f, at + 2), get_i16(f, at + 4)};
}

NativeStatus get_status(const CanFrame& f, std::size_t at) {
  NativeStatus st;
  st.temp_centi_c = get_i16(f, at);
  st.bits = f.data[at + 2];
  st.version = f.data[at + 3];
  st.rate_hz = get_u16(f, at + 4);
  return st;
}

bool at_full_scale(std::int16_t v) {
  return v >= kNativeFullScale || v <= -kNativeFullScale;
}

std::int16_t temperature_counts(const est::RawSample& s) {
  if (!s.has_temp || !std::isfinite(s.temp_c))
    return kNativeNoTemperature;
  const double c = std::clamp(std::nearbyint(s.temp_c * 100.0), -32767.0, 32767.0);
  return static_cast<std::int16_t>(c);
}

}  // namespace

// ── Frames ─────────────────────────────────────────────────────────────────────────────

CanFrame encode_native_gyro(std::uint8_t node, const NativeSample& s, double t_s) {
  CanFrame f = frame(node, NativeFrameKind::kGyro, kNativeClassicLength, t_s);
  put_triple(f, 0, s.gyro);
  put_u16(f, 6, s.counter);
  return f;
}

CanFrame encode_native_accel(std::uint8_t node, const NativeSample& s, double t_s) {
  CanFrame f = frame(node, NativeFrameKind::kAccel, kNativeClassicLength, t_s);
  put_triple(f, 0, s.accel);
  put_u16(f, 6, s.counter);
  return f;
}

CanFrame encode_native_status(std::uint8_t node, const NativeStatus& st, double t_s) {
  CanFrame f = frame(node, NativeFrameKind::kStatus, kNativeClassicLength, t_s);
  put_i16(f, 0, st.temp_centi_c);
  f.data[2] = st.bits;
  f.data[3] = st.version;
  put_u16(f, 4, st.rate_hz);
  put_u16(f, 6, st.counter);
  return f;
}

CanFrame encode_native_fd(std::uint8_t node, const NativeSample& s, const NativeStatus& st,
                          double t_s) {
  CanFrame f = frame(node, NativeFrameKind::kFdSample, kNativeFdLength, t_s);
  put_triple(f, 0, s.gyro);
  put_triple(f, 6, s.accel);
  put_u16(f, 12, s.counter);
  put_i16(f, 14, st.temp_centi_c);
  f.data[16] = st.bits;
  f.data[17] = st.version;
  put_u16(f, 18, st.rate_hz);
  return f;
}

std::int16_t native_counts(double value, bool* clipped) {
  bool clip = false;
  double r = 0.0;
  if (std::isnan(value)) {
    clip = true;
  } else {
    r = std::nearbyint(value);
    if (r < -32768.0) {
      r = -32768.0;
      clip = true;
    } else if (r > 32767.0) {
      r = 32767.0;
      clip = true;
    }
  }
  if (clipped != nullptr)
    *clipped = clip;
  return static_cast<std::int16_t>(r);
}

// ── Encoder ────────────────────────────────────────────────────────────────────────────

std::string NativeCanEncoderSettings::validate() const {
  std::string out;
  if (node >= kNativeCanNodes)
    out += "node " + std::to_string(node) + " out of range 0..15\n";
  if (!(rate_hz >= 100.0 && rate_hz <= 1000.0))
    out += "rate_hz " + std::to_string(rate_hz) + " out of range 100..1000 Hz\n";
  if (!out.empty())
    out.pop_back();
  return out;
}

NativeCanEncoder::NativeCanEncoder(NativeCanEncoderSettings settings) : s_(settings) {
  if (const std::string err = s_.validate(); !err.empty())
    throw std::invalid_argument("NativeCanEncoder: " + err);
  status_every_ = s_.status_every > 0
                      ? s_.status_every
                      : std::max(1u, static_cast<unsigned>(std::lround(s_.rate_hz / 10.0)));
}

std::size_t NativeCanEncoder::encode(const est::RawSample& sample, std::vector<CanFrame>& out) {
  NativeSample s;
  s.counter = static_cast<std::uint16_t>(sample.counter & 0xFFFFu);
  std::uint8_t bits = 0;
  for (int i = 0; i < 3; ++i) {
    const auto u = static_cast<std::size_t>(i);
    bool clipped = false;
    s.gyro[u] = native_counts(sample.gyro[i], &clipped);
    if (clipped)
      bits |= kNativeGyroSaturated;
    s.accel[u] = native_counts(sample.accel[i], &clipped);
    if (clipped)
      bits |= kNativeAccelSaturated;
  }
  NativeStatus st;
  st.temp_centi_c = temperature_counts(sample);
  st.rate_hz = static_cast<std::uint16_t>(std::lround(s_.rate_hz));
  st.counter = s.counter;
  const std::size_t before = out.size();
  if (s_.fd) {
    st.bits = bits;
    out.push_back(encode_native_fd(s_.node, s, st, sample.t_s));
    return out.size() - before;
  }
  if (first_ || since_status_ >= status_every_) {
    st.bits = latched_bits_;
    out.push_back(encode_native_status(s_.node, st, sample.t_s));
    latched_bits_ = 0;
    since_status_ = 0;
    first_ = false;
  }
  latched_bits_ |= bits;
  ++since_status_;
  out.push_back(encode_native_gyro(s_.node, s, sample.t_s));
  out.push_back(encode_native_accel(s_.node, s, sample.t_s));
  return out.size() - before;
}

// ── Sample clock ───────────────────────────────────────────────────────────────────────

std::string SampleClockSettings::validate() const {
  std::string out;
  if (!(smoothing > 0.0 && smoothing <= 1.0))
    out += "clock smoothing must be in (0, 1]\n";
  if (!(max_step > 0.0 && max_step < 1.0))
    out += "clock max_step must be in (0, 1) sample periods\n";
  if (!(resync_s > 0.0) || !std::isfinite(resync_s))
    out += "clock resync_s must be a positive time\n";
  if (!out.empty())
    out.pop_back();
  return out;
}

SampleClock::SampleClock(SampleClockSettings settings) : s_(settings) {
  if (const std::string err = s_.validate(); !err.empty())
    throw std::invalid_argument("SampleClock: " + err);
}

double SampleClock::time(std::int64_t k, double t_rx_s, double period_s) {
  const double kt = static_cast<double>(k) * period_s;
  if (!anchored_ || period_s != period_) {
    anchored_ = true;
    period_ = period_s;
    offset_ = t_rx_s - kt;
    settling_ = s_.settle_samples;
    return t_rx_s;
  }
  const double candidate = t_rx_s - kt;
  const double error = candidate - offset_;
  if (!(std::fabs(error) <= s_.resync_s)) {
    offset_ = candidate;
    settling_ = s_.settle_samples;
    ++resyncs_;
    return t_rx_s;
  }
  if (settling_ > 0) {
    // The first frames after anchoring: frames are delayed on their way, never early, so the
    // earliest receive time is the best anchor (the very first frame may have been late).
    --settling_;
    offset_ = std::min(offset_, candidate);
    return offset_ + kt;
  }
  const double limit = s_.max_step * period_s;
  offset_ += std::clamp(s_.smoothing * error, -limit, limit);
  return offset_ + kt;
}

// ── Decoder ────────────────────────────────────────────────────────────────────────────

std::string NativeCanDecoderSettings::validate() const {
  std::string out;
  if (nodes.empty())
    out += "nodes: at least one node id is needed\n";
  for (std::size_t i = 0; i < nodes.size(); ++i) {
    if (nodes[i] >= kNativeCanNodes)
      out += "nodes: node id " + std::to_string(nodes[i]) + " out of range 0..15\n";
    for (std::size_t j = 0; j < i; ++j) {
      if (nodes[j] == nodes[i])
        out += "nodes: node id " + std::to_string(nodes[i]) + " given twice\n";
    }
  }
  if (!(rate_hz >= 0.0) || !std::isfinite(rate_hz))
    out += "rate_hz must be 0 (from the status frames) or a positive rate\n";
  if (max_pending < 1 || max_pending > 64)
    out += "max_pending " + std::to_string(max_pending) + " out of range 1..64\n";
  if (!(status_timeout_s > 0.0))
    out += "status_timeout_s must be positive\n";
  if (const std::string c = clock.validate(); !c.empty())
    out += c + "\n";
  if (!out.empty())
    out.pop_back();
  return out;
}

NativeCanDecoder::NativeCanDecoder(NativeCanDecoderSettings settings) : s_(std::move(settings)) {
  if (const std::string err = s_.validate(); !err.empty())
    throw std::invalid_argument("NativeCanDecoder: " + err);
  for (const std::uint8_t id : s_.nodes) {
    Node n;
    n.id = id;
    n.clock = SampleClock(s_.clock);
    n.pending.reserve(s_.max_pending + 1);
    nodes_.push_back(std::move(n));
  }
}

const NativeCanNodeCounters& NativeCanDecoder::counters(std::uint8_t node) const {
  for (const Node& n : nodes_) {
    if (n.id == node)
      return n.counters;
  }
  throw std::out_of_range("NativeCanDecoder: node " + std::to_string(node) + " not configured");
}

NativeCanDecoder::Node* NativeCanDecoder::node_for(std::uint8_t id) {
  for (Node& n : nodes_) {
    if (n.id == id)
      return &n;
  }
  return nullptr;
}

std::size_t NativeCanDecoder::feed(const CanFrame& f, std::vector<NodeSample>& out) {
  ++frames_;
  const std::uint32_t first = kNativeCanBaseId;
  const std::uint32_t last = kNativeCanBaseId + kNativeCanNodes * kNativeCanNodeStride - 1;
  if (f.extended || f.id < first || f.id > last) {
    ++unknown_ids_;
    return 0;
  }
  const auto node_id = static_cast<std::uint8_t>((f.id - first) / kNativeCanNodeStride);
  Node* n = node_for(node_id);
  if (n == nullptr) {
    ++unknown_ids_;
    return 0;
  }
  ++n->counters.frames;
  const std::size_t len = std::min<std::size_t>(f.len, f.data.size());
  std::size_t emitted = 0;
  switch (f.id & 0xFu) {
    case static_cast<std::uint32_t>(NativeFrameKind::kGyro):
    case static_cast<std::uint32_t>(NativeFrameKind::kAccel):
      if (len < kNativeClassicLength) {
        ++n->counters.bad_length;
        break;
      }
      on_half(*n, f, static_cast<NativeFrameKind>(f.id & 0xFu), out, emitted);
      break;
    case static_cast<std::uint32_t>(NativeFrameKind::kStatus):
      if (len < kNativeClassicLength) {
        ++n->counters.bad_length;
        break;
      }
      on_status(*n, f);
      break;
    case static_cast<std::uint32_t>(NativeFrameKind::kFdSample):
      if (len < kNativeFdLength) {
        ++n->counters.bad_length;
        break;
      }
      on_fd(*n, f, out, emitted);
      break;
    default:
      ++n->counters.unknown_ids;
      break;
  }
  return emitted;
}

std::size_t NativeCanDecoder::flush(std::vector<NodeSample>& out) {
  std::size_t emitted = 0;
  for (Node& n : nodes_) {
    for (const Pending& p : n.pending) {
      emit(n, p, out);
      ++emitted;
    }
    n.pending.clear();
  }
  return emitted;
}

void NativeCanDecoder::on_status(Node& n, const CanFrame& f) {
  const NativeStatus st = get_status(f, 0);
  if (st.version != kNativeCanVersion) {
    ++n.counters.bad_version;
    return;
  }
  n.status = st;
  n.status.counter = get_u16(f, 6);
  n.have_status = true;
  n.status_t_rx = f.t_s;
  ++n.counters.status_frames;
  if ((st.bits & (kNativeGyroSaturated | kNativeAccelSaturated)) != 0)
    ++n.counters.status_saturated;
}

void NativeCanDecoder::on_half(Node& n, const CanFrame& f, NativeFrameKind kind,
                               std::vector<NodeSample>& out, std::size_t& emitted) {
  std::int64_t k = 0;
  if (!place(n, get_u16(f, 6), k, out, emitted))
    return;
  Pending* p = find_or_make(n, k, out, emitted);
  if (p == nullptr)
    return;
  const bool gyro = kind == NativeFrameKind::kGyro;
  if (gyro ? p->has_gyro : p->has_accel) {
    ++n.counters.duplicates;
    return;
  }
  if (gyro) {
    p->has_gyro = true;
    p->gyro = get_triple(f, 0);
    n.latest_gyro = std::max(n.latest_gyro, k);
  } else {
    p->has_accel = true;
    p->accel = get_triple(f, 0);
    n.latest_accel = std::max(n.latest_accel, k);
  }
  p->t_rx = f.t_s;
  resolve(n, out, emitted);
}

void NativeCanDecoder::on_fd(Node& n, const CanFrame& f, std::vector<NodeSample>& out,
                             std::size_t& emitted) {
  const NativeStatus st = get_status(f, 14);
  if (st.version != kNativeCanVersion) {
    ++n.counters.bad_version;
    return;
  }
  const std::uint16_t counter = get_u16(f, 12);
  // The FD frame carries the status too: its rate and temperature hold for the node.
  n.status = st;
  n.status.counter = counter;
  n.have_status = true;
  n.status_t_rx = f.t_s;
  std::int64_t k = 0;
  if (!place(n, counter, k, out, emitted))
    return;
  Pending* p = find_or_make(n, k, out, emitted);
  if (p == nullptr)
    return;
  if (p->has_gyro || p->has_accel) {
    ++n.counters.duplicates;
    return;
  }
  p->has_gyro = true;
  p->has_accel = true;
  p->gyro = get_triple(f, 0);
  p->accel = get_triple(f, 6);
  p->fd = true;
  p->fd_status = st;
  p->t_rx = f.t_s;
  n.latest_gyro = std::max(n.latest_gyro, k);
  n.latest_accel = std::max(n.latest_accel, k);
  resolve(n, out, emitted);
}

bool NativeCanDecoder::place(Node& n, std::uint16_t counter, std::int64_t& index,
                             std::vector<NodeSample>& out, std::size_t& emitted) {
  if (!n.seen) {
    n.seen = true;
    n.ref_index = counter;
    index = counter;
    return true;
  }
  const auto ref16 = static_cast<std::uint16_t>(n.ref_index & 0xFFFF);
  const auto diff = static_cast<std::int16_t>(static_cast<std::uint16_t>(counter - ref16));
  std::int64_t k = n.ref_index + diff;
  if (n.emitted_any && k <= n.last_emitted) {
    if (n.last_emitted - k < kStaleWindow) {
      ++n.counters.stale;
      return false;
    }
    // The counter jumped far back: the sensor restarted. Emit what is waiting, and continue
    // the index after the last sample so that samples stay in order.
    ++n.counters.restarts;
    for (const Pending& p : n.pending) {
      emit(n, p, out);
      ++emitted;
    }
    n.pending.clear();
    const std::int64_t next = n.last_emitted + 1;
    k = next + static_cast<std::uint16_t>(counter - static_cast<std::uint16_t>(next & 0xFFFF));
    n.latest_gyro = n.last_emitted;
    n.latest_accel = n.last_emitted;
    n.restart_gap = true;
    n.clock.reset();
    n.ref_index = k;
  }
  n.ref_index = std::max(n.ref_index, k);
  index = k;
  return true;
}

NativeCanDecoder::Pending* NativeCanDecoder::find_or_make(Node& n, std::int64_t index,
                                                          std::vector<NodeSample>& out,
                                                          std::size_t& emitted) {
  const auto by_index = [](const Pending& p, std::int64_t k) { return p.index < k; };
  auto it = std::lower_bound(n.pending.begin(), n.pending.end(), index, by_index);
  if (it != n.pending.end() && it->index == index)
    return &*it;
  // Bounded memory: the oldest half sample goes out as it is.
  while (n.pending.size() >= s_.max_pending) {
    emit(n, n.pending.front(), out);
    ++emitted;
    n.pending.erase(n.pending.begin());
  }
  if (n.emitted_any && index <= n.last_emitted) {
    ++n.counters.stale;
    return nullptr;
  }
  it = std::lower_bound(n.pending.begin(), n.pending.end(), index, by_index);
  Pending p;
  p.index = index;
  return &*n.pending.insert(it, p);
}

void NativeCanDecoder::resolve(Node& n, std::vector<NodeSample>& out, std::size_t& emitted) {
  // A half sample is complete when its other channel has moved past it: each channel's
  // frames arrive in counter order, so the missing frame will not come any more.
  while (!n.pending.empty()) {
    const Pending& p = n.pending.front();
    const bool gyro_done = p.has_gyro || n.latest_gyro > p.index;
    const bool accel_done = p.has_accel || n.latest_accel > p.index;
    if (!gyro_done || !accel_done)
      break;
    emit(n, p, out);
    ++emitted;
    n.pending.erase(n.pending.begin());
  }
}

void NativeCanDecoder::emit(Node& n, const Pending& p, std::vector<NodeSample>& out) {
  NativeCanNodeCounters& c = n.counters;
  NodeSample ns;
  ns.node = n.id;
  est::RawSample& r = ns.sample;
  r.counter = static_cast<std::uint32_t>(p.index & 0xFFFF);
  r.has_counter = true;
  bool saturated = false;
  if (p.has_gyro) {
    for (std::size_t i = 0; i < 3; ++i) {
      n.hold_gyro[i] = p.gyro[i];
      saturated = saturated || at_full_scale(p.gyro[i]);
    }
  } else {
    r.flags |= est::kMissingChannel;
    ++c.missing_gyro;
  }
  if (p.has_accel) {
    for (std::size_t i = 0; i < 3; ++i) {
      n.hold_accel[i] = p.accel[i];
      saturated = saturated || at_full_scale(p.accel[i]);
    }
  } else {
    r.flags |= est::kMissingChannel;
    ++c.missing_accel;
  }
  r.gyro = {n.hold_gyro[0], n.hold_gyro[1], n.hold_gyro[2]};
  r.accel = {n.hold_accel[0], n.hold_accel[1], n.hold_accel[2]};
  if (p.fd && (p.fd_status.bits & (kNativeGyroSaturated | kNativeAccelSaturated)) != 0)
    saturated = true;
  if (saturated) {
    r.flags |= est::kSaturated;
    ++c.saturated;
  }

  // After a restart the counter says nothing about lost samples: flag, do not count.
  bool gap = false;
  if (n.restart_gap) {
    gap = true;
    n.restart_gap = false;
  } else if (n.emitted_any && p.index > n.last_emitted + 1) {
    gap = true;
    c.skipped += static_cast<std::uint64_t>(p.index - n.last_emitted - 1);
  }
  if (gap) {
    r.flags |= est::kCounterGap;
    ++c.counter_gaps;
  }

  std::int16_t temp = kNativeNoTemperature;
  if (p.fd)
    temp = p.fd_status.temp_centi_c;
  else if (n.have_status && p.t_rx - n.status_t_rx <= s_.status_timeout_s)
    temp = n.status.temp_centi_c;
  if (temp != kNativeNoTemperature) {
    r.has_temp = true;
    r.temp_c = temp / 100.0;
  }

  double rate = s_.rate_hz;
  if (rate <= 0.0 && n.have_status)
    rate = n.status.rate_hz;
  if (s_.time_source == NativeTimeSource::kSampleClock && rate > 0.0) {
    r.t_s = n.clock.time(p.index, p.t_rx, 1.0 / rate);
    c.time_resyncs = n.clock.resyncs();
  } else {
    r.t_s = p.t_rx;
  }

  n.last_emitted = p.index;
  n.emitted_any = true;
  ++c.samples;
  out.push_back(ns);
}

}  // namespace gaitd::proto
