// The SCAPE stiffness controller: policy set-point (x_d, k, k_lim) in, actuator targets out. One law
// for every task; the task supplies its task map (task_map.hpp) and its sizes (controller_config.hpp).
//
// Per task-map block b, with joint angles q_b, routing a_b = R_b q_b, diagonal series stiffness K_a,b
// and task coordinates x_b (all blocks independent):
//   J_b      = d x_b / d q_b                               from the task map
//   K_x,b    = diag(J_b^-T R_b^T K_a,b R_b J_b^-1)          passive task stiffness, off-diagonals dropped
//   K_b[i]   = k/k_max * K_x,b[i] on grasp entries, K_x,b[i] on the others   (commanded)
//   F_d,b    = K_b (x_d,b - x_b) - D_b xdot_b              desired task force (angular errors wrapped)
//   tau_b    = J_b^T F_d,b                                 joint torque, joint-limit rule applied
//   a_cmd,b  = R_b q_b + K_a,b^-1 R_b^-T tau_b              clamped to the actuator limits
//   F_est,b  = LPF( J_b^-T R_b^T K_a,b (a_meas,b - R_b q_b) )   series-elastic force estimate
// (k, k_lim) follow StiffnessLimits (stiffness_limits.hpp). docs/controller.md holds the derivation,
// the units and the rules for limits, faults and singularities.
#pragma once

#include <memory>

#include "scape/controller_config.hpp"
#include "scape/low_pass_filter.hpp"
#include "scape/stiffness_limits.hpp"
#include "scape/task_map.hpp"
#include "scape/types.hpp"

namespace scape {

enum class ControllerFault : int {
  kNone = 0,
  kNonFiniteSetpoint = 1,  // set_setpoint() got NaN/inf
  kNonFiniteInput = 2,     // update() got NaN/inf (or a wrong size) in q or actuator_pos
  kNumerical = 3,          // the task map failed (a tip at the object centre) or a non-finite result
};
const char* to_string(ControllerFault fault) noexcept;

class StiffnessController {
 public:
  // Validates the config (throws std::invalid_argument naming the field) and builds its task map
  // (the polar map loads the URDF: std::runtime_error when it cannot).
  explicit StiffnessController(const ControllerConfig& config);
  // The same with a task map supplied by the caller (its size and blocks must match the config).
  StiffnessController(const ControllerConfig& config, std::unique_ptr<TaskMap> task_map);
  ~StiffnessController();
  StiffnessController(StiffnessController&&) noexcept;
  StiffnessController& operator=(StiffnessController&&) noexcept;
  StiffnessController(const StiffnessController&) = delete;
  StiffnessController& operator=(const StiffnessController&) = delete;

  // Clears the fault, the filter (force estimate = 0), the held command and the damping history.
  // The set-point goes back to "hold": x_d taken from the first update, k = k_lim = k_max.
  void reset() noexcept;

  // x_d: task coordinates (size n). (k, k_lim) are clamped by limits(). A non-finite value or a wrong
  // size: returns false, keeps the old set-point and latches the fault. No allocation.
  bool set_setpoint(const DofVec& x_d, double k, double k_lim) noexcept;

  // One control cycle. q = joint angles, actuator_pos = measured actuator positions (size n each).
  // Writes actuator_cmd (size n) and returns true. Returns false and writes the last good command when
  // faulted (non-finite input latches the fault until reset()). No allocation, lock or throw.
  bool update(const DofVec& q, const DofVec& actuator_pos, DofVec& actuator_cmd) noexcept;
  // NuFingers-sized overload (n = 4); converts at the boundary.
  bool update(const Vec4& q, const Vec4& actuator_pos, Vec4& actuator_cmd) noexcept;

  // State after the last good update(), task order, size n.
  const DofVec& task_position() const noexcept { return x_; }
  // Filtered series-elastic force estimate (N or N m per task entry; NuFingers: radial N, + away from
  // the object centre, and tangential N m about the object centre).
  const DofVec& force_estimate() const noexcept { return force_filter_.value(); }
  const DofVec& force_estimate_raw() const noexcept { return force_raw_; }  // unfiltered
  const DofVec& task_stiffness() const noexcept { return k_task_; }          // commanded diagonal K
  const DofVec& passive_task_stiffness() const noexcept { return k_passive_; }  // k = k_max values
  const DofVec& desired_force() const noexcept { return f_d_; }    // F_d
  const DofVec& joint_torque() const noexcept { return tau_; }     // tau after the joint-limit rule
  const DofVec& actuator_command() const noexcept { return a_cmd_; }  // last good command
  const DofMat& task_jacobian() const noexcept { return j_task_; }    // n x n, block diagonal
  DofMat task_jacobian(int block) const noexcept;                     // one block of it
  const DofVec& setpoint() const noexcept { return x_d_; }
  double k() const noexcept { return k_; }
  double k_lim() const noexcept { return k_lim_; }
  double k_max() const noexcept { return limits_.k_max(); }
  double k_lim_min() const noexcept { return limits_.k_lim_min(); }
  const StiffnessLimits& limits() const noexcept { return limits_; }
  int size() const noexcept { return layout().size; }
  const TaskLayout& layout() const noexcept { return task_map_->layout(); }
  bool faulted() const noexcept { return fault_ != ControllerFault::kNone; }
  ControllerFault fault() const noexcept { return fault_; }
  bool saturated() const noexcept { return saturated_; }          // some actuator command was clamped
  bool joint_limited() const noexcept { return joint_limited_; }  // the joint-limit rule acted
  bool has_setpoint() const noexcept { return has_setpoint_; }
  const ControllerConfig& config() const noexcept { return config_; }

 private:
  void validate() const;
  void trip(ControllerFault fault) noexcept;
  bool hold(const DofVec& q, DofVec& actuator_cmd) noexcept;

  ControllerConfig config_;
  std::unique_ptr<TaskMap> task_map_;
  StiffnessLimits limits_;
  std::vector<DofMat> routing_inv_t_;  // R_b^-T per block
  LowPassFilter<DofVec> force_filter_;
  DofVec x_, x_prev_, x_d_;
  DofVec force_raw_, k_task_, k_passive_, f_d_, tau_, a_cmd_;
  DofMat j_task_;
  double k_ = 1.0, k_lim_ = 1.0;
  bool has_setpoint_ = false, has_command_ = false, has_previous_x_ = false;
  bool saturated_ = false, joint_limited_ = false;
  ControllerFault fault_ = ControllerFault::kNone;
};

}  // namespace scape
