#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <random>

#include "scape/can/mit_protocol.hpp"

using namespace scape::can;

namespace {
const MitRanges kAk80{};  // defaults: AK80-9-like ranges

double step(const Range& r, int bits) { return (r.max - r.min) / ((1u << bits) - 1u); }
}  // namespace

TEST(MitScaling, EndpointsMapToZeroAndFullScale) {
  EXPECT_EQ(scale_to_uint(-12.5, -12.5, 12.5, 16), 0u);
  EXPECT_EQ(scale_to_uint(12.5, -12.5, 12.5, 16), 0xFFFFu);
  EXPECT_EQ(scale_to_uint(0.0, 0.0, 500.0, 12), 0u);
  EXPECT_EQ(scale_to_uint(500.0, 0.0, 500.0, 12), 0xFFFu);
  EXPECT_DOUBLE_EQ(uint_to_scale(0, -50, 50, 12), -50.0);
  EXPECT_DOUBLE_EQ(uint_to_scale(0xFFF, -50, 50, 12), 50.0);
}

TEST(MitScaling, OutOfRangeAndNanAreClamped) {
  EXPECT_EQ(scale_to_uint(1e9, -12.5, 12.5, 16), 0xFFFFu);
  EXPECT_EQ(scale_to_uint(-1e9, -12.5, 12.5, 16), 0u);
  EXPECT_EQ(scale_to_uint(std::numeric_limits<double>::infinity(), 0, 5, 12), 0xFFFu);
  // NaN becomes 0 (clamped into the range), never an extreme value.
  EXPECT_EQ(scale_to_uint(std::nan(""), -12.5, 12.5, 16), scale_to_uint(0.0, -12.5, 12.5, 16));
  EXPECT_EQ(scale_to_uint(std::nan(""), 0, 500, 12), 0u);
  EXPECT_EQ(scale_to_uint(1.0, 1.0, 1.0, 12), 0u);  // degenerate range
}

TEST(MitCommand, KnownBytes) {
  // Mid-range everything: p = 0 -> 0x8000 (rounded), v = 0 -> 0x800, kp = 250 -> 0x800,
  // kd = 2.5 -> 0x800, t = 0 -> 0x800.
  MitCommand c{0.0, 0.0, 250.0, 2.5, 0.0};
  CanFrame f;
  encode_command(3, c, kAk80, f);
  EXPECT_EQ(f.id, 3u);
  ASSERT_EQ(f.len, 8);
  const uint8_t expected[8] = {0x80, 0x00, 0x80, 0x08, 0x00, 0x80, 0x08, 0x00};
  for (int i = 0; i < 8; ++i) EXPECT_EQ(f.data[i], expected[i]) << "byte " << i;
}

TEST(MitCommand, BitFieldsAreIndependent) {
  // Full scale in one field at a time touches only that field's bits.
  CanFrame f;
  encode_command(1, MitCommand{-12.5, -50, 0, 0, -18}, kAk80, f);
  for (int i = 0; i < 8; ++i) EXPECT_EQ(f.data[i], 0);
  encode_command(1, MitCommand{-12.5, -50, 500, 0, -18}, kAk80, f);  // kp only
  EXPECT_EQ(f.data[3], 0x0F);
  EXPECT_EQ(f.data[4], 0xFF);
  EXPECT_EQ(f.data[2] | f.data[5] | f.data[6] | f.data[7] | f.data[0] | f.data[1], 0);
  encode_command(1, MitCommand{-12.5, 50, 0, 0, -18}, kAk80, f);  // v only
  EXPECT_EQ(f.data[2], 0xFF);
  EXPECT_EQ(f.data[3], 0xF0);
  encode_command(1, MitCommand{-12.5, -50, 0, 5, -18}, kAk80, f);  // kd only
  EXPECT_EQ(f.data[5], 0xFF);
  EXPECT_EQ(f.data[6], 0xF0);
  encode_command(1, MitCommand{-12.5, -50, 0, 0, 18}, kAk80, f);  // torque only
  EXPECT_EQ(f.data[6], 0x0F);
  EXPECT_EQ(f.data[7], 0xFF);
}

TEST(MitCommand, RoundTripWithinHalfAStep) {
  std::mt19937 rng(7);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  for (int n = 0; n < 10000; ++n) {
    MitCommand c;
    c.position = -12.5 + 25.0 * u(rng);
    c.velocity = -50.0 + 100.0 * u(rng);
    c.kp = 500.0 * u(rng);
    c.kd = 5.0 * u(rng);
    c.torque = -18.0 + 36.0 * u(rng);
    CanFrame f;
    encode_command(2, c, kAk80, f);
    MitCommand d;
    ASSERT_TRUE(decode_command(f, kAk80, d));
    EXPECT_NEAR(d.position, c.position, 0.5 * step(kAk80.position, 16) + 1e-12);
    EXPECT_NEAR(d.velocity, c.velocity, 0.5 * step(kAk80.velocity, 12) + 1e-12);
    EXPECT_NEAR(d.kp, c.kp, 0.5 * step(kAk80.kp, 12) + 1e-12);
    EXPECT_NEAR(d.kd, c.kd, 0.5 * step(kAk80.kd, 12) + 1e-12);
    EXPECT_NEAR(d.torque, c.torque, 0.5 * step(kAk80.torque, 12) + 1e-12);
  }
}

