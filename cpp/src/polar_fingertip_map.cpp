#include "scape/polar_fingertip_map.hpp"

#include <stdexcept>

namespace scape {
namespace {

TaskLayout polar_layout() {
  TaskLayout layout;
  layout.size = kJoints;
  layout.block_sizes.assign(kFingers, kJointsPerFinger);
  for (int f = 0; f < kFingers; ++f) {
    layout.grasp[2 * f] = true;        // l
    layout.angular[2 * f + 1] = true;  // theta
  }
  return layout;
}

std::array<Vec2, kFingers> unit_axes(std::array<Vec2, kFingers> axes) {
  for (int f = 0; f < kFingers; ++f) {
    if (!axes[f].allFinite() || !(axes[f].norm() > 1e-9))
      throw std::invalid_argument("ControllerConfig.grasp_axes[" + std::to_string(f) +
                                  "]: must be a non-zero vector");
    axes[f].normalize();
  }
  return axes;
}

}  // namespace

PolarFingertipMap::PolarFingertipMap(const std::string& urdf_path,
                                     const std::array<std::string, kFingers>& tip_frames,
                                     const std::array<std::string, kJoints>& joint_names,
                                     const Vec2& object_centre, const std::array<Vec2, kFingers>& grasp_axes)
    : TaskMap(polar_layout()),
      kinematics_(urdf_path, tip_frames, joint_names),
      object_centre_(object_centre),
      grasp_axes_(unit_axes(grasp_axes)) {}

bool PolarFingertipMap::evaluate(const DofVec& q, DofVec& x, DofMat& jacobian) noexcept {
  const Vec4 q4 = q;
  kinematics_.update(q4);
  x.resize(kJoints);
  jacobian.setZero(kJoints, kJoints);
  for (int f = 0; f < kFingers; ++f) {
    PolarPoint polar;
    if (!polar_point(kinematics_.tip_position(f).head<2>(), object_centre_, grasp_axes_[f], polar)) return false;
    x.segment<2>(2 * f) = polar.x;
    jacobian.block<2, 2>(2 * f, 2 * f) = polar.jacobian * kinematics_.planar_jacobian(f);
  }
  return true;
}

}  // namespace scape
