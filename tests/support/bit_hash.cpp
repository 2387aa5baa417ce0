#include "retro_test/bit_hash.hpp"

namespace retro::test {

void BitHash::add_bytes(const void* data, std::size_t size) noexcept {
  const auto* p = static_cast<const unsigned char*>(data);
  for (std::size_t i = 0; i < size; ++i) {
    state_ ^= p[i];
    state_ *= 0x100000001b3ull;  // FNV-1a 64 prime
  }
}

std::uint64_t hash_bytes(const void* data, std::size_t size) noexcept {
  BitHash h;
  h.add_bytes(data, size);
  return h.value();
}

}  // namespace retro::test
