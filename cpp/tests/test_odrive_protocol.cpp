// ODrive CANSimple behind the motor-protocol seam: frame layouts against the vendor's published
// protocol (odriverobotics/ODrive docs/can-protocol.rst, tools/odrive-cansimple.dbc: id = node_id << 5
// | cmd_id, little-endian, Set_Input_Pos float32 rev + int16 0.001 rev/s + int16 0.001 N m), the
// seam's unit conversions, and NuFingers on ODrive axes in lock-step with the stand-in.
#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <stdexcept>

#include "robot_rig.hpp"
#include "scape/can/hardware_loop.hpp"
#include "scape/can/odrive_protocol.hpp"

#include "lock_step_allocations.hpp"

using namespace scape;
using namespace scape::can;
using namespace scape::test;

namespace {

constexpr double kTwoPi = 6.28318530717958647692;

MotorRanges odrive_ranges() {
  MotorRanges r;
  r.position = {-60.0, 60.0};
  r.velocity = {-200.0, 200.0};
  r.torque = {-10.0, 10.0};
  r.kp = {0.0, 500.0};
  r.kd = {0.0, 5.0};
  return r;
}

void expect_bytes(const CanFrame& f, uint32_t id, std::initializer_list<int> bytes) {
  EXPECT_EQ(f.id, id);
  ASSERT_EQ(f.len, bytes.size());
  int i = 0;
  for (int b : bytes) EXPECT_EQ(f.data[i++], b) << "byte " << i - 1;
}

CanBackendConfig odrive_backend_config() {
  CanBackendConfig c = backend_config();
  for (CanMotorConfig& m : c.motors) {
    m.protocol = "odrive_cansimple";
    m.ranges = odrive_ranges();
  }
  return c;
}

}  // namespace

TEST(OdriveFrames, IdsAreNodeShiftedByFiveOrCommand) {
  EXPECT_EQ(odrive::frame_id(1, odrive::kSetInputPos), 0x02Cu);
  EXPECT_EQ(odrive::frame_id(3, odrive::kGetEncoderEstimates), 0x069u);
  EXPECT_EQ(odrive::frame_id(63, odrive::kHeartbeat), 0x7E1u);
  EXPECT_EQ(odrive::node_of(0x069), 3u);
  EXPECT_EQ(odrive::cmd_of(0x069), 0x09u);
}

TEST(OdriveFrames, SetInputPosKnownBytes) {
  CanFrame f;
  // 1.0 rev = 0x3F800000; 0.5 rev/s = 500 counts = 0x01F4; -0.25 N m = -250 counts = 0xFF06.
  odrive::encode_input_pos(1, odrive::InputPos{1.0, 0.5, -0.25}, f);
  expect_bytes(f, 0x02C, {0x00, 0x00, 0x80, 0x3F, 0xF4, 0x01, 0x06, 0xFF});
  odrive::InputPos in;
  ASSERT_TRUE(odrive::decode_input_pos(f, in));
  EXPECT_DOUBLE_EQ(in.position, 1.0);
  EXPECT_DOUBLE_EQ(in.vel_ff, 0.5);
  EXPECT_DOUBLE_EQ(in.torque_ff, -0.25);
}

TEST(OdriveFrames, FeedForwardsSaturateAtTheInt16RangeAndNanIsZero) {
  CanFrame f;
  odrive::encode_input_pos(2, odrive::InputPos{NAN, 1e6, -1e6}, f);
  expect_bytes(f, 0x04C, {0x00, 0x00, 0x00, 0x00, 0xFF, 0x7F, 0x00, 0x80});
}

TEST(OdriveFrames, EncoderEstimatesKnownBytes) {
  CanFrame f;
  // -2.5 rev = 0xC0200000, 0.25 rev/s = 0x3E800000.
  odrive::encode_encoder_estimates(3, -2.5, 0.25, f);
  expect_bytes(f, 0x069, {0x00, 0x00, 0x20, 0xC0, 0x00, 0x00, 0x80, 0x3E});
}

