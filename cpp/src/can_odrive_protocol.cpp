#include <cmath>
#include <cstring>

#include "scape/can/odrive_protocol.hpp"

namespace scape::can::odrive {

namespace {
void put_u32(uint8_t* p, uint32_t v) noexcept {
  for (int i = 0; i < 4; ++i) p[i] = static_cast<uint8_t>(v >> (8 * i));
}
void put_f32(uint8_t* p, float v) noexcept {
  uint32_t u;
  std::memcpy(&u, &v, 4);
  put_u32(p, u);
}
int16_t to_i16(double x) noexcept {
  if (std::isnan(x)) return 0;
  return static_cast<int16_t>(clamp(std::nearbyint(x / kFeedForwardScale), -32768.0, 32767.0));
}
void start(uint32_t id, CanFrame& f) noexcept {
  f.id = id;
  f.len = 8;
  f.error = false;
  std::memset(f.data, 0, 8);
}
}  // namespace

double clamp(double x, double lo, double hi) noexcept { return x < lo ? lo : (x > hi ? hi : x); }

uint32_t read_u32(const uint8_t* p) noexcept {
  return uint32_t(p[0]) | (uint32_t(p[1]) << 8) | (uint32_t(p[2]) << 16) | (uint32_t(p[3]) << 24);
}
float read_f32(const uint8_t* p) noexcept {
  const uint32_t u = read_u32(p);
  float v;
  std::memcpy(&v, &u, 4);
  return v;
}

void encode_input_pos(uint32_t node_id, const InputPos& in, CanFrame& f) noexcept {
  start(frame_id(node_id, kSetInputPos), f);
  put_f32(f.data, static_cast<float>(std::isnan(in.position) ? 0.0 : in.position));
  const int16_t v = to_i16(in.vel_ff), t = to_i16(in.torque_ff);
  f.data[4] = static_cast<uint8_t>(static_cast<uint16_t>(v) & 0xFF);
  f.data[5] = static_cast<uint8_t>(static_cast<uint16_t>(v) >> 8);
  f.data[6] = static_cast<uint8_t>(static_cast<uint16_t>(t) & 0xFF);
  f.data[7] = static_cast<uint8_t>(static_cast<uint16_t>(t) >> 8);
}

bool decode_input_pos(const CanFrame& f, InputPos& in) noexcept {
  if (f.error || f.len != 8 || cmd_of(f.id) != kSetInputPos) return false;
  in.position = read_f32(f.data);
  in.vel_ff = static_cast<int16_t>(uint16_t(f.data[4]) | (uint16_t(f.data[5]) << 8)) * kFeedForwardScale;
  in.torque_ff = static_cast<int16_t>(uint16_t(f.data[6]) | (uint16_t(f.data[7]) << 8)) * kFeedForwardScale;
  return true;
}

void encode_encoder_estimates(uint32_t node_id, double pos_rev, double vel_rev_s, CanFrame& f) noexcept {
  start(frame_id(node_id, kGetEncoderEstimates), f);
  put_f32(f.data, static_cast<float>(pos_rev));
  put_f32(f.data + 4, static_cast<float>(vel_rev_s));
}

bool decode_encoder_estimates(const CanFrame& f, double& pos_rev, double& vel_rev_s) noexcept {
  if (f.error || f.len != 8 || cmd_of(f.id) != kGetEncoderEstimates) return false;
  pos_rev = read_f32(f.data);
  vel_rev_s = read_f32(f.data + 4);
  return true;
}

void encode_heartbeat(uint32_t node_id, const Heartbeat& h, CanFrame& f) noexcept {
  start(frame_id(node_id, kHeartbeat), f);
  put_u32(f.data, h.axis_error);
  f.data[4] = h.axis_state;
  f.data[5] = h.motor_error ? 1 : 0;
  f.data[6] = h.encoder_error ? 1 : 0;
  f.data[7] = static_cast<uint8_t>((h.controller_error ? 0x01 : 0) | (h.trajectory_done ? 0x80 : 0));
}

bool decode_heartbeat(const CanFrame& f, Heartbeat& h) noexcept {
  if (f.error || f.len != 8 || cmd_of(f.id) != kHeartbeat) return false;
  h.axis_error = read_u32(f.data);
  h.axis_state = f.data[4];
  h.motor_error = (f.data[5] & 1) != 0;
  h.encoder_error = (f.data[6] & 1) != 0;
  h.controller_error = (f.data[7] & 0x01) != 0;
  h.trajectory_done = (f.data[7] & 0x80) != 0;
  return true;
}

void encode_axis_state(uint32_t node_id, uint32_t state, CanFrame& f) noexcept {
  start(frame_id(node_id, kSetAxisState), f);
  put_u32(f.data, state);
}

void encode_float_pair(uint32_t id, float a, float b, CanFrame& f) noexcept {
  start(id, f);
  put_f32(f.data, a);
  put_f32(f.data + 4, b);
}

}  // namespace scape::can::odrive

