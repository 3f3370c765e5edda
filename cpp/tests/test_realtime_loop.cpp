// The hardware loop without hardware: CanBackend + CanControlTask against the robot stand-in
// (EmulatedRobot) on the in-process loopback bus, stepped cycle by cycle in lock-step; RealtimeLoop
// timing with a trivial task.
#include <gtest/gtest.h>

#include <atomic>
#include <chrono>
#include <cmath>
#include <thread>
#include <vector>

#include "scape/can/can_backend.hpp"
#include "scape/realtime_loop.hpp"
#include "robot_rig.hpp"

using namespace scape;
using namespace scape::can;

using namespace scape::test;

TEST(Seqlock, StoresAndLoadsConsistently) {
  struct Big {
    double v[16];
  };
  Seqlock<Big> lock;
  std::atomic<bool> stop{false};
  std::thread writer([&] {
    Big b;
    for (int n = 0; !stop; ++n) {
      for (double& x : b.v) x = n;
      lock.store(b);
    }
  });
  int torn = 0, reads = 0;
  const auto until = std::chrono::steady_clock::now() + std::chrono::milliseconds(200);
  while (std::chrono::steady_clock::now() < until) {
    Big b;
    if (!lock.try_load(b)) continue;
    ++reads;
    for (double x : b.v)
      if (x != b.v[0]) ++torn;
  }
  stop = true;
  writer.join();
  EXPECT_GT(reads, 100);
  EXPECT_EQ(torn, 0);
  EXPECT_GT(lock.version(), 0u);
}

TEST(RealtimeLoop, RunsAtItsRate) {
  struct Count : CycleTask {
    std::atomic<uint64_t> n{0};
    std::atomic<bool> finished{false};
    bool cycle(int64_t, uint64_t) noexcept override { return ++n < 100000; }
    void finish(int64_t) noexcept override { finished = true; }
  } task;
  RealtimeOptions opt;
  opt.rate_hz = 1000;
  opt.realtime = false;
  RealtimeLoop loop(task, opt);
  loop.start();
  std::this_thread::sleep_for(std::chrono::milliseconds(300));
  loop.request_stop();
  loop.join();
  EXPECT_TRUE(task.finished);
  EXPECT_FALSE(loop.running());
  const auto& s = loop.stats();
  EXPECT_GT(s.cycles.load(), 30u);  // ~300 expected; loose for loaded CI machines and the VM
  EXPECT_LT(s.cycles.load(), 320u);
  uint64_t in_hist = 0;
  for (const auto& b : s.period_histogram) in_hist += b.load();
  EXPECT_EQ(in_hist + 1, s.cycles.load());
  // Absolute releases: the mean period is the nominal one unless cycles were skipped.
  const double mean = s.period_sum_ns.load() / static_cast<double>(in_hist);
  const double skipped = static_cast<double>(s.skipped_periods.load() + s.deadline_misses.load());
  EXPECT_NEAR(mean, 1e6 * (1.0 + skipped / static_cast<double>(in_hist)), 0.2e6);
  EXPECT_THROW(RealtimeLoop(task, RealtimeOptions{0.0}), std::invalid_argument);
}

TEST(RealtimeLoop, TaskCanEndTheLoop) {
  struct Three : CycleTask {
    int n = 0;
    bool cycle(int64_t, uint64_t) noexcept override { return ++n < 3; }
    void finish(int64_t) noexcept override {}
  } task;
  RealtimeLoop loop(task, RealtimeOptions{2000.0, false});
  loop.start();
  loop.join();
  EXPECT_EQ(task.n, 3);
  EXPECT_TRUE(loop.finished());
}

TEST(CanBackend, UnitConversion) {
  auto bus = LoopbackBus::create();
  auto port = bus->endpoint();
  CanBackendConfig c = backend_config();
  c.motors[1].direction = -1;
  c.motors[1].zero_offset = 0.5;
  CanBackend b(*port, c);
  EXPECT_NEAR(b.motor_from_tendon(0, 0.0285), 1.0, 1e-12);
  EXPECT_NEAR(b.motor_from_tendon(1, 0.0285), -0.5, 1e-12);
  for (double t : {-0.05, 0.0, 0.03}) EXPECT_NEAR(b.tendon_from_motor(1, b.motor_from_tendon(1, t)), t, 1e-12);
}

