// The SCAPE stiffness controller: policy set-point (x_d, k, k_lim) in, actuator (tendon) targets out.
//
// Per finger f (left = 0, right = 1), with joint angles q_f (rad), tendon routing a_f = R_f q_f (m),
// diagonal series (tendon) stiffness K_a,f (N/m) and polar task coordinates x_f = (l, theta):
//   J_f      = J_polar,f * J_xy,f                          task Jacobian (2x2)
//   K_x,f    = diag(J_f^-T R_f^T K_a,f R_f J_f^-1)           passive task stiffness, off-diagonals dropped
//   K_f      = diag(k/k_max * K_x,f[0], K_x,f[1])          commanded (radial entry scaled by k)
//   F_d,f    = K_f (x_d,f - x_f) - D_f xdot_f              desired task force (D default 0)
//   tau_f    = J_f^T F_d,f                                 joint torque (N m), joint-limit rule applied
//   a_cmd,f  = R_f q_f + K_a,f^-1 R_f^-T tau_f              clamped to the actuator limits
//   F_est,f  = LPF( J_f^-T R_f^T K_a,f (a_meas,f - R_f q_f) )   series-elastic force estimate
// docs/controller.md holds the derivation, the units and the rules for limits and singularities.
#pragma once

#include <array>
#include <memory>
#include <string>

#include "scape/finger_kinematics.hpp"
#include "scape/low_pass_filter.hpp"
#include "scape/types.hpp"

namespace scape {

// Everything the controller needs to know about the robot. All vectors are in the project's orders:
// joints [L1, L2, R1, R2], actuators [T1_L, T2_L, T1_R, T2_R], task [l_L, theta_L, l_R, theta_R].
struct ControllerConfig {
  std::string urdf_path;                                          // URDF read by Pinocchio
  std::array<std::string, kFingers> tip_frames = default_tip_frames();  // fingertip frame names
  std::array<std::string, kJoints> joint_names = default_joint_names(); // URDF joint names
  std::array<Mat2, kFingers> routing{Mat2::Identity(), Mat2::Identity()};  // R_f: a_f = R_f q_f (m/rad)
  Vec4 series_stiffness = Vec4::Constant(1400.0);   // K_a diagonal, per actuator (N/m)
  Vec4 joint_lower = Vec4::Constant(-1.0);          // joint limits (rad)
  Vec4 joint_upper = Vec4::Constant(1.0);           // joint limits (rad)
  Vec4 actuator_lower = Vec4::Constant(-0.1);       // actuator (tendon) limits (m)
  Vec4 actuator_upper = Vec4::Constant(0.1);        // actuator (tendon) limits (m)
  Vec2 object_centre = Vec2::Zero();                // object centre, world xy (m)
  std::array<Vec2, kFingers> grasp_axes{Vec2(0.0, -1.0), Vec2(0.0, 1.0)};  // unit u_f, world xy
  double k_max = 1.0;                               // stiffness unit; k = k_max is the passive stiffness
  double dt = 0.002;                                // control period (s)
  double force_filter_tau = 0.05;                   // force-estimate low-pass time constant (s)
  // Optional task damping D (per task entry: N s/m radial, N m s/rad tangential), default off.
  // The radial entry is scaled by k/k_max like the stiffness. xdot is the finite difference of x.
  Vec4 task_damping = Vec4::Zero();
  // Damped inverse of J: J^+ = J^T (J J^T + lambda^2 I)^-1 with lambda^2 = 0 when the smallest
  // singular value sigma_min >= singular_threshold, else lambda^2 = (1 - (sigma_min/threshold)^2) *
  // damping_lambda^2 (continuous; exact inverse away from singularities).
  // NuFingers: sigma_min ~ 0.09 at the initial pose; it reaches 0 with the finger straight (q2 = 0).
  double singular_threshold = 1e-2;
  double damping_lambda = 1e-2;
};

// The NuFingers configuration with the values of hardware/nufingers/nufingers.yaml (used by the C++
// tests and backends that do not read YAML; a Python test checks that the two agree).
ControllerConfig nufingers_config(const std::string& urdf_path, double dt = 0.002,
                                  double force_filter_tau = 0.05);

enum class ControllerFault : int {
  kNone = 0,
  kNonFiniteSetpoint = 1,  // set_setpoint() got NaN/inf
  kNonFiniteInput = 2,     // update() got NaN/inf in q or actuator_pos
  kNumerical = 3,          // a tip at the object centre or a non-finite intermediate result
};
const char* to_string(ControllerFault fault) noexcept;

class StiffnessController {
 public:
  // Validates the config (throws std::invalid_argument with the field name) and loads the URDF.
  explicit StiffnessController(const ControllerConfig& config);
  ~StiffnessController();
  StiffnessController(StiffnessController&&) noexcept;
  StiffnessController& operator=(StiffnessController&&) noexcept;
  StiffnessController(const StiffnessController&) = delete;
  StiffnessController& operator=(const StiffnessController&) = delete;