TEST(OdriveFrames, HeartbeatKnownBytes) {
  CanFrame f;
  f.id = odrive::frame_id(1, odrive::kHeartbeat);
  f.len = 8;
  const uint8_t bytes[8] = {0x01, 0x00, 0x00, 0x80, 0x08, 0x00, 0x01, 0x80};
  std::memcpy(f.data, bytes, 8);
  odrive::Heartbeat h;
  ASSERT_TRUE(odrive::decode_heartbeat(f, h));
  EXPECT_EQ(h.axis_error, 0x80000001u);
  EXPECT_EQ(h.axis_state, odrive::kAxisStateClosedLoop);
  EXPECT_FALSE(h.motor_error);
  EXPECT_TRUE(h.encoder_error);
  EXPECT_FALSE(h.controller_error);
  EXPECT_TRUE(h.trajectory_done);
  CanFrame g;
  odrive::encode_heartbeat(1, h, g);
  EXPECT_EQ(std::memcmp(f.data, g.data, 8), 0);
}

TEST(OdriveFrames, SetAxisStateKnownBytes) {
  CanFrame f;
  odrive::encode_axis_state(2, odrive::kAxisStateClosedLoop, f);
  expect_bytes(f, 0x047, {0x08, 0, 0, 0, 0, 0, 0, 0});
  odrive::encode_axis_state(2, odrive::kAxisStateIdle, f);
  expect_bytes(f, 0x047, {0x01, 0, 0, 0, 0, 0, 0, 0});
}

TEST(OdriveSeam, CommandsAreInTurnsAndClampedIntoTheRanges) {
  const OdriveProtocol p(odrive_ranges());
  CanFrame f;
  p.command_frame(4, MotorCommand{kTwoPi, kTwoPi * 0.5, 100.0, 1.0, 0.75}, f);
  odrive::InputPos in;
  ASSERT_TRUE(odrive::decode_input_pos(f, in));
  EXPECT_EQ(f.id, 0x08Cu);
  EXPECT_NEAR(in.position, 1.0, 1e-7);
  EXPECT_NEAR(in.vel_ff, 0.5, 1e-12);
  EXPECT_NEAR(in.torque_ff, 0.75, 1e-12);
  p.command_frame(4, MotorCommand{1e3, 0.0, 0.0, 0.0, -1e3}, f);
  ASSERT_TRUE(odrive::decode_input_pos(f, in));
  EXPECT_NEAR(in.position * kTwoPi, 60.0, 1e-5);
  EXPECT_NEAR(in.torque_ff, -10.0, 1e-12);
}

TEST(OdriveSeam, EngageSendsGainsThenClosedLoopAndTheDriveRecoversKpKd) {
  const OdriveProtocol p(odrive_ranges());
  CanFrame f[MotorProtocol::kMaxFrames];
  ASSERT_EQ(p.engage_frames(1, MotorCommand{0.3, 0.0, 100.0, 1.0, 0.0}, f), 4);
  EXPECT_EQ(odrive::cmd_of(f[0].id), odrive::kSetVelGains);
  EXPECT_NEAR(odrive::read_f32(f[0].data), kTwoPi * 1.0, 1e-5);  // vel_gain = 2 pi kd
  EXPECT_EQ(odrive::cmd_of(f[1].id), odrive::kSetPosGain);
  EXPECT_NEAR(odrive::read_f32(f[1].data), 100.0, 1e-5);  // pos_gain = kp / kd
  EXPECT_EQ(odrive::cmd_of(f[2].id), odrive::kSetInputPos);
  EXPECT_EQ(odrive::cmd_of(f[3].id), odrive::kSetAxisState);
  MotorDrive d;
  EXPECT_EQ(p.handle_frame(f[0], 1, d), MotorFrameKind::kSetting);
  EXPECT_EQ(p.handle_frame(f[1], 1, d), MotorFrameKind::kSetting);
  EXPECT_EQ(p.handle_frame(f[2], 1, d), MotorFrameKind::kCommand);
  EXPECT_FALSE(d.enabled);
  EXPECT_EQ(p.handle_frame(f[3], 1, d), MotorFrameKind::kEnable);
  EXPECT_TRUE(d.enabled);
  EXPECT_NEAR(d.command.kp, 100.0, 1e-4);
  EXPECT_NEAR(d.command.kd, 1.0, 1e-6);
  EXPECT_NEAR(d.command.position, 0.3, 1e-6);
  EXPECT_EQ(p.handle_frame(f[3], 2, d), MotorFrameKind::kNone);  // another node's frame
  ASSERT_EQ(p.disable_frames(1, f), 1);
  EXPECT_EQ(p.handle_frame(f[0], 1, d), MotorFrameKind::kDisable);
  EXPECT_FALSE(d.enabled);
}

