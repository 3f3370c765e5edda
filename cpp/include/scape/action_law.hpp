// The paper's incremental action rule for NuFingers (the authors' env code, steps 1-3): a policy action in
// [-1, 1]^n (n = 2: [a_l, a_theta]; n = 4: [a_l, a_theta, a_k, a_klim]) moves clipped accumulators
// (L, Theta) and the stiffness pair (k, k_lim) (StiffnessCommand); the result is the controller set-point.
#pragma once

#include "scape/stiffness_limits.hpp"
#include "scape/types.hpp"

namespace scape {

class ActionLaw {
 public:
  static constexpr double kInitialL = 0.08;           // m (both fingers get l_d = L/2)
  static constexpr double kLimitL = 0.16;             // |L| <= 0.16 m, i.e. |l_d| <= 0.08 m
  static constexpr double kLimitTheta = 1.0471975511965976;  // |Theta| <= pi/3 rad
  static constexpr double kStepL = 0.02;              // |dl| <= 0.02 m per action
  static constexpr double kStepTheta = 0.05235987755982988;  // |dtheta| <= pi/60 rad per action
  static constexpr double kScaleL = 50.0;             // dl = a_l / 50
  static constexpr double kScaleTheta = 20.0;         // dtheta = a_theta / 20
  static constexpr double kStiffnessRate = StiffnessCommand::kRate;  // dk = 0.2 k_max a (per action)

  // Throws std::invalid_argument unless k_max is finite and > 0.
  explicit ActionLaw(double k_max = 1.0);

  // L = 0.08, Theta = 0, k = k_lim = k_max.
  void reset() noexcept;

  // Applies one action of n = 2 or 4 entries (each clipped to [-1, 1]). Returns false and changes
  // nothing when n is not 2 or 4 or an entry is not finite. On success writes the set-point
  // x_d = [L/2, Theta, L/2, Theta] and the new k, k_lim (n = 2 keeps k = k_lim = k_max).
  bool apply(const double* action, int n, Vec4& x_d, double& k, double& k_lim) noexcept;

  Vec4 setpoint() const noexcept;
  double L() const noexcept { return L_; }
  double theta() const noexcept { return theta_; }
  double k() const noexcept { return stiffness_.k(); }
  double k_lim() const noexcept { return stiffness_.k_lim(); }
  double k_max() const noexcept { return stiffness_.limits().k_max(); }
  double k_lim_min() const noexcept { return stiffness_.limits().k_lim_min(); }

 private:
  StiffnessCommand stiffness_;  // the (k, k_lim) rule shared with every task
  double L_ = kInitialL, theta_ = 0.0;
};

}  // namespace scape
