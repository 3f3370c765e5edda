// The hardware backend: the robot's motors (one per actuator, up to kMaxMotors, each speaking the
// protocol its motor map names, motor_protocol.hpp) and the joint sensor board on one CAN bus,
// behind the ControlBackend interface of the loop, plus CanControlTask, the per-cycle work of the
// real-time thread (poll the bus, safety checks, set-point watchdog, the shared ControlCycle,
// telemetry for Python). The motor map (a robot's hardware/<robot>/motors.yaml) says how many
// motors, which protocol, ids, ranges and limits; nothing here is fixed to one robot.
//
// Units: the controller works in actuator units (NuFingers: tendon metres); motor rad = direction *
// actuator / actuator_per_motor_rad + zero_offset. Joint angles come from the sensor board (the
// board's joint i is motor i's joint); motor angles from the motors' replies. The motors run a stiff
// position loop (kp, kd from the motor map); the series springs are the passive stiffness.
#pragma once

#include <array>
#include <atomic>
#include <cstdint>

#include <memory>
#include <string>
#include <vector>

#include "scape/can/can_transport.hpp"
#include "scape/can/motor_protocol.hpp"
#include "scape/can/sensor_board_protocol.hpp"
#include "scape/control_backend.hpp"
#include "scape/control_loop.hpp"
#include "scape/realtime_loop.hpp"
#include "scape/stiffness_controller.hpp"

namespace scape::can {

// At most this many motors on one backend (the controller's kMaxDof).
constexpr int kMaxMotors = kMaxDof;

struct CanMotorConfig {
  uint32_t can_id = 1;
  std::string protocol = "mit";        // make_motor_protocol() name
  MotorRanges ranges{};
  bool extended_reply = true;          // MIT: 8-byte reply (ignored by other protocols)
  // The robot's values come from its motor map (scape.can.motor_config.backend_config); the
  // defaults are a direct drive with no position loop (kp = kd = 0), not any robot's.
  int direction = 1;
  double zero_offset = 0.0;            // motor rad at actuator 0
  double tendon_per_motor_rad = 1.0;   // actuator units per motor rad (NuFingers: pulley radius Rm, m/rad)
  double motor_min = -1.0, motor_max = 1.0;  // calibrated motor range (rad)
  double joint_min = -1.0, joint_max = 1.0;  // joint limits of the matching joint (rad)
  double kp = 0.0, kd = 0.0;           // gains of the drive's position loop (N m/rad, N m s/rad)
  double velocity_limit = 1.0;         // rad/s
};

struct CanBackendConfig {
  std::vector<CanMotorConfig> motors{};  // one per actuator, in actuator order; 1..kMaxMotors
  uint32_t host_id = 0x000;
  uint32_t joints_id = 0x010;
  uint32_t object_id = 0x011;
  int reply_timeout_cycles = 5;
  int sensor_timeout_cycles = 5;
  int startup_timeout_cycles = 500;
  int exit_repeats = 3;                // disable frames per motor on a fault (cycles)
  double joint_limit_margin = 0.1;     // rad beyond the joint limits that trips a fault
};

enum class BackendState : int { kIdle = 0, kStarting = 1, kRunning = 2, kFaulted = 3, kStopped = 4 };

enum class CanFault : int {
  kNone = 0,
  kReplyTimeout = 1,     // a motor did not answer for reply_timeout_cycles
  kSensorTimeout = 2,    // no joint frame for sensor_timeout_cycles
  kMotorError = 3,       // a motor reported an error code
  kStartupTimeout = 4,   // a motor or the sensor board did not answer during start-up
  kOutOfRange = 5,       // start-up: a motor or joint outside its calibrated range
  kJointLimit = 6,       // a joint beyond its limit + margin while running
  kVelocityLimit = 7,    // a motor faster than its velocity limit
  kSendFailed = 8,       // commands could not be queued for reply_timeout_cycles cycles
  kBusError = 9,         // bus-off or controller error reported by the driver
  kControllerFault = 10, // the stiffness controller latched a fault
  kSensorFault = 11,     // the sensor board flags an encoder fault
};
const char* to_string(CanFault fault) noexcept;
const char* to_string(BackendState state) noexcept;

struct MotorState {
  double position = 0, velocity = 0, torque = 0, temperature = 0;
  uint32_t error = 0;
  bool seen = false;
  int64_t last_reply_cycle = -1;
  int64_t tx_time_ns = 0;       // last command (CLOCK_REALTIME)
  bool awaiting_reply = false;  // a command is unanswered (motors that answer each frame only)
  double latency_last_us = 0, latency_max_us = 0, latency_sum_us = 0;
  uint64_t replies = 0, replies_lost = 0;
};

class CanBackend : public ControlBackend {
 public:
  // Throws std::invalid_argument (one line) for no motors, more than kMaxMotors or than the sensor
  // board has joints, or an unknown protocol name.
  CanBackend(CanTransport& transport, const CanBackendConfig& config);

