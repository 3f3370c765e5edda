// The boundary between the control loop and a robot: a backend reads joint samples and writes
// actuator commands. Two implementations: MujocoBackend (simulation, mujoco_backend.hpp) and the CAN
// backend (hardware). Units and orders as in types.hpp.
#pragma once

#include "scape/types.hpp"

namespace scape {

// One measurement of the robot, taken at the start of a control cycle.
struct JointSample {
  Vec4 q = Vec4::Zero();             // joint angles [L1, L2, R1, R2] (rad)
  Vec4 actuator_pos = Vec4::Zero();  // actuator (tendon) positions [T1_L, T2_L, T1_R, T2_R] (m)
  double time = 0.0;                 // backend clock (s)
};

// Everything the loop needs from a robot. Implementations must not allocate, lock or throw in
// read() and write(): both run once per control cycle (500-1000 Hz).
class ControlBackend {
 public:
  virtual ~ControlBackend() = default;
  // Fills sample; returns false when no valid sample is available (the loop then holds its command).
  virtual bool read(JointSample& sample) noexcept = 0;
  // Sends actuator targets (tendon displacement, m); returns false when they could not be applied.
  virtual bool write(const Vec4& actuator_cmd) noexcept = 0;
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
