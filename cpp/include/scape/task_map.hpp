// The task map of a stiffness-controlled robot: joint angles q -> task coordinates x and the task
// Jacobian J = dx/dq, organised in independent square blocks.
//
// A block b owns the consecutive indices [offset_b, offset_b + size_b) of the joints, the actuators
// and the task entries alike (one finger, one gripper finger, one wrist): J and the tendon routing are
// block diagonal. Each task entry is flagged
//   angular - its errors and rates are wrapped to (-pi, pi] (rad),
//   grasp   - a "grasp direction" entry: its commanded stiffness is scaled by k/k_max; the other
//             entries keep the passive stiffness.
// Implementations: PolarFingertipMap (NuFingers, polar_fingertip_map.hpp) and JointIdentityMap
// (x = q, joint_identity_map.hpp).
#pragma once

#include <array>
#include <vector>

#include "scape/types.hpp"

namespace scape {

// Sizes and flags of a task; fixed when the map is built.
struct TaskLayout {
  static constexpr int kMaxBlockSize = 2;  // blocks of 1 or 2 entries

  int size = 0;                           // n: joints = actuators = task entries, <= kMaxDof
  std::vector<int> block_sizes;           // in order; they sum to size
  std::array<bool, kMaxDof> angular{};    // per task entry
  std::array<bool, kMaxDof> grasp{};      // per task entry

  int blocks() const noexcept { return static_cast<int>(block_sizes.size()); }
  int block_offset(int block) const noexcept;
  // Throws std::invalid_argument unless 0 < size <= kMaxDof and the blocks (each 1..kMaxBlockSize)
  // sum to size.
  void validate() const;
};

class TaskMap {
 public:
  virtual ~TaskMap() = default;

  const TaskLayout& layout() const noexcept { return layout_; }
  int size() const noexcept { return layout_.size; }

  // Task coordinates x (size n) and the block-diagonal Jacobian dx/dq (n x n; zero off the blocks) at
  // q (size n). Returns false on a numerical failure (x, J then unspecified). No allocation, no throw.
  virtual bool evaluate(const DofVec& q, DofVec& x, DofMat& jacobian) noexcept = 0;

 protected:
  explicit TaskMap(TaskLayout layout);  // validates the layout

 private:
  TaskLayout layout_;
};

}  // namespace scape