TEST(CanBackend, StartupThenRunsWithConfiguredGains) {
  Rig rig;
  rig.run(3);
  EXPECT_EQ(rig.backend.state(), BackendState::kRunning);
  for (int i = 0; i < rig.robot->status().motors; ++i) EXPECT_TRUE(rig.robot->status().enabled[i]);
  rig.tap.clear();
  rig.run(200);
  rig.tap.drain();
  ASSERT_EQ(rig.backend.state(), BackendState::kRunning) << to_string(rig.backend.fault());
  int commands = 0;
  for (const CanFrame& f : rig.tap.frames) {
    MitCommand c;
    ASSERT_TRUE(decode_command(f, rig.config.motors[f.id - 1].ranges, c));
    EXPECT_NEAR(c.kp, 100.0, 0.2);
    EXPECT_NEAR(c.kd, 1.0, 0.002);
    EXPECT_NEAR(c.velocity, 0.0, 0.03);
    EXPECT_GE(c.position, -3.0 - 1e-3);
    EXPECT_LE(c.position, 3.0 + 1e-3);
    ++commands;
  }
  EXPECT_EQ(commands, 4 * 200);
  // Holding: with no set-point the motors stay where they were.
  const CanTelemetry t = rig.task.telemetry();
  for (int i = 0; i < 4; ++i) EXPECT_NEAR(t.motor_command[i], rig.robot->status().motor_position[i], 0.01);
  EXPECT_EQ(t.replies_lost, 0u);
  EXPECT_EQ(t.sensor_frames_lost, 0u);
}

TEST(CanBackend, NoTorqueBeforeEveryMotorAnswers) {
  Rig rig;
  rig.inject(RobotFaultKind::kDrop, 2);
  rig.run(60);
  EXPECT_EQ(rig.backend.state(), BackendState::kFaulted);
  EXPECT_EQ(rig.backend.fault(), CanFault::kStartupTimeout);
  EXPECT_EQ(rig.backend.fault_motor(), 2);
  EXPECT_EQ(rig.tap.torque_commands(), 0);
  for (int i = 0; i < 4; ++i) EXPECT_GE(rig.tap.exits(i), 1);
}

TEST(CanBackend, StartupRefusesAMotorOutsideItsRange) {
  Rig rig;
  rig.model.d->ctrl[1] = 4.0;  // the pulley of motor 1; calibrated range is [-3, 3]
  rig.robot->reset();
  rig.run(5);
  EXPECT_EQ(rig.backend.fault(), CanFault::kOutOfRange);
  EXPECT_EQ(rig.backend.fault_motor(), 1);
  EXPECT_EQ(rig.tap.torque_commands(), 0);
}

TEST(CanBackend, ReplyTimeoutExitsMotorModeOnAllMotorsWithinAFewCycles) {
  Rig rig;
  rig.run(20);
  ASSERT_EQ(rig.backend.state(), BackendState::kRunning);
  rig.inject(RobotFaultKind::kDrop, 3);
  int cycles = 0;
  while (rig.backend.state() == BackendState::kRunning && cycles < 50) {
    rig.run(1);
    ++cycles;
  }
  EXPECT_EQ(rig.backend.fault(), CanFault::kReplyTimeout);
  EXPECT_EQ(rig.backend.fault_motor(), 3);
  EXPECT_LE(cycles, rig.config.reply_timeout_cycles + 2);
  rig.run(5);
  for (int i = 0; i < 4; ++i) {
    EXPECT_FALSE(rig.robot->status().enabled[i]);
    EXPECT_EQ(rig.tap.exits(i), rig.config.exit_repeats);
  }
  // No torque commands after the fault.
  rig.tap.clear();
  rig.run(10);
  EXPECT_EQ(rig.tap.torque_commands(), 0);
}

TEST(CanBackend, MotorErrorCodeTrips) {
  Rig rig;
  rig.run(10);
  rig.inject(RobotFaultKind::kError, 0, static_cast<double>(MitError::kOverTemperature));
  rig.run(3);
  EXPECT_EQ(rig.backend.fault(), CanFault::kMotorError);
  EXPECT_EQ(rig.backend.fault_detail(), 1);
  EXPECT_EQ(rig.task.telemetry().fault, static_cast<int>(CanFault::kMotorError));
}

