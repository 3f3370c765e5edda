#include "scape/can/mit_protocol.hpp"
#include "scape/can/sensor_board_protocol.hpp"

namespace scape::can {

void encode_sensor_joints(uint32_t id, const SensorJoints& s, CanFrame& frame) noexcept {
  uint64_t bits = 0;
  for (int i = 0; i < 4; ++i) {
    const uint64_t raw = scale_to_uint(s.q[i], kJointAngleMin, kJointAngleMax, kJointEncoderBits);
    bits |= raw << (50 - 14 * i);
  }
  bits |= uint64_t(s.counter & 0xF) << 4;
  bits |= uint64_t(s.status & 0xF);
  frame.id = id;
  frame.len = 8;
  frame.error = false;
  for (int i = 0; i < 8; ++i) frame.data[i] = static_cast<uint8_t>(bits >> (56 - 8 * i));
}

bool decode_sensor_joints(const CanFrame& frame, SensorJoints& s) noexcept {
  if (frame.error || frame.len != 8) return false;
  uint64_t bits = 0;
  for (int i = 0; i < 8; ++i) bits = (bits << 8) | frame.data[i];
  for (int i = 0; i < 4; ++i) {
    const uint32_t raw = static_cast<uint32_t>((bits >> (50 - 14 * i)) & 0x3FFF);
    s.q[i] = uint_to_scale(raw, kJointAngleMin, kJointAngleMax, kJointEncoderBits);
  }
  s.counter = static_cast<uint8_t>((bits >> 4) & 0xF);
  s.status = static_cast<uint8_t>(bits & 0xF);
  return true;
}

void encode_sensor_object(uint32_t id, const SensorObject& s, CanFrame& frame) noexcept {
  const uint32_t a = scale_to_uint(s.angle, kObjectAngleMin, kObjectAngleMax, kObjectAngleBits);
  const uint32_t f = scale_to_uint(s.force, kObjectForceMin, kObjectForceMax, kObjectForceBits);
  frame.id = id;
  frame.len = 6;
  frame.error = false;
  frame.data[0] = static_cast<uint8_t>(a >> 8);
  frame.data[1] = static_cast<uint8_t>(a & 0xFF);
  frame.data[2] = static_cast<uint8_t>(f >> 8);
  frame.data[3] = static_cast<uint8_t>(f & 0xFF);
  frame.data[4] = s.counter;
  frame.data[5] = s.status;
  frame.data[6] = 0;
  frame.data[7] = 0;
}

bool decode_sensor_object(const CanFrame& frame, SensorObject& s) noexcept {
  if (frame.error || frame.len != 6) return false;
  const uint8_t* d = frame.data;
  s.angle = uint_to_scale((uint32_t(d[0]) << 8) | d[1], kObjectAngleMin, kObjectAngleMax, kObjectAngleBits);
  s.force = uint_to_scale((uint32_t(d[2]) << 8) | d[3], kObjectForceMin, kObjectForceMax, kObjectForceBits);
  s.counter = d[4];
  s.status = d[5];
  return true;
}

}  // namespace scape::can
