// ODrive's CANSimple protocol (ODrive firmware 0.5.x / ODrive Pro and S1; odriverobotics/ODrive
// docs/can-protocol.rst and tools/odrive-cansimple.dbc). Pure functions: no allocation, no state.
//
// Arbitration id = node_id << 5 | cmd_id (11-bit standard ids, node_id 0..63). Little-endian.
//   0x01 Heartbeat (axis -> host)        bytes 0..3 Axis_Error (uint32), byte 4 Axis_State (uint8),
//                                        byte 5 bit 0 motor error flag, byte 6 bit 0 encoder error
//                                        flag, byte 7 bit 0 controller error flag, bit 7 trajectory done
//   0x07 Set_Axis_State (host -> axis)   bytes 0..3 requested state (uint32): 1 IDLE, 8 CLOSED_LOOP_CONTROL
//   0x09 Get_Encoder_Estimates (axis ->) bytes 0..3 Pos_Estimate (float32, rev), 4..7 Vel_Estimate (float32, rev/s)
//   0x0C Set_Input_Pos (host -> axis)    bytes 0..3 Input_Pos (float32, rev), 4..5 Vel_FF (int16, 0.001 rev/s),
//                                        6..7 Torque_FF (int16, 0.001 N m)
//   0x1A Set_Pos_Gain (host -> axis)     bytes 0..3 Pos_Gain (float32, (rev/s)/rev)
//   0x1B Set_Vel_Gains (host -> axis)    bytes 0..3 Vel_Gain (float32, N m/(rev/s)), 4..7 Vel_Integrator_Gain
// Every frame is 8 bytes (as in the DBC; unused bytes 0).
//
// The drive runs a cascaded loop, torque = vel_gain (pos_gain (p_in - p) + v_ff - v) + t_ff, in
// turns: the seam's kp [N m/rad] = pos_gain vel_gain / 2 pi and kd [N m s/rad] = vel_gain / 2 pi, so
// vel_gain = 2 pi kd and pos_gain = kp / kd (kd > 0; the integrator gain is sent as 0). The gains are
// sent once, when control begins (engage_frames); Set_Input_Pos carries position and feed-forwards.
// The axis reports cyclically (encoder estimates every cycle, a heartbeat less often), whatever its
// state; entering closed loop holds the present position.
#pragma once

#include <cstdint>

#include "scape/can/can_frame.hpp"
#include "scape/can/motor_protocol.hpp"

namespace scape::can::odrive {

constexpr uint32_t kHeartbeat = 0x01;
constexpr uint32_t kSetAxisState = 0x07;
constexpr uint32_t kGetEncoderEstimates = 0x09;
constexpr uint32_t kSetInputPos = 0x0C;
constexpr uint32_t kSetPosGain = 0x1A;
constexpr uint32_t kSetVelGains = 0x1B;
constexpr uint32_t kAxisStateIdle = 1;
constexpr uint32_t kAxisStateClosedLoop = 8;
constexpr uint32_t kMaxNodeId = 0x3F;
constexpr double kFeedForwardScale = 0.001;  // Vel_FF rev/s and Torque_FF N m per count

inline uint32_t frame_id(uint32_t node_id, uint32_t cmd_id) noexcept { return (node_id << 5) | (cmd_id & 0x1F); }
inline uint32_t node_of(uint32_t id) noexcept { return (id >> 5) & kMaxNodeId; }
inline uint32_t cmd_of(uint32_t id) noexcept { return id & 0x1F; }

struct InputPos {
  double position = 0.0;  // rev
  double vel_ff = 0.0;    // rev/s
  double torque_ff = 0.0; // N m
};
struct Heartbeat {
  uint32_t axis_error = 0;
  uint8_t axis_state = 0;
  bool motor_error = false, encoder_error = false, controller_error = false, trajectory_done = false;
};

// Wire codecs (values in the wire's units, turns). Feed-forwards saturate at the int16 range; NaN is 0.
void encode_input_pos(uint32_t node_id, const InputPos& in, CanFrame& frame) noexcept;
bool decode_input_pos(const CanFrame& frame, InputPos& in) noexcept;
void encode_encoder_estimates(uint32_t node_id, double pos_rev, double vel_rev_s, CanFrame& frame) noexcept;
bool decode_encoder_estimates(const CanFrame& frame, double& pos_rev, double& vel_rev_s) noexcept;
void encode_heartbeat(uint32_t node_id, const Heartbeat& h, CanFrame& frame) noexcept;
bool decode_heartbeat(const CanFrame& frame, Heartbeat& h) noexcept;
void encode_axis_state(uint32_t node_id, uint32_t state, CanFrame& frame) noexcept;
void encode_float_pair(uint32_t id, float a, float b, CanFrame& frame) noexcept;  // Set_Pos_Gain, Set_Vel_Gains
uint32_t read_u32(const uint8_t* p) noexcept;
double clamp(double x, double lo, double hi) noexcept;
float read_f32(const uint8_t* p) noexcept;

}  // namespace scape::can::odrive

namespace scape::can {

// CANSimple behind the seam; the motor map's can_id is the axis node_id.
class OdriveProtocol final : public MotorProtocol {
 public:
  explicit OdriveProtocol(const MotorRanges& ranges) : MotorProtocol(ranges) {}
  const char* name() const noexcept override { return "odrive_cansimple"; }

  int receive_ids(uint32_t motor_id, uint32_t host_id, uint32_t* out) const noexcept override;
  int startup_frames(uint32_t motor_id, CanFrame* out) const noexcept override;
  bool poll_frame(uint32_t motor_id, CanFrame& out) const noexcept override;
  int engage_frames(uint32_t motor_id, const MotorCommand& hold, CanFrame* out) const noexcept override;
  void command_frame(uint32_t motor_id, const MotorCommand& command, CanFrame& out) const noexcept override;
  int disable_frames(uint32_t motor_id, CanFrame* out) const noexcept override;
  bool decode_reply(const CanFrame& frame, uint32_t host_id, MotorReply& reply) const noexcept override;

  int listen_ids(uint32_t motor_id, uint32_t* out) const noexcept override;
  MotorFrameKind handle_frame(const CanFrame& frame, uint32_t motor_id, MotorDrive& drive) const noexcept override;
  bool answers_frames() const noexcept override { return false; }
  int report_frames(uint32_t host_id, const MotorReply& reply, bool status, CanFrame* out) const noexcept override;
};

}  // namespace scape::can
