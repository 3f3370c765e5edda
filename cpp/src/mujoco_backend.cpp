#include "scape/mujoco_backend.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <stdexcept>
#include <string>

#include "scape/low_pass_filter.hpp"

namespace scape {

namespace {
[[noreturn]] void bad(const std::string& what) { throw std::invalid_argument("MujocoBackend: " + what); }
}  // namespace

MujocoBackend::MujocoBackend(const mjModel* model, mjData* data, const MujocoBackendConfig& config)
    : model_(model), data_(data), config_(config) {
  if (model_ == nullptr || data_ == nullptr) bad("model and data must not be null");
  for (int i = 0; i < kJoints; ++i) {
    const int j = config_.joint_ids[i];
    if (j < 0 || j >= model_->njnt) bad("joint_ids[" + std::to_string(i) + "] is not a joint of the model");
    if (model_->jnt_type[j] != mjJNT_HINGE && model_->jnt_type[j] != mjJNT_SLIDE)
      bad("joint_ids[" + std::to_string(i) + "] is not a hinge or slide joint");
    qpos_adr_[i] = model_->jnt_qposadr[j];
    const int a = config_.actuator_ids[i];
    if (a < 0 || a >= model_->nu) bad("actuator_ids[" + std::to_string(i) + "] is not an actuator of the model");
    if (model_->actuator_ctrllimited[a]) {
      ctrl_lo_[i] = model_->actuator_ctrlrange[2 * a];
      ctrl_hi_[i] = model_->actuator_ctrlrange[2 * a + 1];
    } else {
      ctrl_lo_[i] = -std::numeric_limits<double>::infinity();
      ctrl_hi_[i] = std::numeric_limits<double>::infinity();
    }
  }
  if (!(config_.motor_pulley_radius > 0.0) || !std::isfinite(config_.motor_pulley_radius))
    bad("motor_pulley_radius must be finite and > 0");
  if (config_.physics_steps_per_cycle < 1) bad("physics_steps_per_cycle must be >= 1");
  if (config_.force_sensor_id >= 0) {
    if (config_.force_sensor_id >= model_->nsensor) bad("force_sensor_id is not a sensor of the model");
    sensor_adr_ = model_->sensor_adr[config_.force_sensor_id];
    sensor_alpha_ = low_pass_alpha(model_->opt.timestep, config_.force_filter_tau);
  }
  bad_qacc_count_ = data_->warning[mjWARN_BADQACC].number;
}

bool MujocoBackend::read(JointSample& sample) noexcept {
  const double rm = config_.motor_pulley_radius;
  for (int i = 0; i < kJoints; ++i) {
    sample.q[i] = data_->qpos[qpos_adr_[i]];
    const double ctrl = data_->ctrl[config_.actuator_ids[i]];
    sample.actuator_pos[i] = std::clamp(ctrl, ctrl_lo_[i], ctrl_hi_[i]) * rm;
  }
  sample.time = data_->time;
  return sample.q.allFinite() && sample.actuator_pos.allFinite();
}

bool MujocoBackend::write(const Vec4& actuator_cmd) noexcept {
  if (!actuator_cmd.allFinite()) return false;
  const double rm = config_.motor_pulley_radius;
  for (int i = 0; i < kJoints; ++i)
    data_->ctrl[config_.actuator_ids[i]] = std::clamp(actuator_cmd[i] / rm, ctrl_lo_[i], ctrl_hi_[i]);
  return true;
}

bool MujocoBackend::advance() noexcept {
  for (int s = 0; s < config_.physics_steps_per_cycle; ++s) {
    mj_step(model_, data_);
    if (sensor_adr_ >= 0) {
      sensor_filtered_ += sensor_alpha_ * (data_->sensordata[sensor_adr_] - sensor_filtered_);
      sensor_peak_ = std::max(sensor_peak_, sensor_filtered_);
    }
  }
  const int bad_count = data_->warning[mjWARN_BADQACC].number;
  if (bad_count != bad_qacc_count_) {
    bad_qacc_count_ = bad_count;
    return false;
  }
  return true;
}

double MujocoBackend::sensor_raw() const noexcept {
  return sensor_adr_ >= 0 ? data_->sensordata[sensor_adr_] : 0.0;
}

}  // namespace scape
