// The joint-identity task map: the task coordinate of each joint IS the joint (x = q, J = I), one
// 1x1 block per joint. Used by tasks whose actuators drive their joints directly (a gripper's finger
// slides, a wrist hinge). No entry is angular (joint ranges are narrower than a turn).
#pragma once

#include <vector>

#include "scape/task_map.hpp"

namespace scape {

class JointIdentityMap final : public TaskMap {
 public:
  // grasp[i]: whether entry i is a grasp-direction entry (scaled by k/k_max); its size is the number
  // of joints (1..kMaxDof). Throws std::invalid_argument otherwise.
  explicit JointIdentityMap(const std::vector<bool>& grasp);

  bool evaluate(const DofVec& q, DofVec& x, DofMat& jacobian) noexcept override;
};

}  // namespace scape
