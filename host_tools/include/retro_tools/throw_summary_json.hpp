#pragma once
// The JSON object of one throw's summary: the line `retro sim --json` prints and the dict the Python
// module returns, so both carry the same keys and values. Optional values (regret, control-cost
// difference) are null when absent; "can" is present only for a run over CAN.
#include <nlohmann/json.hpp>

#include "retro_tools/catch_sim.hpp"

namespace retro::tools {

[[nodiscard]] nlohmann::json throw_summary_json(const ThrowSummary& s);

}  // namespace retro::tools
