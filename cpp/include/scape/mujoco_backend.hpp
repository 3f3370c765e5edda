// MuJoCo backend of the control loop: reads the finger joints and the actuator (motor) positions
// from mjData, writes the actuator targets to mjData::ctrl and steps the physics itself (mj_step).
//
// The model and data are owned by the caller (in Python: mujoco.MjModel / MjData, passed through
// their _address), so rendering and inspection see the very state the loop steps.
//
// NuFingers models its series elasticity as a position actuator on each tendon: ctrl is the motor
// angle (rad), the actuator's gear is 1/Rm and its kp the series stiffness times Rm^2. The motor is
// an ideal position source, so the measured actuator position of a cycle is the commanded motor
// angle in effect (clamped to ctrlrange) times Rm.
#pragma once

#include <array>
#include <cstdint>

#include <mujoco/mujoco.h>

#include "scape/control_backend.hpp"
#include "scape/types.hpp"

namespace scape {

struct MujocoBackendConfig {
  std::array<int, kJoints> joint_ids{-1, -1, -1, -1};        // mjModel joint ids, order [L1, L2, R1, R2]
  std::array<int, kJoints> actuator_ids{-1, -1, -1, -1};     // mjModel actuator ids, [T1_L .. T2_R]
  double motor_pulley_radius = 0.0285;   // Rm (m): ctrl (motor rad) = actuator command (m) / Rm
  int physics_steps_per_cycle = 1;       // mj_step calls per control cycle
  // Ground truth for evaluation: a sensor (e.g. the object's touch sensor) low-pass filtered at
  // every physics step with time constant force_filter_tau (s). -1 = none.
  int force_sensor_id = -1;
  double force_filter_tau = 0.05;
};

class MujocoBackend : public SteppedBackend {
 public:
  // Checks the ids against the model; throws std::invalid_argument naming the bad field.
  MujocoBackend(const mjModel* model, mjData* data, const MujocoBackendConfig& config);

  bool read(JointSample& sample) noexcept override;
  // ctrl = clamp(cmd / Rm, ctrlrange). Returns false (ctrl unchanged) on a non-finite command.
  bool write(const Vec4& actuator_cmd) noexcept override;
  // physics_steps_per_cycle x (mj_step, then the ground-truth filter). Returns false when the
  // physics diverged (MuJoCo's bad-acceleration warning fired, or the state is not finite).
  bool advance() noexcept override;

  // mj_forward: makes positions, contacts and sensors consistent with the current qpos/qvel.
  void forward() noexcept { mj_forward(model_, data_); }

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
  std::array<int, kJoints> qpos_adr_{};
  std::array<double, kJoints> ctrl_lo_{}, ctrl_hi_{};
  int sensor_adr_ = -1;
  double sensor_alpha_ = 1.0;
  double sensor_filtered_ = 0.0;
  double sensor_peak_ = 0.0;
  int bad_qacc_count_ = 0;
};

}  // namespace scape
