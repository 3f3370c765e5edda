// One control loop for simulation and hardware.
//
// ControlCycle is a single cycle: read a joint sample -> StiffnessController::update -> write the
// actuator command. It is the unit both loops share: ControlLoop runs it synchronously against a
// SteppedBackend (MuJoCo: read -> update -> write -> mj_step, n times), and the real-time thread of
// the hardware loop runs the same ControlCycle at its own clock. Nothing here allocates, locks or
// throws per cycle.
#pragma once

#include <cstdint>

#include "scape/control_backend.hpp"
#include "scape/stiffness_controller.hpp"

namespace scape {

// Counters since construction or the last reset_stats().
struct CycleStats {
  std::uint64_t cycles = 0;               // cycles run
  std::uint64_t read_failures = 0;        // backend.read() returned false (command held)
  std::uint64_t controller_failures = 0;  // controller.update() returned false (faulted)
  std::uint64_t write_failures = 0;       // backend.write() returned false
  std::uint64_t advance_failures = 0;     // SteppedBackend::advance() returned false (ControlLoop)
};

class ControlCycle {
 public:
  // Both references must outlive the cycle.
  ControlCycle(ControlBackend& backend, StiffnessController& controller) noexcept;

  // Runs one cycle and returns true when read, update and write all succeeded. When read fails the
  // last command is written again; when the controller is faulted it writes its last good command.
  bool run() noexcept;

  const JointSample& sample() const noexcept { return sample_; }   // last sample read
  const DofVec& command() const noexcept { return command_; }      // last command written
  const CycleStats& stats() const noexcept { return stats_; }
  CycleStats& mutable_stats() noexcept { return stats_; }
  void reset_stats() noexcept { stats_ = CycleStats{}; }
  // Sets the command held when no sample could be read before the first good cycle.
  void set_held_command(const DofVec& command) noexcept { command_ = command; }

  ControlBackend& backend() noexcept { return backend_; }
  StiffnessController& controller() noexcept { return controller_; }

 private:
  ControlBackend& backend_;
  StiffnessController& controller_;
  JointSample sample_;
  DofVec command_;  // sized by the controller
  CycleStats stats_;
};

// Synchronous loop for stepped backends (simulation): cycle, then advance, n times.
class ControlLoop {
 public:
  ControlLoop(SteppedBackend& backend, StiffnessController& controller) noexcept;

  // Runs n_cycles cycles; returns how many of them were fully successful (cycle and advance).
  // Stops early only when the backend cannot advance.
  int run(int n_cycles) noexcept;

  ControlCycle& cycle() noexcept { return cycle_; }
  const ControlCycle& cycle() const noexcept { return cycle_; }

 private:
  SteppedBackend& backend_;
  ControlCycle cycle_;
};

}  // namespace scape
