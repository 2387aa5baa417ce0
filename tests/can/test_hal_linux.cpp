// The real-time loop (with a scripted clock for the overrun policies, and the real monotonic clock)
// and the UDP ball input over loopback.
#include <gtest/gtest.h>

#include <arpa/inet.h>
#include <netinet/in.h>
#include <sys/socket.h>
#include <unistd.h>

#include <cmath>
#include <cstring>
#include <vector>

#include "retro/hal/linux/ball_packet.hpp"
#include "retro/hal/linux/monotonic_clock.hpp"
#include "retro/hal/linux/realtime_loop.hpp"
#include "retro/hal/linux/udp_ball_sensor.hpp"
#include "retro_test/allocation_counter.hpp"

using namespace retro::hal;

namespace {
// A clock that only moves when told to: sleep_until jumps to the deadline.
class ScriptedClock final : public Clock {
 public:
  Nanoseconds t = 1'000'000'000;
  Nanoseconds now() noexcept override { return t; }
  Status sleep_until(Nanoseconds d) noexcept override {
    if (d <= t) return Status::overrun;
    t = d;
    return Status::ok;
  }
};
// Each tick "takes" duration[k] of the scripted clock.
class ScriptedTask final : public PeriodicTask {
 public:
  ScriptedClock& clock;
  std::array<Nanoseconds, 64> duration{};
  std::array<Nanoseconds, 64> seen{};
  std::size_t n = 0;
  bool aborted = false;
  explicit ScriptedTask(ScriptedClock& c) : clock(c) {}
  TickOutcome tick(Nanoseconds now) noexcept override {
    if (n < seen.size()) seen[n] = now;
    clock.t += duration[n % duration.size()];
    ++n;
    return TickOutcome::running;
  }
  void on_abort() noexcept override { aborted = true; }
};
constexpr Nanoseconds P = 1'000'000;
}  // namespace

