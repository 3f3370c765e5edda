// The stiffness law against a hand derivation, the limits, the fault state, the force filter, the
// series-elastic force estimate and the no-allocation rule of update().
#include <gtest/gtest.h>

#include <atomic>
#include <cmath>
#include <cstdlib>
#include <limits>
#include <random>
#include <stdexcept>

#include <Eigen/LU>

#include "scape/low_pass_filter.hpp"
#include "scape/stiffness_controller.hpp"

#include "allocation_counter.hpp"

namespace {

using scape::ControllerConfig;
using scape::Mat2;
using scape::StiffnessController;
using scape::Vec2;
using scape::Vec4;

constexpr double kPi = 3.14159265358979323846;
constexpr double kL1 = 0.100, kL2 = 0.075, kC = 0.01575, kRm = 0.0285, kKa = 1400.0;
const std::string kUrdf = std::string(SCAPE_SOURCE_DIR) + "/hardware/nufingers/nufingers.urdf";

Vec4 initial_q() {
  Vec4 q;
  q << 0.537, -1.72, -0.537, -1.72;
  return q;
}

// ---- hand derivation (independent of the library) --------------------------------------------
struct HandFinger {
  Vec2 x;        // (l, theta)
  Mat2 j;        // task Jacobian
  Mat2 r;        // routing
};
HandFinger hand_finger(const Vec4& q, int f) {
  const double y0 = f == 0 ? -0.0635 : 0.0635;
  const double s = f == 0 ? 1.0 : -1.0;
  const double q1 = q[2 * f], q2 = q[2 * f + 1], phi = q1 + s * q2;
  const Vec2 tip(0.0873 - kL1 * std::cos(q1) - kL2 * std::cos(phi), y0 - kL1 * std::sin(q1) - kL2 * std::sin(phi));
  Mat2 jxy;
  jxy << kL1 * std::sin(q1) + kL2 * std::sin(phi), s * kL2 * std::sin(phi),
      -kL1 * std::cos(q1) - kL2 * std::cos(phi), -s * kL2 * std::cos(phi);
  const Vec2 d = tip - Vec2(-0.0327, 0.0);
  const Vec2 u = f == 0 ? Vec2(0.0, -1.0) : Vec2(0.0, 1.0);
  const double l = d.norm();
  Mat2 jp;
  jp(0, 0) = d.x() / l;
  jp(0, 1) = d.y() / l;
  jp(1, 0) = -d.y() / (l * l);
  jp(1, 1) = d.x() / (l * l);
  HandFinger h;
  h.x = Vec2(l, std::atan2(u.x() * d.y() - u.y() * d.x(), u.dot(d)));
  h.j = jp * jxy;
  h.r << kC, 0.0, s * kC, kC;
  return h;
}

struct HandLaw {
  Vec4 x, k_passive, k_task, f_d, tau, a_cmd;
};
HandLaw hand_law(const Vec4& q, const Vec4& x_d, double k) {
  HandLaw out;
  for (int f = 0; f < 2; ++f) {
    const HandFinger h = hand_finger(q, f);
    const Mat2 jinv = h.j.inverse();
    const Mat2 kx = jinv.transpose() * (h.r.transpose() * (kKa * Mat2::Identity()) * h.r) * jinv;
    out.x.segment<2>(2 * f) = h.x;
    out.k_passive.segment<2>(2 * f) = Vec2(kx(0, 0), kx(1, 1));
    out.k_task.segment<2>(2 * f) = Vec2(k * kx(0, 0), kx(1, 1));
    const Vec2 fd(k * kx(0, 0) * (x_d[2 * f] - h.x[0]), kx(1, 1) * (x_d[2 * f + 1] - h.x[1]));
    out.f_d.segment<2>(2 * f) = fd;
    const Vec2 tau = h.j.transpose() * fd;
    out.tau.segment<2>(2 * f) = tau;
    out.a_cmd.segment<2>(2 * f) = h.r * q.segment<2>(2 * f) + h.r.transpose().inverse() * tau / kKa;
  }
  return out;
}

ControllerConfig config() { return scape::nufingers_config(kUrdf); }

TEST(StiffnessController, ConfigMatchesNuFingers) {
  const ControllerConfig c = config();
  EXPECT_DOUBLE_EQ(c.actuator_upper[0], 3.0 * kRm);
  EXPECT_DOUBLE_EQ(c.actuator_lower[3], -3.0 * kRm);
  EXPECT_DOUBLE_EQ(c.routing[1](1, 0), -kC);
  EXPECT_DOUBLE_EQ(c.routing[0](1, 0), kC);
  EXPECT_DOUBLE_EQ(c.k_max, 1.0);
}

TEST(StiffnessController, RejectsBadConfig) {
  ControllerConfig c = config();
  c.routing[0] = Mat2::Zero();
  EXPECT_THROW(StiffnessController{c}, std::invalid_argument);
  c = config();
  c.series_stiffness[2] = 0.0;
  EXPECT_THROW(StiffnessController{c}, std::invalid_argument);
  c = config();
  c.k_max = -1.0;
  EXPECT_THROW(StiffnessController{c}, std::invalid_argument);
  c = config();
  c.joint_lower[1] = 1.0;
  EXPECT_THROW(StiffnessController{c}, std::invalid_argument);
  c = config();
  c.urdf_path = "/nonexistent.urdf";
  EXPECT_THROW(StiffnessController{c}, std::runtime_error);
}

TEST(StiffnessController, PassiveStiffnessAtInitialPose) {
  // the authors' NuFingers controller: about 43 N/m radial and 0.115 N m/rad angular at the initial pose.
  StiffnessController ctrl(config());
  Vec4 cmd;
  ASSERT_TRUE(ctrl.update(initial_q(), Vec4::Zero(), cmd));
  for (int f = 0; f < 2; ++f) {
    EXPECT_NEAR(ctrl.passive_task_stiffness()[2 * f], 43.2, 0.1);
    EXPECT_NEAR(ctrl.passive_task_stiffness()[2 * f + 1], 0.1152, 1e-3);
  }
  // Without a set-point the first update holds the pose: zero force, command = R q.
  EXPECT_LT(ctrl.desired_force().cwiseAbs().maxCoeff(), 1e-15);
  Vec4 rq;
  rq << kC * 0.537, kC * (0.537 - 1.72), -kC * 0.537, kC * (0.537 - 1.72);
  EXPECT_LT((cmd - rq).cwiseAbs().maxCoeff(), 1e-15);
}

TEST(StiffnessController, LawMatchesHandDerivation) {
  StiffnessController ctrl(config());
  std::mt19937 rng(11);
  std::uniform_real_distribution<double> dq(-0.25, 0.25), dl(-0.01, 0.01), dth(-0.2, 0.2), kk(0.0, 1.0);
  for (int trial = 0; trial < 200; ++trial) {
    Vec4 q = initial_q();
    for (int i = 0; i < 4; ++i) q[i] += dq(rng);
    const HandLaw now = hand_law(q, Vec4::Zero(), 1.0);
    Vec4 x_d;
    x_d << now.x[0] + dl(rng), now.x[1] + dth(rng), now.x[2] + dl(rng), now.x[3] + dth(rng);
    const double k = kk(rng);
    ASSERT_TRUE(ctrl.set_setpoint(x_d, k, 1.0));
    Vec4 cmd;
    ASSERT_TRUE(ctrl.update(q, Vec4::Zero(), cmd));
    const HandLaw h = hand_law(q, x_d, k);
    auto rel = [](const Vec4& a, const Vec4& b) { return (a - b).cwiseAbs().maxCoeff() / (1e-12 + b.cwiseAbs().maxCoeff()); };
    EXPECT_LT(rel(ctrl.task_position(), h.x), 1e-9);
    EXPECT_LT(rel(ctrl.passive_task_stiffness(), h.k_passive), 1e-9);
    EXPECT_LT(rel(ctrl.task_stiffness(), h.k_task), 1e-9);
    EXPECT_LT(rel(ctrl.desired_force(), h.f_d), 1e-9);
    EXPECT_LT(rel(ctrl.joint_torque(), h.tau), 1e-9);
    if (!ctrl.saturated()) EXPECT_LT(rel(cmd, h.a_cmd), 1e-9);
    for (int f = 0; f < 2; ++f)
      EXPECT_LT((ctrl.task_jacobian(f) - hand_finger(q, f).j).cwiseAbs().maxCoeff(), 1e-9);
    // The spring deflection of the command produces exactly tau at the joints: R^T K_a (a - R q) = tau.
    for (int f = 0; f < 2; ++f) {
      const Mat2 r = hand_finger(q, f).r;
      const Vec2 tau = r.transpose() * (kKa * (cmd.segment<2>(2 * f) - r * q.segment<2>(2 * f)));
      if (!ctrl.saturated()) EXPECT_LT((tau - h.tau.segment<2>(2 * f)).cwiseAbs().maxCoeff(), 1e-12);
    }
  }
}

TEST(StiffnessController, SetpointClamping) {
  StiffnessController ctrl(config());
  const Vec4 x_d = Vec4::Constant(0.04);
  ASSERT_TRUE(ctrl.set_setpoint(x_d, 5.0, 0.5));
  EXPECT_DOUBLE_EQ(ctrl.k_lim(), 0.5);
  EXPECT_DOUBLE_EQ(ctrl.k(), 0.5);  // k <= k_lim
  ASSERT_TRUE(ctrl.set_setpoint(x_d, 0.3, 7.0));
  EXPECT_DOUBLE_EQ(ctrl.k_lim(), 1.0);  // k_lim <= k_max
  EXPECT_DOUBLE_EQ(ctrl.k(), 0.3);
  ASSERT_TRUE(ctrl.set_setpoint(x_d, 0.5, 0.0));
  EXPECT_DOUBLE_EQ(ctrl.k_lim(), 1.0 / 25);  // k_lim >= k_max/25
  EXPECT_DOUBLE_EQ(ctrl.k(), 1.0 / 25);
  ASSERT_TRUE(ctrl.set_setpoint(x_d, -3.0, -3.0));
  EXPECT_DOUBLE_EQ(ctrl.k_lim(), 1.0 / 25);
  EXPECT_DOUBLE_EQ(ctrl.k(), 0.0);  // k >= 0
  // k_max other than 1 scales both limits.
  ControllerConfig c = config();
  c.k_max = 250.0;
  StiffnessController big(c);
  ASSERT_TRUE(big.set_setpoint(x_d, 1e9, 1.0));
  EXPECT_DOUBLE_EQ(big.k_lim(), 10.0);
  EXPECT_DOUBLE_EQ(big.k(), 10.0);
}

TEST(StiffnessController, StiffnessScalesRadialOnly) {
  StiffnessController ctrl(config());
  Vec4 cmd;
  const Vec4 q = initial_q();
  Vec4 x_d = hand_law(q, Vec4::Zero(), 1.0).x;
  x_d[0] -= 0.01;
  x_d[2] -= 0.01;
  x_d[1] += 0.1;
  ASSERT_TRUE(ctrl.set_setpoint(x_d, 0.0, 1.0));
  ASSERT_TRUE(ctrl.update(q, Vec4::Zero(), cmd));
  EXPECT_EQ(ctrl.desired_force()[0], 0.0);  // k = 0: no radial force
  EXPECT_EQ(ctrl.desired_force()[2], 0.0);
  EXPECT_NEAR(ctrl.desired_force()[1], ctrl.passive_task_stiffness()[1] * 0.1, 1e-12);
  ASSERT_TRUE(ctrl.set_setpoint(x_d, 0.25, 1.0));
  ASSERT_TRUE(ctrl.update(q, Vec4::Zero(), cmd));
  EXPECT_NEAR(ctrl.task_stiffness()[0], 0.25 * ctrl.passive_task_stiffness()[0], 1e-12);
  EXPECT_DOUBLE_EQ(ctrl.task_stiffness()[1], ctrl.passive_task_stiffness()[1]);
  EXPECT_NEAR(ctrl.desired_force()[0], -0.01 * 0.25 * ctrl.passive_task_stiffness()[0], 1e-12);
  EXPECT_LT(ctrl.desired_force()[0], 0.0);  // a smaller l_d squeezes (negative radial force)
}

TEST(StiffnessController, ThetaErrorIsWrapped) {
  StiffnessController ctrl(config());
  const Vec4 q = initial_q();
  Vec4 x_d = hand_law(q, Vec4::Zero(), 1.0).x;
  x_d[1] += 2.0 * kPi + 0.05;
  ASSERT_TRUE(ctrl.set_setpoint(x_d, 1.0, 1.0));
  Vec4 cmd;
  ASSERT_TRUE(ctrl.update(q, Vec4::Zero(), cmd));
  EXPECT_NEAR(ctrl.desired_force()[1], ctrl.passive_task_stiffness()[1] * 0.05, 1e-12);
}

TEST(StiffnessController, ActuatorSaturation) {
  StiffnessController ctrl(config());
  const Vec4 q = initial_q();
  Vec4 x_d = hand_law(q, Vec4::Zero(), 1.0).x;
  x_d[1] += 3.0;  // a huge tangential error
  x_d[0] -= 3.0;
  ASSERT_TRUE(ctrl.set_setpoint(x_d, 1.0, 1.0));
  Vec4 cmd;
  ASSERT_TRUE(ctrl.update(q, Vec4::Zero(), cmd));
  EXPECT_TRUE(ctrl.saturated());
  const ControllerConfig c = config();
  EXPECT_TRUE((cmd.array() <= c.actuator_upper.array()).all());
  EXPECT_TRUE((cmd.array() >= c.actuator_lower.array()).all());
  EXPECT_TRUE(((cmd.array() == c.actuator_upper.array()) || (cmd.array() == c.actuator_lower.array())).any());
}

TEST(StiffnessController, JointLimitRule) {
  // L1 at its upper limit (1.5 rad): a torque that pushes it further is dropped, one that brings it
  // back is kept.
  StiffnessController ctrl(config());
  Vec4 q = initial_q();
  q[0] = 1.5;
  const HandFinger h = hand_finger(q, 0);
  // Task displacement whose torque is +tau1 only: F = J^-T (1, 0).
  const Vec2 f_push = h.j.transpose().inverse() * Vec2(1e-3, 0.0);
  Vec4 x = hand_law(q, Vec4::Zero(), 1.0).x;
  const HandLaw k_ref = hand_law(q, x, 1.0);
  Vec4 x_d = x;
  x_d[0] += f_push[0] / k_ref.k_passive[0];
  x_d[1] += f_push[1] / k_ref.k_passive[1];
  ASSERT_TRUE(ctrl.set_setpoint(x_d, 1.0, 1.0));
  Vec4 cmd;
  ASSERT_TRUE(ctrl.update(q, Vec4::Zero(), cmd));
  EXPECT_TRUE(ctrl.joint_limited());
  EXPECT_EQ(ctrl.joint_torque()[0], 0.0);
  EXPECT_NEAR(ctrl.desired_force()[0], f_push[0], 1e-12);
  // Opposite direction: allowed.
  x_d[0] = 2 * x[0] - x_d[0];
  x_d[1] = 2 * x[1] - x_d[1];
  ASSERT_TRUE(ctrl.set_setpoint(x_d, 1.0, 1.0));
  ASSERT_TRUE(ctrl.update(q, Vec4::Zero(), cmd));
  EXPECT_FALSE(ctrl.joint_limited());
  EXPECT_NEAR(ctrl.joint_torque()[0], -1e-3, 1e-9);
  // Past the limit (1.6 rad) the rule holds too.
  q[0] = 1.6;
  x_d = hand_law(q, Vec4::Zero(), 1.0).x;
  x_d[1] += 0.2;  // theta up: pushes L1 positive at this pose?
  ASSERT_TRUE(ctrl.set_setpoint(x_d, 1.0, 1.0));
  ASSERT_TRUE(ctrl.update(q, Vec4::Zero(), cmd));
  EXPECT_LE(ctrl.joint_torque()[0], 0.0);
}

TEST(StiffnessController, StaticDeflectionGivesHandComputedForce) {
  ControllerConfig c = config();
  c.force_filter_tau = 0.0;  // unfiltered
  StiffnessController ctrl(c);
  const Vec4 q = initial_q();
  // Tendon T1_L stretched by 1 mm, T2_R by -2 mm: tendon forces 1.4 N and -2.8 N.
  Vec4 a_meas;
  a_meas << kC * q[0] + 1e-3, kC * (q[0] + q[1]), kC * q[2], kC * (-q[2] + q[3]) - 2e-3;
  Vec4 cmd;
  ASSERT_TRUE(ctrl.update(q, a_meas, cmd));
  // By hand: tau_L = R_L^T (1.4, 0) = (c 1.4, 0); tau_R = R_R^T (0, -2.8) = (c 2.8, -c 2.8).
  const Vec2 tau_l(kC * 1.4, 0.0), tau_r(kC * 2.8, -kC * 2.8);
  const Vec2 f_l = hand_finger(q, 0).j.transpose().inverse() * tau_l;
  const Vec2 f_r = hand_finger(q, 1).j.transpose().inverse() * tau_r;
  EXPECT_NEAR(ctrl.force_estimate_raw()[0], f_l[0], 1e-9);
  EXPECT_NEAR(ctrl.force_estimate_raw()[1], f_l[1], 1e-12);
  EXPECT_NEAR(ctrl.force_estimate_raw()[2], f_r[0], 1e-9);
  EXPECT_NEAR(ctrl.force_estimate_raw()[3], f_r[1], 1e-12);
  EXPECT_TRUE(ctrl.force_estimate().isApprox(ctrl.force_estimate_raw()));  // tau = 0: no filtering
  // Round trip: measuring exactly the commanded deflection estimates the desired force.
  StiffnessController ctrl2(c);
  Vec4 x_d = hand_law(q, Vec4::Zero(), 1.0).x + Vec4(-0.004, 0.03, -0.006, -0.02);
  ASSERT_TRUE(ctrl2.set_setpoint(x_d, 0.7, 0.9));
  ASSERT_TRUE(ctrl2.update(q, Vec4::Zero(), cmd));
  ASSERT_FALSE(ctrl2.saturated());
  ASSERT_TRUE(ctrl2.update(q, cmd, cmd));
  EXPECT_LT((ctrl2.force_estimate_raw() - ctrl2.desired_force()).cwiseAbs().maxCoeff(), 1e-12);
}

TEST(LowPassFilter, ExactDiscretisationStepResponse) {
  const double dt = 0.002, tau = 0.05;
  EXPECT_DOUBLE_EQ(scape::low_pass_alpha(dt, tau), 1.0 - std::exp(-dt / tau));
  EXPECT_DOUBLE_EQ(scape::low_pass_alpha(dt, 0.0), 1.0);
  scape::LowPassFilter<double> filter(dt, tau, 0.0);
  for (int n = 1; n <= 250; ++n) {
    filter.update(1.0);
    EXPECT_NEAR(filter.value(), 1.0 - std::exp(-n * dt / tau), 1e-12) << n;
  }
  // After exactly one time constant (25 steps of 2 ms), the step reached 1 - 1/e.
  scape::LowPassFilter<double> f2(dt, tau, 0.0);
  for (int n = 0; n < 25; ++n) f2.update(1.0);
  EXPECT_NEAR(f2.value(), 1.0 - std::exp(-1.0), 1e-12);
  // The discretisation does not depend on the step: 10 steps of 1 ms = 5 steps of 2 ms.
  scape::LowPassFilter<double> fine(0.001, tau, 0.0), coarse(0.002, tau, 0.0);
  for (int n = 0; n < 10; ++n) fine.update(1.0);
  for (int n = 0; n < 5; ++n) coarse.update(1.0);
  EXPECT_NEAR(fine.value(), coarse.value(), 1e-14);
}

TEST(StiffnessController, ForceEstimateIsFiltered) {
  ControllerConfig c = config();
  c.dt = 0.001;
  c.force_filter_tau = 0.05;
  StiffnessController ctrl(c);
  const Vec4 q = initial_q();
  Vec4 a_meas;
  a_meas << kC * q[0] + 1e-3, kC * (q[0] + q[1]), kC * q[2], kC * (-q[2] + q[3]);
  Vec4 cmd;
  for (int n = 1; n <= 100; ++n) {
    ASSERT_TRUE(ctrl.update(q, a_meas, cmd));
    const Vec4 expected = ctrl.force_estimate_raw() * (1.0 - std::exp(-n * 0.001 / 0.05));
    EXPECT_LT((ctrl.force_estimate() - expected).cwiseAbs().maxCoeff(), 1e-12);
  }
  ctrl.reset();
  EXPECT_EQ(ctrl.force_estimate(), Vec4::Zero());
}

TEST(StiffnessController, DampingOffByDefaultAndOnWhenConfigured) {
  const Vec4 q0 = initial_q();
  Vec4 q1 = q0;
  q1[0] += 0.001;
  q1[2] -= 0.002;
  const Vec4 x_d = hand_law(q0, Vec4::Zero(), 1.0).x;
  Vec4 cmd;
  StiffnessController plain(config());
  ASSERT_TRUE(plain.set_setpoint(x_d, 0.5, 1.0));
  ASSERT_TRUE(plain.update(q0, Vec4::Zero(), cmd));
  ASSERT_TRUE(plain.update(q1, Vec4::Zero(), cmd));
  const HandLaw h = hand_law(q1, x_d, 0.5);
  EXPECT_LT((plain.desired_force() - h.f_d).cwiseAbs().maxCoeff(), 1e-12);

  ControllerConfig c = config();
  c.task_damping << 2.0, 0.01, 2.0, 0.01;
  StiffnessController damped(c);
  ASSERT_TRUE(damped.set_setpoint(x_d, 0.5, 1.0));
  ASSERT_TRUE(damped.update(q0, Vec4::Zero(), cmd));
  ASSERT_TRUE(damped.update(q1, Vec4::Zero(), cmd));
  const Vec4 xdot = (hand_law(q1, Vec4::Zero(), 1.0).x - hand_law(q0, Vec4::Zero(), 1.0).x) / c.dt;
  Vec4 expected = h.f_d;
  expected[0] -= 0.5 * 2.0 * xdot[0];
  expected[1] -= 0.01 * xdot[1];
  expected[2] -= 0.5 * 2.0 * xdot[2];
  expected[3] -= 0.01 * xdot[3];
  EXPECT_LT((damped.desired_force() - expected).cwiseAbs().maxCoeff(), 1e-9);
}

TEST(StiffnessController, NonFiniteSetpointFaultsAndHoldsCommand) {
  StiffnessController ctrl(config());
  const Vec4 q = initial_q();
  Vec4 x_d = hand_law(q, Vec4::Zero(), 1.0).x;
  x_d[0] -= 0.005;
  ASSERT_TRUE(ctrl.set_setpoint(x_d, 1.0, 1.0));
  Vec4 good;
  ASSERT_TRUE(ctrl.update(q, Vec4::Zero(), good));
  const double nan = std::numeric_limits<double>::quiet_NaN();
  const double inf = std::numeric_limits<double>::infinity();
  EXPECT_FALSE(ctrl.set_setpoint(x_d, nan, 1.0));
  EXPECT_TRUE(ctrl.faulted());
  EXPECT_EQ(ctrl.fault(), scape::ControllerFault::kNonFiniteSetpoint);
  EXPECT_DOUBLE_EQ(ctrl.k(), 1.0);  // old set-point kept
  Vec4 q_moved = q;
  q_moved[1] += 0.1;
  Vec4 cmd;
  EXPECT_FALSE(ctrl.update(q_moved, Vec4::Zero(), cmd));
  EXPECT_EQ(cmd, good);
  EXPECT_FALSE(ctrl.set_setpoint(x_d, 1.0, 1.0));  // latched until reset
  ctrl.reset();
  EXPECT_FALSE(ctrl.faulted());
  EXPECT_TRUE(ctrl.update(q_moved, Vec4::Zero(), cmd));
  for (double bad : {nan, inf, -inf}) {
    StiffnessController c2(config());
    Vec4 xb = x_d;
    xb[3] = bad;
    EXPECT_FALSE(c2.set_setpoint(xb, 1.0, 1.0));
    EXPECT_TRUE(c2.faulted());
    StiffnessController c3(config());
    EXPECT_FALSE(c3.set_setpoint(x_d, 1.0, bad));
    EXPECT_TRUE(c3.faulted());
  }
}

TEST(StiffnessController, NonFiniteMeasurementFaults) {
  const double nan = std::numeric_limits<double>::quiet_NaN();
  StiffnessController ctrl(config());
  const Vec4 q = initial_q();
  Vec4 good, cmd;
  ASSERT_TRUE(ctrl.update(q, Vec4::Zero(), good));
  Vec4 bad_q = q;
  bad_q[2] = nan;
  EXPECT_FALSE(ctrl.update(bad_q, Vec4::Zero(), cmd));
  EXPECT_EQ(ctrl.fault(), scape::ControllerFault::kNonFiniteInput);
  EXPECT_EQ(cmd, good);
  EXPECT_FALSE(ctrl.update(q, Vec4::Zero(), cmd));  // latched
  EXPECT_EQ(cmd, good);
  // Fault before any good update: the zero-force command R q (or the rest position).
  StiffnessController fresh(config());
  Vec4 bad_a = Vec4::Zero();
  bad_a[0] = std::numeric_limits<double>::infinity();
  EXPECT_FALSE(fresh.update(q, bad_a, cmd));
  Vec4 rq;
  rq << kC * q[0], kC * (q[0] + q[1]), kC * q[2], kC * (-q[2] + q[3]);
  EXPECT_LT((cmd - rq).cwiseAbs().maxCoeff(), 1e-15);
  StiffnessController fresh2(config());
  EXPECT_FALSE(fresh2.update(bad_q, Vec4::Zero(), cmd));
  EXPECT_TRUE(cmd.allFinite());
  EXPECT_EQ(cmd, Vec4::Zero());
}

TEST(StiffnessController, SingularPoseStaysFinite) {
  // Straight fingers (q2 = 0) make J singular; the damped inverse keeps everything finite.
  StiffnessController ctrl(config());
  Vec4 q;
  q << 0.3, 0.0, -0.3, 0.0;
  Vec4 x_d = hand_law(q, Vec4::Zero(), 1.0).x;
  x_d[0] -= 0.01;
  ASSERT_TRUE(ctrl.set_setpoint(x_d, 1.0, 1.0));
  Vec4 cmd;
  EXPECT_TRUE(ctrl.update(q, Vec4::Constant(1e-3), cmd));
  EXPECT_TRUE(cmd.allFinite());
  EXPECT_TRUE(ctrl.force_estimate().allFinite());
  EXPECT_TRUE(ctrl.passive_task_stiffness().allFinite());
  EXPECT_FALSE(ctrl.faulted());
}

TEST(StiffnessController, UpdateDoesNotAllocate) {
  StiffnessController ctrl(config());
  const Vec4 q = initial_q();
  Vec4 x_d = hand_law(q, Vec4::Zero(), 1.0).x;
  ASSERT_TRUE(ctrl.set_setpoint(x_d, 0.5, 0.8));
  Vec4 cmd;
  ASSERT_TRUE(ctrl.update(q, Vec4::Zero(), cmd));  // warm-up
  g_allocations = 0;
  g_counting = true;
  for (int i = 0; i < 1000; ++i) {
    Vec4 qi = q;
    qi[i % 4] += 1e-4 * (i % 7);
    ctrl.update(qi, cmd, cmd);
    ctrl.set_setpoint(x_d, 0.4, 0.6);
  }
  g_counting = false;
  EXPECT_EQ(g_allocations.load(), 0);
  // The counter itself works.
  g_counting = true;
  void* p = std::malloc(64);
  g_counting = false;
  std::free(p);
  EXPECT_EQ(g_allocations.load(), 1);
}

TEST(StiffnessController, JointMapUpdateDoesNotAllocate) {
  const scape::DofVec ka = Vec2(250.0, 250.0), lower = Vec2::Zero(), upper = Vec2::Constant(0.05);
  StiffnessController ctrl(scape::joint_space_config(ka, lower, upper, Vec2::Constant(-1.0), Vec2::Constant(1.0),
                                                     250.0, 10.0));
  const scape::DofVec x_d = Vec2(0.01, 0.02);
  scape::DofVec q = Vec2(0.02, 0.03), cmd;
  ASSERT_TRUE(ctrl.set_setpoint(x_d, 100.0, 200.0));
  ASSERT_TRUE(ctrl.update(q, q, cmd));  // warm-up
  g_allocations = 0;
  g_counting = true;
  for (int i = 0; i < 1000; ++i) {
    q[i % 2] = 0.001 * (i % 50);
    ctrl.update(q, cmd, cmd);
    ctrl.set_setpoint(x_d, 50.0 + (i % 7), 150.0);
  }
  g_counting = false;
  EXPECT_EQ(g_allocations.load(), 0);
  EXPECT_FALSE(ctrl.faulted());
}

}  // namespace