TEST(MitCommand, OtherModelRanges) {
  MitRanges ak10;  // AK10-9-like
  ak10.position = {-12.5, 12.5};
  ak10.velocity = {-50, 50};
  ak10.torque = {-65, 65};
  CanFrame f;
  encode_command(4, MitCommand{1.0, 2.0, 100.0, 1.0, 30.0}, ak10, f);
  MitCommand d;
  ASSERT_TRUE(decode_command(f, ak10, d));
  EXPECT_NEAR(d.torque, 30.0, 0.5 * step(ak10.torque, 12) + 1e-12);
  // Decoding with the wrong model's ranges gives a different torque: ranges matter.
  ASSERT_TRUE(decode_command(f, kAk80, d));
  EXPECT_GT(std::abs(d.torque - 30.0), 10.0);
}

TEST(MitCommand, SaturatedValuesAreClampedAndNeverASpecialFrame) {
  CanFrame f;
  encode_command(1, MitCommand{100, 100, 1e4, 1e4, 100}, kAk80, f);
  MitSpecial which;
  EXPECT_FALSE(is_special(f, which));
  MitCommand d;
  ASSERT_TRUE(decode_command(f, kAk80, d));
  EXPECT_DOUBLE_EQ(d.position, 12.5);
  EXPECT_DOUBLE_EQ(d.kp, 500.0);
  EXPECT_DOUBLE_EQ(d.torque, 18.0);
  EXPECT_LT(d.kd, 5.0);
  EXPECT_GT(d.kd, 4.99);
}

TEST(MitCommand, NanCommandIsHarmless) {
  const double nan = std::nan("");
  CanFrame f;
  encode_command(1, MitCommand{nan, nan, nan, nan, nan}, kAk80, f);
  MitCommand d;
  ASSERT_TRUE(decode_command(f, kAk80, d));
  EXPECT_NEAR(d.position, 0.0, step(kAk80.position, 16));
  EXPECT_DOUBLE_EQ(d.kp, 0.0);
  EXPECT_DOUBLE_EQ(d.kd, 0.0);
  EXPECT_NEAR(d.torque, 0.0, step(kAk80.torque, 12));
}

TEST(MitSpecialFrames, Bytes) {
  CanFrame f;
  const std::pair<MitSpecial, uint8_t> cases[] = {
      {MitSpecial::kEnterMotorMode, 0xFC}, {MitSpecial::kExitMotorMode, 0xFD}, {MitSpecial::kSetZero, 0xFE}};
  for (auto [which, last] : cases) {
    encode_special(7, which, f);
    EXPECT_EQ(f.id, 7u);
    ASSERT_EQ(f.len, 8);
    for (int i = 0; i < 7; ++i) EXPECT_EQ(f.data[i], 0xFF);
    EXPECT_EQ(f.data[7], last);
    MitSpecial got;
    ASSERT_TRUE(is_special(f, got));
    EXPECT_EQ(got, which);
    MitCommand c;
    EXPECT_FALSE(decode_command(f, kAk80, c));
  }
  f.data[7] = 0xFB;
  MitSpecial got;
  EXPECT_FALSE(is_special(f, got));
}

TEST(MitReply, RoundTripExtended) {
  MitReply r;
  r.motor_id = 4;
  r.position = -1.234;
  r.velocity = 3.21;
  r.torque = -5.5;
  r.temperature = 37.0;
  r.error = static_cast<uint8_t>(MitError::kOverCurrent);
  CanFrame f;
  encode_reply(0, r, kAk80, true, f);
  EXPECT_EQ(f.id, 0u);
  EXPECT_EQ(f.len, 8);
  EXPECT_EQ(f.data[0], 4);
  EXPECT_EQ(f.data[6], 77);
  EXPECT_EQ(f.data[7], 2);
  MitReply d;
  ASSERT_TRUE(decode_reply(f, kAk80, d));
  EXPECT_EQ(d.motor_id, 4);
  EXPECT_TRUE(d.extended);
  EXPECT_NEAR(d.position, r.position, 0.5 * step(kAk80.position, 16) + 1e-12);
  EXPECT_NEAR(d.velocity, r.velocity, 0.5 * step(kAk80.velocity, 12) + 1e-12);
  EXPECT_NEAR(d.torque, r.torque, 0.5 * step(kAk80.torque, 12) + 1e-12);
  EXPECT_DOUBLE_EQ(d.temperature, 37.0);
  EXPECT_EQ(d.error, 2);
}

TEST(MitReply, ShortReplyAndBadLengths) {
  MitReply r;
  r.motor_id = 1;
  r.position = 12.5;
  r.velocity = -50;
  r.torque = 18;
  CanFrame f;
  encode_reply(0, r, kAk80, false, f);
  EXPECT_EQ(f.len, 6);
  MitReply d;
  ASSERT_TRUE(decode_reply(f, kAk80, d));
  EXPECT_FALSE(d.extended);
  EXPECT_DOUBLE_EQ(d.position, 12.5);
  EXPECT_DOUBLE_EQ(d.velocity, -50.0);
  EXPECT_DOUBLE_EQ(d.torque, 18.0);
  EXPECT_EQ(d.error, 0);
  for (uint8_t len : {0, 1, 5, 7}) {
    f.len = len;
    EXPECT_FALSE(decode_reply(f, kAk80, d)) << int(len);
  }
  f.len = 8;
  f.error = true;
  EXPECT_FALSE(decode_reply(f, kAk80, d));
}

TEST(MitReply, TemperatureClamped) {
  MitReply r;
  r.temperature = 500;
  CanFrame f;
  encode_reply(0, r, kAk80, true, f);
  EXPECT_EQ(f.data[6], 255);
  r.temperature = -100;
  encode_reply(0, r, kAk80, true, f);
  EXPECT_EQ(f.data[6], 0);
}
