// The canopen HAL against the drive emulator over the socketpair transport (real sai code on both
// ends, issue 17 §4): frame sizes and bus load, units round trip, the 402 state decoding, the
// SDO client (expedited, segmented, abort codes), bring-up of 7 drives with the configuration
// read back from the drives, SYNC cadence and PDO contents, and each fault (heartbeat loss,
// EMCY, bus-off, missing / corrupted TPDOs, a drive that refuses to enable, an SDO abort at
// bring-up) ending in a latched fault with the right code; quick stop and fault reset.
#include <linux/can/error.h>

#include <cmath>

#include <gtest/gtest.h>

#include "hal/socketcan/canopen.hpp"
#include "hal/socketcan/sdo_client.hpp"
#include "support/canopen_rig.hpp"

namespace sai::hal::socketcan {
namespace {

using test::CanopenRig;

TEST(CanopenFrames, FrameBitsAndBusLoad) {
  EXPECT_EQ(frame_bits(0, false), 47);  // SYNC
  EXPECT_EQ(frame_bits(8, false), 111);
  EXPECT_EQ(frame_bits(8, true), 135);  // + 24 worst-case stuff bits
  EXPECT_EQ(frame_bits(6, true), 115);
  const BusLoad b = bus_load(7, 1000.0, 1000000);
  EXPECT_EQ(b.frames_per_cycle, 22);
  EXPECT_EQ(b.bits_per_cycle, 55 + 7 * (115 + 135 + 115));
  EXPECT_GT(b.load, 1.0);  // 7 drives do not fit at 1 kHz on 1 Mbit/s
  EXPECT_NEAR(b.max_rate_hz, 1e6 / b.bits_per_cycle, 1e-9);
  EXPECT_LT(bus_load(7, 250.0, 1000000).load, 1.0);
}

TEST(CanopenUnits, CountsRoundTrip) {
  for (int dir : {1, -1}) {
    JointUnits u;
    u.counts_per_rev = 16384;
    u.gear_ratio = 121.5;
    u.direction = dir;
    u.offset_rad = 0.3;
    for (double q : {-3.0, -0.5, 0.0, 0.3, 1.234567, 6.0}) {
      const std::int32_t c = u.to_counts(q);
      EXPECT_NEAR(u.from_counts(c), q, 0.5 / u.counts_per_rad() + 1e-12) << q;
      EXPECT_EQ(u.to_counts(u.from_counts(c)), c);
    }
    for (double v : {-1.0, 0.0, 0.01, 0.7}) {
      EXPECT_NEAR(u.from_counts_per_s(u.to_counts_per_s(v)), v, 0.5 / u.counts_per_rad() + 1e-12);
    }
    EXPECT_EQ(u.to_counts(0.3 + 2 * M_PI), dir * 16384 * 121.5);  // one joint turn
  }
}

TEST(Cia402, StatuswordDecodeAndControlwordPath) {
  for (auto s :
       {DriveState::kNotReadyToSwitchOn, DriveState::kSwitchOnDisabled,
        DriveState::kReadyToSwitchOn, DriveState::kSwitchedOn, DriveState::kOperationEnabled,
        DriveState::kQuickStopActive, DriveState::kFaultReactionActive, DriveState::kFault}) {
    EXPECT_EQ(decode_statusword(statusword_for(s) | kSwRemote | kSwTargetReached), s)
        << to_string(s);
  }
  EXPECT_EQ(decode_statusword(0x0637), DriveState::kOperationEnabled);
  EXPECT_EQ(next_controlword(DriveState::kSwitchOnDisabled, true, false), kCwShutdown);
  EXPECT_EQ(next_controlword(DriveState::kReadyToSwitchOn, true, false), kCwSwitchOn);
  EXPECT_EQ(next_controlword(DriveState::kSwitchedOn, true, false), kCwEnableOperation);
  EXPECT_EQ(next_controlword(DriveState::kOperationEnabled, true, true), kCwQuickStop);
  EXPECT_EQ(next_controlword(DriveState::kQuickStopActive, true, false), kCwEnableOperation);
  EXPECT_EQ(next_controlword(DriveState::kOperationEnabled, false, false), kCwShutdown);
}

TEST(CanTransport, SocketPairCarriesFramesAndErrorFrames) {
  auto pair = SocketPairTransport::create_pair("t");
  ASSERT_TRUE(pair.has_value());
  auto& [a, b] = *pair;
  CanFrame f = make_frame(0x183, {1, 2, 3});
  ASSERT_EQ(a->send(f), IoResult::kOk);
  CanFrame g{};
  ASSERT_EQ(b->receive(g), IoResult::kOk);
  EXPECT_EQ(cob_id(g), 0x183u);
  EXPECT_EQ(g.can_dlc, 3);
  EXPECT_EQ(g.data[2], 3);
  EXPECT_EQ(b->receive(g), IoResult::kEmpty);
  CanFrame passive{};
  passive.can_id = CAN_ERR_FLAG | CAN_ERR_CRTL;
  passive.can_dlc = CAN_ERR_DLC;
  passive.data[1] = CAN_ERR_CRTL_TX_PASSIVE;
  a->send(passive);
  ASSERT_EQ(b->receive(g), IoResult::kOk);
  EXPECT_EQ(b->bus_state(), BusState::kPassive);
  CanFrame off{};
  off.can_id = CAN_ERR_FLAG | CAN_ERR_BUSOFF;
  off.can_dlc = CAN_ERR_DLC;
  a->send(off);
  ASSERT_EQ(b->receive(g), IoResult::kOk);
  EXPECT_EQ(b->bus_state(), BusState::kBusOff);
  EXPECT_EQ(b->counters().bus_off_events.load(), 1u);
  EXPECT_NE(describe_frame(off).find("bus-off"), std::string::npos) << describe_frame(off);
}

TEST(CanTransport, RawSocketCanGivesAClearErrorHere) {
  // The raw PF_CAN transport is real code; on a kernel without PF_CAN (this VM) or without the
  // interface it must fail with a readable error, never crash.
  auto t = SocketCanTransport::open("vcan0");
  if (t) GTEST_SKIP() << "vcan0 exists here";
  EXPECT_NE(t.error().message.find("vcan0"), std::string::npos) << t.error().message;
  auto bad = SocketCanTransport::open("a-very-long-interface-name");
  ASSERT_FALSE(bad.has_value());
  EXPECT_NE(bad.error().message.find("1..15"), std::string::npos) << bad.error().message;
}

TEST(CanopenSdo, ExpeditedSegmentedAndAborts) {
  auto pair = SocketPairTransport::create_pair("sdo");
  ASSERT_TRUE(pair.has_value());
  DriveEmulator emu(std::move(pair->second),
                    {EmulatedDriveParams{5, 0.005, 0, "drive five, segmented"}});
  emu.start();
  SdoClient sdo(*pair->first, 1000);
  auto type = sdo.read_u32(5, 0x1000, 0);
  ASSERT_TRUE(type.has_value()) << type.error().message;
  EXPECT_EQ(*type, 0x00020192u);
  auto name = sdo.read_string(5, 0x1008, 0);  // 21 bytes: segmented upload
  ASSERT_TRUE(name.has_value()) << name.error().message;
  EXPECT_EQ(*name, "drive five, segmented");
  const std::string label = "joint 5 of the left arm, wrist roll";  // segmented download
  ASSERT_TRUE(sdo.download(5, 0x2000, 0, {label.begin(), label.end()}).has_value());
  auto back = sdo.read_string(5, 0x2000, 0);
  ASSERT_TRUE(back.has_value());
  EXPECT_EQ(*back, label);
  ASSERT_TRUE(sdo.write_verify(5, 0x1017, 0, 77, 2).has_value());
  EXPECT_EQ(emu.object(5, 0x1017, 0), 77u);

  auto ro = sdo.write(5, 0x6041, 0, 1, 2);
  ASSERT_FALSE(ro.has_value());
  EXPECT_NE(ro.error().message.find("0x06010002"), std::string::npos) << ro.error().message;
  EXPECT_NE(ro.error().message.find("read only"), std::string::npos) << ro.error().message;
  auto none = sdo.read_u32(5, 0x5000, 0);
  ASSERT_FALSE(none.has_value());
  EXPECT_NE(none.error().message.find("does not exist"), std::string::npos) << none.error().message;
  auto len = sdo.write(5, 0x1017, 0, 1, 4);
  ASSERT_FALSE(len.has_value());
  EXPECT_NE(len.error().message.find("0x06070012"), std::string::npos) << len.error().message;
  auto mode = sdo.write(5, 0x6060, 0, 3, 1);  // profile velocity: not supported by the emulator
  ASSERT_FALSE(mode.has_value());
  EXPECT_NE(mode.error().message.find("invalid value"), std::string::npos) << mode.error().message;
  // Mapping a valid PDO is refused (CiA 301: invalidate it first).
  auto map = sdo.write(5, 0x1A00, 1, 0x60410010, 4);
  ASSERT_FALSE(map.has_value());
  EXPECT_NE(map.error().message.find("0x06010000"), std::string::npos) << map.error().message;
  emu.sdo_abort(5, 0x1018, 1, 0x08000021);
  auto injected = sdo.read_u32(5, 0x1018, 1);
  ASSERT_FALSE(injected.has_value());
  EXPECT_NE(injected.error().message.find("node 5 object 0x1018:01"), std::string::npos);
  EXPECT_NE(injected.error().message.find("local control"), std::string::npos)
      << injected.error().message;
  auto silent = SdoClient(*pair->first, 100).read_u32(9, 0x1000, 0);
  ASSERT_FALSE(silent.has_value());
  EXPECT_EQ(silent.error().code, ErrorCode::kTimeout);
  EXPECT_NE(silent.error().message.find("node 9"), std::string::npos) << silent.error().message;
}

TEST(CanopenMaster, BringsUpSevenDrivesAndTheConfigurationReadsBack) {
  CanopenRig r(test::jaco2_model());
  auto* emu = r.emulator;
  for (int n = 1; n <= 7; ++n) {
    EXPECT_EQ(emu->nmt_state(n), NmtState::kOperational) << n;
    EXPECT_EQ(emu->object(n, 0x1017, 0), 20u);
    EXPECT_EQ(emu->object(n, 0x6060, 0), 9u);  // CSV
    EXPECT_EQ(emu->object(n, 0x1600, 0), 2u);
    EXPECT_EQ(emu->object(n, 0x1600, 1), 0x60400010u);
    EXPECT_EQ(emu->object(n, 0x1600, 2), 0x60FF0020u);
    EXPECT_EQ(emu->object(n, 0x1400, 1), 0x200u + n);
    EXPECT_EQ(emu->object(n, 0x1400, 2), 1u);
    EXPECT_EQ(emu->object(n, 0x1A00, 0), 3u);
    EXPECT_EQ(emu->object(n, 0x1A00, 1), 0x60410010u);
    EXPECT_EQ(emu->object(n, 0x1A00, 2), 0x60640020u);
    EXPECT_EQ(emu->object(n, 0x1A00, 3), 0x60770010u);
    EXPECT_EQ(emu->object(n, 0x1A01, 1), 0x606C0020u);
    EXPECT_EQ(emu->object(n, 0x1A01, 2), 0x603F0010u);
    EXPECT_EQ(emu->object(n, 0x1801, 1), 0x280u + n);
    EXPECT_EQ(emu->object(n, 0x608F, 1), 16384u);
    EXPECT_EQ(emu->object(n, 0x6091, 1), n <= 4 ? 160000u : 121000u);
    EXPECT_EQ(emu->object(n, 0x6091, 2), 1000u);
    const double vmax = test::jaco2_model().arms[0].limits[static_cast<std::size_t>(n - 1)].vel_max;
    EXPECT_NEAR(
        static_cast<double>(*emu->object(n, 0x607F, 0)),
        vmax * r.config.arms[0].joints[static_cast<std::size_t>(n - 1)].units.counts_per_rad() *
            1.05,
        1.0);
    EXPECT_EQ(emu->state(n), DriveState::kSwitchOnDisabled);
  }
  ASSERT_TRUE(r.enable_all()) << describe_fault_code(r.state.fault_code);
  for (int j = 0; j < 7; ++j) {
    EXPECT_EQ(r.arm->drive_state(j), DriveState::kOperationEnabled);
    EXPECT_EQ(emu->state(j + 1), DriveState::kOperationEnabled);
  }
  // The positions read are the home pose the drives started at (units and offsets applied).
  for (int j = 0; j < 7; ++j) {
    EXPECT_NEAR(r.state.position[static_cast<std::size_t>(j)],
                test::jaco2_model().arms[0].home[static_cast<std::size_t>(j)], 1e-5)
        << j;
  }
}

TEST(CanopenMaster, SyncCadenceAndPdoContents) {
  CanopenRig r(test::jaco2_model());
  ASSERT_TRUE(r.enable_all());
  const auto s0 = r.arm->stats();
  const auto emu_syncs0 = r.emulator->syncs();
  r.cmd.velocity.fill(0.0);
  r.cmd.velocity[3] = 0.2;   // node 4, direction -1
  r.cmd.velocity[6] = -0.1;  // node 7
  for (int i = 0; i < 300; ++i) r.cycle();
  const auto s1 = r.arm->stats();
  // One SYNC and one RPDO per drive per cycle.
  EXPECT_EQ(s1.cycles - s0.cycles, 300u);
  EXPECT_EQ(s1.syncs - s0.syncs, 300u);
  EXPECT_EQ(s1.rpdos - s0.rpdos, 7u * 300u);
  ASSERT_TRUE(r.until([&] { return r.emulator->syncs() - emu_syncs0 >= 300; }, 10.0, false));
  // Two TPDOs per drive per SYNC (allow for the VM stalling a few cycles).
  EXPECT_GE(s1.tpdos - s0.tpdos, 2u * 7u * 280u);
  const auto& units = r.config.arms[0].joints;
  EXPECT_EQ(static_cast<std::int32_t>(*r.emulator->object(4, 0x60FF, 0)),
            units[3].units.to_counts_per_s(0.2));
  EXPECT_LT(static_cast<std::int32_t>(*r.emulator->object(4, 0x60FF, 0)), 0);  // direction -1
  EXPECT_EQ(static_cast<std::int32_t>(*r.emulator->object(7, 0x60FF, 0)),
            units[6].units.to_counts_per_s(-0.1));
  EXPECT_EQ(*r.emulator->object(1, 0x60FF, 0), 0u);
  EXPECT_EQ(*r.emulator->object(3, 0x6040, 0), kCwEnableOperation);
  // The measured velocity and position follow (first-order motor), in rad.
  EXPECT_NEAR(r.state.velocity[3], 0.2, 0.01);
  EXPECT_NEAR(r.state.velocity[6], -0.1, 0.01);
  const double q3 = units[3].units.from_counts(r.emulator->position(4));
  EXPECT_NEAR(r.state.position[3], q3, 0.2 * 0.01);  // at most ~a cycle apart
  EXPECT_GT(r.state.position[3], test::jaco2_model().arms[0].home[3] + 0.03);
  EXPECT_EQ(s1.fault_code, 0u);
}

TEST(CanopenFaults, HeartbeatLossFaultsNamingTheNode) {
  CanopenRig r(test::jaco2_model());
  ASSERT_TRUE(r.enable_all());
  r.emulator->stop_heartbeat(3);
  ASSERT_TRUE(r.until([&] { return r.last == HalStatus::kFault; }));
  EXPECT_EQ(r.state.state, DeviceState::kFault);
  EXPECT_EQ(fault_kind(r.state.fault_code), FaultKind::kHeartbeat);
  EXPECT_EQ(fault_node(r.state.fault_code), 3);
  EXPECT_NE(r.arm->describe_fault(r.state.fault_code).find("heartbeat of node 3"),
            std::string::npos);
}

TEST(CanopenFaults, EmcyIsDecodedIntoTheFault) {
  CanopenRig r(test::jaco2_model());
  ASSERT_TRUE(r.enable_all());
  r.emulator->emergency(5, 0x2310, 0x03, {0xDE, 0xAD, 0xBE, 0xEF, 0x01});
  ASSERT_TRUE(r.until([&] { return r.last == HalStatus::kFault; }));
  EXPECT_EQ(fault_kind(r.state.fault_code), FaultKind::kEmcy);
  EXPECT_EQ(fault_node(r.state.fault_code), 5);
  EXPECT_EQ(fault_detail(r.state.fault_code), 0x2310);
  const std::string text = r.arm->describe_fault(r.state.fault_code);
  EXPECT_NE(text.find("0x2310 (current)"), std::string::npos) << text;
  EXPECT_NE(text.find("error register 0x03"), std::string::npos) << text;
  EXPECT_NE(text.find("DE AD BE EF 01"), std::string::npos) << text;
  EXPECT_NE(text.find("joint 5"), std::string::npos) << text;
}

TEST(CanopenFaults, DriveFaultWithoutEmcyReportsTheErrorCodeAndResets) {
  CanopenRig r(test::jaco2_model());
  ASSERT_TRUE(r.enable_all());
  // A drive that faults: the statusword Fault bit with 0x603F = 0x4310 (temperature).
  r.emulator->fault_silently(2, 0x4310);
  ASSERT_TRUE(r.until([&] { return r.last == HalStatus::kFault; }));
  EXPECT_EQ(fault_kind(r.state.fault_code), FaultKind::kDriveFault);
  EXPECT_EQ(fault_node(r.state.fault_code), 2);
  EXPECT_EQ(fault_detail(r.state.fault_code), 0x4310);
  EXPECT_NE(r.arm->describe_fault(r.state.fault_code).find("temperature"), std::string::npos);
  ASSERT_TRUE(r.until([&] { return r.arm->drive_state(1) == DriveState::kFault; }));
  // Reset (what the servo loop does): disable + enable sends the fault-reset edge.
  r.arm->disable();
  r.cycle();
  r.arm->enable();
  ASSERT_TRUE(r.until([&] { return r.state.state == DeviceState::kEnabled; }))
      << r.arm->describe_fault(r.state.fault_code);
  EXPECT_EQ(r.state.fault_code, 0u);
  EXPECT_EQ(r.emulator->state(2), DriveState::kOperationEnabled);
  EXPECT_EQ(*r.emulator->object(2, 0x603F, 0), 0u);
}

TEST(CanopenFaults, BusOffFaults) {
  CanopenRig r(test::jaco2_model());
  ASSERT_TRUE(r.enable_all());
  r.emulator->bus_off();
  ASSERT_TRUE(r.until([&] { return r.last == HalStatus::kFault; }));
  EXPECT_EQ(fault_kind(r.state.fault_code), FaultKind::kBusOff);
  EXPECT_EQ(r.arm->stats().bus, BusState::kBusOff);
  // A reset while the bus is still off faults again.
  r.arm->disable();
  r.arm->enable();
  r.cycle();
  EXPECT_EQ(fault_kind(r.state.fault_code), FaultKind::kBusOff);
}

TEST(CanopenFaults, MissingTpdosFaultAfterTheConfiguredCycles) {
  CanopenRig r(test::jaco2_model());
  ASSERT_TRUE(r.enable_all());
  const auto missed0 = r.arm->stats().tpdo_missed;
  r.emulator->lose_tpdos(2, 10);  // fewer than tpdo_miss_limit (40): counted, no fault
  for (int i = 0; i < 100; ++i) r.cycle();
  EXPECT_GE(r.arm->stats().tpdo_missed - missed0, 10u);
  EXPECT_EQ(r.state.fault_code, 0u);
  r.emulator->lose_tpdos(2, -1);
  ASSERT_TRUE(r.until([&] { return r.last == HalStatus::kFault; }));
  EXPECT_EQ(fault_kind(r.state.fault_code), FaultKind::kTpdoMissing);
  EXPECT_EQ(fault_node(r.state.fault_code), 2);
  EXPECT_GE(fault_detail(r.state.fault_code), 40);
}

TEST(CanopenFaults, CorruptedAndLateTpdosAreCountedNotUsed) {
  CanopenRig r(test::jaco2_model());
  ASSERT_TRUE(r.enable_all());
  r.emulator->corrupt_tpdos(6, 5);
  r.emulator->delay_tpdos(4, 10000, 5);  // 10 ms late: arrive in a later cycle
  for (int i = 0; i < 100; ++i) r.cycle();
  const auto s = r.arm->stats();
  EXPECT_GE(s.bad_frames, 10u);  // two wrong-length TPDOs per corrupted SYNC
  EXPECT_GE(s.tpdo_missed, 6u);  // 5 corrupted + the late ones (how many: the VM's pace)
  EXPECT_EQ(s.fault_code, 0u);
  r.emulator->corrupt_tpdos(6, -1);
  ASSERT_TRUE(r.until([&] { return r.last == HalStatus::kFault; }));
  EXPECT_EQ(fault_kind(r.state.fault_code), FaultKind::kTpdoMissing);
  EXPECT_EQ(fault_node(r.state.fault_code), 6);
}

TEST(CanopenFaults, DriveThatRefusesToEnableTimesOut) {
  CanopenRig r(test::jaco2_model());
  r.emulator->refuse_enable(6);
  r.arm->enable();
  ASSERT_TRUE(r.until([&] { return r.last == HalStatus::kFault; }));
  EXPECT_EQ(fault_kind(r.state.fault_code), FaultKind::kEnableTimeout);
  EXPECT_EQ(fault_node(r.state.fault_code), 6);
  EXPECT_NE(r.arm->describe_fault(r.state.fault_code).find("switched on"), std::string::npos)
      << r.arm->describe_fault(r.state.fault_code);
}

TEST(CanopenFaults, SdoAbortAtBringUpNamesJointNodeAndObject) {
  CanopenRig r(test::jaco2_model(), "", /*bring_up=*/false);
  r.emulator->sdo_abort(4, 0x6060, 0, 0x06090030);
  auto up = r.arm->bring_up();
  ASSERT_FALSE(up.has_value());
  const std::string& m = up.error().message;
  EXPECT_NE(m.find("joint 4"), std::string::npos) << m;
  EXPECT_NE(m.find("node 4 object 0x6060:00"), std::string::npos) << m;
  EXPECT_NE(m.find("0x06090030"), std::string::npos) << m;
  EXPECT_NE(m.find("invalid value"), std::string::npos) << m;
}

TEST(CanopenFaults, MissingNodeAtBringUp) {
  // The config names node 8 for a joint; no such drive on the bus.
  auto c = parse_canopen_config(test::canopen_yaml(7), "x.yaml");
  ASSERT_TRUE(c.has_value());
  c->boot_timeout_ms = 300;
  c->arms[0].joints[6].node = 8;
  auto pair = SocketPairTransport::create_pair("m");
  std::vector<EmulatedDriveParams> drives;
  for (int n = 1; n <= 7; ++n) drives.push_back({n, 0.005, 0, "d"});
  auto emu = std::make_unique<DriveEmulator>(std::move(pair->second), drives);
  emu->start();
  CanopenArm arm(std::move(pair->first), *c, c->arms[0], test::jaco2_model().arms[0]);
  arm.attach_emulator(std::move(emu));
  auto up = arm.bring_up();
  ASSERT_FALSE(up.has_value());
  EXPECT_NE(up.error().message.find("node(s) 8"), std::string::npos) << up.error().message;
}

TEST(CanopenMaster, QuickStopOnEstopAndBack) {
  CanopenRig r(test::jaco2_model());
  ASSERT_TRUE(r.enable_all());
  r.cmd.velocity.fill(0.1);
  for (int i = 0; i < 50; ++i) r.cycle();
  r.arm->request_stop(StopRequest::kHold);  // config: quick stop on e-stop only
  for (int i = 0; i < 20; ++i) r.cycle();
  EXPECT_EQ(r.emulator->state(1), DriveState::kOperationEnabled);
  r.arm->request_stop(StopRequest::kEstop);
  ASSERT_TRUE(r.until([&] {
    for (int n = 1; n <= 7; ++n) {
      if (r.emulator->state(n) != DriveState::kQuickStopActive) return false;
    }
    return true;
  }));
  EXPECT_EQ(r.arm->controlword(0), kCwQuickStop);
  ASSERT_TRUE(r.until([&] { return std::abs(r.emulator->velocity(1)) < 1.0; }));  // ramped down
  r.arm->request_stop(StopRequest::kNone);
  ASSERT_TRUE(r.until([&] { return r.state.state == DeviceState::kEnabled; }));
  EXPECT_EQ(r.emulator->state(1), DriveState::kOperationEnabled);
  EXPECT_EQ(r.state.fault_code, 0u);
}

TEST(CanopenMaster, CyclicSynchronousPositionMode) {
  CanopenRig r(test::jaco2_model(), "  mode: csp\n");
  EXPECT_EQ(r.emulator->object(1, 0x6060, 0), 8u);
  EXPECT_EQ(r.emulator->object(1, 0x1600, 2), 0x607A0020u);
  ASSERT_TRUE(r.enable_all());
  const double q0 = r.state.position[0];
  r.cmd.velocity.fill(0.0);
  r.cmd.velocity[0] = 0.3;
  for (int i = 0; i < 500; ++i) r.cycle();
  r.cmd.velocity[0] = 0.0;
  for (int i = 0; i < 20; ++i) r.cycle();
  // ~0.5 s at 0.3 rad/s (the period measured per cycle, so VM stalls count too).
  EXPECT_GT(r.state.position[0] - q0, 0.1);
  EXPECT_EQ(r.state.fault_code, 0u);
}

TEST(CanopenConfig, ErrorsNameFileAndField) {
  auto bad_node = parse_canopen_config(
      "canopen:\n  arms:\n    - joints:\n        - {node: 1}\n        - {node: 200}\n", "bad.yaml");
  ASSERT_FALSE(bad_node.has_value());
  EXPECT_NE(bad_node.error().message.find("bad.yaml"), std::string::npos)
      << bad_node.error().message;
  EXPECT_NE(bad_node.error().message.find("canopen.arms[0].joints[1].node"), std::string::npos)
      << bad_node.error().message;
  auto dup = parse_canopen_config(
      "canopen:\n  arms:\n    - joints:\n        - {node: 3}\n        - {node: 3}\n", "dup.yaml");
  ASSERT_FALSE(dup.has_value());
  EXPECT_NE(dup.error().message.find("used by two joints"), std::string::npos);
  auto typo = parse_canopen_config("canopen:\n  heartbeat: 5\n  arms: []\n", "typo.yaml");
  ASSERT_FALSE(typo.has_value());
  EXPECT_NE(typo.error().message.find("heartbeat"), std::string::npos) << typo.error().message;
  auto mode =
      parse_canopen_config("canopen:\n  mode: pp\n  arms:\n    - joints: [{node: 1}]\n", "m.yaml");
  ASSERT_FALSE(mode.has_value());
  EXPECT_NE(mode.error().message.find("canopen.mode"), std::string::npos) << mode.error().message;
  auto ok = parse_canopen_config(test::canopen_yaml(3), "ok.yaml");
  ASSERT_TRUE(ok.has_value());
  auto count = arm_config_for(*ok, test::jaco2_model(), 0);
  ASSERT_FALSE(count.has_value());
  EXPECT_NE(count.error().message.find("ok.yaml: canopen.arms[0].joints: 3 joints"),
            std::string::npos)
      << count.error().message;
}

TEST(CanopenFrames, DescribeFrameGivesTheCanopenMeaning) {
  EXPECT_NE(describe_frame(make_frame(0x080, {})).find("SYNC"), std::string::npos);
  EXPECT_NE(describe_frame(make_frame(0x703, {0x05})).find("heartbeat node 3: operational"),
            std::string::npos);
  EXPECT_NE(describe_frame(make_frame(0x703, {0x00})).find("boot-up node 3"), std::string::npos);
  EXPECT_NE(describe_frame(nmt_frame(NmtCommand::kStart, 0)).find("NMT start all nodes"),
            std::string::npos)
      << describe_frame(nmt_frame(NmtCommand::kStart, 0));
  EXPECT_NE(
      describe_frame(make_frame(0x085, {0x10, 0x23, 0x01, 0, 0, 0, 0, 0})).find("0x2310 (current)"),
      std::string::npos);
  EXPECT_NE(describe_frame(make_frame(0x584, {0x80, 0x60, 0x60, 0, 0x30, 0, 0x09, 0x06}))
                .find("abort 0x6060:00 code 0x06090030 (invalid value"),
            std::string::npos)
      << describe_frame(make_frame(0x584, {0x80, 0x60, 0x60, 0, 0x30, 0, 0x09, 0x06}));
  EXPECT_NE(describe_frame(make_frame(0x281, {1, 2, 3, 4, 5, 6})).find("TPDO2 node 1"),
            std::string::npos);
}

}  // namespace
}  // namespace sai::hal::socketcan
