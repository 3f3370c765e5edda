// The NuFingers controller configuration: its polar fingertip map and the numbers of
// hardware/nufingers/nufingers.yaml (tests/test_controller_bindings.py checks that the two agree).
#include "scape/controller_config.hpp"

namespace scape {

ControllerConfig nufingers_config(const std::string& urdf_path, double dt, double force_filter_tau) {
  constexpr double c = 0.01575;   // joint pulley radius (m)
  constexpr double rm = 0.0285;   // motor pulley radius (m)
  constexpr double motor_limit = 3.0;  // rad
  ControllerConfig config;
  config.task_map = TaskMapKind::kPolarFingertips;
  config.urdf_path = urdf_path;
  config.tip_frames = default_tip_frames();
  config.joint_names = default_joint_names();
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
  config.task_damping = Vec4::Zero();
  config.k_max = 1.0;
  config.dt = dt;
  config.force_filter_tau = force_filter_tau;
  return config;
}

}  // namespace scape
