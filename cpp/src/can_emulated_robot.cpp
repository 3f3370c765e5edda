#include <cmath>
#include <ctime>
#include <stdexcept>
#include <string>

#include "scape/can/emulated_robot.hpp"
#include "scape/can/sensor_board_protocol.hpp"

namespace scape::can {

namespace {
int64_t monotonic_ns() noexcept {
  timespec ts;
  clock_gettime(CLOCK_MONOTONIC, &ts);
  return int64_t(ts.tv_sec) * 1'000'000'000LL + ts.tv_nsec;
}

void sleep_until(int64_t t_ns) noexcept {
  timespec ts{static_cast<time_t>(t_ns / 1'000'000'000LL), static_cast<long>(t_ns % 1'000'000'000LL)};
  while (clock_nanosleep(CLOCK_MONOTONIC, TIMER_ABSTIME, &ts, nullptr) == EINTR) {
  }
}

int id_of(const mjModel* m, mjtObj type, const std::string& name, const char* kind) {
  const int id = mj_name2id(m, type, name.c_str());
  if (id < 0) throw std::invalid_argument(std::string("robot: the model has no ") + kind + " '" + name + "'");
  return id;
}

void check_effects(const RobotEffects& e) {
  if (!(e.latency >= 0.0) || !(e.latency < 1.0)) throw std::invalid_argument("robot: latency must be in [0, 1) s");
  if (!(e.joint_noise >= 0.0) || !(e.object_noise >= 0.0))
    throw std::invalid_argument("robot: sensor noise must be >= 0");
}
}  // namespace

EmulatedRobot::EmulatedRobot(std::unique_ptr<CanTransport> transport, const mjModel* model, mjData* data,
                             const EmulatedRobotConfig& config, const RobotEffects& effects)
    : transport_(std::move(transport)), model_(model), data_(data), config_(config), rng_(config.seed) {
  if (!transport_ || !model_ || !data_) throw std::invalid_argument("robot: transport, model and data are required");
  if (!(config.sensor_rate_hz > 0.0) || config.object_divider < 1 || !(config.force_filter_tau > 0.0))
    throw std::invalid_argument("robot: sensor_rate_hz and force_filter_tau must be > 0, object_divider >= 1");
  if (!(config.poll_interval > 0.0) || config.poll_interval > 0.01)
    throw std::invalid_argument("robot: poll_interval must be in (0, 0.01] s");
  n_ = static_cast<int>(config.motors.size());
  if (n_ < 1 || n_ > kMaxMotors || n_ > kSensorBoardJoints)
    throw std::invalid_argument("robot: " + std::to_string(n_) + " motors, need 1.." +
                                std::to_string(kSensorBoardJoints) + " (the sensor board's joints)");
  for (int i = 0; i < n_; ++i) {
    const EmulatedMotorConfig& m = config.motors[i];
    protocols_.push_back(make_motor_protocol(m.protocol, m.ranges, m.extended_reply));
    cyclic_ = cyclic_ || !protocols_.back()->answers_frames();
    qpos_[i] = model->jnt_qposadr[id_of(model, mjOBJ_JOINT, m.joint, "joint")];
    actuator_[i] = id_of(model, mjOBJ_ACTUATOR, m.actuator, "actuator");
  }
  object_qpos_ = model->jnt_qposadr[id_of(model, mjOBJ_JOINT, config.object_joint, "joint")];
  touch_adr_ = model->sensor_adr[id_of(model, mjOBJ_SENSOR, config.touch_sensor, "sensor")];
  sensor_period_ = 1.0 / config.sensor_rate_hz;
  force_alpha_ = 1.0 - std::exp(-model->opt.timestep / config.force_filter_tau);
  set_effects(effects);
  reset();
}

EmulatedRobot::~EmulatedRobot() { stop(); }

std::vector<uint32_t> EmulatedRobot::listen_ids(const EmulatedRobotConfig& config) {
  std::vector<uint32_t> ids;
  uint32_t buf[MotorProtocol::kMaxFrames];
  for (const EmulatedMotorConfig& m : config.motors) {
    const int n = make_motor_protocol(m.protocol, m.ranges, m.extended_reply)->listen_ids(m.id, buf);
    ids.insert(ids.end(), buf, buf + n);
  }
  return ids;
}

void EmulatedRobot::set_effects(const RobotEffects& effects) {
  if (running()) throw std::logic_error("robot: set_effects while the thread runs");
  check_effects(effects);
  for (int i = 0; i < n_; ++i) {
    const double shaft = motors_[i].state().shaft;
    motors_[i] = MotorModel(effects.motor, config_.motors[i].ranges);
    motors_[i].reset(shaft);
  }
  effects_ = effects;
}

void EmulatedRobot::set_faults(const RobotFault* faults, int n) {
  if (running()) throw std::logic_error("robot: set_faults while the thread runs");
  if (n < 0 || n > kMaxFaults) throw std::invalid_argument("robot: at most 16 faults");
  for (int i = 0; i < n; ++i) faults_[i] = faults[i];
  n_faults_ = n;
}

void EmulatedRobot::reset() {
  if (running()) throw std::logic_error("robot: reset while the thread runs");
  for (int i = 0; i < n_; ++i) {
    motors_[i].reset(data_->ctrl[actuator_[i]]);
    drives_[i] = MotorDrive{};
  }
  n_pending_ = 0;
  sim_time_ = 0.0;
  next_sensor_ = sensor_period_;  // the first joint frame one period after the reset
  next_report_ns_ = static_cast<int64_t>(std::llround(sensor_period_ * 1e9));
  force_filtered_ = force_peak_ = lag_dropped_ = 0.0;
  // The fault clock: from the first frame that enables a motor, or from now where a motor reports
  // cyclically (it is enabled only once every motor has reported).
  enable_ns_ = cyclic_ ? 0 : -1;
  diverged_ = false;
  joints_counter_ = object_counter_ = 0;
  sensor_cycles_ = report_cycles_ = 0;
  counts_ = RobotCounters{};
  CanFrame drain[64];
  while (transport_->receive(drain, 64) > 0) {
  }
  publish();
}

int64_t EmulatedRobot::now_ns() const noexcept {
  return threaded_ ? monotonic_ns() - wall_start_ns_ : static_cast<int64_t>(std::llround(sim_time_ * 1e9));
}

bool EmulatedRobot::fault_active(RobotFaultKind kind, int motor, double* value) const noexcept {
  if (enable_ns_ < 0) return false;
  const double t = static_cast<double>(now_ns() - enable_ns_) * 1e-9;
  bool any = false;
  for (int i = 0; i < n_faults_; ++i) {
    const RobotFault& f = faults_[i];
    if (f.kind != kind || t < f.start || t >= f.start + f.duration) continue;
    if (f.motor >= 0 && motor >= 0 && f.motor != motor) continue;
    any = true;
    if (value) *value += f.value;
  }
  return any;
}

void EmulatedRobot::send(const CanFrame& f) noexcept {
  if (!transport_->send(f)) ++counts_.send_failures;
}

void EmulatedRobot::serve_bus() noexcept {
  int n;
  do {
    n = transport_->receive(rx_, 64);
    for (int k = 0; k < n; ++k) handle(rx_[k]);
  } while (n == 64);
}

void EmulatedRobot::handle(const CanFrame& f) noexcept {
  if (f.error) return;
  for (int i = 0; i < n_; ++i) {
    MotorDrive& d = drives_[i];
    const MotorFrameKind kind = protocols_[i]->handle_frame(f, config_.motors[i].id, d);
    if (kind == MotorFrameKind::kNone) continue;
    switch (kind) {
      case MotorFrameKind::kEnable:
        ++counts_.specials;
        // Into the loop at the present position (ODrive syncs its input; MIT's gains are 0 here).
        d.command.position = motors_[i].reported_position();
        d.command.velocity = d.command.torque = 0.0;
        if (enable_ns_ < 0) enable_ns_ = now_ns();
        break;
      case MotorFrameKind::kDisable:
        ++counts_.specials;
        ++counts_.exits;
        break;
      case MotorFrameKind::kZero:
        ++counts_.specials;
        motors_[i].set_zero();
        break;
      case MotorFrameKind::kCommand:
        ++counts_.commands;
        break;
      default:
        break;
    }
    if (protocols_[i]->answers_frames()) reply(i, true);
    return;
  }
}

void EmulatedRobot::reply(int i, bool status) noexcept {
  if (fault_active(RobotFaultKind::kSilence, -1) || fault_active(RobotFaultKind::kDrop, i)) {
    ++counts_.dropped;
    return;
  }
  double code = 0.0;
  const bool error = fault_active(RobotFaultKind::kError, i, &code);
  const MotorModelState& s = motors_[i].state();
  MotorReply r;
  r.motor_id = config_.motors[i].id;
  r.position = motors_[i].reported_position();
  r.velocity = s.rotor_velocity;
  r.torque = s.torque;
  r.temperature = 30.0;
  r.error = error ? static_cast<uint32_t>(code > 0.0 ? code : 1.0) : 0;
  r.enabled = drives_[i].enabled;
  CanFrame frames[MotorProtocol::kMaxFrames];
  int n = protocols_[i]->report_frames(config_.host_id, r, status || error, frames);
  if (n > MotorProtocol::kMaxFrames) n = MotorProtocol::kMaxFrames;
  const bool corrupt = fault_active(RobotFaultKind::kCorrupt, i);
  double extra = 0.0;
  fault_active(RobotFaultKind::kDelay, i, &extra);
  const double delay = effects_.latency + extra;
  for (int k = 0; k < n; ++k) {
    Pending p;
    p.frame = frames[k];
    if (corrupt) p.frame.len = 3;  // wrong length: the host must reject it
    if (delay <= 0.0) {
      send(p.frame);
      ++counts_.replies;
      continue;
    }
    if (n_pending_ == kMaxPending) {
      ++counts_.pending_overflow;
      continue;
    }
    p.due_ns = now_ns() + static_cast<int64_t>(std::llround(delay * 1e9));
    pending_[n_pending_++] = p;
  }
}

void EmulatedRobot::deliver_due() noexcept {
  if (n_pending_ == 0) return;
  const int64_t now = now_ns();
  int kept = 0;
  for (int k = 0; k < n_pending_; ++k) {  // in arrival order: equal delays keep their order
    if (pending_[k].due_ns <= now) {
      send(pending_[k].frame);
      ++counts_.replies;
    } else {
      pending_[kept++] = pending_[k];
    }
  }
  n_pending_ = kept;
}

bool EmulatedRobot::step_physics() noexcept {
  if (diverged_) return false;
  const double dt = model_->opt.timestep;
  for (int i = 0; i < n_; ++i) {
    // The position actuator is the spring; its force is the spring's torque on the pulley.
    motors_[i].step(drives_[i].command, drives_[i].enabled, data_->actuator_force[actuator_[i]], dt);
    data_->ctrl[actuator_[i]] = motors_[i].state().shaft;
  }
  mj_step(model_, data_);
  if (data_->warning[mjWARN_BADQACC].number > 0 || !std::isfinite(data_->qpos[object_qpos_])) {
    diverged_ = true;
    publish();
    return false;
  }
  sim_time_ += dt;
  force_filtered_ += force_alpha_ * (data_->sensordata[touch_adr_] - force_filtered_);
  if (force_filtered_ > force_peak_) force_peak_ = force_filtered_;
  cyclic_reports();
  if (sim_time_ >= next_sensor_ - 1e-9) {
    next_sensor_ += sensor_period_;
    sensor_frames();
  }
  publish();
  return true;
}

// Cyclic reporters (ODrive) report at the sensor rate on the robot's clock (simulated time in
// lock-step, wall-clock time on the thread: a drive's own timer, whatever the physics' lag), a
// status frame every kStatusDivider-th.
void EmulatedRobot::cyclic_reports() noexcept {
  if (!cyclic_) return;
  const int64_t now = now_ns();
  if (now < next_report_ns_ - 1000) return;  // 1 us: the simulated clock's rounding
  const int64_t period = static_cast<int64_t>(std::llround(sensor_period_ * 1e9));
  next_report_ns_ += period;
  if (next_report_ns_ < now) next_report_ns_ = now + period;  // behind (a stall): no burst
  const bool status = report_cycles_++ % kStatusDivider == 0;
  for (int i = 0; i < n_; ++i)
    if (!protocols_[i]->answers_frames()) reply(i, status);
}

void EmulatedRobot::sensor_frames() noexcept {
  if (fault_active(RobotFaultKind::kSilence, -1) || fault_active(RobotFaultKind::kSensorSilence, -1)) return;
  SensorJoints j;
  for (int i = 0; i < n_; ++i) j.q[i] = data_->qpos[qpos_[i]] + effects_.joint_noise * normal_(rng_);
  j.counter = joints_counter_;
  joints_counter_ = static_cast<uint8_t>((joints_counter_ + 1) & 0x0F);
  CanFrame f;
  encode_sensor_joints(config_.joints_id, j, f);
  send(f);
  ++counts_.sensor_frames;
  if (++sensor_cycles_ % static_cast<uint64_t>(config_.object_divider) != 0) return;
  SensorObject o;
  o.angle = data_->qpos[object_qpos_] + effects_.object_noise * normal_(rng_);
  o.force = std::fmax(-100.0, std::fmin(100.0, data_->sensordata[touch_adr_]));
  o.counter = object_counter_++;
  encode_sensor_object(config_.object_id, o, f);
  send(f);
}

void EmulatedRobot::publish() noexcept {
  RobotStatus s;
  s.sim_time = sim_time_;
  s.fault_time = enable_ns_ < 0 ? -1.0 : static_cast<double>(now_ns() - enable_ns_) * 1e-9;
  s.lag_dropped = lag_dropped_;
  s.motors = n_;
  for (int i = 0; i < n_; ++i) {
    s.q[i] = data_->qpos[qpos_[i]];
    s.motor_position[i] = motors_[i].state().shaft;
    s.motor_torque[i] = motors_[i].state().torque;
    s.enabled[i] = drives_[i].enabled;
  }
  s.phi = data_->qpos[object_qpos_];
  s.force = data_->sensordata[touch_adr_];
  s.force_filtered = force_filtered_;
  s.force_peak = force_peak_;
  s.diverged = diverged_;
  s.counts = counts_;
  status_.store(s);
}

bool EmulatedRobot::advance(double seconds) noexcept {
  const double target = sim_time_ + seconds - 0.5 * model_->opt.timestep;
  while (sim_time_ < target) {
    serve_bus();
    deliver_due();
    if (!step_physics()) return false;
    deliver_due();
  }
  return true;
}

void EmulatedRobot::run_thread() noexcept {
  const int64_t step_ns = static_cast<int64_t>(std::llround(model_->opt.timestep * 1e9));
  const int64_t max_lag_ns = static_cast<int64_t>(std::llround(config_.max_lag * 1e9));
  const int64_t poll_ns = static_cast<int64_t>(std::llround(config_.poll_interval * 1e9));
  int64_t next_step = now_ns();
  while (!stop_.load(std::memory_order_relaxed)) {
    serve_bus();
    deliver_due();
    const int64_t now = now_ns();
    if (next_step <= now) {
      step_physics();
      next_step += step_ns;
      if (now - next_step > max_lag_ns) {  // cannot keep up: the simulated clock slows down
        lag_dropped_ += static_cast<double>(now - next_step) * 1e-9;
        next_step = now;
      }
      continue;  // read the bus again before the next step
    }
    cyclic_reports();
    int64_t wake = next_step < now + poll_ns ? next_step : now + poll_ns;
    if (cyclic_ && next_report_ns_ < wake) wake = next_report_ns_;
    if (n_pending_ > 0 && pending_[0].due_ns < wake) wake = pending_[0].due_ns;
    sleep_until(wake + wall_start_ns_);
  }
}

void EmulatedRobot::start() {
  if (running()) throw std::logic_error("robot: already started");
  stop_ = false;
  wall_start_ns_ = monotonic_ns() - now_ns();  // the robot clock goes on from simulated time
  threaded_ = true;
  thread_ = std::thread([this] { run_thread(); });
}

void EmulatedRobot::stop() {
  stop_ = true;
  if (thread_.joinable()) thread_.join();
  threaded_ = false;
}

int run_lockstep(CycleTask& task, EmulatedRobot& robot, double period_s, uint64_t& cycle, int64_t& clock_ns,
                 int n) noexcept {
  const int64_t period_ns = static_cast<int64_t>(std::llround(period_s * 1e9));
  for (int k = 0; k < n; ++k) {
    const bool go_on = task.cycle(clock_ns, cycle++);
    clock_ns += period_ns;
    if (!robot.advance(period_s) || !go_on) return k + 1;
  }
  return n;
}

}  // namespace scape::can
