// NuFingers on the generic controller equals the per-finger NuFingers formulas it replaced: a
// reference copy of that arithmetic (fixed 2x2 per finger, Pinocchio kinematics, polar map) runs beside
// the controller over a random trajectory of joint states, actuator positions and set-points
// (damping on, joint limits and saturation reached) and every output must agree to 1e-12.
#include <gtest/gtest.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <random>

#include <Eigen/LU>

#include "scape/finger_kinematics.hpp"
#include "scape/low_pass_filter.hpp"
#include "scape/stiffness_controller.hpp"

namespace {

using scape::ControllerConfig;
using scape::Mat2;
using scape::Vec2;
using scape::Vec4;

constexpr double kPi = 3.14159265358979323846;
const std::string kUrdf = std::string(SCAPE_SOURCE_DIR) + "/hardware/nufingers/nufingers.urdf";

double wrap_angle(double angle) {
  double wrapped = std::remainder(angle, 2.0 * kPi);
  if (wrapped <= -kPi) wrapped += 2.0 * kPi;
  return wrapped;
}

double smallest_singular_value(const Mat2& m) {
  const double frob2 = m.squaredNorm();
  const double det = std::abs(m.determinant());
  const double disc = std::sqrt(std::max(0.0, frob2 * frob2 - 4.0 * det * det));
  const double s_max2 = 0.5 * (frob2 + disc);
  if (!(s_max2 > 0.0)) return 0.0;
  return det / std::sqrt(s_max2);
}

// The NuFingers law as it was written per finger (set-point clamp included).
struct Reference {
  ControllerConfig c;
  scape::FingerKinematics kinematics;
  std::array<Mat2, 2> routing, r_inv_t;
  std::array<Vec2, 2> axes;
  scape::LowPassFilter<Vec4> filter;
  Vec4 x_d = Vec4::Zero(), x_prev = Vec4::Zero();
  double k = 1.0, k_lim = 1.0;
  bool has_setpoint = false, has_previous_x = false;
  // Outputs.
  Vec4 x, k_passive, k_task, f_d, tau, a_cmd, force_raw;
  bool saturated = false, joint_limited = false;

  explicit Reference(const ControllerConfig& config)
      : c(config), kinematics(config.urdf_path, config.tip_frames, config.joint_names),
        filter(config.dt, config.force_filter_tau, Vec4::Zero()) {
    for (int f = 0; f < 2; ++f) {
      routing[f] = config.routing[f];
      r_inv_t[f] = routing[f].inverse().transpose();
      axes[f] = config.grasp_axes[f].normalized();
    }
    k = k_lim = c.k_max;
  }

  void set_setpoint(const Vec4& target, double k_in, double k_lim_in) {
    x_d = target;
    k_lim = std::clamp(k_lim_in, c.k_max / 25.0, c.k_max);
    k = std::clamp(k_in, 0.0, k_lim);
    has_setpoint = true;
  }

