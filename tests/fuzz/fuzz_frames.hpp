#pragma once
// The frame record the CAN fuzz targets read: [flags] [id: 2 bytes LE, 4 when flags has extended or
// error] [len] [min(len, 64) data bytes]. Identifier, flags and length are taken as they come (not
// masked), so frames no kernel would deliver (id > 0x7FF on a standard frame, len 9 classic, FD with
// RTR, ...) reach the code under test as well.
#include "fuzz_support.hpp"
#include "retro/hal/linux/can_frame.hpp"

namespace retro::fuzz {

inline hal::CanFrame read_frame(Reader& in) noexcept {
  hal::CanFrame f{};
  f.flags = in.u8();
  f.id = (f.flags & (hal::can_flag::extended | hal::can_flag::error)) ? in.u32() : in.u16();
  f.len = in.u8();
  in.bytes(f.data.data(), f.len < hal::kCanFdMaxData ? f.len : hal::kCanFdMaxData);
  return f;
}

// The inverse (for seed generation): appends the record of f to out[pos..), returns the new pos.
inline std::size_t write_frame(const hal::CanFrame& f, std::uint8_t* out, std::size_t pos) noexcept {
  out[pos++] = f.flags;
  const bool wide = (f.flags & (hal::can_flag::extended | hal::can_flag::error)) != 0;
  for (int i = 0; i < (wide ? 4 : 2); ++i) out[pos++] = static_cast<std::uint8_t>((f.id >> (8 * i)) & 0xFFu);
  out[pos++] = f.len;
  for (std::size_t i = 0; i < f.len && i < hal::kCanFdMaxData; ++i) out[pos++] = f.data[i];
  return pos;
}

}  // namespace retro::fuzz
