#include "scape/controller_config.hpp"

#include <stdexcept>
#include <utility>

#include "scape/joint_identity_map.hpp"
#include "scape/polar_fingertip_map.hpp"

namespace scape {

ControllerConfig nufingers_config(const std::string& urdf_path, double dt, double force_filter_tau) {
  constexpr double c = 0.01575;   // joint pulley radius (m)
  constexpr double rm = 0.0285;   // motor pulley radius (m)
  constexpr double motor_limit = 3.0;  // rad
  ControllerConfig config;
  config.urdf_path = urdf_path;
  Mat2 left, right;
  left << c, 0.0, c, c;
  right << c, 0.0, -c, c;
  config.routing = {left, right};
  config.series_stiffness = Vec4::Constant(1400.0);
  Vec4 lower, upper;
  lower << -1.5, -2.5, -1.5, -2.5;
  upper << 1.5, 0.0, 1.5, 0.0;
  config.joint_lower = lower;
  config.joint_upper = upper;
  config.actuator_lower = Vec4::Constant(-motor_limit * rm);
  config.actuator_upper = Vec4::Constant(motor_limit * rm);
  config.object_centre << -0.0327, 0.0;
  config.grasp_axes[0] << 0.0, -1.0;
  config.grasp_axes[1] << 0.0, 1.0;
  config.k_max = 1.0;
  config.dt = dt;
  config.force_filter_tau = force_filter_tau;
  return config;
}

ControllerConfig joint_space_config(const DofVec& series_stiffness, const DofVec& joint_lower,
                                    const DofVec& joint_upper, const DofVec& actuator_lower,
                                    const DofVec& actuator_upper, double k_max,
                                    std::optional<double> k_lim_min, double dt, double force_filter_tau,
                                    std::vector<bool> grasp) {
  const int n = static_cast<int>(series_stiffness.size());
  ControllerConfig config;
  config.task_map = TaskMapKind::kJointIdentity;
  config.urdf_path.clear();
  config.grasp = grasp.empty() ? std::vector<bool>(static_cast<std::size_t>(n), true) : std::move(grasp);
  config.routing.assign(static_cast<std::size_t>(n), DofMat::Identity(1, 1));
  config.series_stiffness = series_stiffness;
  config.joint_lower = joint_lower;
  config.joint_upper = joint_upper;
  config.actuator_lower = actuator_lower;
  config.actuator_upper = actuator_upper;
  config.k_max = k_max;
  config.k_lim_min = k_lim_min;
  config.dt = dt;
  config.force_filter_tau = force_filter_tau;
  config.task_damping = DofVec::Zero(n);
  return config;
}

std::unique_ptr<TaskMap> make_task_map(const ControllerConfig& c) {
  switch (c.task_map) {
    case TaskMapKind::kPolarFingertips:
      return std::make_unique<PolarFingertipMap>(c.urdf_path, c.tip_frames, c.joint_names, c.object_centre,
                                                 c.grasp_axes);
    case TaskMapKind::kJointIdentity:
      return std::make_unique<JointIdentityMap>(c.grasp);
  }
  throw std::invalid_argument("ControllerConfig.task_map: unknown kind");
}

}  // namespace scape
