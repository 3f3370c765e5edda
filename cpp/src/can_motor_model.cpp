#include <cmath>
#include <stdexcept>
#include <string>

#include "scape/can/motor_model.hpp"

namespace scape::can {

MotorModel::MotorModel(const MotorDynamics& dynamics, const MotorRanges& ranges) : dynamics_(dynamics) {
  if (!(dynamics.rotor_inertia > 0.0)) throw std::invalid_argument("motor: rotor_inertia must be > 0");
  if (!(dynamics.coulomb_friction >= 0.0) || !(dynamics.backlash >= 0.0) || !(dynamics.torque_limit >= 0.0) ||
      !(dynamics.encoder_resolution >= 0.0))
    throw std::invalid_argument("motor: friction, backlash, torque_limit and encoder_resolution must be >= 0");
  const double range_limit = std::fmin(std::fabs(ranges.torque.min), std::fabs(ranges.torque.max));
  torque_limit_ = dynamics.torque_limit > 0.0 ? std::fmin(dynamics.torque_limit, range_limit) : range_limit;
}

void MotorModel::reset(double position) noexcept {
  state_ = MotorModelState{};
  state_.rotor = state_.shaft = position;
  zero_ = 0.0;
}

void MotorModel::step(const MotorCommand& c, bool enabled, double spring_torque, double dt) noexcept {
  const double J = dynamics_.rotor_inertia;
  const double kp = enabled ? c.kp : 0.0, kd = enabled ? c.kd : 0.0;
  const double p = enabled ? c.position + zero_ : 0.0, vc = enabled ? c.velocity : 0.0;
  const double tff = enabled ? c.torque : 0.0;
  const double rotor = state_.rotor, v0 = state_.rotor_velocity;
  const double drive = kp * (p - rotor) + kd * vc + tff;
  double v = (J * v0 + dt * (drive - spring_torque)) / (J + dt * kd + dt * dt * kp);
  double tau = kp * (p - rotor - dt * v) + kd * (vc - v) + tff;
  if (std::fabs(tau) > torque_limit_) {
    tau = std::copysign(torque_limit_, tau);
    v = v0 + dt * (tau - spring_torque) / J;
  }
  const double dv = dynamics_.coulomb_friction * dt / J;
  if (dv > 0.0) v = std::fabs(v) <= dv ? 0.0 : v - std::copysign(dv, v);
  state_.torque = tau;
  state_.rotor_velocity = v;
  state_.rotor = rotor + v * dt;
  const double half = 0.5 * dynamics_.backlash;
  if (state_.rotor - state_.shaft > half) state_.shaft = state_.rotor - half;
  if (state_.shaft - state_.rotor > half) state_.shaft = state_.rotor + half;
}

void MotorModel::set_zero() noexcept { zero_ = state_.shaft; }

double MotorModel::reported_position() const noexcept {
  const double p = state_.shaft - zero_;
  const double r = dynamics_.encoder_resolution;
  return r > 0.0 ? r * std::round(p / r) : p;
}

}  // namespace scape::can
