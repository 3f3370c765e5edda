// Sizes and index conventions shared by every part of the core.
#pragma once

#include <Eigen/Core>

namespace scape {

// Generic sizes: a task supplies its own number of joints n (= actuators = task entries), at most
// kMaxDof. Vectors and matrices of that size have a dynamic size and a fixed capacity, so they live
// on the stack or inside their owner and never allocate.
constexpr int kMaxDof = 8;
using DofVec = Eigen::Matrix<double, Eigen::Dynamic, 1, 0, kMaxDof, 1>;               // size n
using DofMat = Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, 0, kMaxDof, kMaxDof>;  // n x n

// NuFingers hardware: finger 0 = left, finger 1 = right, two joints each.
// Joint order      [L1, L2, R1, R2]            (rad)
// Actuator order   [T1_L, T2_L, T1_R, T2_R]    (tendon displacement, m; motor rad = m / pulley radius)
// Task order       [l_L, theta_L, l_R, theta_R] (m, rad): polar fingertip coordinates about the
//                  object centre; l is the radial (grasp) direction.
constexpr int kFingers = 2;
constexpr int kJointsPerFinger = 2;
constexpr int kJoints = kFingers * kJointsPerFinger;

using Vec2 = Eigen::Vector2d;
using Vec4 = Eigen::Matrix<double, kJoints, 1>;
using Mat2 = Eigen::Matrix2d;

}  // namespace scape
