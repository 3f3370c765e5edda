#include <cmath>

#include "scape/can/mit_protocol.hpp"

namespace scape::can {

namespace {
inline double clamp(double x, double lo, double hi) noexcept { return x < lo ? lo : (x > hi ? hi : x); }
}  // namespace

uint32_t scale_to_uint(double x, double lo, double hi, int bits) noexcept {
  const double full = static_cast<double>((1u << bits) - 1u);
  if (!(hi > lo)) return 0;
  if (std::isnan(x)) x = 0.0;
  x = clamp(x, lo, hi);
  const double raw = std::nearbyint((x - lo) * full / (hi - lo));
  return static_cast<uint32_t>(clamp(raw, 0.0, full));
}

double uint_to_scale(uint32_t raw, double lo, double hi, int bits) noexcept {
  const double full = static_cast<double>((1u << bits) - 1u);
  return lo + static_cast<double>(raw) * (hi - lo) / full;
}

void encode_command(uint32_t motor_id, const MitCommand& cmd, const MitRanges& r,
                    CanFrame& frame) noexcept {
  const uint32_t p = scale_to_uint(cmd.position, r.position.min, r.position.max, kPositionBits);
  const uint32_t v = scale_to_uint(cmd.velocity, r.velocity.min, r.velocity.max, kVelocityBits);
  const uint32_t kp = scale_to_uint(cmd.kp, r.kp.min, r.kp.max, kGainBits);
  uint32_t kd = scale_to_uint(cmd.kd, r.kd.min, r.kd.max, kGainBits);
  const uint32_t t = scale_to_uint(cmd.torque, r.torque.min, r.torque.max, kTorqueBits);
  // p, v, kp all at full scale and kd too would make bytes 0..6 equal FF: with t >= 0xFFC the frame
  // would read as a special frame. Take one count off kd (a 0.02 % change) so that cannot happen.
  if (p == 0xFFFFu && v == 0xFFFu && kp == 0xFFFu && kd == 0xFFFu && t >= 0xFF0u) kd = 0xFFEu;
  frame.id = motor_id;
  frame.len = 8;
  frame.error = false;
  frame.data[0] = static_cast<uint8_t>(p >> 8);
  frame.data[1] = static_cast<uint8_t>(p & 0xFF);
  frame.data[2] = static_cast<uint8_t>(v >> 4);
  frame.data[3] = static_cast<uint8_t>(((v & 0xF) << 4) | (kp >> 8));
  frame.data[4] = static_cast<uint8_t>(kp & 0xFF);
  frame.data[5] = static_cast<uint8_t>(kd >> 4);
  frame.data[6] = static_cast<uint8_t>(((kd & 0xF) << 4) | (t >> 8));
  frame.data[7] = static_cast<uint8_t>(t & 0xFF);
}

bool decode_command(const CanFrame& frame, const MitRanges& r, MitCommand& cmd) noexcept {
  MitSpecial which;
  if (frame.len != 8 || is_special(frame, which)) return false;
  const uint8_t* d = frame.data;
  const uint32_t p = (uint32_t(d[0]) << 8) | d[1];
  const uint32_t v = (uint32_t(d[2]) << 4) | (d[3] >> 4);
  const uint32_t kp = (uint32_t(d[3] & 0xF) << 8) | d[4];
  const uint32_t kd = (uint32_t(d[5]) << 4) | (d[6] >> 4);
  const uint32_t t = (uint32_t(d[6] & 0xF) << 8) | d[7];
  cmd.position = uint_to_scale(p, r.position.min, r.position.max, kPositionBits);
  cmd.velocity = uint_to_scale(v, r.velocity.min, r.velocity.max, kVelocityBits);
  cmd.kp = uint_to_scale(kp, r.kp.min, r.kp.max, kGainBits);
  cmd.kd = uint_to_scale(kd, r.kd.min, r.kd.max, kGainBits);
  cmd.torque = uint_to_scale(t, r.torque.min, r.torque.max, kTorqueBits);
  return true;
}

void encode_reply(uint32_t host_id, const MitReply& reply, const MitRanges& r, bool extended,
                  CanFrame& frame) noexcept {
  const uint32_t p = scale_to_uint(reply.position, r.position.min, r.position.max, kPositionBits);
  const uint32_t v = scale_to_uint(reply.velocity, r.velocity.min, r.velocity.max, kVelocityBits);
  const uint32_t t = scale_to_uint(reply.torque, r.torque.min, r.torque.max, kTorqueBits);
  frame.id = host_id;
  frame.error = false;
  frame.len = extended ? 8 : 6;
  frame.data[0] = reply.motor_id;
  frame.data[1] = static_cast<uint8_t>(p >> 8);
  frame.data[2] = static_cast<uint8_t>(p & 0xFF);
  frame.data[3] = static_cast<uint8_t>(v >> 4);
  frame.data[4] = static_cast<uint8_t>(((v & 0xF) << 4) | (t >> 8));
  frame.data[5] = static_cast<uint8_t>(t & 0xFF);
  if (extended) {
    const double temp = std::isnan(reply.temperature) ? 0.0 : reply.temperature;
    frame.data[6] = static_cast<uint8_t>(clamp(std::nearbyint(temp + kTemperatureOffset), 0.0, 255.0));
    frame.data[7] = reply.error;
  } else {
    frame.data[6] = 0;
    frame.data[7] = 0;
  }
}

bool decode_reply(const CanFrame& frame, const MitRanges& r, MitReply& reply) noexcept {
  if (frame.error || (frame.len != 6 && frame.len != 8)) return false;
  const uint8_t* d = frame.data;
  const uint32_t p = (uint32_t(d[1]) << 8) | d[2];
  const uint32_t v = (uint32_t(d[3]) << 4) | (d[4] >> 4);
  const uint32_t t = (uint32_t(d[4] & 0xF) << 8) | d[5];
  reply.motor_id = d[0];
  reply.position = uint_to_scale(p, r.position.min, r.position.max, kPositionBits);
  reply.velocity = uint_to_scale(v, r.velocity.min, r.velocity.max, kVelocityBits);
  reply.torque = uint_to_scale(t, r.torque.min, r.torque.max, kTorqueBits);
  reply.extended = frame.len == 8;
  reply.temperature = reply.extended ? static_cast<double>(d[6]) - kTemperatureOffset : 0.0;
  reply.error = reply.extended ? d[7] : 0;
  return true;
}

void encode_special(uint32_t motor_id, MitSpecial which, CanFrame& frame) noexcept {
  frame.id = motor_id;
  frame.len = 8;
  frame.error = false;
  for (int i = 0; i < 7; ++i) frame.data[i] = 0xFF;
  frame.data[7] = static_cast<uint8_t>(which);
}

bool is_special(const CanFrame& frame, MitSpecial& which) noexcept {
  if (frame.len != 8) return false;
  for (int i = 0; i < 7; ++i)
    if (frame.data[i] != 0xFF) return false;
  const uint8_t last = frame.data[7];
  if (last < 0xFC || last > 0xFE) return false;
  which = static_cast<MitSpecial>(last);
  return true;
}

// ---- MIT mode behind the seam ----

int MitProtocol::receive_ids(uint32_t, uint32_t host_id, uint32_t* out) const noexcept {
  out[0] = host_id;
  return 1;
}

int MitProtocol::startup_frames(uint32_t motor_id, CanFrame* out) const noexcept {
  encode_special(motor_id, MitSpecial::kEnterMotorMode, out[0]);
  return 1;
}

bool MitProtocol::poll_frame(uint32_t motor_id, CanFrame& out) const noexcept {
  encode_command(motor_id, MitCommand{}, ranges(), out);  // kp = kd = 0: the motor answers, no torque
  return true;
}

int MitProtocol::engage_frames(uint32_t, const MotorCommand&, CanFrame*) const noexcept { return 0; }

void MitProtocol::command_frame(uint32_t motor_id, const MotorCommand& command, CanFrame& out) const noexcept {
  encode_command(motor_id, command, ranges(), out);
}

int MitProtocol::disable_frames(uint32_t motor_id, CanFrame* out) const noexcept {
  encode_special(motor_id, MitSpecial::kExitMotorMode, out[0]);
  return 1;
}

bool MitProtocol::decode_reply(const CanFrame& frame, uint32_t host_id, MotorReply& reply) const noexcept {
  MitReply r;
  if (frame.id != host_id || !scape::can::decode_reply(frame, ranges(), r)) return false;
  reply.motor_id = r.motor_id;
  reply.position = r.position;
  reply.velocity = r.velocity;
  reply.torque = r.torque;
  reply.temperature = r.temperature;
  reply.error = r.error;
  reply.state = true;
  reply.status = true;
  return true;
}

int MitProtocol::listen_ids(uint32_t motor_id, uint32_t* out) const noexcept {
  out[0] = motor_id;
  return 1;
}

MotorFrameKind MitProtocol::handle_frame(const CanFrame& frame, uint32_t motor_id, MotorDrive& drive) const noexcept {
  if (frame.error || frame.id != motor_id) return MotorFrameKind::kNone;
  MitSpecial which;
  if (is_special(frame, which)) {
    if (which == MitSpecial::kEnterMotorMode) {
      drive.enabled = true;
      return MotorFrameKind::kEnable;
    }
    if (which == MitSpecial::kExitMotorMode) {
      drive.enabled = false;
      drive.command = MitCommand{};
      return MotorFrameKind::kDisable;
    }
    return MotorFrameKind::kZero;
  }
  MitCommand c;
  if (!decode_command(frame, ranges(), c)) return MotorFrameKind::kNone;
  drive.command = c;
  return MotorFrameKind::kCommand;
}

int MitProtocol::report_frames(uint32_t host_id, const MotorReply& reply, bool, CanFrame* out) const noexcept {
  MitReply r;
  r.motor_id = static_cast<uint8_t>(reply.motor_id);
  r.position = reply.position;
  r.velocity = reply.velocity;
  r.torque = reply.torque;
  r.temperature = reply.temperature;
  r.error = static_cast<uint8_t>(reply.error > 0xFF ? 0xFF : reply.error);
  encode_reply(host_id, r, ranges(), extended_, out[0]);
  return 1;
}

}  // namespace scape::can
