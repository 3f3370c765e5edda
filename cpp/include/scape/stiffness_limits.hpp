// The stiffness rules every task shares: the clamp of (k, k_lim) and the incremental stiffness
// command of the SCAPE action space. Both are allocation-free and never throw after construction.
#pragma once

#include <optional>

namespace scape {

// k and k_lim after the clamp.
struct Stiffness {
  double k = 0.0;
  double k_lim = 0.0;
};

// k_lim is clamped to [k_lim_min, k_max] first, then k to [0, k_lim]. k_lim_min defaults to k_max/25
// and may be set per task anywhere in (0, k_max]. k and k_lim are in the task's stiffness unit (k = k_max
// is the passive stiffness of the actuators).
class StiffnessLimits {
 public:
  static constexpr double kDefaultFloorRatio = 25.0;  // default k_lim_min = k_max / 25

  // Throws std::invalid_argument unless k_max is finite and > 0 and k_lim_min (when given) is in
  // (0, k_max].
  explicit StiffnessLimits(double k_max = 1.0, std::optional<double> k_lim_min = std::nullopt);

  // The clamp; the caller refuses non-finite values before (NaN passes through std::clamp).
  Stiffness clamp(double k, double k_lim) const noexcept;

  double k_max() const noexcept { return k_max_; }
  double k_lim_min() const noexcept { return k_lim_min_; }

 private:
  double k_max_;
  double k_lim_min_;
};

// Incremental stiffness command (the authors' env code, step 3): per action, with a_k and a_klim clipped to
// [-1, 1],  k_lim <- clamp(k_lim + 0.2 k_max a_klim)  and then  k <- clamp(k + 0.2 k_max a_k), using
// StiffnessLimits::clamp. Starts at k = k_lim = k_max.
class StiffnessCommand {
 public:
  static constexpr double kRate = 0.2;  // change per unit action, in units of k_max

  explicit StiffnessCommand(const StiffnessLimits& limits);

  void reset() noexcept;  // k = k_lim = k_max
  // Returns false and changes nothing when a_k or a_klim is not finite.
  bool apply(double a_k, double a_klim) noexcept;

  double k() const noexcept { return state_.k; }
  double k_lim() const noexcept { return state_.k_lim; }
  const Stiffness& stiffness() const noexcept { return state_; }
  const StiffnessLimits& limits() const noexcept { return limits_; }

 private:
  StiffnessLimits limits_;
  Stiffness state_;
};

}  // namespace scape
