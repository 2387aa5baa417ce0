// Instruction-count driver for the forward-dynamics derivatives (no timing: run it under callgrind).
//   derivatives_callgrind <aba|rnea>       the shipped derivatives.hpp
//   derivatives_callgrind_old <aba|rnea>   the previous version (old_derivatives.hpp, RETRO_OLD_DERIVATIVES)
// runs 2000 calls of aba_derivatives (or rnea_derivatives) over 64 fixed random states inside
// run_calls(), so that
//   valgrind --tool=callgrind --toggle-collect='*run_calls*' derivatives_callgrind aba
// counts those calls only. One version per executable: with both in one translation unit GCC reaches
// --param inline-unit-growth and the counts describe the inliner rather than the code. Prints a checksum
// so that the work is not optimised away.
#include <cstdio>
#include <cstring>
#include <memory>
#include <random>

#ifdef RETRO_OLD_DERIVATIVES
#include "old_derivatives.hpp"
#endif
#include "retro/model/derivatives.hpp"
#include "retro/model/panda.hpp"

namespace {
using namespace retro::model;
using M7 = retro::Mat<double, kJoints, kJoints>;
using JV = JointVec<double>;
constexpr int kStates = 64;
constexpr int kCalls = 2000;
JV qs[kStates], qds[kStates], xs[kStates];

#ifdef RETRO_OLD_DERIVATIVES
using old_impl::old_aba_derivatives;
using old_impl::old_rnea_derivatives;
#define ABA_DERIVATIVES old_aba_derivatives
#define RNEA_DERIVATIVES old_rnea_derivatives
#else
#define ABA_DERIVATIVES aba_derivatives
#define RNEA_DERIVATIVES rnea_derivatives
#endif

__attribute__((noinline)) double run_calls(const ArmModel<double>& m, ArmData<double>& d, bool aba_case) {
  M7 a, b, c;
  double s = 0;
  for (int n = 0; n < kCalls; ++n) {
    const int k = n % kStates;
    if (aba_case) {
      ABA_DERIVATIVES(m, d, qs[k], qds[k], xs[k], a, b, c);
      s += a(3, 2) + b(1, 5) + c(6, 6);
    } else {
      RNEA_DERIVATIVES(m, d, qs[k], qds[k], xs[k], a, b);
      s += a(3, 2) + b(1, 5);
    }
  }
  return s;
}
}  // namespace

int main(int argc, char** argv) {
  if (argc != 2) {
    std::fprintf(stderr, "usage: %s <aba|rnea>\n", argv[0]);
    return 2;
  }
  const auto m = make_panda<double>();
  auto d = std::make_unique<ArmData<double>>();
  std::mt19937_64 rng(42);
  for (int s = 0; s < kStates; ++s)
    for (int i = 0; i < kJoints; ++i) {
      qs[s](i) = std::uniform_real_distribution<double>(m.q_min(i), m.q_max(i))(rng);
      qds[s](i) = std::uniform_real_distribution<double>(-m.qd_max(i), m.qd_max(i))(rng);
      xs[s](i) = 0.3 * std::uniform_real_distribution<double>(-m.tau_max(i), m.tau_max(i))(rng);  // tau or qdd
    }
  const double r = run_calls(m, *d, std::strcmp(argv[1], "aba") == 0);
  std::printf("%.17g\n", r);
  return 0;
}
