// Xsens Xbus framing and MTData2 (proto/xbus.md).
#include "gaitd/proto/xbus.hpp"

#include <algorithm>
#include <cmath>
#include <cstring>
#include <sstream>
#include <stdexcept>

#include "gaitd/proto/byte_order.hpp"

namespace gaitd::proto {
namespace {

constexpr double kTwo20 = 1048576.0;     // 2^20
constexpr double kTwo32 = 4294967296.0;  // 2^32

// v · scale rounded to the nearest integer, clamped to [lo, hi]; NaN gives 0.
std::int64_t to_fixed(double v, double scale, double lo, double hi) {
  double x = v * scale;
  if (std::isnan(x))
    return 0;
  x = std::clamp(x, lo, hi);
  return std::llround(x);
}

std::uint16_t real_id(std::uint16_t base, XbusNumberFormat f) {
  return static_cast<std::uint16_t>(base | static_cast<std::uint16_t>(f));
}

void append_real_item(std::vector<std::uint8_t>& payload, std::uint16_t base, XbusNumberFormat f,
                      std::span<const double> values) {
  std::array<std::uint8_t, 3 * 8> data{};
  const std::size_t n = xbus_value_size(f);
  for (std::size_t i = 0; i < values.size(); ++i)
    store_xbus_value(std::span<std::uint8_t>(data).subspan(i * n), f, values[i]);
  append_mtdata2_item(payload, real_id(base, f),
                      std::span<const std::uint8_t>(data).first(values.size() * n));
}

std::string join_lines(const std::ostringstream& o) {
  std::string s = o.str();
  if (!s.empty() && s.back() == '\n')
    s.pop_back();
  return s;
}

}  // namespace

std::size_t xbus_value_size(XbusNumberFormat f) {
  switch (f) {
    case XbusNumberFormat::kFloat32:
    case XbusNumberFormat::kFixed1220:
      return 4;
    case XbusNumberFormat::kFixed1632:
      return 6;
    case XbusNumberFormat::kFloat64:
      return 8;
  }
  return 4;  // not reached: the enum has two bits
}

void store_xbus_value(std::span<std::uint8_t> out, XbusNumberFormat f, double v) {
  switch (f) {
    case XbusNumberFormat::kFloat32:
      store_f32_be(out, static_cast<float>(v));
      return;
    case XbusNumberFormat::kFixed1220:
      store_i32_be(out,
                   static_cast<std::int32_t>(to_fixed(v, kTwo20, -2147483648.0, 2147483647.0)));
      return;
    case XbusNumberFormat::kFixed1632: {
      // A 48-bit two's complement number of 2^-32 steps: its low 32 bits (the fraction) come
      // first, then its high 16 bits (the signed integer part).
      const std::int64_t q = to_fixed(v, kTwo32, -140737488355328.0, 140737488355327.0);
      store_u32_be(out, static_cast<std::uint32_t>(static_cast<std::uint64_t>(q) & 0xFFFFFFFFu));
      store_i16_be(out.subspan(4), static_cast<std::int16_t>(q >> 32));
      return;
    }
    case XbusNumberFormat::kFloat64:
      store_f64_be(out, v);
      return;
  }
}

double load_xbus_value(std::span<const std::uint8_t> in, XbusNumberFormat f) {
  switch (f) {
    case XbusNumberFormat::kFloat32:
      return static_cast<double>(load_f32_be(in));
    case XbusNumberFormat::kFixed1220:
      return static_cast<double>(load_i32_be(in)) / kTwo20;
    case XbusNumberFormat::kFixed1632: {
      const std::uint32_t fraction = load_u32_be(in);
      const std::int16_t integer = load_i16_be(in.subspan(4));
      const std::int64_t q = static_cast<std::int64_t>(integer) * 4294967296LL + fraction;
      return static_cast<double>(q) / kTwo32;  // |q| < 2^48: exact in a double
    }
    case XbusNumberFormat::kFloat64:
      return load_f64_be(in);
  }
  return 0.0;  // not reached
}

std::vector<std::uint8_t> encode_xbus(std::uint8_t mid, std::span<const std::uint8_t> data,
                                      std::uint8_t bus_id) {
  if (data.size() > kXbusMaxDataLength)
    return {};
  const bool extended = data.size() > kXbusMaxShortDataLength;
  std::vector<std::uint8_t> msg;
  msg.reserve(data.size() + (extended ? 7 : 5));
  msg.push_back(kXbusPreamble);
  msg.push_back(bus_id);
  msg.push_back(mid);
  if (extended) {
    msg.push_back(kXbusExtendedLength);
    msg.push_back(static_cast<std::uint8_t>(data.size() >> 8));
    msg.push_back(static_cast<std::uint8_t>(data.size() & 0xFFu));
  } else {
    msg.push_back(static_cast<std::uint8_t>(data.size()));
  }
  msg.insert(msg.end(), data.begin(), data.end());
  unsigned sum = 0;
  for (std::size_t i = 1; i < msg.size(); ++i)
    sum += msg[i];
  msg.push_back(static_cast<std::uint8_t>(0x100u - (sum & 0xFFu)));
  return msg;
}

bool append_mtdata2_item(std::vector<std::uint8_t>& payload, std::uint16_t data_id,
                         std::span<const std::uint8_t> data) {
  if (data.size() > 255)
    return false;
  payload.push_back(static_cast<std::uint8_t>(data_id >> 8));
  payload.push_back(static_cast<std::uint8_t>(data_id & 0xFFu));
  payload.push_back(static_cast<std::uint8_t>(data.size()));
  payload.insert(payload.end(), data.begin(), data.end());
  return true;
}

std::vector<std::uint8_t> mtdata2_payload(const MtData2Sample& s, XbusNumberFormat f) {
  std::vector<std::uint8_t> p;
  std::array<std::uint8_t, 4> word{};
  if (s.has_temp) {
    const double t[1] = {s.temp_c};
    append_real_item(p, kXdiTemperature, f, t);
  }
  if (s.has_packet_counter) {
    store_u16_be(word, s.packet_counter);
    append_mtdata2_item(p, kXdiPacketCounter, std::span<const std::uint8_t>(word).first(2));
  }
  if (s.has_sample_time_fine) {
    store_u32_be(word, s.sample_time_fine);
    append_mtdata2_item(p, kXdiSampleTimeFine, word);
  }
  if (s.has_accel) {
    const double a[3] = {s.accel_mps2.x(), s.accel_mps2.y(), s.accel_mps2.z()};
    append_real_item(p, kXdiAcceleration, f, a);
  }
  if (s.has_gyro) {
    const double g[3] = {s.gyro_rad_s.x(), s.gyro_rad_s.y(), s.gyro_rad_s.z()};
    append_real_item(p, kXdiRateOfTurn, f, g);
  }
  if (s.has_status) {
    store_u32_be(word, s.status_word);
    append_mtdata2_item(p, kXdiStatusWord, word);
  }
  return p;
}

std::vector<std::uint8_t> encode_mtdata2(const MtData2Sample& s, XbusNumberFormat f) {
  return encode_xbus(kXbusMidMtData2, mtdata2_payload(s, f));
}

std::string XbusDecoderSettings::validate() const {
  std::ostringstream o;
  if (!(std::isfinite(packet_rate_hz) && packet_rate_hz >= 0.0))
    o << "Xbus packet rate must be >= 0 Hz (0 = not configured)\n";
  return join_lines(o);
}

// ---- decoder ----------------------------------------------------------------------------

XbusDecoder::XbusDecoder(const XbusDecoderSettings& settings) : settings_(settings) {
  const std::string err = settings_.validate();
  if (!err.empty())
    throw std::invalid_argument("XbusDecoderSettings: " + err);
}

std::size_t XbusDecoder::feed(std::span<const std::uint8_t> bytes,
                              std::vector<est::RawSample>& out) {
  const std::size_t before = out.size();
  feed(bytes, [&out](const est::RawSample& s) { out.push_back(s); });
  return out.size() - before;
}

void XbusDecoder::reset() {
  counters_.bytes_skipped += n_;
  n_ = 0;
}

void XbusDecoder::feed_impl(std::span<const std::uint8_t> bytes, void* ctx, Sink sink) {
  counters_.bytes_in += bytes.size();
  while (!bytes.empty()) {
    // parse() always leaves fewer than buf_.size() bytes (an incomplete message), so k > 0.
    const std::size_t k = std::min(bytes.size(), buf_.size() - n_);
    std::memcpy(buf_.data() + n_, bytes.data(), k);
    n_ += k;
    bytes = bytes.subspan(k);
    parse(ctx, sink);
  }
}

void XbusDecoder::parse(void* ctx, Sink sink) {
  std::size_t p = 0;  // start of the candidate message
  const auto skip = [&](std::size_t k) {
    p += k;
    counters_.bytes_skipped += k;
  };
  while (p < n_) {
    const std::size_t avail = n_ - p;
    if (buf_[p] != kXbusPreamble) {
      const void* hit =
          avail > 1 ? std::memchr(buf_.data() + p + 1, kXbusPreamble, avail - 1) : nullptr;
      const std::size_t next =
          hit != nullptr
              ? static_cast<std::size_t>(static_cast<const std::uint8_t*>(hit) - buf_.data())
              : n_;
      skip(next - p);
      continue;
    }
    if (avail < 2)
      break;
    if (!settings_.accept_any_bus_id && buf_[p + 1] != kXbusBusIdMaster) {
      skip(1);
      continue;
    }
    if (avail < 4)
      break;
    const std::uint8_t mid = buf_[p + 2];
    std::size_t length = buf_[p + 3];
    std::size_t header = 4;
    if (length == kXbusExtendedLength) {
      if (avail < 6)
        break;
      length = load_u16_be(std::span<const std::uint8_t>(buf_).subspan(p + 4));
      header = 6;
      if (length > kXbusMaxDataLength) {
        ++counters_.length_errors;
        skip(1);
        continue;
      }
    }
    const std::size_t total = header + length + 1;
    if (avail < total)
      break;  // wait for the rest (total <= buf_.size(), so it fits)
    unsigned sum = 0;
    for (std::size_t i = p + 1; i < p + total; ++i)
      sum += buf_[i];
    if ((sum & 0xFFu) != 0) {
      ++counters_.checksum_errors;
      skip(1);
      continue;
    }
    if (!accept_message(mid, std::span<const std::uint8_t>(buf_.data() + p + header, length), ctx,
                        sink)) {
      skip(1);
      continue;
    }
    p += total;
  }
  if (p > 0) {
    std::memmove(buf_.data(), buf_.data() + p, n_ - p);
    n_ -= p;
  }
}

bool XbusDecoder::accept_message(std::uint8_t mid, std::span<const std::uint8_t> data, void* ctx,
                                 Sink sink) {
  if (mid != kXbusMidMtData2) {
    ++counters_.messages_ok;
    ++counters_.unknown_mids;
    return true;
  }
  return decode_mtdata2(data, ctx, sink);
}

bool XbusDecoder::decode_mtdata2(std::span<const std::uint8_t> data, void* ctx, Sink sink) {
  // First pass: the items must fill the data exactly. If not, this is not a real message
  // (a false preamble whose checksum matched by chance, 1 in 256): reject it.
  for (std::size_t pos = 0; pos < data.size();) {
    if (data.size() - pos < 3 || data[pos + 2] > data.size() - pos - 3) {
      ++counters_.length_errors;
      return false;
    }
    pos += 3 + data[pos + 2];
  }
  ++counters_.messages_ok;

  bool has_gyro = false, has_accel = false, has_temp = false;
  bool has_counter = false, has_stf = false, has_status = false;
  Eigen::Vector3d gyro{0, 0, 0}, accel{0, 0, 0};
  double temp_c = 0.0;
  std::uint16_t counter = 0;
  std::uint32_t stf = 0, status = 0;

  for (std::size_t pos = 0; pos < data.size();) {
    const std::uint16_t id = load_u16_be(data.subspan(pos));
    const std::size_t size = data[pos + 2];
    const std::span<const std::uint8_t> item = data.subspan(pos + 3, size);
    pos += 3 + size;

    const auto base = static_cast<std::uint16_t>(id & 0xFFF0u);
    const auto fmt = static_cast<XbusNumberFormat>(id & kXdiFormatMask);
    const std::size_t n = xbus_value_size(fmt);
    if (base == kXdiRateOfTurn || base == kXdiAcceleration) {
      if (size != 3 * n) {
        ++counters_.length_errors;
        continue;
      }
      Eigen::Vector3d& v = base == kXdiRateOfTurn ? gyro : accel;
      for (int i = 0; i < 3; ++i)
        v[i] = load_xbus_value(item.subspan(static_cast<std::size_t>(i) * n), fmt);
      (base == kXdiRateOfTurn ? has_gyro : has_accel) = true;
    } else if (base == kXdiTemperature) {
      if (size != n) {
        ++counters_.length_errors;
        continue;
      }
      temp_c = load_xbus_value(item, fmt);
      has_temp = true;
    } else if (id == kXdiPacketCounter) {
      if (size != 2) {
        ++counters_.length_errors;
        continue;
      }
      counter = load_u16_be(item);
      has_counter = true;
    } else if (id == kXdiSampleTimeFine || id == kXdiStatusWord) {
      if (size != 4) {
        ++counters_.length_errors;
        continue;
      }
      (id == kXdiSampleTimeFine ? stf : status) = load_u32_be(item);
      (id == kXdiSampleTimeFine ? has_stf : has_status) = true;
    } else {
      ++counters_.unknown_items;
    }
  }

  // Continuity, over every MTData2 message that carries the item.
  bool gap = false;
  if (has_counter) {
    if (have_counter_) {
      gap = counter != static_cast<std::uint16_t>(prev_counter_ + 1u);
      counter_ext_ +=
          static_cast<std::int16_t>(static_cast<std::uint16_t>(counter - prev_counter_));
    } else {
      counter_ext_ = counter;
    }
    have_counter_ = true;
    prev_counter_ = counter;
    if (gap)
      ++counters_.counter_gaps;
  }
  if (has_stf) {
    if (have_stf_)
      stf_ext_ += static_cast<std::int32_t>(stf - prev_stf_);
    else
      stf_ext_ = stf;
    have_stf_ = true;
    prev_stf_ = stf;
  }

  if (!has_gyro || !has_accel)
    ++counters_.missing_channel;
  if (!has_gyro && !has_accel) {
    pending_gap_ = pending_gap_ || gap;  // the next sample follows the gap
    return true;
  }

  est::RawSample& s = sample_;
  s = est::RawSample{};
  s.gyro = gyro;
  s.accel = accel;
  if (!has_gyro || !has_accel)
    s.flags |= est::kMissingChannel;
  if (has_temp) {
    s.has_temp = true;
    s.temp_c = temp_c;
  }
  if (has_counter) {
    s.has_counter = true;
    s.counter = counter;
  }
  if (gap || pending_gap_)
    s.flags |= est::kCounterGap;
  pending_gap_ = false;
  if (has_stf) {
    s.t_s = static_cast<double>(stf_ext_) / kXbusSampleTimeFineHz;
  } else if (has_counter && settings_.packet_rate_hz > 0.0) {
    s.t_s = static_cast<double>(counter_ext_) / settings_.packet_rate_hz;
  } else {
    ++counters_.no_time;
  }
  if (has_status && (status & (kXbusStatusClipAcc | kXbusStatusClipGyr)) != 0) {
    s.flags |= est::kSaturated;
    ++counters_.saturated;
  }
  ++counters_.samples;
  sink(ctx, s);
  return true;
}

}  // namespace gaitd::proto
