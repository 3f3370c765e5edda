// The robot stand-in on the bus: replies, latency, the sensor board's rate and noise, faults, the
// closed loop with the host in lock-step, and a lock-step run that allocates nothing.
#include <gtest/gtest.h>

#include <atomic>
#include <cmath>
#include <vector>

#include "robot_rig.hpp"
#include "scape/can/hardware_loop.hpp"

#include "lock_step_allocations.hpp"

using namespace scape;
using namespace scape::test;

namespace {

// The host's side of the bus without a backend: sends frames, collects what comes back.
struct Host {
  std::unique_ptr<LoopbackBus::Endpoint> port;
  std::vector<CanFrame> got;
  explicit Host(const std::shared_ptr<LoopbackBus>& bus) : port(bus->endpoint({0x000, 0x010, 0x011})) {}
  void send_special(uint32_t id, MitSpecial w) {
    CanFrame f;
    encode_special(id, w, f);
    port->send(f);
  }
  void send_command(uint32_t id, const MitCommand& c) {
    CanFrame f;
    encode_command(id, c, MitRanges{}, f);
    port->send(f);
  }
  int count(uint32_t id) {
    CanFrame in[64];
    int n;
    while ((n = port->receive(in, 64)) > 0) got.insert(got.end(), in, in + n);
    int c = 0;
    for (const CanFrame& f : got) c += f.id == id;
    return c;
  }
};

struct Bench {
  Model model;
  std::shared_ptr<LoopbackBus> bus = LoopbackBus::create();
  Host host{bus};
  std::unique_ptr<EmulatedRobot> robot;
  explicit Bench(const RobotEffects& e = {}, double sensor_rate = 500.0) {
    model.place(kQ0);
    robot = std::make_unique<EmulatedRobot>(bus->endpoint({1, 2, 3, 4}), model.m, model.d,
                                            robot_config(backend_config(), sensor_rate), e);
  }
};

}  // namespace

TEST(EmulatedRobot, AnswersEveryFrameWithItsState) {
  Bench b;
  for (uint32_t id = 1; id <= 4; ++id) b.host.send_special(id, MitSpecial::kEnterMotorMode);
  b.robot->advance(0.002);
  EXPECT_EQ(b.host.count(0x000), 4);
  for (int i = 0; i < b.robot->status().motors; ++i) EXPECT_TRUE(b.robot->status().enabled[i]);
  MitReply r;
  ASSERT_TRUE(decode_reply(b.host.got[0], MitRanges{}, r));
  double a[4];
  tendons(kQ0, a);
  EXPECT_EQ(r.motor_id, 1);
  EXPECT_NEAR(r.position, a[0] / kRm, 1e-3);  // 16-bit position over 25 rad
  EXPECT_EQ(r.error, 0);
}

TEST(EmulatedRobot, ReplyLatencyIsSimulatedTime) {
  RobotEffects e;
  e.latency = 0.003;
  Bench b(e);
  b.host.send_special(1, MitSpecial::kEnterMotorMode);
  b.robot->advance(0.002);
  EXPECT_EQ(b.host.count(0x000), 0);  // due at 3 ms
  b.robot->advance(0.002);
  EXPECT_EQ(b.host.count(0x000), 1);
}

TEST(EmulatedRobot, SensorBoardSendsAtItsRateOnTheSimulatedClock) {
  Bench b({}, 250.0);
  b.robot->advance(0.2);
  EXPECT_EQ(b.host.count(0x010), 50);
  EXPECT_EQ(b.host.count(0x011), 10);  // every 5th
  EXPECT_NEAR(b.robot->status().sim_time, 0.2, 1e-9);
}

TEST(EmulatedRobot, JointNoiseHasItsStandardDeviation) {
  RobotEffects e;
  e.joint_noise = 0.01;
  Bench b(e);
  b.robot->advance(0.4);
  b.host.count(0x010);
  double sum = 0, sq = 0;
  int n = 0;
  for (const CanFrame& f : b.host.got) {
    SensorJoints s;
    if (f.id != 0x010 || !decode_sensor_joints(f, s)) continue;
    const double d = s.q[0] - b.robot->status().q[0];  // the unpowered finger barely moves
    sum += d;
    sq += d * d;
    ++n;
  }
  ASSERT_EQ(n, 200);
  const double sd = std::sqrt(sq / n - (sum / n) * (sum / n));
  EXPECT_GT(sd, 0.007);
  EXPECT_LT(sd, 0.013);
}

TEST(EmulatedRobot, FaultsSilenceCorruptAndReportErrors) {
  Bench b;
  RobotFault faults[2] = {{RobotFaultKind::kCorrupt, 0, 0, 0, 1e300}, {RobotFaultKind::kError, 1, 2, 0, 1e300}};
  b.robot->set_faults(faults, 2);
  for (uint32_t id = 1; id <= 2; ++id) b.host.send_special(id, MitSpecial::kEnterMotorMode);
  b.robot->advance(0.002);
  ASSERT_EQ(b.host.count(0x000), 2);
  MitReply r;
  EXPECT_FALSE(decode_reply(b.host.got[0], MitRanges{}, r));  // 3 bytes
  ASSERT_TRUE(decode_reply(b.host.got[1], MitRanges{}, r));
  EXPECT_EQ(r.error, 2);
  RobotFault silence{RobotFaultKind::kSilence, -1, 0, 0, 1e300};
  b.robot->set_faults(&silence, 1);
  const int before = b.host.count(0x010);
  b.host.send_special(3, MitSpecial::kEnterMotorMode);
  b.robot->advance(0.02);
  EXPECT_EQ(b.host.count(0x000), 2);
  EXPECT_EQ(b.host.count(0x010), before);
}

TEST(EmulatedRobot, TheLoopMovesTheFingersToItsSetpointInLockStep) {
  Rig rig;
  rig.run(5);
  ASSERT_EQ(rig.backend.state(), BackendState::kRunning);
  const CanTelemetry t0 = rig.task.telemetry();
  Setpoint s;
  for (int i = 0; i < 4; ++i) s.x_d[i] = t0.x[i];
  s.x_d[0] += 0.01;  // left finger: 1 cm further out, away from the object
  for (int k = 0; k < 50; ++k) {  // refreshed: the rig's watchdog is 50 ms
    rig.task.set_setpoint(s);
    rig.run(10);
  }
  const CanTelemetry t = rig.task.telemetry();
  ASSERT_EQ(t.state, static_cast<int>(BackendState::kRunning)) << to_string(static_cast<CanFault>(t.fault));
  EXPECT_NEAR(t.x[0], t0.x[0] + 0.01, 0.002);
  EXPECT_NEAR(t.x[2], t0.x[2], 0.002);
  EXPECT_EQ(t.replies_lost, 0u);
  EXPECT_EQ(t.sensor_frames_lost, 0u);
}

TEST(EmulatedRobot, ALockStepRunAllocatesNothing) {
  expect_lock_step_run_allocates_nothing(backend_config());
}
