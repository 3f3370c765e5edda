// The hardware loop as one object: a CAN transport (SocketCAN, or an endpoint of an in-process
// loopback bus), the CanBackend (four MIT motors + the sensor board), the StiffnessController and
// the CanControlTask, run either by the real-time thread (start/stop, RealtimeLoop) or cycle by
// cycle on a synthetic clock (step(): no waiting, faster than real time against a stand-in robot
// stepped in lock-step, see emulated_robot.hpp). What scape-deploy, the benchmark and the transfer
// evaluation run.
//
// Contract: constructors throw std::invalid_argument (bad rate) or std::runtime_error (no such
// interface); step() refuses (returns 0) while the real-time thread has been started.
// set_setpoint() and telemetry() are lock-free from one other thread.
#pragma once

#include <memory>
#include <string>

#include "scape/can/can_backend.hpp"
#include "scape/can/can_transport.hpp"
#include "scape/controller_config.hpp"
#include "scape/realtime_loop.hpp"
#include "scape/stiffness_controller.hpp"

namespace scape::can {

class EmulatedRobot;

struct HardwareLoopOptions {
  double rate_hz = 500.0;
  bool realtime = true;             // ask for SCHED_FIFO + mlockall on the thread
  double setpoint_timeout_s = 0.5;  // watchdog
  double safe_k = 0.04;             // stiffness the watchdog falls back to (units of k_max)
};

class HardwareLoop {
 public:
  // On a SocketCAN interface (can0, vcan0).
  HardwareLoop(const std::string& interface, const CanBackendConfig& backend, const ControllerConfig& controller,
               const HardwareLoopOptions& options);
  // On an endpoint of an in-process loopback bus.
  HardwareLoop(const std::shared_ptr<LoopbackBus>& bus, const CanBackendConfig& backend,
               const ControllerConfig& controller, const HardwareLoopOptions& options);
  ~HardwareLoop();  // stops the thread (exit motor mode on every motor)

  void start();  // the real-time thread: enter motor mode, start-up check, control
  void stop();
  // n cycles on the synthetic clock, each followed by one period of `robot` (lock-step); returns
  // the cycles run.
  int step_with(EmulatedRobot& robot, int n) noexcept;
  // Orderly end of a lock-step run: exit motor mode on every motor.
  void finish_steps() noexcept;

  void set_setpoint(const Setpoint& s) noexcept { task_->set_setpoint(s); }
  CanTelemetry telemetry() const noexcept { return task_->telemetry(); }
  const LoopStats& loop_stats() const noexcept { return loop_->stats(); }
  const RealtimeLoop& realtime_loop() const noexcept { return *loop_; }
  const TransportStats& transport_stats() const noexcept { return transport_->stats(); }
  const CanBackend& backend() const noexcept { return *backend_; }
  int task_size() const noexcept { return controller_->size(); }  // entries of a set-point's x_d
  double period_s() const noexcept { return 1.0 / options_.rate_hz; }
  bool running() const noexcept { return loop_->running(); }

 private:
  void build(const ControllerConfig& controller);

  CanBackendConfig config_;
  HardwareLoopOptions options_;
  std::unique_ptr<CanTransport> transport_;
  std::unique_ptr<CanBackend> backend_;
  std::unique_ptr<StiffnessController> controller_;
  std::unique_ptr<CanControlTask> task_;
  std::unique_ptr<RealtimeLoop> loop_;
  bool started_ = false;
  uint64_t step_cycle_ = 0;
  int64_t step_clock_ns_ = 0;
};

}  // namespace scape::can
