#include "scape/control_loop.hpp"

namespace scape {

ControlCycle::ControlCycle(ControlBackend& backend, StiffnessController& controller) noexcept
    : backend_(backend), controller_(controller), command_(DofVec::Zero(controller.size())) {}

bool ControlCycle::run() noexcept {
  ++stats_.cycles;
  bool ok = true;
  if (backend_.read(sample_)) {
    if (!controller_.update(sample_.q, sample_.actuator_pos, command_)) {
      ++stats_.controller_failures;
      ok = false;
    }
  } else {
    ++stats_.read_failures;
    ok = false;
  }
  if (!backend_.write(command_)) {
    ++stats_.write_failures;
    ok = false;
  }
  return ok;
}

ControlLoop::ControlLoop(SteppedBackend& backend, StiffnessController& controller) noexcept
    : backend_(backend), cycle_(backend, controller) {}

int ControlLoop::run(int n_cycles) noexcept {
  int good = 0;
  for (int i = 0; i < n_cycles; ++i) {
    const bool cycle_ok = cycle_.run();
    if (!backend_.advance()) {
      ++cycle_.mutable_stats().advance_failures;
      break;
    }
    if (cycle_ok) ++good;
  }
  return good;
}

}  // namespace scape
