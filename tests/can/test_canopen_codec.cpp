// CANopen / CiA 402 codec layer: byte strings checked against the CiA 301/402 frame layouts written out
// by hand (the spec's closed forms), not against our own earlier output.
#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <string>

#include "retro/hal/linux/axis_units.hpp"
#include "retro/hal/linux/bus_load.hpp"
#include "retro/hal/linux/can_frame.hpp"
#include "retro/hal/linux/canopen.hpp"
#include "retro/hal/linux/cia402.hpp"
#include "retro/hal/linux/command_limiter.hpp"
#include "retro/hal/linux/sdo_transfer.hpp"
#include "retro_test/allocation_counter.hpp"

namespace co = retro::hal::canopen;
namespace ds = retro::hal::cia402;
using retro::hal::CanFrame;

namespace {
// "ID#HEX" as candump/cansend write it.
std::string text(const CanFrame& f) {
  char buf[160];
  int n = std::snprintf(buf, sizeof buf, "%03X#", static_cast<unsigned>(f.id));
  for (int i = 0; i < f.len; ++i) n += std::snprintf(buf + n, sizeof buf - static_cast<std::size_t>(n), "%02X", f.data[static_cast<std::size_t>(i)]);
  return buf;
}
CanFrame frame(std::uint32_t id, std::initializer_list<int> bytes) {
  CanFrame f{};
  f.id = id;
  for (int b : bytes) f.data[f.len++] = static_cast<std::uint8_t>(b);
  return f;
}
}  // namespace

TEST(CanopenCodec, NmtSyncHeartbeatEmcyBytes) {
  CanFrame f{};
  ASSERT_EQ(co::encode_nmt(co::NmtCommand::start, 0, f), co::CodecStatus::ok);
  EXPECT_EQ(text(f), "000#0100");
  ASSERT_EQ(co::encode_nmt(co::NmtCommand::reset_node, 5, f), co::CodecStatus::ok);
  EXPECT_EQ(text(f), "000#8105");
  EXPECT_EQ(co::encode_nmt(co::NmtCommand::start, 128, f), co::CodecStatus::invalid_argument);
  co::NmtCommand cmd{};
  std::uint8_t node = 99;
  EXPECT_EQ(co::decode_nmt(frame(0, {0x80, 0x07}), cmd, node), co::CodecStatus::ok);
  EXPECT_EQ(cmd, co::NmtCommand::enter_pre_operational);
  EXPECT_EQ(node, 7);
  EXPECT_EQ(co::decode_nmt(frame(0, {0x80}), cmd, node), co::CodecStatus::wrong_length);
  EXPECT_EQ(co::decode_nmt(frame(0, {0x33, 0x01}), cmd, node), co::CodecStatus::invalid_argument);

  ASSERT_EQ(co::encode_sync(0, f), co::CodecStatus::ok);
  EXPECT_EQ(text(f), "080#");
  std::uint8_t counter = 9;
  EXPECT_EQ(co::decode_sync(frame(0x80, {0x05}), counter), co::CodecStatus::ok);
  EXPECT_EQ(counter, 5);
  EXPECT_EQ(co::decode_sync(frame(0x80, {1, 2}), counter), co::CodecStatus::wrong_length);

  ASSERT_EQ(co::encode_heartbeat(3, co::NmtState::operational, f), co::CodecStatus::ok);
  EXPECT_EQ(text(f), "703#05");
  co::NmtState st{};
  EXPECT_EQ(co::decode_heartbeat(frame(0x77F, {0x7F}), node, st), co::CodecStatus::ok);
  EXPECT_EQ(node, 127);
  EXPECT_EQ(st, co::NmtState::pre_operational);
  EXPECT_EQ(co::decode_heartbeat(frame(0x701, {0x06}), node, st), co::CodecStatus::invalid_argument);
  EXPECT_EQ(co::decode_heartbeat(frame(0x701, {0x05, 0}), node, st), co::CodecStatus::wrong_length);

  co::Emcy e{};
  e.code = 0x2310;  // continuous over-current
  e.error_register = 0x03;
  e.vendor = {1, 2, 3, 4, 5};
  ASSERT_EQ(co::encode_emcy(4, e, f), co::CodecStatus::ok);
  EXPECT_EQ(text(f), "084#1023030102030405");
  co::Emcy d{};
  EXPECT_EQ(co::decode_emcy(f, node, d), co::CodecStatus::ok);
  EXPECT_EQ(d.code, 0x2310);
  EXPECT_EQ(node, 4);
  EXPECT_EQ(co::decode_emcy(frame(0x084, {0x10, 0x23}), node, d), co::CodecStatus::wrong_length);
}

