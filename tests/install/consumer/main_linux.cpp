// Links retro::hal_linux: the UDP ball sensor (compiled in the library) receives one packet from this
// program over the loopback interface and checks it, the monotonic clock stamps it.
#include <arpa/inet.h>
#include <netinet/in.h>
#include <sys/socket.h>
#include <unistd.h>

#include <cmath>
#include <cstdio>

#include <retro/hal/linux/ball_packet.hpp>
#include <retro/hal/linux/monotonic_clock.hpp>
#include <retro/hal/linux/udp_ball_sensor.hpp>

int main() {
  retro::hal::MonotonicClock clock;
  retro::hal::UdpBallSensor sensor(clock);
  retro::hal::UdpBallSensorConfig cfg;
  cfg.port = 0;  // any free port
  if (sensor.open(cfg) != retro::hal::Status::ok || sensor.port() == 0) {
    std::printf("hal_linux: open failed (errno %d)\n", sensor.last_errno());
    return 1;
  }
  retro::hal::BallPacket b{};
  b.sequence = 1;
  b.stamp_ns = clock.now();
  b.x = 1.0;
  b.y = 0.5;
  b.z = 1.5;
  b.valid = true;
  std::uint8_t bytes[retro::hal::kBallPacketSize];
  retro::hal::encode_ball_packet(b, bytes);
  const int s = ::socket(AF_INET, SOCK_DGRAM, 0);
  sockaddr_in to{};
  to.sin_family = AF_INET;
  to.sin_port = htons(sensor.port());
  to.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
  if (s < 0 || ::sendto(s, bytes, sizeof bytes, 0, reinterpret_cast<const sockaddr*>(&to), sizeof to) != sizeof bytes) {
    std::printf("hal_linux: cannot send\n");
    return 1;
  }
  ::close(s);
  retro::hal::BallObservation obs[4];
  std::size_t n = 0;
  for (int tries = 0; tries < 200 && n == 0; ++tries) {
    (void)sensor.read(obs, 4, n);
    if (n == 0) ::usleep(1000);
  }
  if (n != 1 || std::abs(obs[0].position_m.z() - 1.5) > 1e-6) {
    std::printf("hal_linux: expected the packet back, got %zu observations\n", n);
    return 1;
  }
  std::printf("consumer hal_linux ok (port %u, %llu accepted)\n", sensor.port(),
              static_cast<unsigned long long>(sensor.counters().accepted));
  return 0;
}