TEST(CanBackend, SensorSilenceTrips) {
  Rig rig;
  rig.run(10);
  rig.inject(RobotFaultKind::kSensorSilence, -1);
  int cycles = 0;
  for (; cycles < 20 && rig.backend.state() == BackendState::kRunning; ++cycles) rig.run(1);
  EXPECT_EQ(rig.backend.fault(), CanFault::kSensorTimeout);
  EXPECT_LE(cycles, rig.config.sensor_timeout_cycles + 2);
}

TEST(CanBackend, SetpointStiffnessIsClampedAndWatchdogFallsBack) {
  Rig rig;
  rig.run(10);
  Setpoint s;
  const CanTelemetry t0 = rig.task.telemetry();
  for (int i = 0; i < 4; ++i) s.x_d[i] = t0.x[i];
  s.k = 5.0;      // above k_lim and k_max
  s.k_lim = 3.0;  // above k_max
  rig.task.set_setpoint(s);
  rig.run(2);
  CanTelemetry t = rig.task.telemetry();
  EXPECT_LE(t.k, t.k_lim);
  EXPECT_LE(t.k_lim, 1.0);
  EXPECT_FALSE(t.watchdog);
  EXPECT_EQ(t.setpoints, 1u);
  rig.run(30);  // 60 ms > 50 ms timeout
  t = rig.task.telemetry();
  EXPECT_TRUE(t.watchdog);
  EXPECT_NEAR(t.k, 0.04, 1e-12);
  EXPECT_EQ(rig.backend.state(), BackendState::kRunning);
  rig.task.set_setpoint(s);
  rig.run(1);
  EXPECT_FALSE(rig.task.telemetry().watchdog);
}

TEST(CanBackend, CommandsAreClampedToTheMotorLimits) {
  Rig rig;
  rig.run(10);
  Vec4 wild = Vec4::Constant(1.0);  // 1 m of tendon = 35 rad of motor
  ASSERT_TRUE(rig.backend.write(wild));
  for (int i = 0; i < 4; ++i) EXPECT_DOUBLE_EQ(rig.backend.motor_command()[i], 3.0);
  Vec4 nan = Vec4::Constant(std::nan(""));
  ASSERT_TRUE(rig.backend.write(nan));
  for (int i = 0; i < 4; ++i) EXPECT_DOUBLE_EQ(rig.backend.motor_command()[i], 3.0);
  EXPECT_EQ(rig.backend.commands_clamped(), 4u);
}

TEST(CanBackend, OrderlyShutdownExitsMotorMode) {
  Rig rig;
  rig.run(10);
  rig.task.finish(rig.now);
  rig.robot->advance(0.002);
  EXPECT_EQ(rig.backend.state(), BackendState::kStopped);
  for (int i = 0; i < 4; ++i) EXPECT_FALSE(rig.robot->status().enabled[i]);
}

TEST(CanBackend, RealtimeThreadEndToEnd) {
  // The stand-in robot thread has no real-time priority: on a loaded machine it can be descheduled
  // for several cycles. This test is about the thread (cycles run, orderly stop), not the timeouts,
  // which the synchronous tests above cover cycle by cycle.
  CanBackendConfig patient = backend_config();
  patient.reply_timeout_cycles = 100;
  patient.sensor_timeout_cycles = 100;
  Rig rig(patient);
  RealtimeLoop loop(rig.task, RealtimeOptions{500.0, false});
  rig.robot->start();
  loop.start();
  std::this_thread::sleep_for(std::chrono::milliseconds(300));
  const CanTelemetry t = rig.task.telemetry();
  loop.request_stop();
  loop.join();
  rig.robot->stop();
  EXPECT_EQ(t.state, static_cast<int>(BackendState::kRunning)) << to_string(static_cast<CanFault>(t.fault));
  EXPECT_GT(loop.stats().cycles.load(), 50u);
  EXPECT_EQ(rig.backend.state(), BackendState::kStopped);
}

TEST(SocketCan, ClearErrorWithoutKernelSupport) {
  if (socketcan_available()) GTEST_SKIP() << "this kernel has SocketCAN";
  try {
    SocketCanTransport t("vcan0", {0});
    FAIL() << "expected an exception";
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find("SocketCAN is not available"), std::string::npos);
  }
}
