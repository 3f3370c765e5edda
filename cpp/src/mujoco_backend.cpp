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

int id_of(const mjModel* m, mjtObj type, const std::string& name, const char* kind) {
  const int id = mj_name2id(m, type, name.c_str());
  if (id < 0) throw std::invalid_argument(std::string("the model has no ") + kind + " named '" + name + "'");
  return id;
}
}  // namespace

MujocoBackendConfig mujoco_backend_config(const mjModel* m, const std::vector<std::string>& joint_names,
                                          const std::vector<std::string>& actuator_names,
                                          const std::vector<double>& actuator_scale, int physics_steps_per_cycle,
                                          const std::string& force_sensor, double force_filter_tau) {
  if (m == nullptr) bad("model must not be null");
  if (actuator_names.size() != joint_names.size()) bad("actuator_names must have one name per joint");
  MujocoBackendConfig c;
  for (const auto& name : joint_names) c.joint_ids.push_back(id_of(m, mjOBJ_JOINT, name, "joint"));
  for (const auto& name : actuator_names) c.actuator_ids.push_back(id_of(m, mjOBJ_ACTUATOR, name, "actuator"));
  c.actuator_scale = actuator_scale;
  c.physics_steps_per_cycle = physics_steps_per_cycle;
  c.force_sensor_id = force_sensor.empty() ? -1 : id_of(m, mjOBJ_SENSOR, force_sensor, "sensor");
  c.force_filter_tau = force_filter_tau;
  return c;
}

MujocoBackend::MujocoBackend(const mjModel* model, mjData* data, const MujocoBackendConfig& config)
    : model_(model), data_(data), config_(config), size_(static_cast<int>(config.joint_ids.size())) {
  if (model_ == nullptr || data_ == nullptr) bad("model and data must not be null");
  if (size_ < 1 || size_ > kMaxDof) bad("joint_ids must have 1 to " + std::to_string(kMaxDof) + " entries");
  if (static_cast<int>(config_.actuator_ids.size()) != size_) bad("actuator_ids must have one id per joint");
  if (static_cast<int>(config_.actuator_scale.size()) != size_) bad("actuator_scale must have one per actuator");
  for (int i = 0; i < size_; ++i) {
    const std::string index = "[" + std::to_string(i) + "]";
    const int j = config_.joint_ids[i];
    if (j < 0 || j >= model_->njnt) bad("joint_ids" + index + " is not a joint of the model");
    if (model_->jnt_type[j] != mjJNT_HINGE && model_->jnt_type[j] != mjJNT_SLIDE)
      bad("joint_ids" + index + " is not a hinge or slide joint");
    qpos_adr_[i] = model_->jnt_qposadr[j];
    const int a = config_.actuator_ids[i];
    if (a < 0 || a >= model_->nu) bad("actuator_ids" + index + " is not an actuator of the model");
    actuator_id_[i] = a;
    if (!(config_.actuator_scale[i] > 0.0) || !std::isfinite(config_.actuator_scale[i]))
      bad("actuator_scale" + index + " must be finite and > 0");
    scale_[i] = config_.actuator_scale[i];
    const bool limited = model_->actuator_ctrllimited[a];
    ctrl_lo_[i] = limited ? model_->actuator_ctrlrange[2 * a] : -std::numeric_limits<double>::infinity();
    ctrl_hi_[i] = limited ? model_->actuator_ctrlrange[2 * a + 1] : std::numeric_limits<double>::infinity();
  }
  if (config_.physics_steps_per_cycle < 1) bad("physics_steps_per_cycle must be >= 1");
  if (config_.force_sensor_id >= 0) {
    if (config_.force_sensor_id >= model_->nsensor) bad("force_sensor_id is not a sensor of the model");
    sensor_adr_ = model_->sensor_adr[config_.force_sensor_id];
    sensor_alpha_ = low_pass_alpha(model_->opt.timestep, config_.force_filter_tau);
  }
  bad_qacc_count_ = data_->warning[mjWARN_BADQACC].number;
}

bool MujocoBackend::read(JointSample& sample) noexcept {
  sample.q.resize(size_);
  sample.actuator_pos.resize(size_);
  for (int i = 0; i < size_; ++i) {
    sample.q[i] = data_->qpos[qpos_adr_[i]];
    const double ctrl = data_->ctrl[actuator_id_[i]];
    sample.actuator_pos[i] = std::clamp(ctrl, ctrl_lo_[i], ctrl_hi_[i]) * scale_[i];
  }
  sample.time = data_->time;
  return sample.q.allFinite() && sample.actuator_pos.allFinite();
}

bool MujocoBackend::write(const DofVec& actuator_cmd) noexcept {
  if (actuator_cmd.size() != size_ || !actuator_cmd.allFinite()) return false;
  for (int i = 0; i < size_; ++i)
    data_->ctrl[actuator_id_[i]] = std::clamp(actuator_cmd[i] / scale_[i], ctrl_lo_[i], ctrl_hi_[i]);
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

void MujocoBackend::update_kinematics() noexcept {
  mj_kinematics(model_, data_);
  mj_comPos(model_, data_);
  mj_camlight(model_, data_);
  mj_tendon(model_, data_);
  mj_comVel(model_, data_);
}

double MujocoBackend::sensor_raw() const noexcept {
  return sensor_adr_ >= 0 ? data_->sensordata[sensor_adr_] : 0.0;
}

}  // namespace scape
