// Fuzz target: the UDP ball-observation packet (hal/include/retro/hal/linux/ball_packet.hpp) and its
// receiver (hal/src/udp_ball_sensor.cpp).
//
// Input: [now: i64] then datagram records [ctl] [len] [len bytes]; ctl bit 0: the harness rewrites the
// CRC of a 48-byte datagram so that it is correct (else the fuzzer would hardly get past the checksum),
// bits 1-2: the receiver's clock advances by 0 / 1 ms / 50 ms / 1 s before the datagram. Each datagram is
// (1) decoded directly and (2) sent over loopback UDP to a UdpBallSensor that is read after every few.
// Invariants besides ASan/UBSan:
//   * decode_ball_packet returns one of its statuses; ok only for exactly 48 bytes with the right
//     magic, version, checksum and zero reserved bits, and then encode_ball_packet(decoded)
//     reproduces the 48 input bytes exactly (bit for bit, NaN payloads included);
//   * the sensor never hands out a valid observation with a non-finite or out-of-box position, a
//     stamp outside [now - max_age, now + max_future], or one that breaks the sequence rule (an older
//     stamp, or the same stamp without a sequence step of 1 .. max_sequence_jump);
//   * a read fails only when the flood limit tripped the sensor;
//   * every received datagram is counted exactly once (accepted or one drop reason) until a trip.
#include <arpa/inet.h>
#include <netinet/in.h>
#include <sys/socket.h>
#include <unistd.h>

#include <cmath>
#include <cstddef>
#include <cstdint>
#include <cstring>

#include "fuzz_support.hpp"
#include "retro/hal/linux/ball_packet.hpp"
#include "retro/hal/linux/udp_ball_sensor.hpp"

namespace {

using namespace retro::hal;
using retro::fuzz::Reader;

class FuzzClock final : public Clock {
 public:
  Nanoseconds t = 0;
  Nanoseconds now() noexcept override { return t; }
  Status sleep_until(Nanoseconds deadline) noexcept override {
    if (deadline > t) t = deadline;
    return Status::ok;
  }
};

void check_decode(const std::uint8_t* p, std::size_t n) {
  BallPacket b{};
  b.sequence = 0xDEADBEEF;
  const BallPacketStatus s = decode_ball_packet(p, n, b);
  RETRO_FUZZ_CHECK(static_cast<int>(s) <= static_cast<int>(BallPacketStatus::bad_flags));
  RETRO_FUZZ_CHECK(to_string(s) != nullptr);
  if (n < kBallPacketSize) RETRO_FUZZ_CHECK(s == BallPacketStatus::short_packet);
  if (n > kBallPacketSize) RETRO_FUZZ_CHECK(s == BallPacketStatus::long_packet);
  if (s != BallPacketStatus::ok) {
    RETRO_FUZZ_CHECK(b.sequence == 0xDEADBEEF);  // untouched on failure
    return;
  }
  RETRO_FUZZ_CHECK(n == kBallPacketSize);
  std::uint8_t again[kBallPacketSize];
  encode_ball_packet(b, again);
  RETRO_FUZZ_CHECK(std::memcmp(again, p, kBallPacketSize) == 0);
}

struct Rx {
  FuzzClock clock;
  UdpBallSensor sensor{clock};
  int tx = -1;
  sockaddr_in to{};
  UdpBallSensorConfig cfg{};
  Rx() {
    cfg.port = 0;
    tx = ::socket(AF_INET, SOCK_DGRAM | SOCK_CLOEXEC, 0);
    RETRO_FUZZ_CHECK(tx >= 0);
  }
  void open(Nanoseconds now) {
    clock.t = now;
    RETRO_FUZZ_CHECK(sensor.open(cfg) == Status::ok);
    to = sockaddr_in{};
    to.sin_family = AF_INET;
    to.sin_port = htons(sensor.port());
    to.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
  }
};

struct Expect {
  bool have_last = false;
  std::uint32_t last_sequence = 0;
  Nanoseconds last_stamp = 0;
};

void read_and_check(Rx& rx, Expect& e, std::size_t capacity) {
  BallObservation obs[kUdpBallRing];
  std::size_t count = 0;
  const Nanoseconds now = rx.clock.t;
  const Status s = rx.sensor.read(obs, capacity, count);
  RETRO_FUZZ_CHECK(s == Status::ok || s == Status::no_data || s == Status::stale ||
                   (s == Status::io_error && rx.sensor.tripped()));
  RETRO_FUZZ_CHECK(count <= capacity && (count > 0) == (s == Status::ok));
  for (std::size_t i = 0; i < count; ++i) {
    const BallObservation& o = obs[i];
    RETRO_FUZZ_CHECK(o.stamp >= now - rx.cfg.max_age && o.stamp <= now + rx.cfg.max_future);
    if (o.valid) {
      RETRO_FUZZ_CHECK(o.position_m.allFinite());
      for (int k = 0; k < 3; ++k)
        RETRO_FUZZ_CHECK(o.position_m(k) >= rx.cfg.box_min_m[k] && o.position_m(k) <= rx.cfg.box_max_m[k]);
    }
    // the sequence rule: never an older stamp; the same stamp only with a sequence step of 1 .. max_jump
    if (e.have_last) {
      RETRO_FUZZ_CHECK(o.stamp >= e.last_stamp);
      const std::uint32_t step = o.sequence - e.last_sequence;
      if (o.stamp == e.last_stamp) RETRO_FUZZ_CHECK(step >= 1 && step <= rx.cfg.max_sequence_jump);
    }
    e.have_last = true;
    e.last_sequence = o.sequence;
    e.last_stamp = o.stamp;
  }
  const UdpBallCounters& c = rx.sensor.counters();
  RETRO_FUZZ_CHECK(c.received == c.accepted + c.short_packets + c.long_packets + c.bad_header + c.bad_checksum +
                                     c.stale + c.out_of_order + c.out_of_range + c.foreign_source + c.implausible);
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  static Rx rx;
  Reader in(data, size);
  // A clock far from 0 and far from the i64 ends, so that now +- max_age cannot overflow.
  const auto start = static_cast<Nanoseconds>(in.u64() & 0x0FFFFFFFFFFFFFFFull) + 1'000'000'000;
  rx.open(start);
  Expect e;
  int since_read = 0;
  std::uint8_t buf[256];
  while (!in.empty()) {
    const std::uint8_t ctl = in.u8();
    const std::size_t len = in.u8() % 80;  // up to 79: short, exact and long datagrams
    in.bytes(buf, len);
    if ((ctl & 1u) && len == kBallPacketSize) {
      const std::uint32_t crc = crc32_ieee(buf, 44);
      std::memcpy(buf + 44, &crc, 4);
    }
    static constexpr Nanoseconds kAdvance[4] = {0, 1'000'000, 50'000'000, 1'000'000'000};
    rx.clock.t += kAdvance[(ctl >> 1) & 3u];
    check_decode(buf, len);
    const ssize_t sent = ::sendto(rx.tx, buf, len, 0, reinterpret_cast<const sockaddr*>(&rx.to), sizeof rx.to);
    RETRO_FUZZ_CHECK(sent == static_cast<ssize_t>(len));
    if (++since_read >= 1 + static_cast<int>((ctl >> 3) & 7u)) {
      read_and_check(rx, e, 1 + ((ctl >> 4) % kUdpBallRing));
      since_read = 0;
    }
  }
  read_and_check(rx, e, kUdpBallRing);
  return 0;
}