TEST(OdriveSeam, ReportsDecodeAtTheHostInRadians) {
  const OdriveProtocol p(odrive_ranges());
  MotorReply r;
  r.motor_id = 3;
  r.position = 1.25;
  r.velocity = -2.0;
  r.error = 0x40;
  r.enabled = true;
  CanFrame f[MotorProtocol::kMaxFrames];
  ASSERT_EQ(p.report_frames(0, r, false, f), 1);
  ASSERT_EQ(p.report_frames(0, r, true, f), 2);
  MotorReply a, b;
  ASSERT_TRUE(p.decode_reply(f[0], 0, a));
  EXPECT_TRUE(a.state);
  EXPECT_FALSE(a.status);
  EXPECT_EQ(a.motor_id, 3u);
  EXPECT_NEAR(a.position, 1.25, 1e-6);
  EXPECT_NEAR(a.velocity, -2.0, 1e-6);
  ASSERT_TRUE(p.decode_reply(f[1], 0, b));
  EXPECT_FALSE(b.state);
  EXPECT_TRUE(b.status);
  EXPECT_EQ(b.error, 0x40u);
  EXPECT_TRUE(b.enabled);
  CanFrame cmd;
  p.command_frame(3, MotorCommand{}, cmd);
  EXPECT_FALSE(p.decode_reply(cmd, 0, a));  // a host command is no reply
}

TEST(MotorProtocols, MadeByNameAndUnknownNamesListTheKnownOnes) {
  EXPECT_STREQ(make_motor_protocol("mit", MotorRanges{})->name(), "mit");
  EXPECT_STREQ(make_motor_protocol("odrive_cansimple", MotorRanges{})->name(), "odrive_cansimple");
  try {
    make_motor_protocol("canopen", MotorRanges{});
    FAIL() << "no exception";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("mit, odrive_cansimple"), std::string::npos) << e.what();
  }
}

TEST(OdriveBackend, NuFingersOnOdriveAxesStartsHoldsAndSwitchesOff) {
  Rig rig(odrive_backend_config());
  rig.run(5);
  ASSERT_EQ(rig.backend.state(), BackendState::kRunning) << to_string(rig.backend.fault());
  for (int i = 0; i < 4; ++i) EXPECT_TRUE(rig.robot->status().enabled[i]);
  rig.run(300);
  ASSERT_EQ(rig.backend.state(), BackendState::kRunning) << to_string(rig.backend.fault());
  const CanTelemetry t = rig.task.telemetry();
  EXPECT_EQ(t.motors, 4);
  for (int i = 0; i < 4; ++i) EXPECT_NEAR(t.motor_command[i], rig.robot->status().motor_position[i], 0.01);
  EXPECT_GT(rig.robot->status().counts.commands, 4u * 290u);
  EXPECT_EQ(t.invalid_frames, 0u);
  rig.task.finish(rig.now);
  rig.run(1);
  for (int i = 0; i < 4; ++i) EXPECT_FALSE(rig.robot->status().enabled[i]);
}

TEST(OdriveBackend, NoClosedLoopBeforeEveryAxisReports) {
  Rig rig(odrive_backend_config());
  rig.inject(RobotFaultKind::kDrop, 2);
  rig.run(60);
  EXPECT_EQ(rig.backend.fault(), CanFault::kStartupTimeout);
  EXPECT_EQ(rig.backend.fault_motor(), 2);
  for (int i = 0; i < 4; ++i) EXPECT_FALSE(rig.robot->status().enabled[i]);
  EXPECT_EQ(rig.robot->status().counts.commands, 0u);
}

