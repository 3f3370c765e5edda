// The motor-protocol seam: how one motor driver speaks on the bus. The backend (host side) and the
// robot stand-in (motor side) talk to every motor through this interface only; the protocol is
// chosen by name in the motor map (`models.<model>.protocol`) and made by make_motor_protocol().
//
// Implementations: "mit" (mit_protocol.hpp: Ben Katz / T-Motor AK / CubeMars MIT mode) and
// "odrive_cansimple" (odrive_protocol.hpp: ODrive's CANSimple). docs/hardware.md says how to add one.
//
// Units at the seam are those of the loop: rad, rad/s, N m, N m/rad, N m s/rad, whatever the wire
// carries (ODrive: turns). A command asks for the drive's position loop
//   tau = kp (position - p_m) + kd (velocity - v_m) + torque.
//
// Contract: every method is const, noexcept, allocation-free and stateless (pure functions of the
// protocol's ranges and the arguments): the real-time loop calls them every cycle. Frame buffers are
// arrays of at least kMaxFrames.
#pragma once

#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "scape/can/can_frame.hpp"

namespace scape::can {

struct Range {
  double min = 0.0;
  double max = 0.0;
};

// Ranges of one motor model: what the wire can carry and the drive accepts (e.g. AK80-9 in MIT mode:
// P +-12.5 rad, V +-50 rad/s, T +-18 N m, kp 0..500, kd 0..5). Values beyond them are clamped.
struct MotorRanges {
  Range position{-12.5, 12.5};
  Range velocity{-50.0, 50.0};
  Range torque{-18.0, 18.0};
  Range kp{0.0, 500.0};
  Range kd{0.0, 5.0};
};

// A position-loop command (see the top of the file).
struct MotorCommand {
  double position = 0.0;  // rad
  double velocity = 0.0;  // rad/s, feed-forward
  double kp = 0.0;        // N m / rad
  double kd = 0.0;        // N m s / rad
  double torque = 0.0;    // N m, feed-forward
};

// What a motor reports. `state`: the frame carries position and velocity (false for an ODrive
// heartbeat); `status`: it carries the error (false for ODrive's encoder estimates).
struct MotorReply {
  uint32_t motor_id = 0;
  double position = 0.0;     // rad
  double velocity = 0.0;     // rad/s
  double torque = 0.0;       // N m (0 where the protocol does not report it)
  double temperature = 0.0;  // degC (0 where the protocol does not report it)
  uint32_t error = 0;        // protocol's error code or flags; 0 = no error
  bool state = true;
  bool status = true;
  bool enabled = false;      // the drive applies its loop (reported by status frames)
};

// What a frame means to the motor it is addressed to (the stand-in and audits).
enum class MotorFrameKind : int {
  kNone = 0,     // not addressed to this motor, or not understood
  kCommand = 1,  // a position-loop command (MotorDrive::command updated)
  kEnable = 2,   // the drive starts applying its loop (MIT enter motor mode, ODrive closed loop)
  kDisable = 3,  // the drive stops applying torque
  kZero = 4,     // set the present position as zero
  kSetting = 5,  // a gain or other setting (MotorDrive updated; no motion by itself)
};

// The motor side's view of one drive, updated by MotorProtocol::handle_frame.
struct MotorDrive {
  MotorCommand command{};  // what the drive's loop applies while enabled
  bool enabled = false;
  double setting[2] = {0.0, 0.0};  // protocol-private registers (ODrive: pos_gain, vel_gain)
};

class MotorProtocol {
 public:
  static constexpr int kMaxFrames = 4;

  explicit MotorProtocol(const MotorRanges& ranges) : ranges_(ranges) {}
  virtual ~MotorProtocol() = default;

  virtual const char* name() const noexcept = 0;
  const MotorRanges& ranges() const noexcept { return ranges_; }

  // ---- host side ----
  // The CAN ids the host must receive for this motor (replies go to host_id or to ids of its own).
  virtual int receive_ids(uint32_t motor_id, uint32_t host_id, uint32_t* out) const noexcept = 0;
  // Start-up, before any state is known: frames that make the motor report without applying torque
  // (MIT: enter motor mode, then zero-gain polls; ODrive: none, an idle axis reports cyclically).
  virtual int startup_frames(uint32_t motor_id, CanFrame* out) const noexcept = 0;
  // One start-up poll (no torque); false when the protocol needs none.
  virtual bool poll_frame(uint32_t motor_id, CanFrame& out) const noexcept = 0;
  // Control begins: the drive shall hold `hold` (position and the gains). MIT: none (the first
  // command carries everything); ODrive: gains and closed-loop control.
  virtual int engage_frames(uint32_t motor_id, const MotorCommand& hold, CanFrame* out) const noexcept = 0;
  // One command of the loop, clamped into the ranges; never a frame of another meaning.
  virtual void command_frame(uint32_t motor_id, const MotorCommand& command, CanFrame& out) const noexcept = 0;
  // Stop applying torque (a fault, the orderly stop).
  virtual int disable_frames(uint32_t motor_id, CanFrame* out) const noexcept = 0;
  // A frame of some motor of this protocol to the host: true and `reply` filled (motor_id included).
  virtual bool decode_reply(const CanFrame& frame, uint32_t host_id, MotorReply& reply) const noexcept = 0;

  // ---- motor side (the robot stand-in) ----
  // The CAN ids the motor listens on.
  virtual int listen_ids(uint32_t motor_id, uint32_t* out) const noexcept = 0;
  // Applies a received frame to the drive; kNone when it is not for this motor or not understood.
  virtual MotorFrameKind handle_frame(const CanFrame& frame, uint32_t motor_id, MotorDrive& drive) const noexcept = 0;
  // True when the motor answers every frame it handles (MIT); false when it reports cyclically (ODrive).
  virtual bool answers_frames() const noexcept = 0;
  // The frames of one report. `status` asks for the status frame as well where the protocol has one
  // (ODrive heartbeat); protocols whose state frame carries the error ignore it.
  virtual int report_frames(uint32_t host_id, const MotorReply& reply, bool status, CanFrame* out) const noexcept = 0;

 private:
  MotorRanges ranges_;
};

// The protocol named `name` ("mit", "odrive_cansimple") over `ranges`; `extended_reply` selects MIT's
// 8-byte reply (ignored by protocols without that choice). Throws std::invalid_argument naming the
// known protocols for any other name.
std::unique_ptr<MotorProtocol> make_motor_protocol(const std::string& name, const MotorRanges& ranges,
                                                   bool extended_reply = true);
// The names make_motor_protocol knows.
std::vector<std::string> motor_protocol_names();

}  // namespace scape::can
