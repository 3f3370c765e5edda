// First-order low-pass filter with exact (zero-order-hold) discretisation.
#pragma once

#include <cmath>

namespace scape {

// Exact discretisation of  tau * dy/dt = u - y  with u held over the step dt:
//   y[n] = y[n-1] + alpha * (u[n] - y[n-1]),   alpha = 1 - exp(-dt / tau).
// tau <= 0 means no filtering (alpha = 1). Works for double and fixed-size Eigen vectors.
inline double low_pass_alpha(double dt, double tau) noexcept {
  if (!(tau > 0.0)) return 1.0;
  return 1.0 - std::exp(-dt / tau);
}

template <typename T>
class LowPassFilter {
 public:
  LowPassFilter() = default;
  LowPassFilter(double dt, double tau, const T& initial) : alpha_(low_pass_alpha(dt, tau)), y_(initial) {}

  void reset(const T& value) noexcept { y_ = value; }
  const T& update(const T& u) noexcept {
    y_ = y_ + alpha_ * (u - y_);
    return y_;
  }
  const T& value() const noexcept { return y_; }
  double alpha() const noexcept { return alpha_; }

 private:
  double alpha_ = 1.0;
  T y_{};
};

}  // namespace scape
