#include <stdexcept>
#include <vector>

#include "scape/can/emulated_robot.hpp"
#include "scape/can/hardware_loop.hpp"

namespace scape::can {

HardwareLoop::HardwareLoop(const std::string& interface, const CanBackendConfig& backend,
                           const ControllerConfig& controller, const HardwareLoopOptions& options)
    : config_(backend), options_(options) {
  transport_ = std::make_unique<SocketCanTransport>(interface, CanBackend::receive_ids(config_));
  build(controller);
}

HardwareLoop::HardwareLoop(const std::shared_ptr<LoopbackBus>& bus, const CanBackendConfig& backend,
                           const ControllerConfig& controller, const HardwareLoopOptions& options)
    : config_(backend), options_(options) {
  if (!bus) throw std::invalid_argument("HardwareLoop: no loopback bus");
  transport_ = bus->endpoint(CanBackend::receive_ids(config_));
  build(controller);
}

void HardwareLoop::build(const ControllerConfig& controller) {
  if (!(options_.rate_hz > 0.0)) throw std::invalid_argument("HardwareLoop: rate_hz must be > 0");
  backend_ = std::make_unique<CanBackend>(*transport_, config_);
  ControllerConfig cc = controller;
  cc.dt = 1.0 / options_.rate_hz;
  controller_ = std::make_unique<StiffnessController>(cc);
  task_ = std::make_unique<CanControlTask>(
      *backend_, *controller_, CanTaskOptions{1.0 / options_.rate_hz, options_.setpoint_timeout_s, options_.safe_k});
  RealtimeOptions opt;
  opt.rate_hz = options_.rate_hz;
  opt.realtime = options_.realtime;
  loop_ = std::make_unique<RealtimeLoop>(*task_, opt);
}

HardwareLoop::~HardwareLoop() { stop(); }

void HardwareLoop::start() {
  if (step_cycle_ > 0) throw std::logic_error("HardwareLoop: already stepped on the synthetic clock");
  started_ = true;
  loop_->start();
}

void HardwareLoop::stop() {
  loop_->request_stop();
  loop_->join();
}

int HardwareLoop::step_with(EmulatedRobot& robot, int n) noexcept {
  if (started_ || n <= 0) return 0;
  return run_lockstep(*task_, robot, period_s(), step_cycle_, step_clock_ns_, n);
}

void HardwareLoop::finish_steps() noexcept {
  if (!started_) task_->finish(step_clock_ns_);
}

}  // namespace scape::can
