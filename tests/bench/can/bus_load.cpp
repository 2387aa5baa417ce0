// Bus load of the CANopen master's cyclic traffic for seven axes, computed from the frame sizes
// (retro/hal/linux/bus_load.hpp bit counts). Prints a table; docs/hal.md quotes it.
//   bus_load [rate_hz=1000]
#include <cstdio>
#include <cstdlib>
#include <initializer_list>

#include "retro/hal/linux/bus_load.hpp"

namespace {
struct Layout {
  const char* name;
  int rpdo_bytes, tpdo1_bytes, tpdo2_bytes;  // tpdo2 0: not sent
  bool fd;
};
}  // namespace

int main(int argc, char** argv) {
  using namespace retro::hal;
  const double rate = argc > 1 ? std::atof(argv[1]) : 1000.0;
  const int axes = 7;
  const double hb_per_cycle = axes * (1.0 / (rate * 0.010));  // heartbeats every 10 ms
  const Layout layouts[] = {
      {"classic CSP/CSV (RPDO 7 B, TPDO1 7 B, TPDO2 6 B)", 7, 7, 6, false},
      {"classic CST     (RPDO 5 B, TPDO1 7 B, TPDO2 6 B)", 5, 7, 6, false},
      {"CAN FD          (RPDO 7 B, TPDO1 13->16 B, BRS)", 7, 16, 0, true},
  };
  std::printf("%d axes at %.0f Hz, SYNC + RPDO1 per axis + TPDOs per axis + heartbeat every 10 ms\n", axes, rate);
  for (const Layout& l : layouts) {
    for (bool worst : {false, true}) {
      double s = classic_frame_seconds(0, 1e6, worst) + hb_per_cycle * classic_frame_seconds(1, 1e6, worst);
      if (!l.fd) {
        s += axes * (classic_frame_seconds(static_cast<std::size_t>(l.rpdo_bytes), 1e6, worst) +
                     classic_frame_seconds(static_cast<std::size_t>(l.tpdo1_bytes), 1e6, worst) +
                     classic_frame_seconds(static_cast<std::size_t>(l.tpdo2_bytes), 1e6, worst));
        std::printf("  %-52s %-13s %7.1f us/cycle  load %6.1f %% of 1 Mbit/s\n", l.name, worst ? "worst stuff" : "no stuffing",
                    s * 1e6, s * rate * 100);
      } else {
        s += axes * (fd_frame_seconds(static_cast<std::size_t>(l.rpdo_bytes), 1e6, 5e6, true, worst) +
                     fd_frame_seconds(static_cast<std::size_t>(l.tpdo1_bytes), 1e6, 5e6, true, worst));
        std::printf("  %-52s %-13s %7.1f us/cycle  load %6.1f %% of 1/5 Mbit/s FD\n", l.name, worst ? "worst stuff" : "no stuffing",
                    s * 1e6, s * rate * 100);
      }
    }
  }
  return 0;
}