  // Clears the fault, the filter (force estimate = 0), the held command and the damping history.
  // The set-point goes back to "hold": x_d taken from the first update, k = k_lim = k_max.
  void reset() noexcept;

  // x_d = [l_L, theta_L, l_R, theta_R] (m, rad). k_lim is clamped to [k_max/25, k_max], then k to
  // [0, k_lim]. Any non-finite value: returns false, keeps the old set-point and latches the fault.
  bool set_setpoint(const Vec4& x_d, double k, double k_lim) noexcept;

  // One control cycle. q = joint angles (rad), actuator_pos = measured actuator (tendon) positions (m).
  // Writes actuator_cmd (m) and returns true. Returns false and writes the last good command when
  // faulted (non-finite input latches the fault until reset()). No allocation, lock or throw.
  bool update(const Vec4& q, const Vec4& actuator_pos, Vec4& actuator_cmd) noexcept;

  // State after the last good update().
  const Vec4& task_position() const noexcept { return x_; }        // [l_L, th_L, l_R, th_R] (m, rad)
  // Filtered estimate [F_l_L, F_t_L, F_l_R, F_t_R]: radial force (N, + = away from the object centre)
  // and tangential generalised force = torque about the object centre (N m).
  const Vec4& force_estimate() const noexcept { return force_filter_.value(); }
  const Vec4& force_estimate_raw() const noexcept { return force_raw_; }  // unfiltered, same units
  // Commanded task stiffness diag [K_l_L, K_t_L, K_l_R, K_t_R] (N/m, N m/rad): radial scaled by k.
  const Vec4& task_stiffness() const noexcept { return k_task_; }
  const Vec4& passive_task_stiffness() const noexcept { return k_passive_; }  // k = k_max values
  const Vec4& desired_force() const noexcept { return f_d_; }    // F_d (N, N m)
  const Vec4& joint_torque() const noexcept { return tau_; }     // tau after the joint-limit rule (N m)
  const Vec4& actuator_command() const noexcept { return a_cmd_; }  // last good command (m)
  const Mat2& task_jacobian(int finger) const noexcept { return j_task_[finger]; }  // d x_f / d q_f
  const Vec4& setpoint() const noexcept { return x_d_; }
  double k() const noexcept { return k_; }
  double k_lim() const noexcept { return k_lim_; }
  double k_max() const noexcept { return config_.k_max; }
  double k_lim_min() const noexcept { return config_.k_max / 25.0; }
  bool faulted() const noexcept { return fault_ != ControllerFault::kNone; }
  ControllerFault fault() const noexcept { return fault_; }
  bool saturated() const noexcept { return saturated_; }        // some actuator command was clamped
  bool joint_limited() const noexcept { return joint_limited_; }  // the joint-limit rule acted
  bool has_setpoint() const noexcept { return has_setpoint_; }
  const ControllerConfig& config() const noexcept { return config_; }

 private:
  void trip(ControllerFault fault) noexcept;

  ControllerConfig config_;
  std::unique_ptr<FingerKinematics> kinematics_;
  std::array<Mat2, kFingers> r_inv_t_;   // R_f^-T
  LowPassFilter<Vec4> force_filter_;
  Vec4 x_ = Vec4::Zero(), x_prev_ = Vec4::Zero(), x_d_ = Vec4::Zero();
  Vec4 force_raw_ = Vec4::Zero(), k_task_ = Vec4::Zero(), k_passive_ = Vec4::Zero();
  Vec4 f_d_ = Vec4::Zero(), tau_ = Vec4::Zero(), a_cmd_ = Vec4::Zero();
  std::array<Mat2, kFingers> j_task_{Mat2::Zero(), Mat2::Zero()};
  double k_ = 1.0, k_lim_ = 1.0;
  bool has_setpoint_ = false, has_command_ = false, has_previous_x_ = false;
  bool saturated_ = false, joint_limited_ = false;
  ControllerFault fault_ = ControllerFault::kNone;
};

}  // namespace scape
