#include "scape/joint_identity_map.hpp"

namespace scape {
namespace {

TaskLayout identity_layout(const std::vector<bool>& grasp) {
  TaskLayout layout;
  layout.size = static_cast<int>(grasp.size());
  layout.block_sizes.assign(grasp.size(), 1);
  layout.validate();
  for (int i = 0; i < layout.size; ++i) layout.grasp[i] = grasp[i];
  return layout;
}

}  // namespace

JointIdentityMap::JointIdentityMap(const std::vector<bool>& grasp) : TaskMap(identity_layout(grasp)) {}

bool JointIdentityMap::evaluate(const DofVec& q, DofVec& x, DofMat& jacobian) noexcept {
  x = q;
  jacobian.setIdentity(q.size(), q.size());
  return true;
}

}  // namespace scape
