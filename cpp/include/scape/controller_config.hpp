// What the stiffness controller needs to know about a robot and its task. Every vector has the task's
// size n (joints = actuators = task entries, in the task's order); the routing has one square matrix
// per task-map block. Validated when a StiffnessController is built.
#pragma once

#include <array>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "scape/finger_kinematics.hpp"
#include "scape/task_map.hpp"
#include "scape/types.hpp"

namespace scape {

enum class TaskMapKind : int {
  kPolarFingertips = 0,  // NuFingers: polar fingertip coordinates from the URDF (polar_fingertip_map.hpp)
  kJointIdentity = 1,    // x = q (joint_identity_map.hpp)
};

// What the force estimate reads (paper A.2: F ~ k_passive (x_desired - x), which supports both).
enum class ForceEstimate : int {
  // The series spring's deflection as commanded after the limits: K_a (a_cmd - R q) through J^-T.
  // At a joint limit the push further out is dropped from the command, so it reads ~0 there.
  kSpringDeflection = 0,
  // The spring force the law asks for, before the joint-limit rule: k (x_d - x) - D xdot. At a
  // joint limit it reads the commanded push (the authors' kp (ctrl - q) with a servo that pushes
  // on against the limit). Elsewhere the two agree.
  kCommandedForce = 1,
};

// The default is joint space with no joints: a robot fills it in (joint_space_config(), or
// nufingers_config() for NuFingers' polar fingertip map).
struct ControllerConfig {
  TaskMapKind task_map = TaskMapKind::kJointIdentity;

  // Polar fingertip map only (NuFingers orders: joints [L1, L2, R1, R2]; nufingers_config.cpp).
  std::string urdf_path;                          // URDF read by Pinocchio
  std::array<std::string, kFingers> tip_frames;   // fingertip frame names
  std::array<std::string, kJoints> joint_names;   // URDF joint names
  Vec2 object_centre = Vec2::Zero();              // world xy (m)
  std::array<Vec2, kFingers> grasp_axes{Vec2(0.0, -1.0), Vec2(0.0, 1.0)};  // unit u_f, world xy

  // Joint identity map only: grasp[i] marks a grasp-direction entry (scaled by k/k_max). Empty = all.
  std::vector<bool> grasp;

  // Routing R_b per block: actuator positions a_b = R_b q_b (m/rad or 1). Identity for direct drives.
  std::vector<DofMat> routing;
  DofVec series_stiffness = DofVec::Zero(0);  // K_a per actuator (N/m or N m/rad)
  DofVec joint_lower = DofVec::Zero(0);       // joint limits (rad or m)
  DofVec joint_upper = DofVec::Zero(0);
  DofVec actuator_lower = DofVec::Zero(0);    // actuator limits (m or rad)
  DofVec actuator_upper = DofVec::Zero(0);
  double k_max = 1.0;                     // stiffness unit; k = k_max is the passive stiffness
  std::optional<double> k_lim_min;        // floor of k_lim; unset = k_max / 25
  double dt = 0.002;                      // control period (s)
  double force_filter_tau = 0.05;         // force-estimate low-pass time constant (s); 0 = off
  ForceEstimate force_estimate = ForceEstimate::kSpringDeflection;
  // Optional task damping D per task entry (N s/m or N m s/rad), default off. Grasp entries are
  // scaled by k/k_max like the stiffness. xdot is the finite difference of x.
  DofVec task_damping = DofVec::Zero(0);  // empty = zero
  // Damped inverse of a Jacobian block: J^+ = J^T (J J^T + lambda^2 I)^-1 with lambda^2 = 0 when its
  // smallest singular value sigma_min >= singular_threshold, else (1 - (sigma_min/threshold)^2) *
  // damping_lambda^2 (continuous; exact inverse away from singularities).
  double singular_threshold = 1e-2;
  double damping_lambda = 1e-2;

  int size() const noexcept { return static_cast<int>(series_stiffness.size()); }
};

// The NuFingers configuration with the values of hardware/nufingers/nufingers.yaml (a Python test
// checks that the two agree); defined with its numbers in cpp/src/nufingers_config.cpp.
ControllerConfig nufingers_config(const std::string& urdf_path, double dt = 0.002,
                                  double force_filter_tau = 0.05);

// A joint-space configuration (identity task map and routing), e.g. a gripper or a wrist driven by
// position servos of stiffness series_stiffness. All vectors of the same size n; grasp empty = all.
ControllerConfig joint_space_config(const DofVec& series_stiffness, const DofVec& joint_lower,
                                    const DofVec& joint_upper, const DofVec& actuator_lower,
                                    const DofVec& actuator_upper, double k_max,
                                    std::optional<double> k_lim_min = std::nullopt, double dt = 0.002,
                                    double force_filter_tau = 0.05, std::vector<bool> grasp = {});

// Builds the config's task map (loads the URDF for the polar map). Throws like the map constructors.
std::unique_ptr<TaskMap> make_task_map(const ControllerConfig& config);

}  // namespace scape
