// Fingertip kinematics from the URDF (Pinocchio) against an analytic two-link oracle, and the polar map.
#include <gtest/gtest.h>

#include <cmath>
#include <random>
#include <stdexcept>

#include "scape/finger_kinematics.hpp"

namespace {

using scape::Mat2;
using scape::Vec2;
using scape::Vec3;
using scape::Vec4;

const std::string kUrdf = std::string(SCAPE_SOURCE_DIR) + "/hardware/nufingers/nufingers.urdf";
constexpr double kL1 = 0.100, kL2 = 0.075;

// Analytic oracle, written from the geometry: joint 1 at (0.0873, -/+0.0635, 0.0434), links along
// world -x at q = 0, joint 1 about +z, joint 2 about +z (left) / -z (right).
struct Oracle {
  Vec3 tip;
  Eigen::Matrix<double, 3, 4> jac;
};
Oracle oracle(const Vec4& q, int finger) {
  const double y0 = finger == 0 ? -0.0635 : 0.0635;
  const double s = finger == 0 ? 1.0 : -1.0;
  const double q1 = q[2 * finger], q2 = q[2 * finger + 1];
  const double phi = q1 + s * q2;
  Oracle o;
  o.tip << 0.0873 - kL1 * std::cos(q1) - kL2 * std::cos(phi), y0 - kL1 * std::sin(q1) - kL2 * std::sin(phi),
      0.0434;
  o.jac.setZero();
  o.jac(0, 2 * finger) = kL1 * std::sin(q1) + kL2 * std::sin(phi);
  o.jac(1, 2 * finger) = -kL1 * std::cos(q1) - kL2 * std::cos(phi);
  o.jac(0, 2 * finger + 1) = s * kL2 * std::sin(phi);
  o.jac(1, 2 * finger + 1) = -s * kL2 * std::cos(phi);
  return o;
}

TEST(FingerKinematics, MatchesAnalyticOracleAtRandomJointAngles) {
  scape::FingerKinematics kin(kUrdf);
  std::mt19937 rng(7);
  std::uniform_real_distribution<double> angle(-3.2, 3.2);
  for (int trial = 0; trial < 500; ++trial) {
    Vec4 q;
    for (int i = 0; i < 4; ++i) q[i] = angle(rng);
    kin.update(q);
    for (int f = 0; f < 2; ++f) {
      const Oracle o = oracle(q, f);
      EXPECT_LT((kin.tip_position(f) - o.tip).cwiseAbs().maxCoeff(), 1e-9) << "finger " << f;
      EXPECT_LT((kin.tip_jacobian(f) - o.jac).cwiseAbs().maxCoeff(), 1e-9) << "finger " << f;
      EXPECT_LT((kin.planar_jacobian(f) - o.jac.block<2, 2>(0, 2 * f)).cwiseAbs().maxCoeff(), 1e-9);
    }
  }
}

TEST(FingerKinematics, InitialPoseAndSpecPlanarFormulas) {
  // the authors' NuFingers kinematics: planar frame x = world +y, y = world -x, origin at joint 1;
  // P_L = (-L1 sin q1 - L2 sin(q1 + q2), L1 cos q1 + L2 cos(q1 + q2)), P_R uses q1 - q2.
  scape::FingerKinematics kin(kUrdf);
  Vec4 q;
  q << 0.537, -1.72, -0.537, -1.72;
  kin.update(q);
  const double y0[2] = {-0.0635, 0.0635};
  for (int f = 0; f < 2; ++f) {
    const double q1 = q[2 * f], q2 = q[2 * f + 1];
    const double phi = f == 0 ? q1 + q2 : q1 - q2;
    const Vec2 planar(-kL1 * std::sin(q1) - kL2 * std::sin(phi), kL1 * std::cos(q1) + kL2 * std::cos(phi));
    const Vec3& p = kin.tip_position(f);
    EXPECT_NEAR(p.y() - y0[f], planar.x(), 1e-12);
    EXPECT_NEAR(-(p.x() - 0.0873), planar.y(), 1e-12);
  }
  // The initial pose is mirror-symmetric about the world xz-plane.
  EXPECT_NEAR(kin.tip_position(0).x(), kin.tip_position(1).x(), 1e-12);
  EXPECT_NEAR(kin.tip_position(0).y(), -kin.tip_position(1).y(), 1e-12);
}

TEST(FingerKinematics, ZeroPosePointsAlongMinusX) {
  scape::FingerKinematics kin(kUrdf);
  kin.update(Vec4::Zero());
  EXPECT_NEAR(kin.tip_position(0).x(), 0.0873 - kL1 - kL2, 1e-12);
  EXPECT_NEAR(kin.tip_position(0).y(), -0.0635, 1e-12);
  EXPECT_NEAR(kin.tip_position(1).y(), 0.0635, 1e-12);
}

TEST(FingerKinematics, BadUrdfOrNamesThrow) {
  EXPECT_THROW(scape::FingerKinematics("/nonexistent/robot.urdf"), std::runtime_error);
  EXPECT_THROW(scape::FingerKinematics(kUrdf, {"left_fingertip", "no_such_frame"}), std::runtime_error);
  EXPECT_THROW(scape::FingerKinematics(kUrdf, scape::default_tip_frames(),
                                       {"left_joint1", "left_joint2", "right_joint1", "bogus"}),
               std::runtime_error);
}

TEST(PolarPoint, ValuesSignConventionAndJacobian) {
  const Vec2 obj(-0.0327, 0.0);
  const Vec2 u_left(0.0, -1.0), u_right(0.0, 1.0);
  scape::PolarPoint p;
  // On the grasp axis: theta = 0, l = distance.
  ASSERT_TRUE(scape::polar_point(obj + 0.05 * u_left, obj, u_left, p));
  EXPECT_NEAR(p.x[0], 0.05, 1e-15);
  EXPECT_NEAR(p.x[1], 0.0, 1e-15);
  // Rotating the tip counter-clockwise about the object centre increases theta for both fingers.
  const double a = 0.3;
  Mat2 rot;
  rot << std::cos(a), -std::sin(a), std::sin(a), std::cos(a);
  const Vec2 left_tip = obj + rot * (0.04 * u_left).eval();
  const Vec2 right_tip = obj + rot * (0.04 * u_right).eval();
  ASSERT_TRUE(scape::polar_point(left_tip, obj, u_left, p));
  EXPECT_NEAR(p.x[1], a, 1e-12);
  ASSERT_TRUE(scape::polar_point(right_tip, obj, u_right, p));
  EXPECT_NEAR(p.x[1], a, 1e-12);
  EXPECT_NEAR(p.x[0], 0.04, 1e-12);
  // Jacobian against central differences.
  const Vec2 tip(0.011, 0.037);
  ASSERT_TRUE(scape::polar_point(tip, obj, u_right, p));
  const double h = 1e-7;
  for (int j = 0; j < 2; ++j) {
    scape::PolarPoint plus, minus;
    Vec2 dp = Vec2::Zero();
    dp[j] = h;
    ASSERT_TRUE(scape::polar_point(tip + dp, obj, u_right, plus));
    ASSERT_TRUE(scape::polar_point(tip - dp, obj, u_right, minus));
    const Vec2 numeric = (plus.x - minus.x) / (2 * h);
    EXPECT_NEAR(numeric[0], p.jacobian(0, j), 1e-7);
    EXPECT_NEAR(numeric[1], p.jacobian(1, j), 1e-6);
  }
  // At the centre there are no polar coordinates.
  EXPECT_FALSE(scape::polar_point(obj, obj, u_right, p));
}

}  // namespace
