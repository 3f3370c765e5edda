// MuJoCo backend of the control loop: reads the task's joints and the actuator positions from mjData,
// writes the actuator targets to mjData::ctrl and steps the physics itself (mj_step).
//
// The model and data are owned by the caller (in Python: mujoco.MjModel / MjData, passed through
// their _address), so rendering and inspection see the very state the loop steps.
//
// Each actuator is a MuJoCo position actuator whose ctrl is scaled: actuator position (controller
// units, m or rad) = ctrl * actuator_scale. NuFingers models its series elasticity as a position
// actuator on each tendon: ctrl is the motor angle (rad) and the scale the motor pulley radius Rm (m).
// A direct servo (gripper slide, wrist hinge) has scale 1: ctrl is the servo target itself. The servo
// is an ideal position source, so the measured actuator position of a cycle is the commanded ctrl in
// effect (clamped to ctrlrange) times the scale.
#pragma once

#include <array>
#include <string>
#include <vector>

#include <mujoco/mujoco.h>

#include "scape/control_backend.hpp"
#include "scape/types.hpp"

namespace scape {

struct MujocoBackendConfig {
  std::vector<int> joint_ids;          // mjModel joint ids (hinge or slide), in the task's joint order
  std::vector<int> actuator_ids;       // mjModel actuator ids, in the task's actuator order (same count)
  std::vector<double> actuator_scale;  // per actuator: actuator position per ctrl unit (> 0)
  int physics_steps_per_cycle = 1;     // mj_step calls per control cycle
  // Ground truth for evaluation: a sensor (e.g. the object's touch sensor) low-pass filtered at
  // every physics step with time constant force_filter_tau (s). -1 = none.
  int force_sensor_id = -1;
  double force_filter_tau = 0.05;
};

// The config from the model's names: joints and actuators (one per joint, same order), a scale for
// every actuator, an optional sensor (empty name: none). Throws std::invalid_argument naming the
// first name the model lacks.
MujocoBackendConfig mujoco_backend_config(const mjModel* model, const std::vector<std::string>& joint_names,
                                          const std::vector<std::string>& actuator_names,
                                          const std::vector<double>& actuator_scale, int physics_steps_per_cycle,
                                          const std::string& force_sensor, double force_filter_tau);

class MujocoBackend : public SteppedBackend {
 public:
  // Checks the ids, counts (1..kMaxDof) and scales against the model; throws std::invalid_argument
  // naming the bad field.
  MujocoBackend(const mjModel* model, mjData* data, const MujocoBackendConfig& config);

  int size() const noexcept { return size_; }
  bool read(JointSample& sample) noexcept override;
  // ctrl = clamp(cmd / scale, ctrlrange). Returns false (ctrl unchanged) on a non-finite command or a
  // wrong size.
  bool write(const DofVec& actuator_cmd) noexcept override;
  // physics_steps_per_cycle x (mj_step, then the ground-truth filter). Returns false when the
  // physics diverged (MuJoCo's bad-acceleration warning fired, or the state is not finite).
  bool advance() noexcept override;

  // Poses and velocities consistent with the current qpos/qvel: bodies, geoms, sites, cameras,
  // lights, tendons and com-based velocities (mj_kinematics, mj_comPos, mj_camlight, mj_tendon,
  // mj_comVel), what observations and rendering read. Not mj_forward: no collision and no constraint
  // solve, so contacts, forces and sensors keep the values of the last physics step (which the next
  // mj_step recomputes anyway).
  void update_kinematics() noexcept;

  // Ground-truth sensor value: raw (at the last physics step) and filtered.
  double sensor_raw() const noexcept;
  double sensor_filtered() const noexcept { return sensor_filtered_; }
  // Largest filtered value since the last reset_sensor_peak() (or reset_sensor_filter()).
  double sensor_filtered_peak() const noexcept { return sensor_peak_; }
  void reset_sensor_filter(double value = 0.0) noexcept { sensor_filtered_ = sensor_peak_ = value; }
  void reset_sensor_peak() noexcept { sensor_peak_ = sensor_filtered_; }
  bool has_sensor() const noexcept { return sensor_adr_ >= 0; }

  const MujocoBackendConfig& config() const noexcept { return config_; }
  const mjModel* model() const noexcept { return model_; }
  mjData* data() const noexcept { return data_; }

 private:
  const mjModel* model_;
  mjData* data_;
  MujocoBackendConfig config_;
  int size_ = 0;
  std::array<int, kMaxDof> qpos_adr_{}, actuator_id_{};
  std::array<double, kMaxDof> scale_{}, ctrl_lo_{}, ctrl_hi_{};
  int sensor_adr_ = -1;
  double sensor_alpha_ = 1.0;
  double sensor_filtered_ = 0.0;
  double sensor_peak_ = 0.0;
  int bad_qacc_count_ = 0;
};

}  // namespace scape
