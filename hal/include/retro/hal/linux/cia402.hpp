#pragma once
// CiA 402 (IEC 61800-7-201) drive profile: object indices, statusword decoding, controlword commands,
// the master-side command choice per axis, and the drive-side power state machine (used by the
// simulated drives). Pure functions; no allocation.
#include <cstdint>

namespace retro::hal::cia402 {

namespace object {
inline constexpr std::uint16_t controlword = 0x6040;          // u16
inline constexpr std::uint16_t statusword = 0x6041;           // u16
inline constexpr std::uint16_t quick_stop_option = 0x605A;    // i16
inline constexpr std::uint16_t modes_of_operation = 0x6060;   // i8
inline constexpr std::uint16_t modes_display = 0x6061;        // i8
inline constexpr std::uint16_t position_actual = 0x6064;      // i32, increments
inline constexpr std::uint16_t velocity_actual = 0x606C;      // i32, increments/s
inline constexpr std::uint16_t target_torque = 0x6071;        // i16, per mille of rated torque
inline constexpr std::uint16_t rated_torque = 0x6076;         // u32, mN m
inline constexpr std::uint16_t torque_actual = 0x6077;        // i16, per mille of rated torque
inline constexpr std::uint16_t target_position = 0x607A;      // i32, increments
inline constexpr std::uint16_t target_velocity = 0x60FF;      // i32, increments/s
inline constexpr std::uint16_t supported_modes = 0x6502;      // u32
inline constexpr std::uint16_t error_code = 0x603F;           // u16
}  // namespace object
namespace object301 {
inline constexpr std::uint16_t device_type = 0x1000;
inline constexpr std::uint16_t error_register = 0x1001;
inline constexpr std::uint16_t device_name = 0x1008;          // visible string (segmented upload)
inline constexpr std::uint16_t heartbeat_producer = 0x1017;   // u16, ms
inline constexpr std::uint16_t identity = 0x1018;
inline constexpr std::uint16_t rpdo_comm = 0x1400;            // + k: sub1 COB-ID (u32), sub2 transmission type (u8)
inline constexpr std::uint16_t rpdo_map = 0x1600;             // + k: sub0 count, sub1..8 mapping words
inline constexpr std::uint16_t tpdo_comm = 0x1800;
inline constexpr std::uint16_t tpdo_map = 0x1A00;
inline constexpr std::uint32_t cob_id_invalid = 0x80000000u;  // bit 31 of a PDO COB-ID entry
}  // namespace object301

enum class OperationMode : std::int8_t {
  none = 0,
  cyclic_sync_position = 8,
  cyclic_sync_velocity = 9,
  cyclic_sync_torque = 10,
};

enum class PowerState : std::uint8_t {
  not_ready_to_switch_on = 0,
  switch_on_disabled,
  ready_to_switch_on,
  switched_on,
  operation_enabled,
  quick_stop_active,
  fault_reaction_active,
  fault,
};
[[nodiscard]] constexpr const char* to_string(PowerState s) noexcept {
  switch (s) {
    case PowerState::not_ready_to_switch_on: return "not_ready_to_switch_on";
    case PowerState::switch_on_disabled: return "switch_on_disabled";
    case PowerState::ready_to_switch_on: return "ready_to_switch_on";
    case PowerState::switched_on: return "switched_on";
    case PowerState::operation_enabled: return "operation_enabled";
    case PowerState::quick_stop_active: return "quick_stop_active";
    case PowerState::fault_reaction_active: return "fault_reaction_active";
    case PowerState::fault: return "fault";
  }
  return "unknown";
}

namespace sw {  // statusword bits
inline constexpr std::uint16_t ready_to_switch_on = 1u << 0;
inline constexpr std::uint16_t switched_on = 1u << 1;
inline constexpr std::uint16_t operation_enabled = 1u << 2;
inline constexpr std::uint16_t fault = 1u << 3;
inline constexpr std::uint16_t voltage_enabled = 1u << 4;
inline constexpr std::uint16_t quick_stop = 1u << 5;  // 0 = quick stop active
inline constexpr std::uint16_t switch_on_disabled = 1u << 6;
inline constexpr std::uint16_t warning = 1u << 7;
inline constexpr std::uint16_t remote = 1u << 9;
inline constexpr std::uint16_t target_reached = 1u << 10;
inline constexpr std::uint16_t internal_limit = 1u << 11;
inline constexpr std::uint16_t following_error = 1u << 13;  // CSP
}  // namespace sw
namespace cw {  // controlword bits and the commands of CiA 402 table 37
inline constexpr std::uint16_t switch_on = 1u << 0;
inline constexpr std::uint16_t enable_voltage = 1u << 1;
inline constexpr std::uint16_t quick_stop_bit = 1u << 2;  // 0 = quick stop
inline constexpr std::uint16_t enable_operation_bit = 1u << 3;
inline constexpr std::uint16_t fault_reset_bit = 1u << 7;
inline constexpr std::uint16_t halt = 1u << 8;
inline constexpr std::uint16_t shutdown = 0x0006;
inline constexpr std::uint16_t switch_on_cmd = 0x0007;
inline constexpr std::uint16_t disable_voltage = 0x0000;
inline constexpr std::uint16_t quick_stop = 0x0002;
inline constexpr std::uint16_t disable_operation = 0x0007;
inline constexpr std::uint16_t enable_operation = 0x000F;
inline constexpr std::uint16_t fault_reset = 0x0080;
}  // namespace cw

// Statusword -> power state (CiA 402 table 30). Every 16-bit value maps to some state; values that
// match no row (e.g. 0x0001) decode as not_ready_to_switch_on, which no command leaves but waiting.
[[nodiscard]] constexpr PowerState decode_statusword(std::uint16_t s) noexcept {
  if ((s & 0x4F) == 0x00) return PowerState::not_ready_to_switch_on;
  if ((s & 0x4F) == 0x40) return PowerState::switch_on_disabled;
  if ((s & 0x6F) == 0x21) return PowerState::ready_to_switch_on;
  if ((s & 0x6F) == 0x23) return PowerState::switched_on;
  if ((s & 0x6F) == 0x27) return PowerState::operation_enabled;
  if ((s & 0x6F) == 0x07) return PowerState::quick_stop_active;
  if ((s & 0x4F) == 0x0F) return PowerState::fault_reaction_active;
  if ((s & 0x4F) == 0x08) return PowerState::fault;
  return PowerState::not_ready_to_switch_on;
}

// The state bits a drive reports (bits 0..6; voltage_enabled set while powered).
[[nodiscard]] constexpr std::uint16_t encode_statusword(PowerState s) noexcept {
  switch (s) {
    case PowerState::not_ready_to_switch_on: return 0x0000;
    case PowerState::switch_on_disabled: return 0x0040;
    case PowerState::ready_to_switch_on: return 0x0031;
    case PowerState::switched_on: return 0x0033;
    case PowerState::operation_enabled: return 0x0037;
    case PowerState::quick_stop_active: return 0x0017;
    case PowerState::fault_reaction_active: return 0x001F;
    case PowerState::fault: return 0x0018;
  }
  return 0x0000;
}

// Device control commands decoded from a controlword (table 37 masks).
enum class Command : std::uint8_t { none = 0, shutdown, switch_on, enable_operation, disable_voltage, quick_stop, disable_operation };
[[nodiscard]] constexpr Command decode_controlword(std::uint16_t c) noexcept {
  if (c & cw::fault_reset_bit) return Command::none;  // fault reset handled by edge detection
  if ((c & 0x02) == 0x00) return Command::disable_voltage;
  if ((c & 0x06) == 0x02) return Command::quick_stop;
  if ((c & 0x07) == 0x06) return Command::shutdown;
  if ((c & 0x0F) == 0x07) return Command::switch_on;  // == disable_operation in operation_enabled
  if ((c & 0x0F) == 0x0F) return Command::enable_operation;
  return Command::none;
}

// What the master wants from one axis.
enum class Target : std::uint8_t { disabled = 0, operation_enabled, quick_stop };

// The controlword the master sends to move an axis in `state` one step toward `target`.
// `reset_phase` alternates between successive calls while in fault, producing the 0 -> 1 edge of bit 7
// the drive needs for a fault reset. Never returns a controlword that enables from quick_stop_active
// (the arm contract needs disable() before enable() after a quick stop).
[[nodiscard]] constexpr std::uint16_t next_controlword(PowerState state, Target target, bool& reset_phase) noexcept {
  if (state == PowerState::fault) {
    if (target == Target::disabled) {  // fault reset only on request
      reset_phase = !reset_phase;
      return reset_phase ? cw::fault_reset : cw::disable_voltage;
    }
    return cw::disable_voltage;
  }
  reset_phase = false;
  switch (target) {
    case Target::disabled: return cw::disable_voltage;
    case Target::quick_stop:
      return state == PowerState::operation_enabled || state == PowerState::quick_stop_active ? cw::quick_stop
                                                                                              : cw::disable_voltage;
    case Target::operation_enabled:
      switch (state) {
        case PowerState::switch_on_disabled: return cw::shutdown;
        case PowerState::ready_to_switch_on: return cw::switch_on_cmd;
        case PowerState::switched_on: return cw::enable_operation;
        case PowerState::operation_enabled: return cw::enable_operation;
        case PowerState::quick_stop_active: return cw::quick_stop;  // hold; leave only via disable
        default: return cw::disable_voltage;
      }
  }
  return cw::disable_voltage;
}

// Drive side: the power state after applying controlword `c` in `s` (transitions 2..12, 15 of
// CiA 402 figure 14). `previous` is the previously received controlword (for the fault-reset edge);
// `fault_present` forces transition 13 (to fault_reaction_active) from any powered state; a drive
// leaves fault_reaction_active for fault by itself (transition 14, here: on the next call).
[[nodiscard]] constexpr PowerState drive_transition(PowerState s, std::uint16_t c, std::uint16_t previous,
                                                    bool fault_present) noexcept {
  if (s == PowerState::fault_reaction_active) return PowerState::fault;
  if (s == PowerState::fault) {
    const bool edge = (c & cw::fault_reset_bit) && !(previous & cw::fault_reset_bit);
    return edge && !fault_present ? PowerState::switch_on_disabled : PowerState::fault;
  }
  if (fault_present) return PowerState::fault_reaction_active;
  if (s == PowerState::not_ready_to_switch_on) return PowerState::switch_on_disabled;  // transition 1
  const Command cmd = decode_controlword(c);
  switch (s) {
    case PowerState::switch_on_disabled:
      return cmd == Command::shutdown ? PowerState::ready_to_switch_on : s;
    case PowerState::ready_to_switch_on:
      if (cmd == Command::switch_on || cmd == Command::enable_operation) return PowerState::switched_on;
      if (cmd == Command::disable_voltage || cmd == Command::quick_stop) return PowerState::switch_on_disabled;
      return s;
    case PowerState::switched_on:
      if (cmd == Command::enable_operation) return PowerState::operation_enabled;
      if (cmd == Command::shutdown) return PowerState::ready_to_switch_on;
      if (cmd == Command::disable_voltage || cmd == Command::quick_stop) return PowerState::switch_on_disabled;
      return s;
    case PowerState::operation_enabled:
      if (cmd == Command::switch_on) return PowerState::switched_on;  // disable operation (5)
      if (cmd == Command::shutdown) return PowerState::ready_to_switch_on;
      if (cmd == Command::disable_voltage) return PowerState::switch_on_disabled;
      if (cmd == Command::quick_stop) return PowerState::quick_stop_active;
      return s;
    case PowerState::quick_stop_active:
      return cmd == Command::disable_voltage ? PowerState::switch_on_disabled : s;
    default: return s;
  }
}

}  // namespace retro::hal::cia402
