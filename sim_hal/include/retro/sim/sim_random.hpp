#pragma once
// The one seeded random generator of a simulation run. std::mt19937_64's output sequence is fixed by
// the C++ standard; the uniform and normal variates are derived here (not by std::*_distribution,
// whose algorithms are implementation-defined), so a seed gives the same bits with any standard library.
#include <cstdint>
#include <random>

namespace retro::sim {

class SimRandom {
 public:
  explicit SimRandom(std::uint64_t seed = 1) : engine_(seed), seed_(seed) {}
  void reseed(std::uint64_t seed) {
    engine_.seed(seed);
    seed_ = seed;
  }
  [[nodiscard]] std::uint64_t seed() const noexcept { return seed_; }
  [[nodiscard]] std::uint64_t next_u64() { return engine_(); }
  // Uniform in [0, 1) with 53 random bits.
  [[nodiscard]] double uniform();
  // Uniform in [lo, hi).
  [[nodiscard]] double uniform(double lo, double hi) { return lo + (hi - lo) * uniform(); }
  // Standard normal (Box-Muller, one variate per call: two uniforms consumed).
  [[nodiscard]] double normal();
  // True with probability p (one uniform consumed).
  [[nodiscard]] bool bernoulli(double p) { return uniform() < p; }

 private:
  std::mt19937_64 engine_;
  std::uint64_t seed_;
};

}  // namespace retro::sim
