// One motor as the robot stand-in simulates it, whatever its protocol: the drive's PD law on a rotor with
// inertia, a torque limit, Coulomb friction, backlash between rotor and pulley, and the encoder's
// quantisation of the position it reports. The pulley (after the backlash) is the position source
// of the series spring; the spring's torque acts back on the rotor.
//
// Contract: step() is pure arithmetic on the motor's own state (no allocation, no I/O); a disabled
// motor (out of motor mode, an idle axis) applies no torque. Units: rad, rad/s, N m, kg m^2, s.
#pragma once

#include "scape/can/motor_protocol.hpp"

namespace scape::can {

// Effects the training model does not have. All zero (except the inertia) is an ideal motor.
struct MotorDynamics {
  double rotor_inertia = 1e-4;       // kg m^2, reflected through the gearbox; > 0
  double coulomb_friction = 0.0;     // N m on the rotor, >= 0
  double backlash = 0.0;             // rad of play between rotor and pulley (full width), >= 0
  double torque_limit = 0.0;         // N m; 0: the model range's torque maximum
  double encoder_resolution = 0.0;   // rad per encoder count of the reported position; 0: exact
};

struct MotorModelState {
  double rotor = 0.0;           // rad
  double rotor_velocity = 0.0;  // rad/s
  double shaft = 0.0;           // pulley angle after the backlash (rad): the spring's source
  double torque = 0.0;          // N m applied by the motor at the last step
};

class MotorModel {
 public:
  MotorModel() = default;
  // Throws std::invalid_argument for a non-positive inertia or a negative effect.
  MotorModel(const MotorDynamics& dynamics, const MotorRanges& ranges);

  // Puts rotor and pulley at `position` at rest.
  void reset(double position) noexcept;
  // One step of dt: the PD law of `command` (when enabled) against `spring_torque` (the spring's
  // torque on the pulley, positive along the rotor's positive direction reversed: it is subtracted),
  // implicit in the PD terms (stable at stiff gains), then the torque limit, friction and backlash.
  void step(const MotorCommand& command, bool enabled, double spring_torque, double dt) noexcept;
  // Sets the pulley (and the rotor) to a new zero: the set-zero special frame.
  void set_zero() noexcept;
  // The position the encoder reports (the pulley, quantised).
  double reported_position() const noexcept;

  const MotorModelState& state() const noexcept { return state_; }
  const MotorDynamics& dynamics() const noexcept { return dynamics_; }
  double torque_limit() const noexcept { return torque_limit_; }

 private:
  MotorDynamics dynamics_{};
  double torque_limit_ = 18.0;
  double zero_ = 0.0;  // encoder offset after set_zero
  MotorModelState state_{};
};

}  // namespace scape::can
