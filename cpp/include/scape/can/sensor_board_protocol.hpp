// The NuFingers sensor board: a frame format of our own, written down in hardware/nufingers/nufingers.dbc.
//
// SENSOR_JOINTS (default id 0x010), 8 bytes, every control cycle. Big-endian bit fields:
//   bits 63..50  q_L1  (14 bit)     joint angles, rad, linear over [-pi, pi]
//   bits 49..36  q_L2  (14 bit)
//   bits 35..22  q_R1  (14 bit)
//   bits 21..8   q_R2  (14 bit)
//   bits  7..4   counter (4 bit, +1 per frame, wraps)
//   bits  3..0   status: bit i set = encoder i (joint order) faulty
// SENSOR_OBJECT (default id 0x011), 6 bytes, every `object_divider`-th cycle:
//   bytes 0..1   object angle phi, rad, linear over [-pi, pi] (16 bit)
//   bytes 2..3   object force, N, linear over [-100, 100] (16 bit), positive = compression
//   byte  4      counter (+1 per frame, wraps)
//   byte  5      status: bit 0 potentiometer fault, bit 1 force sensor fault, bit 2 force saturated
#pragma once

#include <cstdint>

#include "scape/can/can_frame.hpp"

namespace scape::can {

constexpr int kSensorBoardJoints = 4;  // encoders in one SENSOR_JOINTS frame
constexpr int kJointEncoderBits = 14;
constexpr double kJointAngleMin = -3.14159265358979323846;
constexpr double kJointAngleMax = 3.14159265358979323846;
constexpr int kObjectAngleBits = 16;
constexpr double kObjectAngleMin = -3.14159265358979323846;
constexpr double kObjectAngleMax = 3.14159265358979323846;
constexpr int kObjectForceBits = 16;
constexpr double kObjectForceMin = -100.0;
constexpr double kObjectForceMax = 100.0;

struct SensorJoints {
  double q[kSensorBoardJoints] = {};  // NuFingers: [L1, L2, R1, R2], rad
  uint8_t counter = 0;         // 0..15
  uint8_t status = 0;          // 4 fault bits
};

struct SensorObject {
  double angle = 0.0;  // rad
  double force = 0.0;  // N
  uint8_t counter = 0;
  uint8_t status = 0;
};

void encode_sensor_joints(uint32_t id, const SensorJoints& s, CanFrame& frame) noexcept;
bool decode_sensor_joints(const CanFrame& frame, SensorJoints& s) noexcept;
void encode_sensor_object(uint32_t id, const SensorObject& s, CanFrame& frame) noexcept;
bool decode_sensor_object(const CanFrame& frame, SensorObject& s) noexcept;

// Frames lost between two counters of `bits` bits (0 when consecutive).
inline int counter_gap(uint8_t previous, uint8_t current, int bits) noexcept {
  const int mod = 1 << bits;
  return ((static_cast<int>(current) - static_cast<int>(previous) - 1) % mod + mod) % mod;
}

}  // namespace scape::can
