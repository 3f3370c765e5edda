// The NuFingers incremental action rule (the authors' env code, steps 1-3, clipped accumulators).
#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <stdexcept>
#include <vector>

#include "scape/action_law.hpp"

namespace {

using scape::ActionLaw;
using scape::Vec4;
constexpr double kPi = 3.14159265358979323846;

bool apply(ActionLaw& law, std::initializer_list<double> a, Vec4& x_d, double& k, double& k_lim) {
  std::vector<double> v(a);
  return law.apply(v.data(), static_cast<int>(v.size()), x_d, k, k_lim);
}

TEST(ActionLaw, ResetState) {
  ActionLaw law(1.0);
  EXPECT_DOUBLE_EQ(law.L(), 0.08);
  EXPECT_DOUBLE_EQ(law.theta(), 0.0);
  EXPECT_DOUBLE_EQ(law.k(), 1.0);
  EXPECT_DOUBLE_EQ(law.k_lim(), 1.0);
  Vec4 expected;
  expected << 0.04, 0.0, 0.04, 0.0;
  EXPECT_TRUE(law.setpoint().isApprox(expected));
  EXPECT_THROW(ActionLaw(0.0), std::invalid_argument);
  EXPECT_THROW(ActionLaw(std::nan("")), std::invalid_argument);
}

TEST(ActionLaw, StepSizes) {
  ActionLaw law;
  Vec4 x_d;
  double k, k_lim;
  ASSERT_TRUE(apply(law, {-0.5, 0.4}, x_d, k, k_lim));
  EXPECT_NEAR(law.L(), 0.08 - 0.5 / 50, 1e-15);  // dl = a/50 = -0.01
  EXPECT_NEAR(law.theta(), 0.4 / 20, 1e-15);     // 0.02 < pi/60
  EXPECT_NEAR(x_d[0], law.L() / 2, 1e-15);
  EXPECT_NEAR(x_d[2], law.L() / 2, 1e-15);
  EXPECT_NEAR(x_d[1], law.theta(), 1e-15);
  EXPECT_NEAR(x_d[3], law.theta(), 1e-15);
  // Full action: dl = 1/50 = 0.02 (at the step limit), dtheta = 1/20 = 0.05 < pi/60 = 0.0524.
  law.reset();
  ASSERT_TRUE(apply(law, {1.0, 1.0}, x_d, k, k_lim));
  EXPECT_NEAR(law.L(), 0.10, 1e-15);
  EXPECT_NEAR(law.theta(), 0.05, 1e-15);
  // Entries outside [-1, 1] are clipped first.
  law.reset();
  ASSERT_TRUE(apply(law, {7.0, -9.0}, x_d, k, k_lim));
  EXPECT_NEAR(law.L(), 0.10, 1e-15);
  EXPECT_NEAR(law.theta(), -0.05, 1e-15);
}

TEST(ActionLaw, AccumulatorsAreClippedWithoutWindUp) {
  ActionLaw law;
  Vec4 x_d;
  double k, k_lim;
  for (int i = 0; i < 100; ++i) ASSERT_TRUE(apply(law, {1.0, 1.0}, x_d, k, k_lim));
  EXPECT_DOUBLE_EQ(law.L(), 0.16);
  EXPECT_DOUBLE_EQ(law.theta(), kPi / 3);
  EXPECT_DOUBLE_EQ(x_d[0], 0.08);
  // One step back moves immediately (no wound-up excess to unwind).
  ASSERT_TRUE(apply(law, {-1.0, -1.0}, x_d, k, k_lim));
  EXPECT_NEAR(law.L(), 0.14, 1e-15);
  EXPECT_NEAR(law.theta(), kPi / 3 - 0.05, 1e-15);
  for (int i = 0; i < 100; ++i) ASSERT_TRUE(apply(law, {-1.0, -1.0}, x_d, k, k_lim));
  EXPECT_DOUBLE_EQ(law.L(), -0.16);
  EXPECT_DOUBLE_EQ(law.theta(), -kPi / 3);
  EXPECT_DOUBLE_EQ(x_d[0], -0.08);
}

TEST(ActionLaw, StiffnessRulesFourEntries) {
  for (double k_max : {1.0, 250.0}) {
    ActionLaw law(k_max);
    Vec4 x_d;
    double k, k_lim;
    // k_lim first: 1 - 0.2 = 0.8 (x k_max); then k: clip(1 - 0.2*0.5, 0, 0.8) = 0.8.
    ASSERT_TRUE(apply(law, {0.0, 0.0, -0.5, -1.0}, x_d, k, k_lim));
    EXPECT_NEAR(k_lim, 0.8 * k_max, 1e-12);
    EXPECT_NEAR(k, 0.8 * k_max, 1e-12);
    // k goes down to 0, k_lim to k_max/25 and never below.
    for (int i = 0; i < 20; ++i) ASSERT_TRUE(apply(law, {0.0, 0.0, -1.0, -1.0}, x_d, k, k_lim));
    EXPECT_DOUBLE_EQ(k, 0.0);
    EXPECT_DOUBLE_EQ(k_lim, k_max / 25);
    // k rises but never above k_lim.
    ASSERT_TRUE(apply(law, {0.0, 0.0, 1.0, 0.0}, x_d, k, k_lim));
    EXPECT_DOUBLE_EQ(k, k_max / 25);
    ASSERT_TRUE(apply(law, {0.0, 0.0, 1.0, 1.0}, x_d, k, k_lim));
    EXPECT_NEAR(k_lim, k_max / 25 + 0.2 * k_max, 1e-12);
    EXPECT_NEAR(k, k_lim, 1e-12);
    for (int i = 0; i < 20; ++i) ASSERT_TRUE(apply(law, {0.0, 0.0, 1.0, 1.0}, x_d, k, k_lim));
    EXPECT_DOUBLE_EQ(k_lim, k_max);
    EXPECT_DOUBLE_EQ(k, k_max);
    EXPECT_DOUBLE_EQ(law.k(), k);
    EXPECT_DOUBLE_EQ(law.k_lim(), k_lim);
  }
}

TEST(ActionLaw, TwoEntriesKeepPassiveStiffness) {
  ActionLaw law(1.0);
  Vec4 x_d;
  double k, k_lim;
  ASSERT_TRUE(apply(law, {0.0, 0.0, -1.0, -1.0}, x_d, k, k_lim));
  ASSERT_LT(k, 1.0);
  ASSERT_TRUE(apply(law, {0.3, 0.3}, x_d, k, k_lim));
  EXPECT_DOUBLE_EQ(k, 1.0);
  EXPECT_DOUBLE_EQ(k_lim, 1.0);
}

TEST(ActionLaw, RefusesNonFiniteAndWrongSize) {
  ActionLaw law;
  Vec4 x_d = Vec4::Constant(-7.0);
  double k = -7.0, k_lim = -7.0;
  const double nan = std::numeric_limits<double>::quiet_NaN();
  const double inf = std::numeric_limits<double>::infinity();
  EXPECT_FALSE(apply(law, {nan, 0.0}, x_d, k, k_lim));
  EXPECT_FALSE(apply(law, {0.0, 0.0, 0.0, inf}, x_d, k, k_lim));
  EXPECT_FALSE(apply(law, {0.0, 0.0, 0.0}, x_d, k, k_lim));
  EXPECT_FALSE(law.apply(nullptr, 2, x_d, k, k_lim));
  EXPECT_DOUBLE_EQ(law.L(), 0.08);
  EXPECT_DOUBLE_EQ(law.theta(), 0.0);
  EXPECT_DOUBLE_EQ(k, -7.0);  // outputs untouched
  EXPECT_DOUBLE_EQ(x_d[0], -7.0);
}

}  // namespace