  void update(const Vec4& q, const Vec4& actuator_pos) {
    kinematics.update(q);
    std::array<Mat2, 2> j_task, j_inv;
    for (int f = 0; f < 2; ++f) {
      scape::PolarPoint polar;
      ASSERT_TRUE(scape::polar_point(kinematics.tip_position(f).head<2>(), c.object_centre, axes[f], polar));
      x.segment<2>(2 * f) = polar.x;
      const Mat2 j = polar.jacobian * kinematics.planar_jacobian(f);
      j_task[f] = j;
      const double s_min = smallest_singular_value(j);
      if (s_min >= c.singular_threshold) {
        j_inv[f] = j.inverse();
      } else {
        const double ratio = s_min / c.singular_threshold;
        const double lambda2 = (1.0 - ratio * ratio) * c.damping_lambda * c.damping_lambda;
        j_inv[f] = j.transpose() * (j * j.transpose() + lambda2 * Mat2::Identity()).inverse();
      }
    }
    const double k_scale = k / c.k_max;
    joint_limited = false;
    for (int f = 0; f < 2; ++f) {
      const int o = 2 * f;
      const Mat2& r = routing[f];
      const Vec2 ka = c.series_stiffness.segment<2>(o);
      const Mat2 k_joint = r.transpose() * ka.asDiagonal() * r;
      const Mat2 k_x = j_inv[f].transpose() * k_joint * j_inv[f];
      k_passive.segment<2>(o) = Vec2(k_x(0, 0), k_x(1, 1));
      k_task.segment<2>(o) = Vec2(k_scale * k_x(0, 0), k_x(1, 1));
      Vec2 error(x_d[o] - x[o], wrap_angle(x_d[o + 1] - x[o + 1]));
      if (!has_setpoint) error.setZero();
      Vec2 force = k_task.segment<2>(o).cwiseProduct(error);
      if (has_previous_x) {
        const Vec2 xdot((x[o] - x_prev[o]) / c.dt, wrap_angle(x[o + 1] - x_prev[o + 1]) / c.dt);
        const Vec2 damping(k_scale * c.task_damping[o], c.task_damping[o + 1]);
        force -= damping.cwiseProduct(xdot);
      }
      f_d.segment<2>(o) = force;
      Vec2 torque = j_task[f].transpose() * force;
      for (int i = 0; i < 2; ++i) {
        const int n = o + i;
        if ((q[n] >= c.joint_upper[n] && torque[i] > 0.0) || (q[n] <= c.joint_lower[n] && torque[i] < 0.0)) {
          torque[i] = 0.0;
          joint_limited = true;
        }
      }
      tau.segment<2>(o) = torque;
      const Vec2 a_now = r * q.segment<2>(o);
      a_cmd.segment<2>(o) = a_now + (r_inv_t[f] * torque).cwiseQuotient(ka);
      const Vec2 tau_meas = r.transpose() * ka.cwiseProduct(actuator_pos.segment<2>(o) - a_now);
      force_raw.segment<2>(o) = j_inv[f].transpose() * tau_meas;
    }
    const Vec4 lower = c.actuator_lower, upper = c.actuator_upper;
    const Vec4 clamped = a_cmd.cwiseMax(lower).cwiseMin(upper);
    saturated = (clamped.array() != a_cmd.array()).any();
    if (!has_setpoint) {
      x_d = x;
      has_setpoint = true;
    }
    x_prev = x;
    has_previous_x = true;
    filter.update(force_raw);
    a_cmd = clamped;
  }
};

double max_abs(const Vec4& a, const Vec4& b) { return (a - b).cwiseAbs().maxCoeff(); }

TEST(NuFingersReference, GenericControllerEqualsPerFingerLaw) {
  ControllerConfig config = scape::nufingers_config(kUrdf);
  config.task_damping = Vec4(0.3, 0.002, 0.3, 0.002);
  config.actuator_lower = Vec4::Constant(-0.022);  // narrower than the hardware's, so the clamp acts
  config.actuator_upper = Vec4::Constant(0.022);
  scape::StiffnessController ctrl(config);
  Reference ref(config);
  std::mt19937 rng(7);
  std::uniform_real_distribution<double> unit(-1.0, 1.0), pos(0.0, 1.0);
  Vec4 q;
  q << 0.537, -1.72, -0.537, -1.72;
  Vec4 cmd = Vec4::Zero();
  int saturated = 0, limited = 0;
  for (int step = 0; step < 2000; ++step) {
    if (step > 0 && step % 10 == 0) {
      Vec4 x_d;
      x_d << 0.04 + 0.04 * unit(rng), 0.6 * unit(rng), 0.04 + 0.04 * unit(rng), 0.6 * unit(rng);
      const double k = 1.2 * pos(rng) - 0.1, k_lim = 1.2 * pos(rng) - 0.1;  // out of range too
      ASSERT_TRUE(ctrl.set_setpoint(x_d, k, k_lim));
      ref.set_setpoint(x_d, k, k_lim);
    }
    for (int i = 0; i < 4; ++i) q[i] += 0.02 * unit(rng);
    q = q.cwiseMax(config.joint_lower - Vec4::Constant(0.01)).cwiseMin(config.joint_upper + Vec4::Constant(0.01));
    const Vec4 actuator_pos = cmd + Vec4::Constant(0.002).cwiseProduct(Vec4(unit(rng), unit(rng), unit(rng), unit(rng)));
    ASSERT_TRUE(ctrl.update(q, actuator_pos, cmd)) << "step " << step;
    ref.update(q, actuator_pos);
    ASSERT_LE(max_abs(cmd, ref.a_cmd), 1e-12) << "step " << step;
    ASSERT_LE(max_abs(ctrl.task_position(), ref.x), 1e-12);
    ASSERT_LE(max_abs(ctrl.passive_task_stiffness(), ref.k_passive), 1e-12);
    ASSERT_LE(max_abs(ctrl.task_stiffness(), ref.k_task), 1e-12);
    ASSERT_LE(max_abs(ctrl.desired_force(), ref.f_d), 1e-12);
    ASSERT_LE(max_abs(ctrl.joint_torque(), ref.tau), 1e-12);
    ASSERT_LE(max_abs(ctrl.force_estimate_raw(), ref.force_raw), 1e-12);
    ASSERT_LE(max_abs(ctrl.force_estimate(), ref.filter.value()), 1e-12);
    ASSERT_EQ(ctrl.k(), ref.k);
    ASSERT_EQ(ctrl.k_lim(), ref.k_lim);
    ASSERT_EQ(ctrl.saturated(), ref.saturated);
    ASSERT_EQ(ctrl.joint_limited(), ref.joint_limited);
    saturated += ref.saturated;
    limited += ref.joint_limited;
  }
  // The trajectory exercised the clamps.
  EXPECT_GT(saturated, 0);
  EXPECT_GT(limited, 0);
}

}  // namespace
