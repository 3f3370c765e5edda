// The boundary between the control loop and a robot: a backend reads joint samples and writes
// actuator commands. Two implementations: MujocoBackend (simulation, mujoco_backend.hpp) and the CAN
// backend (hardware). Sizes, units and orders are the task's (types.hpp); NuFingers: 4 joints.
#pragma once

#include "scape/types.hpp"

namespace scape {

// One measurement of the robot, taken at the start of a control cycle.
struct JointSample {
  DofVec q = Vec4::Zero();             // joint positions, size n (NuFingers [L1, L2, R1, R2], rad)
  DofVec actuator_pos = Vec4::Zero();  // actuator positions, size n (NuFingers tendons, m)
  double time = 0.0;                 // backend clock (s)
};

// Everything the loop needs from a robot. Implementations must not allocate, lock or throw in
// read() and write(): both run once per control cycle (500-1000 Hz).
class ControlBackend {
 public:
  virtual ~ControlBackend() = default;
  // Fills sample; returns false when no valid sample is available (the loop then holds its command).
  virtual bool read(JointSample& sample) noexcept = 0;
  // Sends actuator targets (size n; NuFingers tendon displacement, m); returns false when they could
  // not be applied (e.g. a wrong size).
  virtual bool write(const DofVec& actuator_cmd) noexcept = 0;
};

// A backend whose time the loop advances itself (simulation): after each cycle the loop calls
// advance(), which moves the backend on by one control period. Hardware backends are not stepped;
// their time is the wall clock of the real-time thread.
class SteppedBackend : public ControlBackend {
 public:
  // Returns false when the backend could not advance (e.g. the physics diverged).
  virtual bool advance() noexcept = 0;
};

}  // namespace scape