  // The ids this backend must receive: every motor's reply ids, then the sensor board's.
  static std::vector<uint32_t> receive_ids(const CanBackendConfig& config);

  // Start-up: each protocol's start-up frames (MIT: enter motor mode), then start-up polls where the
  // protocol has them (MIT: zero-gain commands, no torque) until every motor has reported and is
  // inside its calibrated range (and the joints inside their limits); then each protocol's engage
  // frames (ODrive: gains, closed loop at the present position) and control.
  void begin_startup(int64_t cycle) noexcept;
  // Drains the bus and runs the per-cycle checks; call once per cycle before read()/write().
  void poll(int64_t cycle) noexcept;
  bool read(JointSample& sample) noexcept override;
  // actuator_cmd: one entry per motor (NuFingers: tendon displacements, m); any other size is refused.
  bool write(const DofVec& actuator_cmd) noexcept override;
  // Orderly stop: the disable frames to every motor.
  void shutdown() noexcept;
  // Fault: the disable frames to every motor now and for exit_repeats - 1 more cycles (see poll()).
  void trip(CanFault fault, int motor, int detail = 0) noexcept;

  BackendState state() const noexcept { return state_; }
  CanFault fault() const noexcept { return fault_; }
  int fault_motor() const noexcept { return fault_motor_; }
  int fault_detail() const noexcept { return fault_detail_; }
  const CanBackendConfig& config() const noexcept { return config_; }
  int motor_count() const noexcept { return n_; }
  const MotorProtocol& protocol(int i) const noexcept { return *protocols_[i]; }
  const std::array<MotorState, kMaxMotors>& motors() const noexcept { return motors_; }
  const SensorJoints& joints() const noexcept { return joints_; }
  const SensorObject& object() const noexcept { return object_; }
  const DofVec& motor_command() const noexcept { return motor_cmd_; }
  const DofVec& actuator_position() const noexcept { return actuator_pos_; }
  double tendon_from_motor(int i, double motor_rad) const noexcept;
  double motor_from_tendon(int i, double tendon_m) const noexcept;

  uint64_t sensor_frames_lost() const noexcept { return sensor_lost_; }
  uint64_t object_frames_lost() const noexcept { return object_lost_; }
  uint64_t invalid_frames() const noexcept { return invalid_frames_; }
  uint64_t error_frames() const noexcept { return error_frames_; }
  uint64_t commands_clamped() const noexcept { return clamped_; }
  uint64_t send_failures() const noexcept { return send_failures_; }
  // Reply latency histogram: command sent -> reply received, bins of 10 us (last bin: above).
  static constexpr int kLatencyBins = 500;
  const std::atomic<uint64_t>* latency_histogram() const noexcept { return latency_hist_; }

 private:
  void handle(const CanFrame& frame) noexcept;
  int motor_index(uint32_t id) const noexcept;
  bool handle_reply(const CanFrame& frame) noexcept;
  void disable_all() noexcept;
  void send_all(const CanFrame* frames, int n) noexcept;

