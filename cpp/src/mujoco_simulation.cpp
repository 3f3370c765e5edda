#include "scape/mujoco_simulation.hpp"

#include <stdexcept>

namespace scape {
namespace {

const MujocoBackendConfig& matching(const MujocoBackendConfig& config, const StiffnessController& controller) {
  if (static_cast<int>(config.joint_ids.size()) != controller.size())
    throw std::invalid_argument("MujocoSimulation: " + std::to_string(config.joint_ids.size()) +
                                " joints for a controller of size " + std::to_string(controller.size()));
  return config;
}

}  // namespace

MujocoSimulation::MujocoSimulation(const mjModel* model, mjData* data, StiffnessController& controller,
                                   const MujocoBackendConfig& config, bool kinematics_after_run)
    : controller_(controller),
      backend_(model, data, matching(config, controller)),
      loop_(backend_, controller_),
      kinematics_after_run_(kinematics_after_run) {}

SimulationRun MujocoSimulation::run(int n_cycles) noexcept {
  // The mujoco Python package installs a profiler clock (mjcb_time) whenever it wraps an mjData, and
  // MuJoCo then reads the clock around every stage of every mj_step: about a fifth of a NuFingers
  // step. Nothing here reads mjData.timer, so the loop switches the profiler off (for the process:
  // mjcb_time is global). Written only when set, so that parallel runs only read it.
  if (mjcb_time != nullptr) mjcb_time = nullptr;
  const auto advance_failures = loop_.cycle().stats().advance_failures;
  backend_.reset_sensor_peak();
  SimulationRun result;
  result.good_cycles = loop_.run(n_cycles);
  if (kinematics_after_run_) backend_.update_kinematics();
  result.diverged = loop_.cycle().stats().advance_failures != advance_failures;
  return result;
}

double MujocoSimulation::control_period() const noexcept {
  return backend_.model()->opt.timestep * backend_.config().physics_steps_per_cycle;
}

}  // namespace scape
