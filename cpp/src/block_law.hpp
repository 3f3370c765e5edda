// Internal to stiffness_controller.cpp: the stiffness law of one task-map block of N entries
// (N = 1 or 2 = TaskLayout::kMaxBlockSize), in fixed-size arithmetic. No allocation, no throw.
#pragma once

#include <algorithm>
#include <cmath>

#include <Eigen/LU>

#include "scape/task_map.hpp"
#include "scape/types.hpp"

namespace scape::detail {

constexpr double kPi = 3.14159265358979323846;

// Angle difference wrapped to (-pi, pi].
inline double wrap_angle(double angle) noexcept {
  if (std::abs(angle) < kPi) return angle;  // what std::remainder returns there, without its cost
  double wrapped = std::remainder(angle, 2.0 * kPi);
  if (wrapped <= -kPi) wrapped += 2.0 * kPi;
  return wrapped;
}

template <int N>
using BlockVec = Eigen::Matrix<double, N, 1>;
template <int N>
using BlockMat = Eigen::Matrix<double, N, N>;

// Smallest singular value in closed form: N = 1: |m|; N = 2: s_max s_min = |det|,
// s_max^2 + s_min^2 = |M|_F^2.
template <int N>
double smallest_singular_value(const BlockMat<N>& m) noexcept {
  static_assert(N == 1 || N == 2, "task-map blocks have 1 or 2 entries");
  if constexpr (N == 1) {
    return std::abs(m(0, 0));
  } else {
    const double frob2 = m.squaredNorm();
    const double det = std::abs(m.determinant());
    const double disc = std::sqrt(std::max(0.0, frob2 * frob2 - 4.0 * det * det));
    const double s_max2 = 0.5 * (frob2 + disc);
    if (!(s_max2 > 0.0)) return 0.0;
    return det / std::sqrt(s_max2);
  }
}

// J^-1 away from singularities, the damped inverse J^T (J J^T + lambda^2 I)^-1 close to them.
template <int N>
BlockMat<N> robust_inverse(const BlockMat<N>& j, double threshold, double damping_lambda) noexcept {
  const double s_min = smallest_singular_value<N>(j);
  if (s_min >= threshold) return j.inverse();
  const double ratio = s_min / threshold;
  const double lambda2 = (1.0 - ratio * ratio) * damping_lambda * damping_lambda;
  return j.transpose() * (j * j.transpose() + lambda2 * BlockMat<N>::Identity()).inverse();
}

template <int N>
BlockMat<N> inverse_transpose(const DofMat& m) noexcept {
  return BlockMat<N>(m.topLeftCorner<N, N>()).inverse().transpose();
}

// Everything one cycle reads (sizes n; routing blocks N x N).
struct CycleInputs {
  const DofVec& q;
  const DofVec& actuator_pos;
  const DofVec& x;
  const DofMat& jacobian;
  const DofVec& x_d;
  const DofVec& x_prev;
  const TaskLayout& layout;
  const DofVec& series_stiffness;
  const DofVec& task_damping;
  const DofVec& joint_lower;
  const DofVec& joint_upper;
  double k_scale;  // k / k_max
  double dt;
  double singular_threshold;
  double damping_lambda;
  bool has_setpoint;
  bool has_previous_x;
  bool commanded_force_estimate;  // ForceEstimate::kCommandedForce
};

// Everything one cycle writes (sizes n, set by the caller).
struct CycleOutputs {
  DofVec k_passive, k_task, f_d, tau, a_cmd, force_raw;
  bool joint_limited = false;
};

template <int N>
void block_law(int o, const DofMat& routing, const DofMat& routing_inv_t, const CycleInputs& in,
               CycleOutputs& out) noexcept {
  using V = BlockVec<N>;
  using M = BlockMat<N>;
  const M j = in.jacobian.block<N, N>(o, o);
  const M j_inv = robust_inverse<N>(j, in.singular_threshold, in.damping_lambda);
  const M r = routing.topLeftCorner<N, N>();
  const M r_inv_t = routing_inv_t.topLeftCorner<N, N>();
  const V ka = in.series_stiffness.segment<N>(o);
  // Passive stiffness K_x = J^-T R^T K_a R J^-1; only its diagonal is kept (docs/controller.md).
  const M k_joint = r.transpose() * ka.asDiagonal() * r;
  const M k_x = j_inv.transpose() * k_joint * j_inv;

  V error, k_task, force;
  for (int i = 0; i < N; ++i) {
    const int n = o + i;
    out.k_passive[n] = k_x(i, i);
    k_task[i] = in.layout.grasp[n] ? in.k_scale * k_x(i, i) : k_x(i, i);
    const double e = in.x_d[n] - in.x[n];
    error[i] = in.layout.angular[n] ? wrap_angle(e) : e;
  }
  if (!in.has_setpoint) error.setZero();  // first update without a set-point holds the pose
  out.k_task.segment<N>(o) = k_task;
  force = k_task.cwiseProduct(error);
  if (in.has_previous_x) {
    V xdot, damping;
    for (int i = 0; i < N; ++i) {
      const int n = o + i;
      const double dx = in.x[n] - in.x_prev[n];
      xdot[i] = (in.layout.angular[n] ? wrap_angle(dx) : dx) / in.dt;
      damping[i] = in.layout.grasp[n] ? in.k_scale * in.task_damping[n] : in.task_damping[n];
    }
    force -= damping.cwiseProduct(xdot);
  }
  out.f_d.segment<N>(o) = force;

  V torque = j.transpose() * force;
  // Joint limits: at or past a limit, the torque component that pushes further out is dropped.
  for (int i = 0; i < N; ++i) {
    const int n = o + i;
    if ((in.q[n] >= in.joint_upper[n] && torque[i] > 0.0) || (in.q[n] <= in.joint_lower[n] && torque[i] < 0.0)) {
      torque[i] = 0.0;
      out.joint_limited = true;
    }
  }
  out.tau.segment<N>(o) = torque;

  const V a_now = r * in.q.segment<N>(o);
  out.a_cmd.segment<N>(o) = a_now + (r_inv_t * torque).cwiseQuotient(ka);
  if (in.commanded_force_estimate) {
    out.force_raw.segment<N>(o) = force;
    return;
  }
  // Series-elastic estimate: actuator forces K_a (a_meas - R q) -> joint torques -> task forces.
  const V tau_meas = r.transpose() * ka.cwiseProduct(in.actuator_pos.segment<N>(o) - a_now);
  out.force_raw.segment<N>(o) = j_inv.transpose() * tau_meas;
}

}  // namespace scape::detail