TEST(CanopenCodec, ClassifyPredefinedConnectionSet) {
  EXPECT_EQ(co::classify(frame(0x000, {})).kind, co::FrameKind::nmt);
  EXPECT_EQ(co::classify(frame(0x080, {})).kind, co::FrameKind::sync);
  EXPECT_EQ(co::classify(frame(0x081, {})).kind, co::FrameKind::emcy);
  auto c = co::classify(frame(0x283, {}));
  EXPECT_EQ(c.kind, co::FrameKind::tpdo);
  EXPECT_EQ(c.pdo_number, 2);
  EXPECT_EQ(c.node, 3);
  c = co::classify(frame(0x507, {}));
  EXPECT_EQ(c.kind, co::FrameKind::rpdo);
  EXPECT_EQ(c.pdo_number, 4);
  EXPECT_EQ(co::classify(frame(0x585, {})).kind, co::FrameKind::sdo_tx);
  EXPECT_EQ(co::classify(frame(0x605, {})).kind, co::FrameKind::sdo_rx);
  EXPECT_EQ(co::classify(frame(0x77F, {})).kind, co::FrameKind::heartbeat);
  EXPECT_EQ(co::classify(frame(0x780, {})).kind, co::FrameKind::unknown);  // node 0
  EXPECT_EQ(co::classify(frame(0x7E5, {})).kind, co::FrameKind::unknown);  // LSS range, not handled
  CanFrame ext = frame(0x181, {});
  ext.flags = retro::hal::can_flag::extended;
  EXPECT_EQ(co::classify(ext).kind, co::FrameKind::unknown);
}

