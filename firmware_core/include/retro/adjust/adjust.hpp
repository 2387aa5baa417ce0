#pragma once
// The RETRO adjustment, all of it (docs/retro_math.md): belief-shift detection, the paper form, the
// first-order sensitivity form, committing an adjustment and re-timing the plan.
#include "retro/adjust/adjust_status.hpp"
#include "retro/adjust/adjustment.hpp"
#include "retro/adjust/belief_shift.hpp"
#include "retro/adjust/commit.hpp"
#include "retro/adjust/nominal.hpp"
#include "retro/adjust/paper_form.hpp"
#include "retro/adjust/retime.hpp"
#include "retro/adjust/sensitivity_form.hpp"
