#include "scape/controller_config.hpp"

#include <stdexcept>
#include <utility>

#include "scape/joint_identity_map.hpp"
#include "scape/polar_fingertip_map.hpp"

namespace scape {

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