TEST(CanopenCodec, SdoExpeditedBytesMatchCia301) {
  CanFrame f{};
  co::SdoClient client;
  const std::uint8_t hb[2] = {0xE8, 0x03};  // 1000 ms
  ASSERT_TRUE(client.start_download(3, 0x1017, 0, hb, 2, 0, 1'000'000, f));
  EXPECT_EQ(text(f), "603#2B171000E8030000");
  // The drive's answer 0x60 (initiate download response) ends the transfer.
  CanFrame out{};
  EXPECT_FALSE(client.on_frame(frame(0x583, {0x60, 0x17, 0x10, 0x00, 0, 0, 0, 0}), 1, out));
  EXPECT_EQ(client.result(), co::SdoResult::done);

  ASSERT_TRUE(client.start_upload(3, 0x6041, 0, 2, 1'000'000, f));
  EXPECT_EQ(text(f), "603#4041600000000000");
  EXPECT_FALSE(client.on_frame(frame(0x583, {0x4B, 0x41, 0x60, 0x00, 0x37, 0x06, 0, 0}), 3, out));
  ASSERT_EQ(client.result(), co::SdoResult::done);
  ASSERT_EQ(client.size(), 2u);
  EXPECT_EQ(co::get_u16(client.data()), 0x0637);

  const std::uint8_t four[4] = {0x01, 0x02, 0x00, 0x00};
  ASSERT_TRUE(client.start_download(1, 0x1A00, 1, four, 4, 4, 1'000'000, f));
  EXPECT_EQ(text(f), "601#23001A0101020000");
  const std::uint8_t one[1] = {8};
  EXPECT_FALSE(client.start_download(1, 0x6060, 0, one, 1, 5, 1'000'000, f));  // busy
  // Abort from the server.
  EXPECT_FALSE(client.on_frame(frame(0x581, {0x80, 0x00, 0x1A, 0x01, 0x41, 0x00, 0x04, 0x06}), 6, out));
  EXPECT_EQ(client.result(), co::SdoResult::aborted);
  EXPECT_EQ(client.abort_code(), co::sdo_abort::cannot_map);
  ASSERT_TRUE(client.start_download(1, 0x6060, 0, one, 1, 7, 1'000'000, f));
  EXPECT_EQ(text(f), "601#2F60600008000000");
  // Timeout queues an abort 0x05040000.
  EXPECT_FALSE(client.poll(500'000, out));
  EXPECT_TRUE(client.poll(1'000'007, out));
  EXPECT_EQ(client.result(), co::SdoResult::timed_out);
  EXPECT_EQ(text(out), "601#8060600000000405");
}

namespace {
class TestDictionary : public co::ObjectDictionary {
 public:
  std::uint8_t value[64]{};
  std::size_t size = 0;
  std::uint32_t read(std::uint16_t index, std::uint8_t, std::uint8_t* out, std::size_t cap,
                     std::size_t& n) noexcept override {
    if (index != 0x1008) return co::sdo_abort::no_object;
    if (size > cap) return co::sdo_abort::out_of_memory;
    std::memcpy(out, value, size);
    n = size;
    return 0;
  }
  std::uint32_t write(std::uint16_t index, std::uint8_t, const std::uint8_t* in, std::size_t n) noexcept override {
    if (index != 0x1008) return co::sdo_abort::no_object;
    std::memcpy(value, in, n);
    size = n;
    return 0;
  }
};
}  // namespace

TEST(CanopenCodec, SdoSegmentedDownloadAndUpload) {
  TestDictionary od;
  co::SdoServer server;
  co::SdoClient client;
  const char* name = "retro sim drive rev1";  // 20 bytes -> segments of 7, 7, 6
  CanFrame req{}, ans{};
  ASSERT_TRUE(client.start_download(2, 0x1008, 0, reinterpret_cast<const std::uint8_t*>(name), 20, 0, 1000, req));
  EXPECT_EQ(text(req), "602#2108100014000000");  // initiate, size indicated, 20 bytes
  std::string client_cs, server_cs;
  for (int guard = 0; guard < 10 && client.result() == co::SdoResult::in_progress; ++guard) {
    ASSERT_TRUE(server.on_frame(2, req, od, ans));
    server_cs += text(ans).substr(4, 2) + " ";
    if (!client.on_frame(ans, 1, req)) break;
    client_cs += text(req).substr(4, 2) + " ";
  }
  EXPECT_EQ(client.result(), co::SdoResult::done);
  EXPECT_EQ(client_cs, "00 10 03 ");       // t=0; t=1; t=0, n=1 unused byte, c=1
  EXPECT_EQ(server_cs, "60 20 30 20 ");    // initiate answer, then segment answers toggling
  ASSERT_EQ(od.size, 20u);
  EXPECT_EQ(std::memcmp(od.value, name, 20), 0);

  ASSERT_TRUE(client.start_upload(2, 0x1008, 0, 2, 1000, req));
  client_cs.clear();
  server_cs.clear();
  for (int guard = 0; guard < 10 && client.result() == co::SdoResult::in_progress; ++guard) {
    ASSERT_TRUE(server.on_frame(2, req, od, ans));
    server_cs += text(ans).substr(4, 2) + " ";
    if (!client.on_frame(ans, 3, req)) break;
    client_cs += text(req).substr(4, 2) + " ";
  }
  EXPECT_EQ(client.result(), co::SdoResult::done);
  EXPECT_EQ(server_cs, "41 00 10 03 ");
  EXPECT_EQ(client_cs, "60 70 60 ");
  ASSERT_EQ(client.size(), 20u);
  EXPECT_EQ(std::memcmp(client.data(), name, 20), 0);

  // A server that repeats the toggle bit makes the client abort with 0x05030000.
  ASSERT_TRUE(client.start_upload(2, 0x1008, 0, 4, 1000, req));
  ASSERT_TRUE(client.on_frame(frame(0x582, {0x41, 0x08, 0x10, 0x00, 14, 0, 0, 0}), 5, req));
  ASSERT_TRUE(client.on_frame(frame(0x582, {0x10, 1, 2, 3, 4, 5, 6, 7}), 6, req));  // t=1, expected 0
  EXPECT_EQ(client.result(), co::SdoResult::aborted);
  EXPECT_EQ(client.abort_code(), co::sdo_abort::toggle_bit);
  EXPECT_EQ(text(req), "602#8008100000000305");
  // Unknown object: the server aborts with 0x06020000.
  ASSERT_TRUE(server.on_frame(2, frame(0x602, {0x40, 0x00, 0x20, 0x00, 0, 0, 0, 0}), od, ans));
  EXPECT_EQ(text(ans), "582#8000200000000206");
}

TEST(CanopenCodec, PdoPackingByMapping) {
  co::PdoMapping m{};
  m.entries[0] = co::from_mapping_word(0x60400010);  // controlword, 16 bit
  m.entries[1] = co::from_mapping_word(0x607A0020);  // target position, 32 bit
  m.count = 2;
  EXPECT_EQ(m.entries[1].index, 0x607A);
  EXPECT_EQ(m.entries[1].bits, 32);
  EXPECT_EQ(co::mapping_word(m.entries[0]), 0x60400010u);
  EXPECT_EQ(m.bytes(), 6u);
  const std::int64_t values[2] = {0x000F, -2};
  CanFrame f{};
  ASSERT_EQ(co::pack_pdo(m, 0x201, values, false, f), co::CodecStatus::ok);
  EXPECT_EQ(text(f), "201#0F00FEFFFFFF");
  std::uint64_t raw[2] = {};
  ASSERT_EQ(co::unpack_pdo(m, f, raw), co::CodecStatus::ok);
  EXPECT_EQ(raw[0], 0x000Fu);
  EXPECT_EQ(co::sign_extend(raw[1], 32), -2);
  f.len = 5;
  EXPECT_EQ(co::unpack_pdo(m, f, raw), co::CodecStatus::wrong_length);
  const std::int64_t too_big[2] = {0x10000, 0};
  EXPECT_EQ(co::pack_pdo(m, 0x201, too_big, false, f), co::CodecStatus::invalid_argument);
  co::PdoMapping bad = m;
  bad.entries[1].bits = 12;
  EXPECT_EQ(co::pack_pdo(bad, 0x201, values, false, f), co::CodecStatus::invalid_argument);
  // CAN FD: a 13-byte mapping travels in a 16-byte frame.
  co::PdoMapping big{};
  big.entries = {co::from_mapping_word(0x60410010), co::from_mapping_word(0x60610008),
                 co::from_mapping_word(0x60640020), co::from_mapping_word(0x606C0020),
                 co::from_mapping_word(0x60770010)};
  big.count = 5;
  const std::int64_t v5[5] = {0x0637, 8, 100000, -5, -1000};
  EXPECT_EQ(co::pack_pdo(big, 0x181, v5, false, f), co::CodecStatus::invalid_argument);
  ASSERT_EQ(co::pack_pdo(big, 0x181, v5, true, f), co::CodecStatus::ok);
  EXPECT_EQ(f.len, 16);
  std::uint64_t r5[5] = {};
  ASSERT_EQ(co::unpack_pdo(big, f, r5), co::CodecStatus::ok);
  EXPECT_EQ(co::sign_extend(r5[4], 16), -1000);
  EXPECT_EQ(co::sign_extend(r5[2], 32), 100000);
}

TEST(CanopenCodec, ErrorFrameDecoding) {
  CanFrame f{};
  f.flags = retro::hal::can_flag::error;
  f.id = 0x040 | 0x004 | 0x200;  // bus-off + controller + counters
  f.len = 8;
  f.data[1] = 0x20 | 0x01;  // tx passive, rx overflow
  f.data[6] = 128;
  f.data[7] = 3;
  retro::hal::CanErrorInfo info{};
  ASSERT_TRUE(retro::hal::decode_error_frame(f, info));
  EXPECT_TRUE(info.bus_off);
  EXPECT_TRUE(info.error_passive);
  EXPECT_TRUE(info.controller_overflow);
  EXPECT_FALSE(info.restarted);
  EXPECT_EQ(info.tx_error_count, 128);
  EXPECT_EQ(info.rx_error_count, 3);
  EXPECT_FALSE(retro::hal::decode_error_frame(frame(0x040, {}), info));
  EXPECT_TRUE(retro::hal::is_valid_fd_length(48));
  EXPECT_FALSE(retro::hal::is_valid_fd_length(9));
  EXPECT_EQ(retro::hal::fd_round_up_length(13), 16u);
}

TEST(Cia402, StatuswordsFromDriveManuals) {
  // Typical statuswords of commercial drives (remote, voltage and target-reached bits set).
  EXPECT_EQ(ds::decode_statusword(0x0250), ds::PowerState::switch_on_disabled);
  EXPECT_EQ(ds::decode_statusword(0x0231), ds::PowerState::ready_to_switch_on);
  EXPECT_EQ(ds::decode_statusword(0x0233), ds::PowerState::switched_on);
  EXPECT_EQ(ds::decode_statusword(0x0637), ds::PowerState::operation_enabled);
  EXPECT_EQ(ds::decode_statusword(0x0617), ds::PowerState::quick_stop_active);
  EXPECT_EQ(ds::decode_statusword(0x021F), ds::PowerState::fault_reaction_active);
  EXPECT_EQ(ds::decode_statusword(0x0218), ds::PowerState::fault);
  EXPECT_EQ(ds::decode_statusword(0x0000), ds::PowerState::not_ready_to_switch_on);
  for (int s = 0; s <= static_cast<int>(ds::PowerState::fault); ++s) {
    const auto p = static_cast<ds::PowerState>(s);
    EXPECT_EQ(ds::decode_statusword(ds::encode_statusword(p)), p) << ds::to_string(p);
  }
}

TEST(Cia402, MasterBringsDriveToOperationEnabledAndBack) {
  bool phase = false;
  ds::PowerState s = ds::PowerState::not_ready_to_switch_on;
  std::uint16_t prev = 0;
  std::string cws;
  for (int i = 0; i < 6; ++i) {
    const std::uint16_t c = ds::next_controlword(s, ds::Target::operation_enabled, phase);
    char b[8];
    std::snprintf(b, sizeof b, "%02X ", c);
    cws += b;
    s = ds::drive_transition(s, c, prev, false);
    prev = c;
  }
  EXPECT_EQ(s, ds::PowerState::operation_enabled);
  EXPECT_EQ(cws, "00 06 07 0F 0F 0F ");  // wait, shutdown, switch on, enable operation (CiA 402)
  // Quick stop, then it stays there even if enable is requested; disable voltage leaves it.
  s = ds::drive_transition(s, ds::next_controlword(s, ds::Target::quick_stop, phase), prev, false);
  EXPECT_EQ(s, ds::PowerState::quick_stop_active);
  s = ds::drive_transition(s, ds::next_controlword(s, ds::Target::operation_enabled, phase), ds::cw::quick_stop, false);
  EXPECT_EQ(s, ds::PowerState::quick_stop_active);
  s = ds::drive_transition(s, ds::next_controlword(s, ds::Target::disabled, phase), ds::cw::quick_stop, false);
  EXPECT_EQ(s, ds::PowerState::switch_on_disabled);
  // Fault: reaction, fault, then reset needs a rising edge of bit 7.
  s = ds::drive_transition(ds::PowerState::operation_enabled, ds::cw::enable_operation, ds::cw::enable_operation, true);
  EXPECT_EQ(s, ds::PowerState::fault_reaction_active);
  s = ds::drive_transition(s, ds::cw::enable_operation, ds::cw::enable_operation, true);
  EXPECT_EQ(s, ds::PowerState::fault);
  EXPECT_EQ(ds::drive_transition(s, ds::cw::fault_reset, ds::cw::fault_reset, false), ds::PowerState::fault);  // no edge
  phase = false;
  std::uint16_t c1 = ds::next_controlword(s, ds::Target::disabled, phase);
  std::uint16_t c2 = ds::next_controlword(s, ds::Target::disabled, phase);
  EXPECT_EQ(c1, ds::cw::fault_reset);
  EXPECT_EQ(c2, ds::cw::disable_voltage);
  EXPECT_EQ(ds::drive_transition(s, c1, c2, false), ds::PowerState::switch_on_disabled);
  EXPECT_EQ(ds::drive_transition(s, c1, c2, true), ds::PowerState::fault);  // fault still present
  // Controlword table 37 decoding.
  EXPECT_EQ(ds::decode_controlword(0x0006), ds::Command::shutdown);
  EXPECT_EQ(ds::decode_controlword(0x000B), ds::Command::quick_stop);
  EXPECT_EQ(ds::decode_controlword(0x000D), ds::Command::disable_voltage);
  EXPECT_EQ(ds::decode_controlword(0x001F), ds::Command::enable_operation);  // mode-specific bit 4 ignored
}

TEST(AxisUnits, ConversionsAndQuantisation) {
  retro::hal::AxisUnits u{};
  u.increments_per_motor_rev = 4096;
  u.gear_ratio = 50;
  u.rated_torque_Nm = 2.0;
  ASSERT_TRUE(u.valid());
  // One joint revolution = 4096 * 50 increments.
  std::int32_t inc = 0;
  EXPECT_EQ(u.position_from_si(2 * M_PI, inc), retro::hal::UnitStatus::ok);
  EXPECT_EQ(inc, 204800);
  EXPECT_DOUBLE_EQ(u.position_to_si(204800), 2 * M_PI);
  for (double q : {-2.7, -0.3, 0.0, 0.123456, 1.9}) {
    ASSERT_EQ(u.position_from_si(q, inc), retro::hal::UnitStatus::ok);
    EXPECT_LE(std::fabs(u.position_to_si(inc) - q), 0.5 * u.rad_per_increment() * (1 + 1e-9));
  }
  // Torque: 1000 per mille = rated torque at the motor = 2 N m * 50 at the joint.
  std::int16_t pm = 0;
  EXPECT_EQ(u.torque_from_si(100.0, pm), retro::hal::UnitStatus::ok);
  EXPECT_EQ(pm, 1000);
  EXPECT_DOUBLE_EQ(u.torque_to_si(-500), -50.0);
  EXPECT_EQ(u.torque_from_si(1e9, pm), retro::hal::UnitStatus::out_of_range);
  EXPECT_EQ(pm, 32767);
  EXPECT_EQ(u.torque_from_si(NAN, pm), retro::hal::UnitStatus::not_finite);
  EXPECT_EQ(pm, 0);
  u.sign = -1;
  u.position_offset_rad = 0.5;
  ASSERT_EQ(u.position_from_si(0.5 + 2 * M_PI, inc), retro::hal::UnitStatus::ok);
  EXPECT_EQ(inc, -204800);
  std::int32_t v = 0;
  ASSERT_EQ(u.velocity_from_si(1.0, v), retro::hal::UnitStatus::ok);
  EXPECT_NEAR(u.velocity_to_si(v), 1.0, u.rad_per_increment());
  u.gear_ratio = 0;
  EXPECT_FALSE(u.valid());
}

TEST(CommandLimiter, StepIsShapedWithinRateAccelAndJerk) {
  retro::hal::LimiterSettings s{};
  s.value_min = -2;
  s.value_max = 2;
  s.rate_max = 1.0;
  s.accel_max = 10.0;
  s.jerk_max = 1000.0;
  retro::hal::CommandLimiter lim;
  lim.reset(0.0);
  const double dt = 1e-3;
  double v[2000];
  for (int i = 0; i < 2000; ++i) v[i] = lim.apply(s, 1.5, dt);
  double prev_r = 0, prev_a = 0, prev = 0;
  for (int i = 0; i < 2000; ++i) {
    const double r = (v[i] - prev) / dt, a = (r - prev_r) / dt, j = (a - prev_a) / dt;
    ASSERT_LE(std::fabs(r), 1.0 + 1e-9) << i;
    ASSERT_LE(std::fabs(a), 10.0 + 1e-6) << i;
    ASSERT_LE(std::fabs(j), 1000.0 + 1e-3) << i;
    prev = v[i];
    prev_r = r;
    prev_a = a;
  }
  EXPECT_GT(v[1999], 1.0);  // it moved toward the target
  EXPECT_GT(lim.limited(), 0u);
  EXPECT_EQ(lim.apply(s, NAN, dt), v[1999]);  // NaN holds
  lim.reset(1.99);
  s.accel_max = 0;
  s.jerk_max = 0;
  s.rate_max = 0;
  EXPECT_EQ(lim.apply(s, 5.0, dt), 2.0);  // value clamp
}

TEST(BusLoad, FrameBitCountsMatchTheCanSpecification) {
  // Classic CAN, 11-bit id: 111 bits for 8 bytes, 135 with worst-case stuffing (55 + 10 n; Davis et al.).
  EXPECT_EQ(retro::hal::classic_frame_bits(8, false), 111u);
  EXPECT_EQ(retro::hal::classic_frame_bits(8, true), 135u);
  for (std::size_t n = 0; n <= 8; ++n) EXPECT_EQ(retro::hal::classic_frame_bits(n, true), 55u + 10u * n) << n;
  const auto fd = retro::hal::fd_frame_bits(64, false);
  EXPECT_EQ(fd.nominal_bits, 29u);
  EXPECT_EQ(fd.data_bits, 1u + 4u + 512u + 4u + 21u + 7u + 1u);
}

TEST(CanopenCodec, HotPathsAllocateNothing) {
  TestDictionary od;
  od.size = 30;
  co::SdoServer server;
  co::SdoClient client;
  co::PdoMapping m{};
  m.entries[0] = co::from_mapping_word(0x60410010);
  m.entries[1] = co::from_mapping_word(0x60640020);
  m.count = 2;
  std::uint64_t sum = 0;
  RETRO_EXPECT_NO_ALLOCATION({
    for (int k = 0; k < 100; ++k) {
      CanFrame f{}, g{};
      const std::int64_t vals[2] = {0x0637, k * 1000};
      (void)co::pack_pdo(m, 0x181, vals, false, f);
      std::uint64_t raw[2];
      if (co::unpack_pdo(m, f, raw) == co::CodecStatus::ok) sum += raw[1];
      (void)co::encode_sync(0, f);
      (void)co::encode_nmt(co::NmtCommand::start, 0, f);
      CanFrame req{}, ans{};
      (void)client.start_upload(1, 0x1008, 0, k, 1000, req);
      for (int guard = 0; guard < 10; ++guard) {
        if (!server.on_frame(1, req, od, ans)) break;
        if (!client.on_frame(ans, k, req)) break;
      }
      sum += client.size();
      bool ph = false;
      sum += ds::next_controlword(ds::decode_statusword(0x0231), ds::Target::operation_enabled, ph);
      (void)g;
    }
  });
  EXPECT_EQ(sum, 100u * 30u + 100u * 0x07u + 1000u * 4950u);
}
