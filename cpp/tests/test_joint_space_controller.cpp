// The stiffness law with the joint-identity task map (Block gripper, Chip wrist): x = q, J = I,
// K_passive = K_a, command q + (k/k_max)(x_d - q) on grasp entries, estimate K_a (a - q).
#include <gtest/gtest.h>

#include <cmath>
#include <stdexcept>

#include "scape/joint_identity_map.hpp"
#include "scape/stiffness_controller.hpp"

namespace {

using scape::DofVec;
using scape::StiffnessController;
using scape::Vec2;

scape::ControllerConfig gripper(std::vector<bool> grasp = {}) {
  return scape::joint_space_config(Vec2(250.0, 250.0), Vec2::Zero(), Vec2::Constant(0.05), Vec2::Constant(-1.0),
                                   Vec2::Constant(1.0), 250.0, 10.0, 0.002, 0.05, std::move(grasp));
}

scape::ControllerConfig wrist() {
  return scape::joint_space_config(DofVec::Constant(1, 50.0), DofVec::Zero(1), DofVec::Ones(1),
                                   DofVec::Constant(1, -1.0), DofVec::Ones(1), 50.0);
}

TEST(JointSpaceController, LayoutAndPassiveStiffness) {
  StiffnessController ctrl(gripper());
  EXPECT_EQ(ctrl.size(), 2);
  EXPECT_EQ(ctrl.layout().blocks(), 2);
  DofVec cmd;
  const DofVec q = Vec2(0.01, 0.03);
  ASSERT_TRUE(ctrl.update(q, q, cmd));
  EXPECT_EQ(ctrl.task_position(), q);
  EXPECT_EQ(ctrl.passive_task_stiffness(), DofVec(Vec2(250.0, 250.0)));
  EXPECT_EQ(cmd, q);  // no set-point: hold
  EXPECT_EQ(ctrl.task_jacobian(1)(0, 0), 1.0);
}

TEST(JointSpaceController, CommandIsScaledPositionControl) {
  StiffnessController ctrl(gripper());
  const DofVec q = Vec2(0.02, 0.03), x_d = Vec2(0.01, 0.045);
  DofVec cmd;
  for (double k : {0.0, 50.0, 125.0, 250.0}) {
    ASSERT_TRUE(ctrl.set_setpoint(x_d, k, 250.0));
    ASSERT_TRUE(ctrl.update(q, q, cmd));
    for (int i = 0; i < 2; ++i) {
      EXPECT_NEAR(cmd[i], q[i] + k / 250.0 * (x_d[i] - q[i]), 1e-15);
      EXPECT_NEAR(ctrl.desired_force()[i], k * (x_d[i] - q[i]), 1e-12);
    }
  }
}

TEST(JointSpaceController, NonGraspEntryKeepsPassiveStiffness) {
  StiffnessController ctrl(gripper({true, false}));
  const DofVec q = Vec2(0.02, 0.03), x_d = Vec2(0.01, 0.04);
  DofVec cmd;
  ASSERT_TRUE(ctrl.set_setpoint(x_d, 50.0, 100.0));
  ASSERT_TRUE(ctrl.update(q, q, cmd));
  EXPECT_DOUBLE_EQ(ctrl.task_stiffness()[0], 50.0);
  EXPECT_DOUBLE_EQ(ctrl.task_stiffness()[1], 250.0);
  EXPECT_NEAR(cmd[1], x_d[1], 1e-15);
}

TEST(JointSpaceController, ForceEstimateAndFilter) {
  StiffnessController ctrl(wrist());
  const DofVec q = DofVec::Constant(1, 0.4), a = DofVec::Constant(1, 0.3);
  DofVec cmd;
  const double alpha = 1.0 - std::exp(-0.002 / 0.05);
  double y = 0.0;
  for (int n = 0; n < 200; ++n) {
    ASSERT_TRUE(ctrl.update(q, a, cmd));
    y += alpha * (50.0 * (0.3 - 0.4) - y);
    EXPECT_NEAR(ctrl.force_estimate_raw()[0], 50.0 * (0.3 - 0.4), 1e-12);
    EXPECT_NEAR(ctrl.force_estimate()[0], y, 1e-12);
  }
  EXPECT_DOUBLE_EQ(ctrl.k_lim_min(), 2.0);
}

// Two control cycles of the gripper at q towards x_d (k = 100 N/m), unfiltered; the servo follows
// its command. Returns the force estimate; `limited` tells whether the joint-limit rule acted.
DofVec estimate_after_two_cycles(scape::ForceEstimate mode, const DofVec& q, const DofVec& x_d,
                                 DofVec& cmd, bool& limited) {
  scape::ControllerConfig config = gripper();
  config.force_estimate = mode;
  config.force_filter_tau = 0.0;
  StiffnessController ctrl(config);
  EXPECT_TRUE(ctrl.set_setpoint(x_d, 100.0, 250.0));
  EXPECT_TRUE(ctrl.update(q, q, cmd));
  EXPECT_TRUE(ctrl.update(q, cmd, cmd));
  limited = ctrl.joint_limited();
  return ctrl.force_estimate();
}

// A full close on nothing: the fingers rest on their lower limit (q = 0) and the set-point asks
// for more. The deflection estimate reads the command after the joint-limit rule (nothing: the push
// is dropped); the commanded estimate reads k (x_d - q), the push the law asks for. Away from the
// limits the two agree.
TEST(JointSpaceController, ForceEstimateAtAJointLimit) {
  using scape::ForceEstimate;
  DofVec cmd;
  bool limited = false;
  for (const auto mode : {ForceEstimate::kSpringDeflection, ForceEstimate::kCommandedForce}) {
    const DofVec f = estimate_after_two_cycles(mode, Vec2::Zero(), Vec2::Constant(-1.0), cmd, limited);
    EXPECT_TRUE(limited);
    EXPECT_EQ(cmd, DofVec(Vec2::Zero()));  // the servo is not driven past the limit in either mode
    const double expected = mode == ForceEstimate::kCommandedForce ? -100.0 : 0.0;
    for (int i = 0; i < 2; ++i) EXPECT_NEAR(f[i], expected, 1e-12);
  }
  const DofVec q = Vec2(0.02, 0.03), x_d = Vec2(0.01, 0.01);
  const DofVec deflection = estimate_after_two_cycles(ForceEstimate::kSpringDeflection, q, x_d, cmd, limited);
  EXPECT_FALSE(limited);
  const DofVec commanded = estimate_after_two_cycles(ForceEstimate::kCommandedForce, q, x_d, cmd, limited);
  for (int i = 0; i < 2; ++i) EXPECT_NEAR(deflection[i], commanded[i], 1e-9);
}

TEST(JointSpaceController, LimitsAndFaults) {
  StiffnessController ctrl(gripper());
  DofVec cmd;
  const DofVec q = Vec2(0.05, 0.0);
  ASSERT_TRUE(ctrl.set_setpoint(Vec2(0.2, -0.2), 400.0, 300.0));
  EXPECT_EQ(ctrl.k(), 250.0);
  ASSERT_TRUE(ctrl.update(q, q, cmd));
  EXPECT_TRUE(ctrl.joint_limited());
  EXPECT_EQ(cmd, q);
  ASSERT_TRUE(ctrl.set_setpoint(Vec2(5.0, 0.0), 250.0, 250.0));
  ASSERT_TRUE(ctrl.update(Vec2(0.02, 0.0), Vec2(0.02, 0.0), cmd));
  EXPECT_TRUE(ctrl.saturated());
  EXPECT_EQ(cmd[0], 1.0);
  EXPECT_FALSE(ctrl.set_setpoint(DofVec::Zero(3), 1.0, 1.0));  // wrong size
  EXPECT_EQ(ctrl.fault(), scape::ControllerFault::kNonFiniteSetpoint);
  ctrl.reset();
  EXPECT_FALSE(ctrl.update(DofVec::Zero(1), DofVec::Zero(1), cmd));
  EXPECT_EQ(ctrl.fault(), scape::ControllerFault::kNonFiniteInput);
}

TEST(JointSpaceController, RejectsBadConfig) {
  auto c = gripper();
  c.joint_upper = DofVec::Constant(3, 0.05);
  EXPECT_THROW(StiffnessController{c}, std::invalid_argument);
  c = gripper();
  c.k_lim_min = 300.0;
  EXPECT_THROW(StiffnessController{c}, std::invalid_argument);
  c = gripper();
  c.grasp = {true};
  EXPECT_THROW(StiffnessController{c}, std::invalid_argument);
  EXPECT_THROW(scape::JointIdentityMap(std::vector<bool>(9, true)), std::invalid_argument);
}

}  // namespace
