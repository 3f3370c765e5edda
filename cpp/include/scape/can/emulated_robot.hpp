// The robot stand-in: a robot in software on a CAN bus (NuFingers in this repository; its names and
// ids come from the caller). One MotorModel per motor (rotor PD, torque limit, Coulomb friction,
// backlash, encoder quantisation), each speaking the protocol its motor map names (motor_protocol.hpp),
// drives the MuJoCo model through the series springs (the model's position actuators, ctrl = pulley
// angle), and the sensor board reports the joint encoders and the object (angle, force) on its own
// clock. Motors of a protocol that answers frames (MIT) reply to each frame; the others (ODrive)
// report cyclically with the sensor board's joint frame, a status frame every kStatusDivider-th.
// Replies leave after a settable latency; faults can be injected (drop, delay, corrupt, error code,
// silence, sensor silence). It is the one stand-in used by the C++ tests, the benchmark,
// `scape-emulate`, the HIL suite and the transfer evaluation.
//
// Clocks: the physics advances a simulated clock in fixed steps of the model's timestep. Two ways
// to run it:
//  - advance(seconds): on the caller's thread, no waiting (lock-step with a loop on a synthetic
//    clock: any speed, deterministic). Frame times (latency, faults) are simulated time.
//  - start()/stop(): its own thread, the physics paced to real time (slower where the machine cannot
//    keep up: the simulated clock then slows down instead of skipping physics); the bus is served
//    between physics steps. Frame times are wall-clock time since start().
// The sensor board sends one joint frame per sensor period of simulated time either way.
//
// Contract: construction checks names and settings and throws std::invalid_argument; reset(),
// set_faults() and set_effects() must not be called while the thread runs (std::logic_error).
// advance() and the thread's cycle do not allocate or lock. status() is lock-free from any thread.
#pragma once

#include <array>
#include <atomic>
#include <cstdint>
#include <memory>
#include <random>
#include <string>
#include <thread>
#include <vector>

#include <mujoco/mujoco.h>

#include "scape/can/can_backend.hpp"
#include "scape/can/can_transport.hpp"
#include "scape/can/motor_model.hpp"
#include "scape/can/motor_protocol.hpp"
#include "scape/realtime_loop.hpp"

namespace scape::can {

enum class RobotFaultKind : int { kDrop = 0, kDelay, kCorrupt, kError, kSilence, kSensorSilence };

// One injected fault: kind, motor (-1: all), value (delay s / error code), window (s after the first
// enable frame since the last reset; from the reset itself where a motor reports cyclically).
struct RobotFault {
  RobotFaultKind kind = RobotFaultKind::kDrop;
  int motor = -1;
  double value = 0.0;
  double start = 0.0;
  double duration = 1e300;
};

// What the training model lacks; every field settable per episode.
struct RobotEffects {
  MotorDynamics motor{};         // the same for every motor
  double latency = 0.0;          // s from command to reply
  double joint_noise = 0.0;      // rad, standard deviation of the reported joint angles
  double object_noise = 0.0;     // rad, standard deviation of the reported object angle
};

// One motor of the stand-in: its bus side (id, protocol, ranges) and the model's joint and actuator
// (the position actuator that is its series spring).
struct EmulatedMotorConfig {
  uint32_t id = 1;
  std::string protocol = "mit";
  MotorRanges ranges{};
  bool extended_reply = true;
  std::string joint;     // the MuJoCo joint whose angle the sensor board reports for this motor
  std::string actuator;  // the MuJoCo position actuator driven by this motor
};

struct EmulatedRobotConfig {
  std::vector<EmulatedMotorConfig> motors{};  // in actuator order, 1..kMaxMotors (<= the board's joints)
  uint32_t host_id = 0x000, joints_id = 0x010, object_id = 0x011;
  double sensor_rate_hz = 500.0;  // joint frames per second of simulated time
  int object_divider = 5;         // one object frame per this many joint frames
  double force_filter_tau = 0.05; // s, ground-truth force filter (as the environment's)
  double max_lag = 0.02;          // s the thread's physics may fall behind before its clock slows
  double poll_interval = 50e-6;   // s between the thread's bus polls while it waits for a physics step
  uint64_t seed = 0;              // sensor noise
  std::string object_joint;       // the object's hinge (the board's object angle)
  std::string touch_sensor;       // the touch sensor (the board's object force)
};

struct RobotCounters {
  uint64_t commands = 0, replies = 0, dropped = 0, specials = 0, exits = 0, sensor_frames = 0;
  uint64_t send_failures = 0, pending_overflow = 0;
};

// A snapshot for Python and tests, published after every physics step.
struct RobotStatus {
  double sim_time = 0.0;        // s of simulated time since reset()
  double fault_time = -1.0;     // s since the first enter-motor-mode (-1: not yet)
  double lag_dropped = 0.0;     // s of real time the thread's physics gave up catching up on
  int motors = 0;
  double q[kMaxMotors] = {};    // true joint angles
  double phi = 0.0;             // true object angle
  double force = 0.0;           // ground-truth touch force, raw
  double force_filtered = 0.0, force_peak = 0.0;
  double motor_position[kMaxMotors] = {}, motor_torque[kMaxMotors] = {};
  bool enabled[kMaxMotors] = {};
  bool diverged = false;        // MuJoCo reported instability; the physics stops
  RobotCounters counts{};
};

class EmulatedRobot {
 public:
  static constexpr int kMaxFaults = 16;
  static constexpr int kMaxPending = 256;
  static constexpr int kStatusDivider = 10;  // cyclic reporters: a status frame every 10th report

