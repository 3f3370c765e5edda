// The MIT motor model of the robot stand-in: PD law, torque limit, Coulomb friction, backlash,
// encoder quantisation, a disabled motor.
#include <gtest/gtest.h>

#include <cmath>
#include <stdexcept>

#include "scape/can/mit_protocol.hpp"
#include "scape/can/motor_model.hpp"

using namespace scape::can;

namespace {
constexpr double kDt = 0.002;

MotorModel motor(MotorDynamics d = {}) {
  MotorModel m(d, MitRanges{});
  m.reset(0.0);
  return m;
}

void run(MotorModel& m, const MitCommand& c, double spring, int steps, bool enabled = true) {
  for (int k = 0; k < steps; ++k) m.step(c, enabled, spring, kDt);
}
}  // namespace

TEST(MotorModel, PdReachesTheCommandedPositionAgainstASpringWithTheStaticError) {
  MotorModel m = motor();
  run(m, MitCommand{0.5, 0.0, 100.0, 1.0, 0.0}, 2.0, 2000);
  // Equilibrium: kp (p - x) = spring torque.
  EXPECT_NEAR(m.state().rotor, 0.5 - 2.0 / 100.0, 1e-6);
  EXPECT_NEAR(m.state().rotor_velocity, 0.0, 1e-6);
  EXPECT_NEAR(m.state().torque, 2.0, 1e-5);
}

TEST(MotorModel, StiffGainsStayStableAtTheStep) {
  MotorModel m = motor();
  run(m, MitCommand{1.0, 0.0, 500.0, 5.0, 0.0}, 0.0, 500);
  EXPECT_NEAR(m.state().rotor, 1.0, 1e-6);
}

TEST(MotorModel, TorqueIsLimited) {
  MotorDynamics d;
  d.torque_limit = 2.0;
  MotorModel m = motor(d);
  m.step(MitCommand{3.0, 0.0, 100.0, 0.0, 0.0}, true, 0.0, kDt);  // kp * 3 = 300 N m asked
  EXPECT_DOUBLE_EQ(m.state().torque, 2.0);
  EXPECT_NEAR(m.state().rotor_velocity, kDt * 2.0 / d.rotor_inertia, 1e-9);
  EXPECT_DOUBLE_EQ(MotorModel(MotorDynamics{}, MitRanges{}).torque_limit(), 18.0);  // the model's range
}

TEST(MotorModel, CoulombFrictionHoldsBelowItsTorque) {
  MotorDynamics d;
  d.coulomb_friction = 0.5;
  MotorModel m = motor(d);
  run(m, MitCommand{0.0, 0.0, 0.0, 0.0, 0.3}, 0.0, 100);  // 0.3 N m feed-forward < 0.5 N m friction
  EXPECT_DOUBLE_EQ(m.state().rotor, 0.0);
  run(m, MitCommand{0.0, 0.0, 0.0, 0.0, 0.8}, 0.0, 100);
  EXPECT_GT(m.state().rotor, 0.0);
}

TEST(MotorModel, BacklashLeavesThePulleyUntilThePlayIsTakenUp) {
  MotorDynamics d;
  d.backlash = 0.02;
  MotorModel m = motor(d);
  run(m, MitCommand{0.009, 0.0, 100.0, 1.0, 0.0}, 0.0, 1000);
  EXPECT_NEAR(m.state().rotor, 0.009, 1e-6);
  EXPECT_DOUBLE_EQ(m.state().shaft, 0.0);  // inside the half play of 0.01 rad
  run(m, MitCommand{0.05, 0.0, 100.0, 1.0, 0.0}, 0.0, 1000);
  EXPECT_NEAR(m.state().shaft, 0.05 - 0.01, 1e-6);
  run(m, MitCommand{0.045, 0.0, 100.0, 1.0, 0.0}, 0.0, 1000);  // back by less than the play
  EXPECT_NEAR(m.state().shaft, 0.04, 1e-6);
}

TEST(MotorModel, EncoderReportsWholeCountsOfItsResolution) {
  MotorDynamics d;
  d.encoder_resolution = 2.0 * 3.14159265358979323846 / 4096.0;
  MotorModel m = motor(d);
  run(m, MitCommand{0.1234, 0.0, 100.0, 1.0, 0.0}, 0.0, 1000);
  const double counts = m.reported_position() / d.encoder_resolution;
  EXPECT_NEAR(counts, std::round(counts), 1e-9);
  EXPECT_NEAR(m.reported_position(), m.state().shaft, 0.5 * d.encoder_resolution + 1e-12);
  EXPECT_NE(m.reported_position(), m.state().shaft);
}

TEST(MotorModel, ADisabledMotorAppliesNoTorque) {
  MotorModel m = motor();
  run(m, MitCommand{1.0, 0.0, 100.0, 1.0, 1.0}, 0.0, 100, false);
  EXPECT_DOUBLE_EQ(m.state().torque, 0.0);
  EXPECT_DOUBLE_EQ(m.state().rotor, 0.0);
  run(m, MitCommand{}, 0.5, 10, false);  // the spring alone turns it back
  EXPECT_LT(m.state().rotor, 0.0);
}

TEST(MotorModel, SetZeroMovesTheReportedOrigin) {
  MotorModel m = motor();
  run(m, MitCommand{0.3, 0.0, 100.0, 1.0, 0.0}, 0.0, 1000);
  m.set_zero();
  EXPECT_NEAR(m.reported_position(), 0.0, 1e-12);
  run(m, MitCommand{0.0, 0.0, 100.0, 1.0, 0.0}, 0.0, 1000);  // 0 in the new frame: stays
  EXPECT_NEAR(m.state().shaft, 0.3, 1e-6);
}

TEST(MotorModel, BadDynamicsAreRefused) {
  MotorDynamics d;
  d.rotor_inertia = 0.0;
  EXPECT_THROW(MotorModel(d, MitRanges{}), std::invalid_argument);
  d = MotorDynamics{};
  d.backlash = -1.0;
  EXPECT_THROW(MotorModel(d, MitRanges{}), std::invalid_argument);
}
