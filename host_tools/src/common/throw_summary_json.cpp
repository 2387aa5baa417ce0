// The JSON form of a ThrowSummary (see retro_tools/throw_summary_json.hpp).
#include "retro_tools/throw_summary_json.hpp"

namespace retro::tools {

nlohmann::json throw_summary_json(const ThrowSummary& s) {
  nlohmann::json j;
  j["scenario"] = s.scenario;
  j["method"] = s.method;
  j["caught"] = s.caught;
  j["miss_distance_m"] = s.miss_distance_m;
  j["intercept_time_s"] = s.intercept_time_s;
  j["adjustments"] = s.adjustments;
  j["replans"] = s.replans;
  j["tick_us_median"] = s.tick_us_median;
  j["tick_us_max"] = s.tick_us_max;
  j["compute_ms_total"] = s.compute_ms_total;
  j["regret"] = s.regret ? nlohmann::json(*s.regret) : nlohmann::json(nullptr);
  j["control_cost_difference"] =
      s.control_cost_difference ? nlohmann::json(*s.control_cost_difference) : nlohmann::json(nullptr);
  j["cost"] = s.cost;
  j["control_cost"] = s.control_cost;
  j["relative_speed_mps"] = s.relative_speed_mps;
  j["controller_state"] = s.controller_state;
  j["status"] = s.status;
  j["peak_tcp_speed_mps"] = s.peak_tcp_speed_mps;
  j["peak_elbow_speed_mps"] = s.peak_elbow_speed_mps;
  j["peak_joint_velocity_fraction"] = s.peak_joint_velocity_fraction;
  j["peak_joint_torque_fraction"] = s.peak_joint_torque_fraction;
  j["peak_tracking_error_rad"] = s.peak_tracking_error_rad;
  j["peak_external_torque_nm"] = s.peak_external_torque_nm;
  if (s.can) {
    const auto& c = *s.can;
    j["can"] = {{"mode", c.mode},
                {"transport", c.transport},
                {"fd", c.fd},
                {"operation_enabled", c.operation_enabled},
                {"enabled_at_s", c.enabled_at_s},
                {"cycles", c.cycles},
                {"frames", c.frames},
                {"payload_bytes", c.payload_bytes},
                {"dropped", c.dropped},
                {"timeouts", c.timeouts},
                {"frames_per_cycle", c.frames_per_cycle},
                {"bus_load", c.bus_load},
                {"bus_load_worst", c.bus_load_worst},
                {"trips", c.trips},
                {"trip_reason", c.trip_reason},
                {"limited_commands", c.limited_commands},
                {"rejected_commands", c.rejected_commands},
                {"missed_syncs", c.missed_syncs},
                {"malformed_frames", c.malformed_frames}};
  }
  return j;
}

}  // namespace retro::tools