  // model/data: the robot's model, owned by the caller, outliving the robot. The transport receives
  // the motors' listen ids (listen_ids(config); the caller filters it).
  EmulatedRobot(std::unique_ptr<CanTransport> transport, const mjModel* model, mjData* data,
                const EmulatedRobotConfig& config, const RobotEffects& effects = {});
  ~EmulatedRobot();
  EmulatedRobot(const EmulatedRobot&) = delete;
  EmulatedRobot& operator=(const EmulatedRobot&) = delete;

  // Back to the start of a run from the caller's mjData: motors at the pulley angles in data->ctrl,
  // out of motor mode, fault clock stopped, counters and ground-truth filter zero, queue empty.
  void reset();
  void set_faults(const RobotFault* faults, int n);  // replaces them; n <= kMaxFaults
  void set_effects(const RobotEffects& effects);

  // Serves the bus and steps the physics until `seconds` more of simulated time have passed.
  // Returns false when the physics diverged.
  bool advance(double seconds) noexcept;

  void start();  // own thread, paced to real time
  void stop();   // joins
  bool running() const noexcept { return thread_.joinable(); }

  // The ids the motors listen on (the transport's receive filter).
  static std::vector<uint32_t> listen_ids(const EmulatedRobotConfig& config);

  RobotStatus status() const noexcept { return status_.load(); }
  const RobotEffects& effects() const noexcept { return effects_; }
  const EmulatedRobotConfig& config() const noexcept { return config_; }
  const CanTransport& transport() const noexcept { return *transport_; }

 private:
  struct Pending {
    int64_t due_ns;
    CanFrame frame;
  };
  int64_t now_ns() const noexcept;
  bool fault_active(RobotFaultKind kind, int motor, double* value = nullptr) const noexcept;
  void serve_bus() noexcept;
  void handle(const CanFrame& frame) noexcept;
  void reply(int motor, bool status) noexcept;
  void send(const CanFrame& frame) noexcept;
  void deliver_due() noexcept;
  bool step_physics() noexcept;
  void sensor_frames() noexcept;
  void cyclic_reports() noexcept;
  void publish() noexcept;
  void run_thread() noexcept;

  std::unique_ptr<CanTransport> transport_;
  const mjModel* model_;
  mjData* data_;
  EmulatedRobotConfig config_;
  RobotEffects effects_;
  int n_ = 0;
  std::vector<std::unique_ptr<MotorProtocol>> protocols_;
  std::array<MotorModel, kMaxMotors> motors_{};
  std::array<MotorDrive, kMaxMotors> drives_{};
  std::array<int, kMaxMotors> qpos_{}, actuator_{};
  int object_qpos_ = 0, touch_adr_ = 0;
  RobotFault faults_[kMaxFaults];
  int n_faults_ = 0;
  Pending pending_[kMaxPending];
  int n_pending_ = 0;
  CanFrame rx_[64];
  std::mt19937_64 rng_;
  std::normal_distribution<double> normal_{0.0, 1.0};
  double sim_time_ = 0.0, next_sensor_ = 0.0, sensor_period_ = 0.002;
  double force_filtered_ = 0.0, force_peak_ = 0.0, lag_dropped_ = 0.0, force_alpha_ = 0.0;
  int64_t enable_ns_ = -1;  // first enter-motor-mode (robot clock)
  int64_t next_report_ns_ = 0;  // next cyclic report (robot clock)
  int64_t wall_start_ns_ = 0;
  bool threaded_ = false, diverged_ = false, cyclic_ = false;
  uint8_t joints_counter_ = 0, object_counter_ = 0;
  uint64_t sensor_cycles_ = 0, report_cycles_ = 0;
  RobotCounters counts_{};
  Seqlock<RobotStatus> status_;
  std::atomic<bool> stop_{false};
  std::thread thread_;
};

// Lock-step: n cycles of `task` on a synthetic clock (period_s per cycle), the robot advanced by one
// period after each. cycle and clock_ns carry the synthetic clock across calls. Returns the cycles
// run (fewer when the task ended or the physics diverged). No allocation, no waiting.
int run_lockstep(CycleTask& task, EmulatedRobot& robot, double period_s, uint64_t& cycle, int64_t& clock_ns,
                 int n) noexcept;

}  // namespace scape::can
