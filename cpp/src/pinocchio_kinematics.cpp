// The only translation unit that includes Pinocchio: URDF parsing, forward kinematics and the
// world-aligned fingertip Jacobians behind scape::FingerKinematics.
#include <stdexcept>
#include <utility>

#include <pinocchio/algorithm/frames.hpp>
#include <pinocchio/algorithm/jacobian.hpp>
#include <pinocchio/algorithm/kinematics.hpp>
#include <pinocchio/multibody/data.hpp>
#include <pinocchio/multibody/model.hpp>
#include <pinocchio/parsers/urdf.hpp>

#include "scape/finger_kinematics.hpp"

namespace scape {

struct FingerKinematics::Impl {
  std::string urdf_path;
  pinocchio::Model model;
  pinocchio::Data data;
  std::array<pinocchio::FrameIndex, kFingers> frame_ids{};
  std::array<int, kJoints> q_index{};  // project joint i -> index in the model's q
  std::array<int, kJoints> v_index{};  // project joint i -> column of the model's Jacobian
  Eigen::VectorXd q_model;             // preallocated
  pinocchio::Data::Matrix6x frame_jacobian;  // preallocated 6 x nv
  std::array<Vec3, kFingers> position{Vec3::Zero(), Vec3::Zero()};
  std::array<TipJacobian, kFingers> jacobian{TipJacobian::Zero(), TipJacobian::Zero()};
};

FingerKinematics::FingerKinematics(const std::string& urdf_path,
                                   const std::array<std::string, kFingers>& tip_frames,
                                   const std::array<std::string, kJoints>& joint_names)
    : impl_(std::make_unique<Impl>()) {
  Impl& s = *impl_;
  s.urdf_path = urdf_path;
  try {
    pinocchio::urdf::buildModel(urdf_path, s.model);
  } catch (const std::exception& error) {
    throw std::runtime_error("FingerKinematics: cannot load URDF '" + urdf_path + "': " + error.what());
  }
  for (int i = 0; i < kJoints; ++i) {
    if (!s.model.existJointName(joint_names[i]))
      throw std::runtime_error("FingerKinematics: URDF '" + urdf_path + "' has no joint '" +
                               joint_names[i] + "'");
    const auto id = s.model.getJointId(joint_names[i]);
    const auto& joint = s.model.joints[id];
    if (joint.nq() != 1 || joint.nv() != 1)
      throw std::runtime_error("FingerKinematics: joint '" + joint_names[i] + "' is not a 1-DOF joint");
    s.q_index[i] = joint.idx_q();
    s.v_index[i] = joint.idx_v();
  }
  if (s.model.nq != kJoints || s.model.nv != kJoints)
    throw std::runtime_error("FingerKinematics: URDF '" + urdf_path + "' must have exactly " +
                             std::to_string(kJoints) + " moving joints");
  for (int f = 0; f < kFingers; ++f) {
    if (!s.model.existFrame(tip_frames[f]))
      throw std::runtime_error("FingerKinematics: URDF '" + urdf_path + "' has no frame '" +
                               tip_frames[f] + "'");
    s.frame_ids[f] = s.model.getFrameId(tip_frames[f]);
  }
  s.data = pinocchio::Data(s.model);
  s.q_model = Eigen::VectorXd::Zero(s.model.nq);
  s.frame_jacobian = pinocchio::Data::Matrix6x::Zero(6, s.model.nv);
  update(Vec4::Zero());
}

FingerKinematics::~FingerKinematics() = default;
FingerKinematics::FingerKinematics(FingerKinematics&&) noexcept = default;
FingerKinematics& FingerKinematics::operator=(FingerKinematics&&) noexcept = default;

void FingerKinematics::update(const Vec4& q) noexcept {
  Impl& s = *impl_;
  for (int i = 0; i < kJoints; ++i) s.q_model[s.q_index[i]] = q[i];
  pinocchio::computeJointJacobians(s.model, s.data, s.q_model);  // includes forward kinematics
  for (int f = 0; f < kFingers; ++f) {
    // only the two tip frames (the same product oMi[parent] * placement as updateFramePlacements)
    s.position[f] = pinocchio::updateFramePlacement(s.model, s.data, s.frame_ids[f]).translation();
    s.frame_jacobian.setZero();
    pinocchio::getFrameJacobian(s.model, s.data, s.frame_ids[f], pinocchio::LOCAL_WORLD_ALIGNED,
                                s.frame_jacobian);
    for (int i = 0; i < kJoints; ++i)
      s.jacobian[f].col(i) = s.frame_jacobian.block<3, 1>(0, s.v_index[i]);
  }
}

const Vec3& FingerKinematics::tip_position(int finger) const noexcept { return impl_->position[finger]; }
const TipJacobian& FingerKinematics::tip_jacobian(int finger) const noexcept {
  return impl_->jacobian[finger];
}
Mat2 FingerKinematics::planar_jacobian(int finger) const noexcept {
  return impl_->jacobian[finger].block<2, 2>(0, kJointsPerFinger * finger);
}
const std::string& FingerKinematics::urdf_path() const noexcept { return impl_->urdf_path; }

}  // namespace scape
