#pragma once
// Array extents from the int dimensions of the module (T, T + 1) without sign-conversion warnings.
#include <cstddef>

namespace retro::adjust::detail {

template <int N>
inline constexpr std::size_t extent = static_cast<std::size_t>(N);

}  // namespace retro::adjust::detail