namespace scape::can {

using namespace odrive;

namespace {
constexpr double kTwoPi = 6.28318530717958647692;
inline double finite_or_zero(double x) noexcept { return std::isfinite(x) ? x : 0.0; }
}  // namespace

int OdriveProtocol::receive_ids(uint32_t motor_id, uint32_t, uint32_t* out) const noexcept {
  out[0] = frame_id(motor_id, kHeartbeat);
  out[1] = frame_id(motor_id, kGetEncoderEstimates);
  return 2;
}

int OdriveProtocol::startup_frames(uint32_t, CanFrame*) const noexcept { return 0; }

bool OdriveProtocol::poll_frame(uint32_t, CanFrame&) const noexcept { return false; }

int OdriveProtocol::engage_frames(uint32_t motor_id, const MotorCommand& hold, CanFrame* out) const noexcept {
  const MotorRanges& r = ranges();
  const double kp = clamp(finite_or_zero(hold.kp), r.kp.min, r.kp.max);
  const double kd = clamp(finite_or_zero(hold.kd), r.kd.min, r.kd.max);
  const double vel_gain = kTwoPi * kd;
  const double pos_gain = kd > 0.0 ? kp / kd : 0.0;  // no damping gain: no position loop either
  encode_float_pair(frame_id(motor_id, kSetVelGains), static_cast<float>(vel_gain), 0.0f, out[0]);
  encode_float_pair(frame_id(motor_id, kSetPosGain), static_cast<float>(pos_gain), 0.0f, out[1]);
  command_frame(motor_id, hold, out[2]);
  encode_axis_state(motor_id, kAxisStateClosedLoop, out[3]);
  return 4;
}

void OdriveProtocol::command_frame(uint32_t motor_id, const MotorCommand& c, CanFrame& out) const noexcept {
  const MotorRanges& r = ranges();
  InputPos in;
  in.position = clamp(finite_or_zero(c.position), r.position.min, r.position.max) / kTwoPi;
  in.vel_ff = clamp(finite_or_zero(c.velocity), r.velocity.min, r.velocity.max) / kTwoPi;
  in.torque_ff = clamp(finite_or_zero(c.torque), r.torque.min, r.torque.max);
  encode_input_pos(motor_id, in, out);
}

int OdriveProtocol::disable_frames(uint32_t motor_id, CanFrame* out) const noexcept {
  encode_axis_state(motor_id, kAxisStateIdle, out[0]);
  return 1;
}

bool OdriveProtocol::decode_reply(const CanFrame& f, uint32_t, MotorReply& reply) const noexcept {
  if (f.error || f.len != 8) return false;
  const uint32_t cmd = cmd_of(f.id);
  reply.motor_id = node_of(f.id);
  if (cmd == kGetEncoderEstimates) {
    double p, v;
    decode_encoder_estimates(f, p, v);
    reply.position = p * kTwoPi;
    reply.velocity = v * kTwoPi;
    reply.torque = 0.0;
    reply.temperature = 0.0;
    reply.state = true;
    reply.status = false;
    return true;
  }
  if (cmd == kHeartbeat) {
    Heartbeat h;
    decode_heartbeat(f, h);
    reply.error = h.axis_error;
    reply.enabled = h.axis_state == kAxisStateClosedLoop;
    reply.state = false;
    reply.status = true;
    return true;
  }
  return false;
}

int OdriveProtocol::listen_ids(uint32_t motor_id, uint32_t* out) const noexcept {
  out[0] = frame_id(motor_id, kSetAxisState);
  out[1] = frame_id(motor_id, kSetInputPos);
  out[2] = frame_id(motor_id, kSetPosGain);
  out[3] = frame_id(motor_id, kSetVelGains);
  return 4;
}

MotorFrameKind OdriveProtocol::handle_frame(const CanFrame& f, uint32_t motor_id, MotorDrive& drive) const noexcept {
  if (f.error || f.len != 8 || node_of(f.id) != motor_id || (f.id >> 11) != 0) return MotorFrameKind::kNone;
  const uint32_t cmd = cmd_of(f.id);
  double& pos_gain = drive.setting[0];
  double& vel_gain = drive.setting[1];
  switch (cmd) {
    case kSetAxisState: {
      const uint32_t state = read_u32(f.data);
      if (state == kAxisStateClosedLoop) {
        drive.enabled = true;
        return MotorFrameKind::kEnable;
      }
      if (state == kAxisStateIdle) {
        drive.enabled = false;
        return MotorFrameKind::kDisable;
      }
      return MotorFrameKind::kNone;
    }
    case kSetInputPos: {
      InputPos in;
      decode_input_pos(f, in);
      drive.command.position = in.position * kTwoPi;
      drive.command.velocity = in.vel_ff * kTwoPi;
      drive.command.torque = in.torque_ff;
      return MotorFrameKind::kCommand;
    }
    case kSetPosGain:
    case kSetVelGains:
      (cmd == kSetPosGain ? pos_gain : vel_gain) = read_f32(f.data);
      drive.command.kd = vel_gain / kTwoPi;
      drive.command.kp = pos_gain * vel_gain / kTwoPi;
      return MotorFrameKind::kSetting;
    default:
      return MotorFrameKind::kNone;
  }
}

int OdriveProtocol::report_frames(uint32_t, const MotorReply& r, bool status, CanFrame* out) const noexcept {
  encode_encoder_estimates(r.motor_id, r.position / kTwoPi, r.velocity / kTwoPi, out[0]);
  if (!status) return 1;
  Heartbeat h;
  h.axis_error = r.error;
  h.axis_state = static_cast<uint8_t>(r.enabled ? kAxisStateClosedLoop : kAxisStateIdle);
  encode_heartbeat(r.motor_id, h, out[1]);
  return 2;
}

}  // namespace scape::can