TEST(RealtimeLoop, SkipPolicyDropsMissedDeadlinesOnTheGrid) {
  ScriptedClock clock;
  ScriptedTask task(clock);
  task.duration.fill(100'000);
  task.duration[5] = 2 * P + P / 2;  // tick 5 runs 2.5 periods
  RealtimeConfig c{};
  c.max_ticks = 10;
  c.policy = OverrunPolicy::skip;
  RealtimeLoop loop(c);
  const Nanoseconds start = clock.t + P;
  EXPECT_EQ(loop.run(task, clock, start), LoopExit::max_ticks);
  EXPECT_EQ(loop.stats().ticks, 10u);
  EXPECT_EQ(loop.stats().overruns, 1u);
  EXPECT_EQ(loop.stats().skipped_periods, 2u);
  EXPECT_EQ(task.seen[5], start + 5 * P);
  EXPECT_EQ(task.seen[6], start + 8 * P);  // deadlines 6 and 7 dropped, still on the grid
  EXPECT_EQ(loop.stats().latency_max, 0);
  EXPECT_EQ(loop.stats().tick_max, 2 * P + P / 2);
}

TEST(RealtimeLoop, HoldPolicyReanchorsAndSafeStopAborts) {
  ScriptedClock clock;
  ScriptedTask task(clock);
  task.duration.fill(100'000);
  task.duration[3] = P + P / 2;
  RealtimeConfig c{};
  c.max_ticks = 6;
  c.policy = OverrunPolicy::hold;
  RealtimeLoop loop(c);
  const Nanoseconds start = clock.t + P;
  EXPECT_EQ(loop.run(task, clock, start), LoopExit::max_ticks);
  const Nanoseconds done3 = start + 3 * P + P + P / 2;
  EXPECT_EQ(task.seen[4], done3 + P);
  EXPECT_EQ(loop.stats().overruns, 1u);
  EXPECT_EQ(loop.stats().skipped_periods, 0u);

  ScriptedTask t2(clock);
  t2.duration.fill(100'000);
  t2.duration[2] = 3 * P;
  c.policy = OverrunPolicy::safe_stop;
  c.max_ticks = 0;
  RealtimeLoop l2(c);
  EXPECT_EQ(l2.run(t2, clock, clock.t + P), LoopExit::overrun_stop);
  EXPECT_TRUE(t2.aborted);
  EXPECT_EQ(t2.n, 3u);

  ScriptedTask t3(clock);
  t3.duration.fill(2 * P);  // every tick overruns
  c.policy = OverrunPolicy::skip;
  c.max_consecutive_overruns = 4;
  RealtimeLoop l3(c);
  EXPECT_EQ(l3.run(t3, clock, clock.t + P), LoopExit::overrun_stop);
  EXPECT_EQ(t3.n, 5u);
  EXPECT_TRUE(t3.aborted);
}

TEST(RealtimeLoop, LoopAllocatesNothing) {
  ScriptedClock clock;
  ScriptedTask task(clock);
  task.duration.fill(1000);
  RealtimeConfig c{};
  c.max_ticks = 500;
  RealtimeLoop loop(c);
  RETRO_EXPECT_NO_ALLOCATION(EXPECT_EQ(loop.run(task, clock), LoopExit::max_ticks));
  EXPECT_EQ(loop.stats().ticks, 500u);
}

TEST(RealtimeLoop, MonotonicClockWakesNeverBeforeTheDeadline) {
  // No SCHED_FIFO or mlockall inside the shared test process; an impossible CPU shows the warning path.
  RealtimeConfig rc{};
  rc.priority = 0;
  rc.lock_memory = false;
  rc.cpu = 1000;
  const RealtimeSetup s = setup_realtime(rc);
  EXPECT_FALSE(s.affinity);
  EXPECT_TRUE(s.stack_prefaulted);
  EXPECT_NE(std::strstr(s.warning, "affinity"), nullptr);  // a refused request is explained, not fatal
  MonotonicClock clock;
  EXPECT_EQ(clock.sleep_until(clock.now() - 1), Status::overrun);
  ScriptedClock dummy;
  struct Count final : PeriodicTask {
    int n = 0;
    TickOutcome tick(Nanoseconds) noexcept override { return ++n == 200 ? TickOutcome::finished : TickOutcome::running; }
    void on_abort() noexcept override {}
  } task;
  RealtimeConfig c{};
  c.period = 500'000;
  c.max_consecutive_overruns = 1 << 30;  // a loaded CI machine overruns; that must not end this test
  RealtimeLoop loop(c);
  EXPECT_EQ(loop.run(task, clock), LoopExit::finished);
  EXPECT_EQ(loop.stats().ticks, 200u);
  EXPECT_GE(loop.stats().latency_min, 0);  // absolute sleep: never early (timing itself is not asserted)
  std::printf("[ info ] 200 ticks at 0.5 ms: latency min %lld us, mean %.1f us, max %lld us, overruns %llu\n",
              static_cast<long long>(loop.stats().latency_min / 1000), loop.stats().latency_mean() / 1000,
              static_cast<long long>(loop.stats().latency_max / 1000),
              static_cast<unsigned long long>(loop.stats().overruns));
}

TEST(BallPacket, Crc32CheckValueAndLayout) {
  const char* check = "123456789";
  EXPECT_EQ(crc32_ieee(reinterpret_cast<const std::uint8_t*>(check), 9), 0xCBF43926u);  // the CRC-32 check value
  BallPacket b{};
  b.sequence = 0x01020304;
  b.stamp_ns = 5;
  b.x = 1.0;
  b.valid = true;
  std::uint8_t buf[kBallPacketSize];
  encode_ball_packet(b, buf);
  EXPECT_EQ(std::memcmp(buf, "RBAL\x01\x01\x00\x00\x04\x03\x02\x01\x05", 13), 0);
  BallPacket d{};
  EXPECT_EQ(decode_ball_packet(buf, 48, d), BallPacketStatus::ok);
  EXPECT_EQ(d.sequence, b.sequence);
  buf[30] ^= 1;
  EXPECT_EQ(decode_ball_packet(buf, 48, d), BallPacketStatus::bad_checksum);
  EXPECT_EQ(decode_ball_packet(buf, 47, d), BallPacketStatus::short_packet);
}

namespace {
class UdpSender {
 public:
  // Sends to 127.0.0.1:port from `from` (an address of the loopback net, any free port).
  explicit UdpSender(std::uint16_t port, const char* from = "127.0.0.1") {
    fd_ = socket(AF_INET, SOCK_DGRAM, 0);
    sockaddr_in self{};
    self.sin_family = AF_INET;
    inet_pton(AF_INET, from, &self.sin_addr);
    bind(fd_, reinterpret_cast<sockaddr*>(&self), sizeof self);
    socklen_t len = sizeof self;
    getsockname(fd_, reinterpret_cast<sockaddr*>(&self), &len);
    port_ = ntohs(self.sin_port);
    a_.sin_family = AF_INET;
    a_.sin_port = htons(port);
    inet_pton(AF_INET, "127.0.0.1", &a_.sin_addr);
  }
  [[nodiscard]] std::uint16_t port() const { return port_; }
  ~UdpSender() { close(fd_); }
  void send(const void* p, std::size_t n) { sendto(fd_, p, n, 0, reinterpret_cast<sockaddr*>(&a_), sizeof a_); }
  void send(const BallPacket& b) {
    std::uint8_t buf[kBallPacketSize];
    encode_ball_packet(b, buf);
    send(buf, sizeof buf);
  }

 private:
  int fd_ = -1;
  std::uint16_t port_ = 0;
  sockaddr_in a_{};
};
}  // namespace

TEST(UdpBallSensor, DropsAndCountsBadPacketsOverLoopback) {
  ScriptedClock clock;
  UdpBallSensor sensor(clock);
  UdpBallSensorConfig c{};
  c.port = 0;
  ASSERT_EQ(sensor.open(c), Status::ok);
  UdpSender tx(sensor.port());
  BallObservation out[16];
  std::size_t n = 99;
  EXPECT_EQ(sensor.read(out, 16, n), Status::no_data);
  EXPECT_EQ(n, 0u);
  auto packet = [&](std::uint32_t seq, double x) {
    BallPacket b{};
    b.sequence = seq;
    b.stamp_ns = clock.t - 50'000'000 + 1'000'000 * static_cast<Nanoseconds>(seq);  // one frame per ms
    b.x = x;
    b.y = 0.5;
    b.z = 1.0;
    b.valid = true;
    return b;
  };
  tx.send(packet(10, 1.0));                       // ok
  tx.send(packet(11, 1.05));                      // ok
  tx.send(packet(11, 1.2));                       // repeated sequence: out of order
  tx.send(packet(9, 1.2));                        // older: out of order
  tx.send(packet(12, 100.0));                     // out of range
  tx.send(packet(13, NAN));                       // not finite
  BallPacket old = packet(14, 1.0);
  old.stamp_ns = clock.t - 500'000'000;           // stale
  tx.send(old);
  std::uint8_t raw[64] = {};
  encode_ball_packet(packet(15, 1.0), *reinterpret_cast<std::uint8_t(*)[kBallPacketSize]>(raw));
  tx.send(raw, 20);                               // short
  tx.send(raw, 60);                               // long
  raw[21] ^= 0x40;
  tx.send(raw, 48);                               // checksum
  tx.send(packet(16, 1.25));                      // ok
  usleep(20000);
  ASSERT_EQ(sensor.read(out, 16, n), Status::ok);
  ASSERT_EQ(n, 3u);
  EXPECT_EQ(out[0].sequence, 10u);
  EXPECT_EQ(out[1].sequence, 11u);
  EXPECT_EQ(out[2].sequence, 16u);
  EXPECT_DOUBLE_EQ(out[2].position_m.x(), 1.25);
  const UdpBallCounters& k = sensor.counters();
  EXPECT_EQ(k.out_of_order, 2u);
  EXPECT_EQ(k.out_of_range, 2u);
  EXPECT_EQ(k.stale, 1u);
  EXPECT_EQ(k.short_packets, 1u);
  EXPECT_EQ(k.long_packets, 1u);
  EXPECT_EQ(k.bad_checksum, 1u);
  EXPECT_EQ(sensor.dropped(), 8u);
  // Overflow: more than the caller's capacity -> the newest are returned, the rest counted.
  for (std::uint32_t s = 20; s < 30; ++s) tx.send(packet(s, 1.25));
  usleep(20000);
  ASSERT_EQ(sensor.read(out, 4, n), Status::ok);
  ASSERT_EQ(n, 4u);
  EXPECT_EQ(out[0].sequence, 26u);
  EXPECT_EQ(out[3].sequence, 29u);
  EXPECT_EQ(sensor.dropped(), 14u);
  // Nothing for longer than the freshness limit: stale.
  clock.t += 300'000'000;
  EXPECT_EQ(sensor.read(out, 4, n), Status::stale);
  // The read path allocates nothing.
  tx.send(packet(40, 0.2));
  usleep(10000);
  RETRO_EXPECT_NO_ALLOCATION((void)sensor.read(out, 4, n));
  EXPECT_EQ(n, 1u);
  UdpBallSensorConfig bad = c;
  bad.address = "not an address";
  EXPECT_EQ(sensor.open(bad), Status::invalid_argument);
}

// Only the configured camera (address and port) is heard: a second sender on the camera's host and one
// on another loopback address are counted as foreign and never reach the controller. The sequence rule
// lets the real camera through after a jump ahead (a forged far-ahead sequence number) and after a
// restart (sequence back to 0): both have newer stamps. A repeated frame is out of order, a position
// that would need 150 m/s is implausible, and a flood trips the sensor until it is opened again.
TEST(UdpBallSensor, HearsOnlyTheCameraRecoversItsSequenceAndTripsOnAFlood) {
  ScriptedClock clock;
  UdpBallSensor sensor(clock);
  UdpBallSensorConfig c{};
  c.port = 0;
  ASSERT_EQ(sensor.open(c), Status::ok);
  UdpSender camera(sensor.port());
  UdpSender neighbour(sensor.port());              // same host, other port
  UdpSender intruder(sensor.port(), "127.0.0.2");  // other address
  c.camera_address = "127.0.0.1";
  c.camera_port = camera.port();
  c.port = sensor.port();
  sensor.close();
  ASSERT_EQ(sensor.open(c), Status::ok);
  BallObservation out[16];
  std::size_t n = 0;
  Nanoseconds stamp = clock.t - 40'000'000;
  auto packet = [&](std::uint32_t seq, double x) {
    BallPacket b{};
    b.sequence = seq;
    b.stamp_ns = (stamp += 1'000'000);
    b.x = x;
    b.y = 0.2;
    b.z = 1.0;
    b.valid = true;
    return b;
  };
  camera.send(packet(100, 1.00));
  neighbour.send(packet(101, 1.01));
  intruder.send(packet(102, 1.02));
  camera.send(packet(101, 1.01));
  camera.send(packet(101 + 0x7FFFFFFFu, 1.02));  // a jump ahead by 2^31 - 1 (from the camera's address)
  camera.send(packet(102, 1.03));                // the real camera again: newer stamp, accepted
  camera.send(packet(0, 1.04));                  // a camera restart
  camera.send(packet(1, 1.05));
  BallPacket again = packet(1, 1.05);
  again.stamp_ns = stamp - 1'000'000;            // the same frame twice
  camera.send(again);
  camera.send(packet(2, 1.35));                  // 0.3 m in 2 ms: 150 m/s
  camera.send(packet(3, 1.06));
  usleep(20000);
  ASSERT_EQ(sensor.read(out, 16, n), Status::ok);
  ASSERT_EQ(n, 7u);
  const std::uint32_t expected[] = {100, 101, 101 + 0x7FFFFFFFu, 102, 0, 1, 3};
  for (std::size_t i = 0; i < n; ++i) EXPECT_EQ(out[i].sequence, expected[i]) << i;
  const UdpBallCounters& k = sensor.counters();
  EXPECT_EQ(k.foreign_source, 2u);
  EXPECT_EQ(k.resyncs, 3u);  // the jump, the camera after it, the restart
  EXPECT_EQ(k.out_of_order, 1u);
  EXPECT_EQ(k.implausible, 1u);
  EXPECT_FALSE(sensor.tripped());
  // A flood: more than flood_limit datagrams in one read trips; it stays tripped until open().
  const BallPacket flood = packet(4, 1.06);
  for (std::size_t i = 0; i <= c.flood_limit; ++i) intruder.send(flood);
  usleep(20000);
  EXPECT_EQ(sensor.read(out, 16, n), Status::io_error);
  EXPECT_EQ(n, 0u);
  EXPECT_TRUE(sensor.tripped());
  EXPECT_EQ(sensor.counters().flood_trips, 1u);
  camera.send(packet(5, 1.07));
  usleep(10000);
  EXPECT_EQ(sensor.read(out, 16, n), Status::io_error);
  sensor.close();
  ASSERT_EQ(sensor.open(c), Status::ok);
  camera.send(packet(6, 1.08));
  usleep(10000);
  ASSERT_EQ(sensor.read(out, 16, n), Status::ok);
  EXPECT_EQ(n, 1u);
  UdpBallSensorConfig bad = c;
  bad.camera_address = "not an address";
  EXPECT_EQ(sensor.open(bad), Status::invalid_argument);
}
