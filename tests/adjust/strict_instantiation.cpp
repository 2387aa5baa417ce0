// Explicit instantiations of every retro::adjust template for double and float, compiled with the
// strict firmware warnings (-Wshadow -Wconversion -Wsign-conversion, see CMakeLists.txt): the header
// check compiles the headers but cannot see inside templates that nothing instantiates.
#include "retro/adjust/adjust.hpp"

namespace retro::adjust {

template ShiftReport<double> detect_shift<double, 100>(BeliefSpan<double, 100>, BeliefSpan<double, 100>, double,
                                                      std::array<double, detail::extent<101>>&) noexcept;
template ShiftReport<float> detect_shift<float, 50>(BeliefSpan<float, 50>, BeliefSpan<float, 50>, float,
                                                   std::array<float, detail::extent<51>>&) noexcept;

#define RETRO_ADJUST_INSTANTIATE(S, NX, NU, T)                                                                  \
  template AdjustStatus solve_desirability<S, NX, NU, T>(const Nominal<S, NX, NU, T>&, S,                     \
                                                         PaperWorkspace<S, NX, NU, T>&) noexcept;             \
  template AdjustStatus paper_adjust<S, NX, NU, T>(const Nominal<S, NX, NU, T>&, BeliefArg<S, T>,             \
                                                   BeliefArg<S, T>, const PaperSettings<S>&,                  \
                                                   PaperWorkspace<S, NX, NU, T>&, Adjustment<S, NX, NU, T>&) noexcept; \
  template AdjustStatus prepare_sensitivity<S, NX, NU, T>(const Nominal<S, NX, NU, T>&,                       \
                                                          SensitivityCache<S, NX, NU, T>&) noexcept;          \
  template AdjustStatus sensitivity_adjust<S, NX, NU, T>(                                                     \
      const Nominal<S, NX, NU, T>&, const SensitivityCache<S, NX, NU, T>&, BeliefArg<S, T>, BeliefArg<S, T>,  \
      SensitivityWorkspace<S, NX, NU, T>&, Adjustment<S, NX, NU, T>&) noexcept;                               \
  template AdjustStatus commit_adjustment<S, NX, NU, T>(Nominal<S, NX, NU, T>&, MutableBeliefArg<S, T>,       \
                                                        BeliefArg<S, T>, const Adjustment<S, NX, NU, T>&) noexcept; \
  template bool nominal_finite<S, NX, NU, T>(const Nominal<S, NX, NU, T>&) noexcept;                          \
  template RetimeReport<S> retime_plan<S, NX, NU, T>(const Nominal<S, NX, NU, T>&, S, S, RetimeMode,            \
                                                     const Vec<S, NX>&, Nominal<S, NX, NU, T>&) noexcept;

RETRO_ADJUST_INSTANTIATE(double, 13, 7, 100)
RETRO_ADJUST_INSTANTIATE(double, 14, 7, 100)
RETRO_ADJUST_INSTANTIATE(float, 13, 7, 50)

#undef RETRO_ADJUST_INSTANTIATE

}  // namespace retro::adjust
