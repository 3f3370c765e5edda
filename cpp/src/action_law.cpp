// The NuFingers incremental action rule (the authors' env code, steps 1-3), with clipped accumulators.
#include "scape/action_law.hpp"

#include <algorithm>
#include <cmath>
#include <stdexcept>

namespace scape {
namespace {

StiffnessLimits action_limits(double k_max) {
  if (!std::isfinite(k_max) || !(k_max > 0.0))
    throw std::invalid_argument("ActionLaw: k_max must be finite and > 0");
  return StiffnessLimits(k_max);
}

}  // namespace

ActionLaw::ActionLaw(double k_max) : stiffness_(action_limits(k_max)) { reset(); }

void ActionLaw::reset() noexcept {
  L_ = kInitialL;
  theta_ = 0.0;
  stiffness_.reset();
}

bool ActionLaw::apply(const double* action, int n, Vec4& x_d, double& k, double& k_lim) noexcept {
  if (action == nullptr || (n != 2 && n != 4)) return false;
  for (int i = 0; i < n; ++i)
    if (!std::isfinite(action[i])) return false;
  double a[4] = {0.0, 0.0, 0.0, 0.0};
  for (int i = 0; i < n; ++i) a[i] = std::clamp(action[i], -1.0, 1.0);

  const double dl = std::clamp(a[0] / kScaleL, -kStepL, kStepL);
  const double dtheta = std::clamp(a[1] / kScaleTheta, -kStepTheta, kStepTheta);
  L_ = std::clamp(L_ + dl, -kLimitL, kLimitL);
  theta_ = std::clamp(theta_ + dtheta, -kLimitTheta, kLimitTheta);
  if (n == 4) {
    stiffness_.apply(a[2], a[3]);
  } else {
    stiffness_.reset();  // k = k_lim = k_max
  }
  x_d = setpoint();
  k = stiffness_.k();
  k_lim = stiffness_.k_lim();
  return true;
}

Vec4 ActionLaw::setpoint() const noexcept {
  Vec4 x_d;
  x_d << 0.5 * L_, theta_, 0.5 * L_, theta_;
  return x_d;
}

}  // namespace scape
