#include <gtest/gtest.h>

#include <random>

#include "scape/can/sensor_board_protocol.hpp"

using namespace scape::can;

TEST(SensorBoardProtocol, JointsRoundTrip) {
  std::mt19937 rng(3);
  std::uniform_real_distribution<double> u(-3.14159, 3.14159);
  const double half_step = 0.5 * (kJointAngleMax - kJointAngleMin) / ((1 << kJointEncoderBits) - 1);
  for (int n = 0; n < 5000; ++n) {
    SensorJoints s;
    for (double& q : s.q) q = u(rng);
    s.counter = n & 0xF;
    s.status = (n >> 4) & 0xF;
    CanFrame f;
    encode_sensor_joints(0x10, s, f);
    EXPECT_EQ(f.id, 0x10u);
    EXPECT_EQ(f.len, 8);
    SensorJoints d;
    ASSERT_TRUE(decode_sensor_joints(f, d));
    for (int i = 0; i < 4; ++i) EXPECT_NEAR(d.q[i], s.q[i], half_step + 1e-12);
    EXPECT_EQ(d.counter, s.counter);
    EXPECT_EQ(d.status, s.status);
  }
}

TEST(SensorBoardProtocol, JointFieldsLayout) {
  SensorJoints s;
  for (double& q : s.q) q = kJointAngleMin;
  s.q[0] = kJointAngleMax;  // L1 full scale: the top 14 bits
  s.counter = 0xF;
  s.status = 0x0;
  CanFrame f;
  encode_sensor_joints(0x10, s, f);
  EXPECT_EQ(f.data[0], 0xFF);
  EXPECT_EQ(f.data[1], 0xFC);
  for (int i = 2; i < 7; ++i) EXPECT_EQ(f.data[i], 0) << i;
  EXPECT_EQ(f.data[7], 0xF0);
  s.q[0] = kJointAngleMin;
  s.q[3] = kJointAngleMax;  // R2: bits 21..8
  s.counter = 0;
  s.status = 0x5;
  encode_sensor_joints(0x10, s, f);
  EXPECT_EQ(f.data[4], 0x00);
  EXPECT_EQ(f.data[5], 0x3F);
  EXPECT_EQ(f.data[6], 0xFF);
  EXPECT_EQ(f.data[7], 0x05);
}

TEST(SensorBoardProtocol, ObjectRoundTripAndClamp) {
  SensorObject s;
  s.angle = 0.7;
  s.force = -3.25;
  s.counter = 200;
  s.status = 4;
  CanFrame f;
  encode_sensor_object(0x11, s, f);
  EXPECT_EQ(f.len, 6);
  SensorObject d;
  ASSERT_TRUE(decode_sensor_object(f, d));
  EXPECT_NEAR(d.angle, 0.7, 1e-4);
  EXPECT_NEAR(d.force, -3.25, 2e-3);
  EXPECT_EQ(d.counter, 200);
  EXPECT_EQ(d.status, 4);
  s.force = 1e6;
  encode_sensor_object(0x11, s, f);
  ASSERT_TRUE(decode_sensor_object(f, d));
  EXPECT_DOUBLE_EQ(d.force, kObjectForceMax);
}

TEST(SensorBoardProtocol, WrongLengthsRejected) {
  CanFrame f;
  f.len = 6;
  SensorJoints j;
  EXPECT_FALSE(decode_sensor_joints(f, j));
  f.len = 8;
  SensorObject o;
  EXPECT_FALSE(decode_sensor_object(f, o));
}

TEST(SensorBoardProtocol, CounterGap) {
  EXPECT_EQ(counter_gap(3, 4, 4), 0);
  EXPECT_EQ(counter_gap(15, 0, 4), 0);
  EXPECT_EQ(counter_gap(14, 1, 4), 2);
  EXPECT_EQ(counter_gap(255, 0, 8), 0);
  EXPECT_EQ(counter_gap(10, 10, 8), 255);
}
