// The NuFingers task map: polar fingertip coordinates (l, theta) about the object centre in the world
// xy-plane, one 2x2 block per finger. Task order [l_L, theta_L, l_R, theta_R] (m, rad); theta is
// angular, l is the grasp direction. J_f = J_polar,f * J_xy,f with J_xy,f from Pinocchio
// (finger_kinematics.hpp) and J_polar from polar_point(); rows in m/rad and 1.
#pragma once

#include <array>
#include <string>

#include "scape/finger_kinematics.hpp"
#include "scape/task_map.hpp"

namespace scape {

class PolarFingertipMap final : public TaskMap {
 public:
  // Loads the URDF (throws std::runtime_error as FingerKinematics does); grasp axes are normalised
  // (throws std::invalid_argument when one is zero or not finite).
  PolarFingertipMap(const std::string& urdf_path, const std::array<std::string, kFingers>& tip_frames,
                    const std::array<std::string, kJoints>& joint_names, const Vec2& object_centre,
                    const std::array<Vec2, kFingers>& grasp_axes);

  // q = [L1, L2, R1, R2] (rad). Returns false when a fingertip is at the object centre.
  bool evaluate(const DofVec& q, DofVec& x, DofMat& jacobian) noexcept override;

 private:
  FingerKinematics kinematics_;
  Vec2 object_centre_;
  std::array<Vec2, kFingers> grasp_axes_;
};

}  // namespace scape