TEST(OdriveBackend, AnAxisErrorInTheHeartbeatTripsAndIdlesEveryAxis) {
  Rig rig(odrive_backend_config());
  rig.run(20);
  ASSERT_EQ(rig.backend.state(), BackendState::kRunning);
  rig.inject(RobotFaultKind::kError, 1, 0x100);
  rig.run(3);
  EXPECT_EQ(rig.backend.fault(), CanFault::kMotorError);
  EXPECT_EQ(rig.backend.fault_motor(), 1);
  EXPECT_EQ(rig.backend.fault_detail(), 0x100);
  rig.run(2);
  for (int i = 0; i < 4; ++i) EXPECT_FALSE(rig.robot->status().enabled[i]);
}

TEST(OdriveBackend, LockStepRunAllocatesNothing) {
  expect_lock_step_run_allocates_nothing(odrive_backend_config());
}

TEST(OdriveBackend, TheLoopMovesTheFingersToItsSetpointOnOdriveAxes) {
  Rig rig(odrive_backend_config());
  rig.run(5);
  ASSERT_EQ(rig.backend.state(), BackendState::kRunning);
  const CanTelemetry t0 = rig.task.telemetry();
  Setpoint s;
  s.n = t0.task_size;
  for (int i = 0; i < s.n; ++i) s.x_d[i] = t0.x[i];
  s.x_d[0] += 0.01;  // left finger: 1 cm further out, away from the object
  for (int k = 0; k < 50; ++k) {
    rig.task.set_setpoint(s);
    rig.run(10);
  }
  const CanTelemetry t = rig.task.telemetry();
  ASSERT_EQ(t.state, static_cast<int>(BackendState::kRunning)) << to_string(static_cast<CanFault>(t.fault));
  EXPECT_NEAR(t.x[0], t0.x[0] + 0.01, 0.002);
  EXPECT_NEAR(t.x[2], t0.x[2], 0.002);
  EXPECT_EQ(t.sensor_frames_lost, 0u);
}

TEST(OdriveBackend, AxesReportingSlowerThanTheLoopLoseNoReplies) {
  Rig rig(odrive_backend_config());
  // The axes (and the board) report at 250 Hz, the loop runs at 500 Hz: a cycle without a fresh
  // estimate is no lost reply for a cyclic reporter (the reply timeout watches it).
  rig.robot = std::make_unique<EmulatedRobot>(rig.bus->endpoint(EmulatedRobot::listen_ids(robot_config(rig.config))),
                                              rig.model.m, rig.model.d, robot_config(rig.config, 250.0));
  rig.run(300);
  const CanTelemetry t = rig.task.telemetry();
  ASSERT_EQ(rig.backend.state(), BackendState::kRunning) << to_string(rig.backend.fault());
  EXPECT_EQ(t.replies_lost, 0u);
}

TEST(RobotSizedBackend, TheMotorCountComesFromTheConfigWithinTheBoardsJoints) {
  auto bus = LoopbackBus::create();
  auto port = bus->endpoint();
  CanBackendConfig c = backend_config();
  c.motors.resize(2);
  CanBackend two(*port, c);
  EXPECT_EQ(two.motor_count(), 2);
  EXPECT_EQ(two.motor_command().size(), 2);
  EXPECT_EQ(CanBackend::receive_ids(c), (std::vector<uint32_t>{0x000, 0x010, 0x011}));
  c.motors.resize(kSensorBoardJoints + 1);
  EXPECT_THROW(CanBackend(*port, c), std::invalid_argument);
  c.motors.clear();
  EXPECT_THROW(CanBackend(*port, c), std::invalid_argument);
  c = odrive_backend_config();
  EXPECT_EQ(CanBackend::receive_ids(c).size(), 4u * 2u + 2u);  // heartbeat + estimates per node, the board
  c.motors[3].protocol = "canopen";
  EXPECT_THROW(CanBackend(*port, c), std::invalid_argument);
}
