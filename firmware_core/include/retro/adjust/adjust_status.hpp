#pragma once
// Status codes of the RETRO adjustment (retro::adjust). Every public function of the module returns one.
#include <cstdint>

namespace retro::adjust {

enum class AdjustStatus : std::uint8_t {
  ok = 0,
  invalid_input,                // a NaN/inf in the nominal, the beliefs or a time argument
  invalid_settings,             // eta <= 0, threshold < 0, step_scale not finite, p_min outside (0, 1]
  covariance_not_positive,      // a prior or posterior covariance is not symmetric positive definite
  desirability_diverged,        // the first-exit equation has no positive solution (e^{dL/eta} too small
                                // against the passive self-transition); raise eta
  control_metric_not_positive,  // R_t (or Q_uu) is not positive definite: no inverse for the control law
  not_prepared,                 // the sensitivity cache does not belong to this nominal (call prepare)
  aliasing,                     // input and output objects are the same where they must differ
  adjustment_not_ok,            // commit() was given an adjustment whose status is not ok
  ddp_regularised,              // (warning, nominal_from_ddp) the DDP gains carry a regularisation
                                // mu > 1e-6: the Nominal is filled and usable, the sensitivity is inexact
};

[[nodiscard]] constexpr const char* to_string(AdjustStatus s) noexcept {
  switch (s) {
    case AdjustStatus::ok: return "ok";
    case AdjustStatus::invalid_input: return "invalid_input";
    case AdjustStatus::invalid_settings: return "invalid_settings";
    case AdjustStatus::covariance_not_positive: return "covariance_not_positive";
    case AdjustStatus::desirability_diverged: return "desirability_diverged";
    case AdjustStatus::control_metric_not_positive: return "control_metric_not_positive";
    case AdjustStatus::not_prepared: return "not_prepared";
    case AdjustStatus::aliasing: return "aliasing";
    case AdjustStatus::adjustment_not_ok: return "adjustment_not_ok";
    case AdjustStatus::ddp_regularised: return "ddp_regularised";
  }
  return "unknown";
}

}  // namespace retro::adjust
