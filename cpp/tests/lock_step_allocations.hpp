// The check both motor protocols' loop tests make: after a warm-up, 200 lock-step cycles of the
// HardwareLoop against the emulated NuFingers allocate nothing. Include it instead of
// allocation_counter.hpp, in one source file per test executable.
#pragma once

#include <gtest/gtest.h>

#include "allocation_counter.hpp"
#include "robot_rig.hpp"
#include "scape/can/hardware_loop.hpp"

namespace scape::test {

inline void expect_lock_step_run_allocates_nothing(const CanBackendConfig& c) {
  can::HardwareLoopOptions o;
  o.realtime = false;
  Model model;
  model.place(kQ0);
  auto bus = LoopbackBus::create();
  EmulatedRobot robot(bus->endpoint(EmulatedRobot::listen_ids(robot_config(c))), model.m, model.d, robot_config(c));
  can::HardwareLoop loop(bus, c, nufingers_config(SCAPE_SOURCE_DIR "/hardware/nufingers/nufingers.urdf", 0.002), o);
  ASSERT_EQ(loop.step_with(robot, 10), 10);
  ASSERT_EQ(loop.telemetry().state, static_cast<int>(BackendState::kRunning));
  g_allocations = 0;
  g_counting = true;
  const int n = loop.step_with(robot, 200);
  g_counting = false;
  EXPECT_EQ(n, 200);
  EXPECT_EQ(g_allocations.load(), 0);
}

}  // namespace scape::test
