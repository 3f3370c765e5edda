// MIT-mode motor protocol (the command/reply format of Ben Katz's motor controller firmware, also
// spoken by T-Motor AK and CubeMars actuators). Pure functions: no allocation, no state.
//
// Command, 8 bytes, sent to CAN id = motor id. Big-endian bit fields, each value scaled linearly
// over its model range [min, max] onto an unsigned integer of the given width:
//   bits 63..48  position p   (16 bit)
//   bits 47..36  velocity v   (12 bit)
//   bits 35..24  gain kp      (12 bit)
//   bits 23..12  gain kd      (12 bit)
//   bits 11..0   torque t_ff  (12 bit)
// The motor applies  tau = kp (p - p_m) + kd (v - v_m) + t_ff.
//
// Reply, sent by the motor to the host id:
//   byte 0       motor id
//   bytes 1..2   position (16 bit)
//   byte 3 + hi nibble of byte 4   velocity (12 bit)
//   lo nibble of byte 4 + byte 5   torque (12 bit)
//   byte 6       temperature, degC + 40   (AK replies, 8 bytes; the original firmware sends 6)
//   byte 7       error code (MitError)
//
// Special frames (to the motor id): FF FF FF FF FF FF FF FC enter motor mode, ... FD exit motor
// mode, ... FE set the current position as zero.
#pragma once

#include <cstdint>

#include "scape/can/can_frame.hpp"
#include "scape/can/motor_protocol.hpp"

namespace scape::can {

// MIT mode's ranges and command are the seam's (motor_protocol.hpp).
using MitRanges = MotorRanges;
using MitCommand = MotorCommand;

enum class MitError : uint8_t {
  kNone = 0,
  kOverTemperature = 1,
  kOverCurrent = 2,
  kOverVoltage = 3,
  kUnderVoltage = 4,
  kEncoderFault = 5,
  kPhaseCurrentUnbalance = 6,
};

struct MitReply {
  uint8_t motor_id = 0;
  double position = 0.0;     // rad
  double velocity = 0.0;     // rad/s
  double torque = 0.0;       // N m
  double temperature = 0.0;  // degC (0 when the reply has no temperature byte)
  uint8_t error = 0;         // MitError value (0 when the reply has no error byte)
  bool extended = false;     // true for the 8-byte reply that carries temperature and error
};

enum class MitSpecial : uint8_t { kEnterMotorMode = 0xFC, kExitMotorMode = 0xFD, kSetZero = 0xFE };

constexpr int kPositionBits = 16;
constexpr int kVelocityBits = 12;
constexpr int kGainBits = 12;
constexpr int kTorqueBits = 12;
constexpr double kTemperatureOffset = 40.0;

// Linear map of x, clamped to [lo, hi], to an unsigned integer of `bits` bits (rounded to nearest);
// NaN maps to the value of 0 clamped into the range (so a NaN never becomes an extreme command).
uint32_t scale_to_uint(double x, double lo, double hi, int bits) noexcept;
double uint_to_scale(uint32_t raw, double lo, double hi, int bits) noexcept;

// Writes an 8-byte command frame for motor `motor_id`. Values outside the model ranges are clamped.
// The encoder never produces the bytes of a special frame (it would be taken as a mode change).
void encode_command(uint32_t motor_id, const MitCommand& cmd, const MitRanges& ranges,
                    CanFrame& frame) noexcept;
// Decodes a command frame (used by the emulator and by log audits). False if the length is wrong
// or the frame is a special frame.
bool decode_command(const CanFrame& frame, const MitRanges& ranges, MitCommand& cmd) noexcept;

// Writes a reply frame (emulator side). `extended` selects the 8-byte AK reply.
void encode_reply(uint32_t host_id, const MitReply& reply, const MitRanges& ranges, bool extended,
                  CanFrame& frame) noexcept;
// Decodes a reply frame of 6 or 8 bytes. False on any other length.
bool decode_reply(const CanFrame& frame, const MitRanges& ranges, MitReply& reply) noexcept;

void encode_special(uint32_t motor_id, MitSpecial which, CanFrame& frame) noexcept;
// True (and `which` set) if the frame is one of the three special frames.
bool is_special(const CanFrame& frame, MitSpecial& which) noexcept;

// MIT mode behind the seam: replies to host_id (motor id in byte 0); start-up = enter motor mode and
// zero-gain polls; disable = exit motor mode; the motor answers every frame it handles.
class MitProtocol final : public MotorProtocol {
 public:
  MitProtocol(const MotorRanges& ranges, bool extended_reply) : MotorProtocol(ranges), extended_(extended_reply) {}
  const char* name() const noexcept override { return "mit"; }
  bool extended_reply() const noexcept { return extended_; }

  int receive_ids(uint32_t motor_id, uint32_t host_id, uint32_t* out) const noexcept override;
  int startup_frames(uint32_t motor_id, CanFrame* out) const noexcept override;
  bool poll_frame(uint32_t motor_id, CanFrame& out) const noexcept override;
  int engage_frames(uint32_t motor_id, const MotorCommand& hold, CanFrame* out) const noexcept override;
  void command_frame(uint32_t motor_id, const MotorCommand& command, CanFrame& out) const noexcept override;
  int disable_frames(uint32_t motor_id, CanFrame* out) const noexcept override;
  bool decode_reply(const CanFrame& frame, uint32_t host_id, MotorReply& reply) const noexcept override;

  int listen_ids(uint32_t motor_id, uint32_t* out) const noexcept override;
  MotorFrameKind handle_frame(const CanFrame& frame, uint32_t motor_id, MotorDrive& drive) const noexcept override;
  bool answers_frames() const noexcept override { return true; }
  int report_frames(uint32_t host_id, const MotorReply& reply, bool status, CanFrame* out) const noexcept override;

 private:
  bool extended_;
};

}  // namespace scape::can
