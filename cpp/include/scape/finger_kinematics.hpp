// Forward kinematics and fingertip Jacobians of the NuFingers hand, from its URDF (Pinocchio), and the
// polar task map used by the stiffness controller.
//
// Pinocchio is included by one translation unit only (src/pinocchio_kinematics.cpp); this header is
// Eigen-only and hides the model behind a pointer (pimpl).
#pragma once

#include <array>
#include <cmath>
#include <memory>
#include <string>

#include <Eigen/Core>

#include "scape/types.hpp"

namespace scape {

using Vec3 = Eigen::Vector3d;
using TipJacobian = Eigen::Matrix<double, 3, kJoints>;  // d p_tip / d q, rows world x,y,z; cols [L1,L2,R1,R2]

// Joint names in the URDF, in the project's joint order [L1, L2, R1, R2].
inline const std::array<std::string, kJoints>& default_joint_names() {
  static const std::array<std::string, kJoints> names{"left_joint1", "left_joint2", "right_joint1",
                                                      "right_joint2"};
  return names;
}
// Fingertip frame names, [left, right].
inline const std::array<std::string, kFingers>& default_tip_frames() {
  static const std::array<std::string, kFingers> names{"left_fingertip", "right_fingertip"};
  return names;
}

// Fingertip positions (world frame, m) and translational Jacobians expressed in world-aligned axes
// (Pinocchio LOCAL_WORLD_ALIGNED), as functions of q = [L1, L2, R1, R2] (rad).
//
// Construction parses the URDF and preallocates everything; update() does not allocate or throw.
class FingerKinematics {
 public:
  // Throws std::runtime_error if the URDF cannot be read or lacks a named joint or frame.
  explicit FingerKinematics(const std::string& urdf_path,
                            const std::array<std::string, kFingers>& tip_frames = default_tip_frames(),
                            const std::array<std::string, kJoints>& joint_names = default_joint_names());
  ~FingerKinematics();
  FingerKinematics(FingerKinematics&&) noexcept;
  FingerKinematics& operator=(FingerKinematics&&) noexcept;
  FingerKinematics(const FingerKinematics&) = delete;
  FingerKinematics& operator=(const FingerKinematics&) = delete;

  // Computes the tip placements and Jacobians at q (rad). No allocation, no throw.
  void update(const Vec4& q) noexcept;

  // Results of the last update(). finger: 0 = left, 1 = right.
  const Vec3& tip_position(int finger) const noexcept;          // world, m
  const TipJacobian& tip_jacobian(int finger) const noexcept;   // m/rad, all four joints
  // Planar Jacobian of one finger: world x,y rows, that finger's two joint columns (m/rad).
  Mat2 planar_jacobian(int finger) const noexcept;

  const std::string& urdf_path() const noexcept;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

// Polar coordinates of a fingertip about the object centre in the world xy-plane
// (docs/architecture.md): d = p_tip - p_obj, l = |d| (m), theta = atan2(u x d, u . d) (rad) with u
// the finger's unit grasp axis. jacobian = d(l, theta)/d(d) = [d^T/l; (z x d)^T/l^2] (rows: 1, 1/m).
struct PolarPoint {
  Vec2 x;         // (l, theta)
  Mat2 jacobian;  // d x / d d
};

// Returns false (and leaves out untouched) when l is zero or not finite.
inline bool polar_point(const Vec2& tip_xy, const Vec2& object_xy, const Vec2& grasp_axis,
                        PolarPoint& out) noexcept {
  const Vec2 d = tip_xy - object_xy;
  const double l2 = d.squaredNorm();
  if (!(l2 > 0.0) || !std::isfinite(l2)) return false;
  const double l = std::sqrt(l2);
  const double cross = grasp_axis.x() * d.y() - grasp_axis.y() * d.x();
  const double dot = grasp_axis.dot(d);
  out.x[0] = l;
  out.x[1] = std::atan2(cross, dot);
  out.jacobian(0, 0) = d.x() / l;
  out.jacobian(0, 1) = d.y() / l;
  out.jacobian(1, 0) = -d.y() / l2;
  out.jacobian(1, 1) = d.x() / l2;
  return true;
}

}  // namespace scape
