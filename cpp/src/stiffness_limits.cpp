// The shared stiffness clamp and the incremental stiffness command.
#include "scape/stiffness_limits.hpp"

#include <algorithm>
#include <cmath>
#include <stdexcept>

namespace scape {

StiffnessLimits::StiffnessLimits(double k_max, std::optional<double> k_lim_min)
    : k_max_(k_max), k_lim_min_(k_lim_min.value_or(k_max / kDefaultFloorRatio)) {
  if (!std::isfinite(k_max_) || !(k_max_ > 0.0))
    throw std::invalid_argument("k_max must be finite and > 0");
  if (!std::isfinite(k_lim_min_) || !(k_lim_min_ > 0.0) || k_lim_min_ > k_max_)
    throw std::invalid_argument("k_lim_min must be in (0, k_max]");
}

Stiffness StiffnessLimits::clamp(double k, double k_lim) const noexcept {
  Stiffness out;
  out.k_lim = std::clamp(k_lim, k_lim_min_, k_max_);
  out.k = std::clamp(k, 0.0, out.k_lim);
  return out;
}

StiffnessCommand::StiffnessCommand(const StiffnessLimits& limits) : limits_(limits) { reset(); }

void StiffnessCommand::reset() noexcept { state_ = Stiffness{limits_.k_max(), limits_.k_max()}; }

bool StiffnessCommand::apply(double a_k, double a_klim) noexcept {
  if (!std::isfinite(a_k) || !std::isfinite(a_klim)) return false;
  const double step = kRate * limits_.k_max();
  state_ = limits_.clamp(state_.k + step * std::clamp(a_k, -1.0, 1.0),
                         state_.k_lim + step * std::clamp(a_klim, -1.0, 1.0));
  return true;
}

}  // namespace scape
