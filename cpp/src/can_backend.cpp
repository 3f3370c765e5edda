#include <algorithm>
#include <cmath>
#include <ctime>
#include <stdexcept>
#include <string>

#include "scape/can/can_backend.hpp"

namespace scape::can {

namespace {
constexpr uint32_t kErrBusOff = 0x040;     // CAN_ERR_BUSOFF
constexpr uint32_t kErrController = 0x004; // CAN_ERR_CRTL
}  // namespace

const char* to_string(CanFault f) noexcept {
  switch (f) {
    case CanFault::kNone: return "none";
    case CanFault::kReplyTimeout: return "reply_timeout";
    case CanFault::kSensorTimeout: return "sensor_timeout";
    case CanFault::kMotorError: return "motor_error";
    case CanFault::kStartupTimeout: return "startup_timeout";
    case CanFault::kOutOfRange: return "out_of_range";
    case CanFault::kJointLimit: return "joint_limit";
    case CanFault::kVelocityLimit: return "velocity_limit";
    case CanFault::kSendFailed: return "send_failed";
    case CanFault::kBusError: return "bus_error";
    case CanFault::kControllerFault: return "controller_fault";
    case CanFault::kSensorFault: return "sensor_fault";
  }
  return "unknown";
}

const char* to_string(BackendState s) noexcept {
  switch (s) {
    case BackendState::kIdle: return "idle";
    case BackendState::kStarting: return "starting";
    case BackendState::kRunning: return "running";
    case BackendState::kFaulted: return "faulted";
    case BackendState::kStopped: return "stopped";
  }
  return "unknown";
}

CanBackend::CanBackend(CanTransport& transport, const CanBackendConfig& config)
    : transport_(transport), config_(config), n_(static_cast<int>(config.motors.size())) {
  if (n_ < 1 || n_ > kMaxMotors)
    throw std::invalid_argument("CanBackend: " + std::to_string(n_) + " motors, need 1.." + std::to_string(kMaxMotors));
  if (n_ > kSensorBoardJoints)
    throw std::invalid_argument("CanBackend: " + std::to_string(n_) + " motors but the sensor board reports " +
                                std::to_string(kSensorBoardJoints) + " joints");
  for (const CanMotorConfig& m : config_.motors)
    protocols_.push_back(make_motor_protocol(m.protocol, m.ranges, m.extended_reply));
  for (auto& b : latency_hist_) b.store(0, std::memory_order_relaxed);
  motor_cmd_.resize(n_);
  actuator_pos_ = DofVec::Zero(n_);
  for (int i = 0; i < n_; ++i) motor_cmd_[i] = config_.motors[i].zero_offset;
}

std::vector<uint32_t> CanBackend::receive_ids(const CanBackendConfig& c) {
  std::vector<uint32_t> ids;
  uint32_t buf[MotorProtocol::kMaxFrames];
  for (const CanMotorConfig& m : c.motors) {
    const int n = make_motor_protocol(m.protocol, m.ranges, m.extended_reply)->receive_ids(m.can_id, c.host_id, buf);
    for (int k = 0; k < n; ++k)
      if (std::find(ids.begin(), ids.end(), buf[k]) == ids.end()) ids.push_back(buf[k]);
  }
  ids.push_back(c.joints_id);
  ids.push_back(c.object_id);
  return ids;
}

double CanBackend::tendon_from_motor(int i, double motor_rad) const noexcept {
  const CanMotorConfig& m = config_.motors[i];
  return m.direction * (motor_rad - m.zero_offset) * m.tendon_per_motor_rad;
}

double CanBackend::motor_from_tendon(int i, double tendon_m) const noexcept {
  const CanMotorConfig& m = config_.motors[i];
  return m.direction * tendon_m / m.tendon_per_motor_rad + m.zero_offset;
}

int CanBackend::motor_index(uint32_t id) const noexcept {
  for (int i = 0; i < n_; ++i)
    if (config_.motors[i].can_id == id) return i;
  return -1;
}

void CanBackend::send_all(const CanFrame* frames, int n) noexcept {
  for (int k = 0; k < n; ++k) transport_.send(frames[k]);
}

void CanBackend::disable_all() noexcept {
  CanFrame f[MotorProtocol::kMaxFrames];
  for (int i = 0; i < n_; ++i) send_all(f, protocols_[i]->disable_frames(config_.motors[i].can_id, f));
}

void CanBackend::begin_startup(int64_t cycle) noexcept {
  state_ = BackendState::kStarting;
  startup_cycle_ = cycle;
  cycle_ = cycle;
  CanFrame f[MotorProtocol::kMaxFrames];
  const int64_t now = frame_clock_ns();
  for (int i = 0; i < n_; ++i) {
    const int n = protocols_[i]->startup_frames(config_.motors[i].can_id, f);
    send_all(f, n);
    motors_[i].tx_time_ns = now;
    motors_[i].awaiting_reply = n > 0;
  }
}

void CanBackend::trip(CanFault fault, int motor, int detail) noexcept {
  if (state_ == BackendState::kFaulted) return;
  state_ = BackendState::kFaulted;
  fault_ = fault;
  fault_motor_ = motor;
  fault_detail_ = detail;
  disable_all();
  exit_left_ = config_.exit_repeats - 1;
}

void CanBackend::shutdown() noexcept {
  if (state_ == BackendState::kIdle) return;
  disable_all();
  if (state_ != BackendState::kFaulted) state_ = BackendState::kStopped;
}

void CanBackend::handle(const CanFrame& f) noexcept {
  if (f.error) {
    ++error_frames_;
    if ((f.id & (kErrBusOff | kErrController)) != 0 && (f.id & kErrBusOff) != 0)
      trip(CanFault::kBusError, -1, static_cast<int>(f.id));
    return;
  }
  if (handle_reply(f)) return;
  if (f.id == config_.joints_id) {
    SensorJoints s;
    if (!decode_sensor_joints(f, s)) {
      ++invalid_frames_;
      return;
    }
    if (joints_seen_) sensor_lost_ += counter_gap(joints_.counter, s.counter, 4);
    joints_ = s;
    joints_seen_ = true;
    joints_cycle_ = cycle_;
    return;
  }
  if (f.id == config_.object_id) {
    SensorObject s;
    if (!decode_sensor_object(f, s)) {
      ++invalid_frames_;
      return;
    }
    if (object_seen_) object_lost_ += counter_gap(object_.counter, s.counter, 8);
    object_ = s;
    object_seen_ = true;
    return;
  }
  ++invalid_frames_;
}

// A motor's reply or status frame: true when some motor's protocol reads it (counted invalid when
// it names no configured motor).
bool CanBackend::handle_reply(const CanFrame& f) noexcept {
  MotorReply r;
  bool decoded = false;
  for (int i = 0; i < n_; ++i) {
    if (!protocols_[i]->decode_reply(f, config_.host_id, r)) continue;
    decoded = true;
    if (r.motor_id != config_.motors[i].can_id) continue;
    MotorState& m = motors_[i];
    if (r.status) m.error = r.error;
    if (!r.state) return true;
    m.position = r.position;
    m.velocity = r.velocity;
    m.torque = r.torque;
    m.temperature = r.temperature;
    m.seen = true;
    m.last_reply_cycle = cycle_;
    ++m.replies;
    if (m.awaiting_reply) {
      const double lat = static_cast<double>(f.timestamp_ns - m.tx_time_ns) * 1e-3;
      if (lat >= 0) {
        m.latency_last_us = lat;
        if (lat > m.latency_max_us) m.latency_max_us = lat;
        m.latency_sum_us += lat;
        int bin = static_cast<int>(lat / 10.0);
        if (bin >= kLatencyBins) bin = kLatencyBins - 1;
        latency_hist_[bin].fetch_add(1, std::memory_order_relaxed);
      }
      m.awaiting_reply = false;
    }
    return true;
  }
  if (decoded) ++invalid_frames_;
  return decoded;
}

void CanBackend::poll(int64_t cycle) noexcept {
  cycle_ = cycle;
  int n;
  do {
    n = transport_.receive(rx_, 64);
    for (int k = 0; k < n; ++k) handle(rx_[k]);
  } while (n == 64);

  if (state_ == BackendState::kFaulted) {
    if (exit_left_ > 0) {
      disable_all();
      --exit_left_;
    }
    return;
  }
  if (state_ != BackendState::kStarting && state_ != BackendState::kRunning) return;

  for (int i = 0; i < n_; ++i) {
    if (motors_[i].error != 0) return trip(CanFault::kMotorError, i, static_cast<int>(motors_[i].error));
  }
  if (joints_seen_ && joints_.status != 0) return trip(CanFault::kSensorFault, -1, joints_.status);

  if (state_ == BackendState::kStarting) {
    bool all = joints_seen_;
    for (int i = 0; i < n_; ++i) all = all && motors_[i].seen;
    if (all) {
      for (int i = 0; i < n_; ++i) {
        const CanMotorConfig& c = config_.motors[i];
        const double p = motors_[i].position;
        if (!(p >= c.motor_min && p <= c.motor_max)) return trip(CanFault::kOutOfRange, i, 0);
        const double q = joints_.q[i];
        if (!(q >= c.joint_min && q <= c.joint_max)) return trip(CanFault::kOutOfRange, i, 1);
      }
      state_ = BackendState::kRunning;
      CanFrame f[MotorProtocol::kMaxFrames];
      for (int i = 0; i < n_; ++i) {
        const CanMotorConfig& c = config_.motors[i];
        motors_[i].last_reply_cycle = cycle;
        motor_cmd_[i] = motors_[i].position;
        actuator_pos_[i] = tendon_from_motor(i, motors_[i].position);
        send_all(f, protocols_[i]->engage_frames(c.can_id, MotorCommand{motors_[i].position, 0.0, c.kp, c.kd, 0.0}, f));
      }
      joints_cycle_ = cycle;
      return;
    }
    if (cycle - startup_cycle_ > config_.startup_timeout_cycles) {
      int missing = -1;
      for (int i = 0; i < n_; ++i)
        if (!motors_[i].seen) missing = i;
      return trip(CanFault::kStartupTimeout, missing, joints_seen_ ? 0 : 1);
    }
    // Start-up polls (MIT: zero-gain commands): each makes the motor report, no torque is applied.
    CanFrame f;
    const int64_t now = frame_clock_ns();
    for (int i = 0; i < n_; ++i) {
      if (!protocols_[i]->poll_frame(config_.motors[i].can_id, f)) continue;
      transport_.send(f);
      motors_[i].tx_time_ns = now;
      motors_[i].awaiting_reply = true;
    }
    return;
  }

  // Running.
  for (int i = 0; i < n_; ++i) {
    const MotorState& m = motors_[i];
    if (cycle - m.last_reply_cycle > config_.reply_timeout_cycles) return trip(CanFault::kReplyTimeout, i, 0);
    if (std::abs(m.velocity) > config_.motors[i].velocity_limit) return trip(CanFault::kVelocityLimit, i, 0);
    const double q = joints_.q[i];
    const CanMotorConfig& c = config_.motors[i];
    if (q < c.joint_min - config_.joint_limit_margin || q > c.joint_max + config_.joint_limit_margin)
      return trip(CanFault::kJointLimit, i, 0);
  }
  if (cycle - joints_cycle_ > config_.sensor_timeout_cycles) return trip(CanFault::kSensorTimeout, -1, 0);
  if (consecutive_send_failures_ > config_.reply_timeout_cycles) return trip(CanFault::kSendFailed, -1, 0);
}

bool CanBackend::read(JointSample& sample) noexcept {
  if (state_ != BackendState::kRunning) return false;
  sample.q.resize(n_);
  sample.actuator_pos.resize(n_);
  for (int i = 0; i < n_; ++i) {
    sample.q[i] = joints_.q[i];
    actuator_pos_[i] = tendon_from_motor(i, motors_[i].position);
    sample.actuator_pos[i] = actuator_pos_[i];
  }
  sample.time = static_cast<double>(cycle_);
  return true;
}

bool CanBackend::write(const DofVec& actuator_cmd) noexcept {
  if (state_ != BackendState::kRunning || actuator_cmd.size() != n_) return false;
  CanFrame f;
  bool ok = true;
  const int64_t now = frame_clock_ns();
  for (int i = 0; i < n_; ++i) {
    const CanMotorConfig& c = config_.motors[i];
    double target = motor_from_tendon(i, actuator_cmd[i]);
    if (!std::isfinite(target)) target = motor_cmd_[i];  // hold the last command
    if (target < c.motor_min || target > c.motor_max) {
      target = target < c.motor_min ? c.motor_min : c.motor_max;
      ++clamped_;
    }
    motor_cmd_[i] = target;
    protocols_[i]->command_frame(c.can_id, MotorCommand{target, 0.0, c.kp, c.kd, 0.0}, f);
    MotorState& m = motors_[i];
    // Replies lost and latency: only where the motor answers each command (MIT); a cyclic reporter
    // (ODrive) is watched by the reply timeout alone.
    const bool answers = protocols_[i]->answers_frames();
    if (answers && m.awaiting_reply) ++m.replies_lost;  // the previous command was never answered
    if (transport_.send(f)) {
      m.tx_time_ns = now;
      m.awaiting_reply = answers;
    } else {
      ok = false;
    }
  }
  if (ok) {
    consecutive_send_failures_ = 0;
  } else {
    ++send_failures_;
    ++consecutive_send_failures_;
  }
  return ok;
}

// ---- the per-cycle task ----

CanControlTask::CanControlTask(CanBackend& backend, StiffnessController& controller, CanTaskOptions options)
    : backend_(backend), controller_(controller), control_(backend, controller), options_(options) {}

bool CanControlTask::cycle(int64_t now_ns, uint64_t cycle) noexcept {
  if (!started_) {
    started_ = true;
    start_ns_ = now_ns;
    setpoint_time_ns_ = now_ns;
    backend_.begin_startup(static_cast<int64_t>(cycle));
    publish(now_ns, cycle);
    return true;
  }
  backend_.poll(static_cast<int64_t>(cycle));
  if (backend_.state() == BackendState::kRunning) {
    if (!running_) {
      running_ = true;
      controller_.reset();  // hold: x_d from the first update, k = k_lim = k_max until a set-point
      setpoint_time_ns_ = now_ns;
    }
    Setpoint s;
    const uint64_t version = setpoint_.version();
    if (version != setpoint_version_ && setpoint_.try_load(s)) {
      setpoint_version_ = version;
      setpoint_time_ns_ = now_ns;
      ++setpoints_;
      const int n = s.n > 0 ? s.n : controller_.size();
      DofVec x_d(n);
      for (int i = 0; i < n; ++i) x_d[i] = s.x_d[i];
      controller_.set_setpoint(x_d, s.k, s.k_lim);  // clamps k, k_lim; rejects non-finite values and a wrong size
      watchdog_ = false;
    } else if (!watchdog_ && static_cast<double>(now_ns - setpoint_time_ns_) * 1e-9 > options_.setpoint_timeout_s) {
      // No set-point in time: hold the current pose with a low, safe stiffness.
      watchdog_ = true;
      const double k_lim = std::max(options_.safe_k, controller_.k_lim_min());
      const DofVec hold = controller_.task_position();
      controller_.set_setpoint(hold, std::min(options_.safe_k, k_lim), k_lim);
    }
    control_.run();
    if (controller_.faulted()) backend_.trip(CanFault::kControllerFault, -1, static_cast<int>(controller_.fault()));
  }
  publish(now_ns, cycle);
  return true;
}

void CanControlTask::finish(int64_t now_ns) noexcept {
  backend_.shutdown();
  publish(now_ns, 0);
}

void CanControlTask::publish(int64_t now_ns, uint64_t cycle) noexcept {
  CanTelemetry t;
  t.time_ns = now_ns - start_ns_;
  t.cycle = cycle;
  t.state = static_cast<int>(backend_.state());
  t.fault = static_cast<int>(backend_.fault());
  t.fault_motor = backend_.fault_motor();
  t.fault_detail = backend_.fault_detail();
  const auto& motors = backend_.motors();
  const int n = backend_.motor_count();
  t.motors = n;
  const int task = static_cast<int>(controller_.task_position().size());
  t.task_size = task;
  for (int i = 0; i < task; ++i) {
    t.x[i] = controller_.task_position()[i];
    t.x_d[i] = controller_.setpoint()[i];
    t.force[i] = controller_.force_estimate()[i];
  }
  for (int i = 0; i < n; ++i) {
    t.q[i] = backend_.joints().q[i];
    t.motor_position[i] = motors[i].position;
    t.motor_velocity[i] = motors[i].velocity;
    t.motor_torque[i] = motors[i].torque;
    t.motor_temperature[i] = motors[i].temperature;
    t.motor_error[i] = motors[i].error;
    t.actuator_position[i] = backend_.actuator_position()[i];
    t.actuator_command[i] = i < control_.command().size() ? control_.command()[i] : 0.0;
    t.motor_command[i] = backend_.motor_command()[i];
    t.latency_last_us[i] = motors[i].latency_last_us;
    t.latency_max_us[i] = motors[i].latency_max_us;
    t.latency_mean_us[i] = motors[i].replies ? motors[i].latency_sum_us / static_cast<double>(motors[i].replies) : 0.0;
    t.replies_lost += motors[i].replies_lost;
  }
  t.k = controller_.k();
  t.k_lim = controller_.k_lim();
  t.object_angle = backend_.object().angle;
  t.object_force = backend_.object().force;
  t.watchdog = watchdog_;
  t.setpoint_age_s = static_cast<double>(now_ns - setpoint_time_ns_) * 1e-9;
  t.setpoints = setpoints_;
  t.sensor_frames_lost = backend_.sensor_frames_lost() + backend_.object_frames_lost();
  t.invalid_frames = backend_.invalid_frames();
  t.error_frames = backend_.error_frames();
  t.commands_clamped = backend_.commands_clamped();
  t.send_failures = backend_.send_failures();
  telemetry_.store(t);
}

}  // namespace scape::can
