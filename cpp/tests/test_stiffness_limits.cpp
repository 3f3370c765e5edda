// The shared stiffness rules: the (k, k_lim) clamp and the incremental stiffness command.
#include <gtest/gtest.h>

#include <cmath>
#include <stdexcept>

#include "scape/stiffness_limits.hpp"

namespace {

using scape::StiffnessCommand;
using scape::StiffnessLimits;

TEST(StiffnessLimits, DefaultFloorAndValidation) {
  EXPECT_DOUBLE_EQ(StiffnessLimits(250.0).k_lim_min(), 10.0);
  EXPECT_DOUBLE_EQ(StiffnessLimits(50.0, 10.0).k_lim_min(), 10.0);
  EXPECT_DOUBLE_EQ(StiffnessLimits(50.0, 50.0).k_lim_min(), 50.0);
  EXPECT_THROW(StiffnessLimits(0.0), std::invalid_argument);
  EXPECT_THROW(StiffnessLimits(std::nan("")), std::invalid_argument);
  EXPECT_THROW(StiffnessLimits(50.0, 0.0), std::invalid_argument);
  EXPECT_THROW(StiffnessLimits(50.0, 51.0), std::invalid_argument);
}

TEST(StiffnessLimits, KLimFirstThenK) {
  const StiffnessLimits limits(250.0, 10.0);
  struct Case { double k, k_lim, want_k, want_k_lim; };
  for (const Case& c : {Case{300, 400, 250, 250}, Case{200, 100, 100, 100}, Case{5, 1, 5, 10},
                        Case{-3, 50, 0, 50}, Case{40, 60, 40, 60}, Case{20, -5, 10, 10}}) {
    const scape::Stiffness s = limits.clamp(c.k, c.k_lim);
    EXPECT_EQ(s.k, c.want_k) << c.k << " " << c.k_lim;
    EXPECT_EQ(s.k_lim, c.want_k_lim) << c.k << " " << c.k_lim;
  }
}

TEST(StiffnessCommand, IncrementsClipsAndRefuses) {
  StiffnessCommand cmd(StiffnessLimits(50.0));  // Chip: k_lim_min = 2
  EXPECT_EQ(cmd.k(), 50.0);
  EXPECT_EQ(cmd.k_lim(), 50.0);
  ASSERT_TRUE(cmd.apply(0.0, -1.0));  // k_lim 40, k clamped to 40
  EXPECT_DOUBLE_EQ(cmd.k_lim(), 40.0);
  EXPECT_DOUBLE_EQ(cmd.k(), 40.0);
  ASSERT_TRUE(cmd.apply(-3.0, 0.0));  // clipped to -1: k 30
  EXPECT_DOUBLE_EQ(cmd.k(), 30.0);
  for (int i = 0; i < 20; ++i) ASSERT_TRUE(cmd.apply(-1.0, -1.0));
  EXPECT_DOUBLE_EQ(cmd.k_lim(), 2.0);
  EXPECT_DOUBLE_EQ(cmd.k(), 0.0);
  EXPECT_FALSE(cmd.apply(std::nan(""), 0.0));
  EXPECT_FALSE(cmd.apply(0.0, INFINITY));
  EXPECT_DOUBLE_EQ(cmd.k(), 0.0);
  cmd.reset();
  EXPECT_EQ(cmd.k(), 50.0);
  EXPECT_EQ(cmd.k_lim(), 50.0);
}

}  // namespace
