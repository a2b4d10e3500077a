// Explicit byte-order helpers for wire formats: load and store fixed-width integers and IEEE
// 754 floats, little-endian (_le) or big-endian (_be), from and to byte spans. Codecs use
// these instead of casting structs over wire bytes, so the result does not depend on the
// host's byte order, alignment or padding.
//
// Precondition of every function: the span holds at least as many bytes as the value is wide
// (2, 4 or 8); only that many leading bytes are read or written. Checked by assert in debug
// builds. Use subspan() for an offset: load_u16_be(payload.subspan(3)).
//
// Signed values are two's complement; floats are IEEE 754 binary32 / binary64 (the bits are
// moved with std::bit_cast, so NaN payloads survive a round trip).
#pragma once

#include <bit>
#include <cassert>
#include <cstddef>
#include <cstdint>
#include <span>

namespace gaitd::proto {

namespace byte_order_detail {

template <std::size_t N>
constexpr std::uint64_t load_le(std::span<const std::uint8_t> b) {
  assert(b.size() >= N);
  std::uint64_t v = 0;
  for (std::size_t i = 0; i < N; ++i)
    v |= static_cast<std::uint64_t>(b[i]) << (8 * i);
  return v;
}

template <std::size_t N>
constexpr std::uint64_t load_be(std::span<const std::uint8_t> b) {
  assert(b.size() >= N);
  std::uint64_t v = 0;
  for (std::size_t i = 0; i < N; ++i)
    v = (v << 8) | b[i];
  return v;
}

template <std::size_t N>
constexpr void store_le(std::span<std::uint8_t> b, std::uint64_t v) {
  assert(b.size() >= N);
  for (std::size_t i = 0; i < N; ++i)
    b[i] = static_cast<std::uint8_t>(v >> (8 * i));
}

template <std::size_t N>
constexpr void store_be(std::span<std::uint8_t> b, std::uint64_t v) {
  assert(b.size() >= N);
  for (std::size_t i = 0; i < N; ++i)
    b[i] = static_cast<std::uint8_t>(v >> (8 * (N - 1 - i)));
}

}  // namespace byte_order_detail

// ---- little-endian ----------------------------------------------------------------------

constexpr std::uint16_t load_u16_le(std::span<const std::uint8_t> b) {
  return static_cast<std::uint16_t>(byte_order_detail::load_le<2>(b));
}
constexpr std::uint32_t load_u32_le(std::span<const std::uint8_t> b) {
  return static_cast<std::uint32_t>(byte_order_detail::load_le<4>(b));
}
constexpr std::uint64_t load_u64_le(std::span<const std::uint8_t> b) {
  return byte_order_detail::load_le<8>(b);
}
constexpr std::int16_t load_i16_le(std::span<const std::uint8_t> b) {
  return static_cast<std::int16_t>(load_u16_le(b));
}
constexpr std::int32_t load_i32_le(std::span<const std::uint8_t> b) {
  return static_cast<std::int32_t>(load_u32_le(b));
}
constexpr std::int64_t load_i64_le(std::span<const std::uint8_t> b) {
  return static_cast<std::int64_t>(load_u64_le(b));
}
constexpr float load_f32_le(std::span<const std::uint8_t> b) {
  return std::bit_cast<float>(load_u32_le(b));
}
constexpr double load_f64_le(std::span<const std::uint8_t> b) {
  return std::bit_cast<double>(load_u64_le(b));
}

constexpr void store_u16_le(std::span<std::uint8_t> b, std::uint16_t v) {
  byte_order_detail::store_le<2>(b, v);
}
constexpr void store_u32_le(std::span<std::uint8_t> b, std::uint32_t v) {
  byte_order_detail::store_le<4>(b, v);
}
constexpr void store_u64_le(std::span<std::uint8_t> b, std::uint64_t v) {
  byte_order_detail::store_le<8>(b, v);
}
constexpr void store_i16_le(std::span<std::uint8_t> b, std::int16_t v) {
  store_u16_le(b, static_cast<std::uint16_t>(v));
}
constexpr void store_i32_le(std::span<std::uint8_t> b, std::int32_t v) {
  store_u32_le(b, static_cast<std::uint32_t>(v));
}
constexpr void store_i64_le(std::span<std::uint8_t> b, std::int64_t v) {
  store_u64_le(b, static_cast<std::uint64_t>(v));
}
constexpr void store_f32_le(std::span<std::uint8_t> b, float v) {
  store_u32_le(b, std::bit_cast<std::uint32_t>(v));
}
constexpr void store_f64_le(std::span<std::uint8_t> b, double v) {
  store_u64_le(b, std::bit_cast<std::uint64_t>(v));
}

// ---- big-endian (network order) ---------------------------------------------------------

constexpr std::uint16_t load_u16_be(std::span<const std::uint8_t> b) {
  return static_cast<std::uint16_t>(byte_order_detail::load_be<2>(b));
}
constexpr std::uint32_t load_u32_be(std::span<const std::uint8_t> b) {
  return static_cast<std::uint32_t>(byte_order_detail::load_be<4>(b));
}
constexpr std::uint64_t load_u64_be(std::span<const std::uint8_t> b) {
  return byte_order_detail::load_be<8>(b);
}
constexpr std::int16_t load_i16_be(std::span<const std::uint8_t> b) {
  return static_cast<std::int16_t>(load_u16_be(b));
}
constexpr std::int32_t load_i32_be(std::span<const std::uint8_t> b) {
  return static_cast<std::int32_t>(load_u32_be(b));
}
constexpr std::int64_t load_i64_be(std::span<const std::uint8_t> b) {
  return static_cast<std::int64_t>(load_u64_be(b));
}
constexpr float load_f32_be(std::span<const std::uint8_t> b) {
  return std::bit_cast<float>(load_u32_be(b));
}
constexpr double load_f64_be(std::span<const std::uint8_t> b) {
  return std::bit_cast<double>(load_u64_be(b));
}

constexpr void store_u16_be(std::span<std::uint8_t> b, std::uint16_t v) {
  byte_order_detail::store_be<2>(b, v);
}
constexpr void store_u32_be(std::span<std::uint8_t> b, std::uint32_t v) {
  byte_order_detail::store_be<4>(b, v);
}
constexpr void store_u64_be(std::span<std::uint8_t> b, std::uint64_t v) {
  byte_order_detail::store_be<8>(b, v);
}
constexpr void store_i16_be(std::span<std::uint8_t> b, std::int16_t v) {
  store_u16_be(b, static_cast<std::uint16_t>(v));
}
constexpr void store_i32_be(std::span<std::uint8_t> b, std::int32_t v) {
  store_u32_be(b, static_cast<std::uint32_t>(v));
}
constexpr void store_i64_be(std::span<std::uint8_t> b, std::int64_t v) {
  store_u64_be(b, static_cast<std::uint64_t>(v));
}
constexpr void store_f32_be(std::span<std::uint8_t> b, float v) {
  store_u32_be(b, std::bit_cast<std::uint32_t>(v));
}
constexpr void store_f64_be(std::span<std::uint8_t> b, double v) {
  store_u64_be(b, std::bit_cast<std::uint64_t>(v));
}

}  // namespace gaitd::proto
