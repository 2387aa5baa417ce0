#pragma once
// The UDP ball-observation packet (version 1), 48 bytes, little-endian:
//   offset size field
//        0    4 magic      0x4C414252 ("RBAL" in memory order R B A L)
//        4    1 version    1
//        5    1 flags      bit 0: valid (the camera saw the ball); other bits 0
//        6    2 reserved   0
//        8    4 sequence   u32, +1 per camera frame (wraps)
//       12    8 stamp_ns   i64, exposure time on the receiver's CLOCK_MONOTONIC (same host or PTP-synced)
//       20   24 x, y, z    IEEE-754 binary64, ball centre in the robot base frame, m
//       44    4 crc32      CRC-32 (IEEE 802.3, reflected, poly 0xEDB88320, as zlib) of bytes 0..43
// Pure functions; no allocation.
#include <array>
#include <cstddef>
#include <cstdint>
#include <cstring>

namespace retro::hal {

inline constexpr std::size_t kBallPacketSize = 48;
inline constexpr std::uint32_t kBallPacketMagic = 0x4C414252u;
inline constexpr std::uint8_t kBallPacketVersion = 1;

[[nodiscard]] constexpr std::uint32_t crc32_ieee(const std::uint8_t* p, std::size_t n) noexcept {
  std::uint32_t c = 0xFFFFFFFFu;
  for (std::size_t i = 0; i < n; ++i) {
    c ^= p[i];
    for (int k = 0; k < 8; ++k) c = (c >> 1) ^ (0xEDB88320u & (0u - (c & 1u)));
  }
  return ~c;
}

struct BallPacket {
  std::uint32_t sequence = 0;
  std::int64_t stamp_ns = 0;
  double x = 0, y = 0, z = 0;
  bool valid = false;
};

inline void encode_ball_packet(const BallPacket& b, std::uint8_t (&out)[kBallPacketSize]) noexcept {
  std::memset(out, 0, kBallPacketSize);
  const std::uint32_t magic = kBallPacketMagic;
  std::memcpy(out + 0, &magic, 4);
  out[4] = kBallPacketVersion;
  out[5] = b.valid ? 1 : 0;
  std::memcpy(out + 8, &b.sequence, 4);
  std::memcpy(out + 12, &b.stamp_ns, 8);
  std::memcpy(out + 20, &b.x, 8);
  std::memcpy(out + 28, &b.y, 8);
  std::memcpy(out + 36, &b.z, 8);
  const std::uint32_t crc = crc32_ieee(out, 44);
  std::memcpy(out + 44, &crc, 4);
}

enum class BallPacketStatus : std::uint8_t { ok = 0, short_packet, long_packet, bad_magic, bad_version, bad_checksum, bad_flags };
[[nodiscard]] constexpr const char* to_string(BallPacketStatus s) noexcept {
  switch (s) {
    case BallPacketStatus::ok: return "ok";
    case BallPacketStatus::short_packet: return "short_packet";
    case BallPacketStatus::long_packet: return "long_packet";
    case BallPacketStatus::bad_magic: return "bad_magic";
    case BallPacketStatus::bad_version: return "bad_version";
    case BallPacketStatus::bad_checksum: return "bad_checksum";
    case BallPacketStatus::bad_flags: return "bad_flags";
  }
  return "unknown";
}

// Structural decoding (range and freshness are the receiver's checks). `out` untouched on failure.
inline BallPacketStatus decode_ball_packet(const std::uint8_t* p, std::size_t n, BallPacket& out) noexcept {
  if (n < kBallPacketSize) return BallPacketStatus::short_packet;
  if (n > kBallPacketSize) return BallPacketStatus::long_packet;
  std::uint32_t magic = 0, crc = 0;
  std::memcpy(&magic, p, 4);
  if (magic != kBallPacketMagic) return BallPacketStatus::bad_magic;
  if (p[4] != kBallPacketVersion) return BallPacketStatus::bad_version;
  std::memcpy(&crc, p + 44, 4);
  if (crc != crc32_ieee(p, 44)) return BallPacketStatus::bad_checksum;
  if ((p[5] & ~1u) != 0 || p[6] != 0 || p[7] != 0) return BallPacketStatus::bad_flags;
  BallPacket b{};
  b.valid = (p[5] & 1u) != 0;
  std::memcpy(&b.sequence, p + 8, 4);
  std::memcpy(&b.stamp_ns, p + 12, 8);
  std::memcpy(&b.x, p + 20, 8);
  std::memcpy(&b.y, p + 28, 8);
  std::memcpy(&b.z, p + 36, 8);
  out = b;
  return BallPacketStatus::ok;
}

}  // namespace retro::hal
