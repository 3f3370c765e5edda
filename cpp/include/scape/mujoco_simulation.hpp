// A task in MuJoCo with the stiffness controller in the loop: a MujocoBackend and the synchronous
// ControlLoop over it. Each control cycle reads the joints and the actuator positions, runs
// StiffnessController::update, writes mjData::ctrl and calls mj_step physics_steps_per_cycle times.
// The model, data and controller are owned by the caller and must outlive the simulation.
#pragma once

#include "scape/control_loop.hpp"
#include "scape/mujoco_backend.hpp"
#include "scape/stiffness_controller.hpp"

namespace scape {

struct SimulationRun {
  int good_cycles = 0;    // cycles in which read, update, write and advance all succeeded
  bool diverged = false;  // MuJoCo reported a bad acceleration (it reset its data); the run stopped
};

class MujocoSimulation {
 public:
  // Throws std::invalid_argument when the backend config is bad or its size differs from the
  // controller's.
  MujocoSimulation(const mjModel* model, mjData* data, StiffnessController& controller,
                   const MujocoBackendConfig& config, bool kinematics_after_run);

  // Runs n_cycles control cycles with the controller's current set-point (then
  // MujocoBackend::update_kinematics when kinematics_after_run); resets the ground-truth peak first.
  // Switches MuJoCo's profiler off (mjcb_time = nullptr, process-wide): mjData.timer stays unset.
  // No allocation.
  SimulationRun run(int n_cycles) noexcept;

  double control_period() const noexcept;  // s
  MujocoBackend& backend() noexcept { return backend_; }
  const MujocoBackend& backend() const noexcept { return backend_; }
  ControlCycle& cycle() noexcept { return loop_.cycle(); }
  const ControlCycle& cycle() const noexcept { return loop_.cycle(); }
  StiffnessController& controller() noexcept { return controller_; }

 private:
  StiffnessController& controller_;
  MujocoBackend backend_;
  ControlLoop loop_;
  bool kinematics_after_run_;
};

}  // namespace scape