  CanTransport& transport_;
  CanBackendConfig config_;
  int n_ = 0;
  std::vector<std::unique_ptr<MotorProtocol>> protocols_;  // one per motor
  BackendState state_ = BackendState::kIdle;
  CanFault fault_ = CanFault::kNone;
  int fault_motor_ = -1, fault_detail_ = 0;
  int exit_left_ = 0;
  int64_t cycle_ = 0, startup_cycle_ = 0;
  std::array<MotorState, kMaxMotors> motors_{};
  SensorJoints joints_{};
  SensorObject object_{};
  bool joints_seen_ = false, object_seen_ = false;
  int64_t joints_cycle_ = -1;
  uint64_t sensor_lost_ = 0, object_lost_ = 0, invalid_frames_ = 0, error_frames_ = 0;
  uint64_t clamped_ = 0, send_failures_ = 0;
  int consecutive_send_failures_ = 0;
  DofVec motor_cmd_, actuator_pos_;  // size n_
  std::atomic<uint64_t> latency_hist_[kLatencyBins];
  CanFrame rx_[64];
};

// The set-point the policy sends: task pose x_d (n entries; 0: the controller's task size), stiffness,
// stiffness limit.
struct Setpoint {
  int n = 0;
  double x_d[kMaxDof] = {};
  double k = 1.0;
  double k_lim = 1.0;
};

// What Python sees of the hardware loop, published once per cycle. Per-motor arrays hold `motors`
// entries, task arrays `task_size`.
struct CanTelemetry {
  int64_t time_ns = 0;
  uint64_t cycle = 0;
  int motors = 0, task_size = 0;
  int state = 0, fault = 0, fault_motor = -1, fault_detail = 0;
  double q[kMaxMotors] = {}, motor_position[kMaxMotors] = {}, motor_velocity[kMaxMotors] = {};
  double motor_torque[kMaxMotors] = {}, motor_temperature[kMaxMotors] = {};
  int64_t motor_error[kMaxMotors] = {};
  double actuator_position[kMaxMotors] = {}, actuator_command[kMaxMotors] = {}, motor_command[kMaxMotors] = {};
  double x[kMaxDof] = {}, x_d[kMaxDof] = {}, force[kMaxDof] = {};
  double k = 0, k_lim = 0;
  double object_angle = 0, object_force = 0;
  bool watchdog = false;
  double setpoint_age_s = 0;
  uint64_t setpoints = 0, replies_lost = 0, sensor_frames_lost = 0, invalid_frames = 0;
  uint64_t error_frames = 0, commands_clamped = 0, send_failures = 0, rx_dropped = 0;
  double latency_last_us[kMaxMotors] = {}, latency_max_us[kMaxMotors] = {}, latency_mean_us[kMaxMotors] = {};
};

struct CanTaskOptions {
  double dt = 0.002;                 // control period (s), = 1 / rate
  double setpoint_timeout_s = 0.5;   // watchdog
  double safe_k = 0.04;              // stiffness the watchdog falls back to (units of k_max)
};

// One cycle of the hardware loop, run by RealtimeLoop (or stepped by hand in tests).
class CanControlTask : public CycleTask {
 public:
  CanControlTask(CanBackend& backend, StiffnessController& controller, CanTaskOptions options);

  bool cycle(int64_t now_ns, uint64_t cycle) noexcept override;
  void finish(int64_t now_ns) noexcept override;

  // From any one thread (Python): a new set-point; lock-free.
  void set_setpoint(const Setpoint& s) noexcept { setpoint_.store(s); }
  CanTelemetry telemetry() const noexcept { return telemetry_.load(); }
  uint64_t telemetry_version() const noexcept { return telemetry_.version(); }
  CanBackend& backend() noexcept { return backend_; }

 private:
  void publish(int64_t now_ns, uint64_t cycle) noexcept;

  CanBackend& backend_;
  StiffnessController& controller_;
  ControlCycle control_;
  CanTaskOptions options_;
  Seqlock<Setpoint> setpoint_;
  Seqlock<CanTelemetry> telemetry_;
  uint64_t setpoint_version_ = 0;
  int64_t setpoint_time_ns_ = 0;
  int64_t start_ns_ = 0;
  bool watchdog_ = false;
  bool started_ = false, running_ = false;
  uint64_t setpoints_ = 0;
};

}  // namespace scape::can
