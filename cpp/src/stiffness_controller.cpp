// The stiffness law of stiffness_controller.hpp. See docs/controller.md for the derivation.
#include "scape/stiffness_controller.hpp"

#include <algorithm>
#include <cmath>
#include <stdexcept>
#include <string>

#include <Eigen/LU>

namespace scape {
namespace {

constexpr double kPi = 3.14159265358979323846;

// Angle difference wrapped to (-pi, pi].
double wrap_angle(double angle) noexcept {
  double wrapped = std::remainder(angle, 2.0 * kPi);
  if (wrapped <= -kPi) wrapped += 2.0 * kPi;
  return wrapped;
}

// Smallest singular value of a 2x2 matrix (closed form: s_max s_min = |det|, s_max^2 + s_min^2 = |M|_F^2).
double smallest_singular_value(const Mat2& m) noexcept {
  const double frob2 = m.squaredNorm();
  const double det = std::abs(m.determinant());
  const double disc = std::sqrt(std::max(0.0, frob2 * frob2 - 4.0 * det * det));
  const double s_max2 = 0.5 * (frob2 + disc);
  if (!(s_max2 > 0.0)) return 0.0;
  return det / std::sqrt(s_max2);
}

void require(bool ok, const std::string& field, const std::string& what) {
  if (!ok) throw std::invalid_argument("ControllerConfig." + field + ": " + what);
}

bool all_finite(const Vec4& v) noexcept { return v.allFinite(); }

}  // namespace

const char* to_string(ControllerFault fault) noexcept {
  switch (fault) {
    case ControllerFault::kNone: return "none";
    case ControllerFault::kNonFiniteSetpoint: return "non-finite set-point";
    case ControllerFault::kNonFiniteInput: return "non-finite joint or actuator measurement";
    case ControllerFault::kNumerical: return "numerical failure (fingertip at the object centre?)";
  }
  return "unknown";
}

ControllerConfig nufingers_config(const std::string& urdf_path, double dt, double force_filter_tau) {
  constexpr double c = 0.01575;   // joint pulley radius (m)
  constexpr double rm = 0.0285;   // motor pulley radius (m)
  constexpr double motor_limit = 3.0;  // rad
  ControllerConfig config;
  config.urdf_path = urdf_path;
  config.routing[0] << c, 0.0, c, c;
  config.routing[1] << c, 0.0, -c, c;
  config.series_stiffness = Vec4::Constant(1400.0);
  config.joint_lower << -1.5, -2.5, -1.5, -2.5;
  config.joint_upper << 1.5, 0.0, 1.5, 0.0;
  config.actuator_lower = Vec4::Constant(-motor_limit * rm);
  config.actuator_upper = Vec4::Constant(motor_limit * rm);
  config.object_centre << -0.0327, 0.0;
  config.grasp_axes[0] << 0.0, -1.0;
  config.grasp_axes[1] << 0.0, 1.0;
  config.k_max = 1.0;
  config.dt = dt;
  config.force_filter_tau = force_filter_tau;
  return config;
}

StiffnessController::StiffnessController(const ControllerConfig& config) : config_(config) {
  const ControllerConfig& c = config_;
  for (int f = 0; f < kFingers; ++f) {
    const std::string name = "routing[" + std::to_string(f) + "]";
    require(c.routing[f].allFinite(), name, "must be finite");
    require(std::abs(c.routing[f].determinant()) > 1e-12, name, "must be invertible");
    r_inv_t_[f] = c.routing[f].inverse().transpose();
    const std::string axis = "grasp_axes[" + std::to_string(f) + "]";
    require(c.grasp_axes[f].allFinite() && c.grasp_axes[f].norm() > 1e-9, axis, "must be a non-zero vector");
    config_.grasp_axes[f].normalize();
  }
  require(all_finite(c.series_stiffness) && (c.series_stiffness.array() > 0.0).all(), "series_stiffness",
          "must be finite and > 0 (N/m)");
  require(all_finite(c.joint_lower) && all_finite(c.joint_upper) &&
              (c.joint_lower.array() < c.joint_upper.array()).all(),
          "joint_lower/joint_upper", "must be finite with lower < upper (rad)");
  require(all_finite(c.actuator_lower) && all_finite(c.actuator_upper) &&
              (c.actuator_lower.array() < c.actuator_upper.array()).all(),
          "actuator_lower/actuator_upper", "must be finite with lower < upper (m)");
  require(c.object_centre.allFinite(), "object_centre", "must be finite (m)");
  require(std::isfinite(c.k_max) && c.k_max > 0.0, "k_max", "must be finite and > 0");
  require(std::isfinite(c.dt) && c.dt > 0.0, "dt", "must be finite and > 0 (s)");
  require(std::isfinite(c.force_filter_tau) && c.force_filter_tau >= 0.0, "force_filter_tau",
          "must be finite and >= 0 (s)");
  require(all_finite(c.task_damping) && (c.task_damping.array() >= 0.0).all(), "task_damping",
          "must be finite and >= 0");
  require(std::isfinite(c.singular_threshold) && c.singular_threshold > 0.0, "singular_threshold",
          "must be finite and > 0");
  require(std::isfinite(c.damping_lambda) && c.damping_lambda >= 0.0, "damping_lambda",
          "must be finite and >= 0");
  kinematics_ = std::make_unique<FingerKinematics>(c.urdf_path, c.tip_frames, c.joint_names);
  force_filter_ = LowPassFilter<Vec4>(c.dt, c.force_filter_tau, Vec4::Zero());
  reset();
}

StiffnessController::~StiffnessController() = default;
StiffnessController::StiffnessController(StiffnessController&&) noexcept = default;
StiffnessController& StiffnessController::operator=(StiffnessController&&) noexcept = default;

void StiffnessController::reset() noexcept {
  fault_ = ControllerFault::kNone;
  force_filter_.reset(Vec4::Zero());
  force_raw_.setZero();
  x_d_.setZero();
  f_d_.setZero();
  tau_.setZero();
  k_ = k_lim_ = config_.k_max;
  has_setpoint_ = has_command_ = has_previous_x_ = false;
  saturated_ = joint_limited_ = false;
}

void StiffnessController::trip(ControllerFault fault) noexcept {
  if (fault_ == ControllerFault::kNone) fault_ = fault;
}

bool StiffnessController::set_setpoint(const Vec4& x_d, double k, double k_lim) noexcept {
  if (faulted()) return false;
  if (!x_d.allFinite() || !std::isfinite(k) || !std::isfinite(k_lim)) {
    trip(ControllerFault::kNonFiniteSetpoint);
    return false;
  }
  x_d_ = x_d;
  k_lim_ = std::clamp(k_lim, k_lim_min(), config_.k_max);
  k_ = std::clamp(k, 0.0, k_lim_);
  has_setpoint_ = true;
  return true;
}

bool StiffnessController::update(const Vec4& q, const Vec4& actuator_pos, Vec4& actuator_cmd) noexcept {
  const ControllerConfig& c = config_;
  auto hold = [&]() {
    if (!has_command_) {
      // Never commanded: the zero-force command R q where q is known, else the actuator rest position.
      Vec4 rest = Vec4::Zero();
      if (q.allFinite())
        for (int f = 0; f < kFingers; ++f)
          rest.segment<2>(2 * f) = c.routing[f] * q.segment<2>(2 * f);
      a_cmd_ = rest.cwiseMax(c.actuator_lower).cwiseMin(c.actuator_upper);
    }
    actuator_cmd = a_cmd_;
    return false;
  };
  if (faulted()) return hold();
  if (!q.allFinite() || !actuator_pos.allFinite()) {
    trip(ControllerFault::kNonFiniteInput);
    return hold();
  }

  kinematics_->update(q);
  Vec4 x, k_passive, k_task, f_d, tau, a_cmd, force_raw;
  std::array<Mat2, kFingers> j_task;
  std::array<Mat2, kFingers> j_inv;
  for (int f = 0; f < kFingers; ++f) {
    PolarPoint polar;
    if (!polar_point(kinematics_->tip_position(f).head<2>(), c.object_centre, c.grasp_axes[f], polar)) {
      trip(ControllerFault::kNumerical);
      return hold();
    }
    x.segment<2>(2 * f) = polar.x;
    const Mat2 j = polar.jacobian * kinematics_->planar_jacobian(f);
    j_task[f] = j;
    // Inverse of J: exact away from singularities, damped least squares close to them.
    const double s_min = smallest_singular_value(j);
    if (s_min >= c.singular_threshold) {
      j_inv[f] = j.inverse();
    } else {
      const double ratio = s_min / c.singular_threshold;
      const double lambda2 = (1.0 - ratio * ratio) * c.damping_lambda * c.damping_lambda;
      j_inv[f] = j.transpose() * (j * j.transpose() + lambda2 * Mat2::Identity()).inverse();
    }
  }

  const double k_scale = k_ / c.k_max;
  joint_limited_ = false;
  for (int f = 0; f < kFingers; ++f) {
    const int o = 2 * f;
    const Mat2& r = c.routing[f];
    const Eigen::Vector2d ka = c.series_stiffness.segment<2>(o);
    // Passive stiffness K_x = J^-T R^T K_a R J^-1; only its diagonal is kept (docs/controller.md).
    const Mat2 k_joint = r.transpose() * ka.asDiagonal() * r;
    const Mat2 k_x = j_inv[f].transpose() * k_joint * j_inv[f];
    k_passive.segment<2>(o) = Eigen::Vector2d(k_x(0, 0), k_x(1, 1));
    k_task.segment<2>(o) = Eigen::Vector2d(k_scale * k_x(0, 0), k_x(1, 1));

    Eigen::Vector2d error(x_d_[o] - x[o], wrap_angle(x_d_[o + 1] - x[o + 1]));
    if (!has_setpoint_) error.setZero();  // first update without a set-point holds the pose
    Eigen::Vector2d force = k_task.segment<2>(o).cwiseProduct(error);
    if (has_previous_x_) {
      const Eigen::Vector2d xdot((x[o] - x_prev_[o]) / c.dt, wrap_angle(x[o + 1] - x_prev_[o + 1]) / c.dt);
      const Eigen::Vector2d damping(k_scale * c.task_damping[o], c.task_damping[o + 1]);
      force -= damping.cwiseProduct(xdot);
    }
    f_d.segment<2>(o) = force;

    Eigen::Vector2d torque = j_task[f].transpose() * force;
    // Joint limits: at or past a limit, the torque component that pushes further out is dropped.
    for (int i = 0; i < kJointsPerFinger; ++i) {
      const int n = o + i;
      if ((q[n] >= c.joint_upper[n] && torque[i] > 0.0) || (q[n] <= c.joint_lower[n] && torque[i] < 0.0)) {
        torque[i] = 0.0;
        joint_limited_ = true;
      }
    }
    tau.segment<2>(o) = torque;

    const Eigen::Vector2d a_now = r * q.segment<2>(o);
    a_cmd.segment<2>(o) = a_now + (r_inv_t_[f] * torque).cwiseQuotient(ka);

    // Series-elastic estimate: tendon forces K_a (a_meas - R q) -> joint torques -> task forces.
    const Eigen::Vector2d tau_meas = r.transpose() * ka.cwiseProduct(actuator_pos.segment<2>(o) - a_now);
    force_raw.segment<2>(o) = j_inv[f].transpose() * tau_meas;
  }

  if (!a_cmd.allFinite() || !force_raw.allFinite() || !x.allFinite()) {
    trip(ControllerFault::kNumerical);
    return hold();
  }
  const Vec4 clamped = a_cmd.cwiseMax(c.actuator_lower).cwiseMin(c.actuator_upper);
  saturated_ = (clamped.array() != a_cmd.array()).any();

  // Commit.
  if (!has_setpoint_) {
    x_d_ = x;
    has_setpoint_ = true;
  }
  x_ = x;
  x_prev_ = x;
  has_previous_x_ = true;
  k_passive_ = k_passive;
  k_task_ = k_task;
  f_d_ = f_d;
  tau_ = tau;
  j_task_ = j_task;
  force_raw_ = force_raw;
  force_filter_.update(force_raw);
  a_cmd_ = clamped;
  has_command_ = true;
  actuator_cmd = a_cmd_;
  return true;
}

}  // namespace scape
