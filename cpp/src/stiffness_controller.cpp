// The stiffness law of stiffness_controller.hpp: validation, set-point, per-block law (block_law.hpp),
// faults and commit. See docs/controller.md for the derivation.
#include "scape/stiffness_controller.hpp"

#include <cmath>
#include <stdexcept>
#include <string>
#include <utility>

#include "block_law.hpp"

namespace scape {
namespace {

void require(bool ok, const std::string& field, const std::string& what) {
  if (!ok) throw std::invalid_argument("ControllerConfig." + field + ": " + what);
}

bool sized_and_finite(const DofVec& v, int n) noexcept { return v.size() == n && v.allFinite(); }

// Blocks are 1x1 or 2x2 (TaskLayout::kMaxBlockSize).
double block_determinant(const DofMat& m) noexcept { return m.rows() == 1 ? m(0, 0) : Mat2(m).determinant(); }

DofMat block_inverse_transpose(const DofMat& m) noexcept {
  if (m.rows() == 1) return detail::inverse_transpose<1>(m);
  return detail::inverse_transpose<2>(m);
}

StiffnessLimits limits_of(const ControllerConfig& c) {
  require(std::isfinite(c.k_max) && c.k_max > 0.0, "k_max", "must be finite and > 0");
  if (c.k_lim_min)
    require(std::isfinite(*c.k_lim_min) && *c.k_lim_min > 0.0 && *c.k_lim_min <= c.k_max, "k_lim_min",
            "must be in (0, k_max]");
  return StiffnessLimits(c.k_max, c.k_lim_min);
}

}  // namespace

const char* to_string(ControllerFault fault) noexcept {
  switch (fault) {
    case ControllerFault::kNone: return "none";
    case ControllerFault::kNonFiniteSetpoint: return "non-finite set-point";
    case ControllerFault::kNonFiniteInput: return "non-finite joint or actuator measurement";
    case ControllerFault::kNumerical: return "numerical failure (the task map could not be evaluated)";
  }
  return "unknown";
}

StiffnessController::StiffnessController(const ControllerConfig& config)
    : StiffnessController(config, nullptr) {}

StiffnessController::StiffnessController(const ControllerConfig& config, std::unique_ptr<TaskMap> task_map)
    : config_(config), limits_(limits_of(config)) {
  if (config_.task_damping.size() == 0) config_.task_damping = DofVec::Zero(config_.size());  // empty = off
  validate();
  task_map_ = task_map ? std::move(task_map) : make_task_map(config_);
  require(task_map_->size() == config_.size(), "series_stiffness", "size differs from the task map's");
  require(static_cast<int>(config_.routing.size()) == layout().blocks(), "routing",
          "needs one matrix per task-map block");
  for (int b = 0; b < layout().blocks(); ++b) {
    const DofMat& r = config_.routing[b];
    const std::string name = "routing[" + std::to_string(b) + "]";
    const int s = layout().block_sizes[b];
    require(r.rows() == s && r.cols() == s, name, "must be " + std::to_string(s) + "x" + std::to_string(s));
    require(r.allFinite(), name, "must be finite");
    require(std::abs(block_determinant(r)) > 1e-12, name, "must be invertible");
    routing_inv_t_.push_back(block_inverse_transpose(r));
  }
  for (auto& axis : config_.grasp_axes) axis.normalize();
  force_filter_ = LowPassFilter<DofVec>(config_.dt, config_.force_filter_tau, DofVec::Zero(size()));
  x_ = x_prev_ = x_d_ = DofVec::Zero(size());
  force_raw_ = k_task_ = k_passive_ = f_d_ = tau_ = a_cmd_ = DofVec::Zero(size());
  j_task_ = DofMat::Zero(size(), size());
  reset();
}

StiffnessController::~StiffnessController() = default;
StiffnessController::StiffnessController(StiffnessController&&) noexcept = default;
StiffnessController& StiffnessController::operator=(StiffnessController&&) noexcept = default;

void StiffnessController::validate() const {
  const ControllerConfig& c = config_;
  const int n = c.size();
  require(n > 0 && n <= kMaxDof, "series_stiffness", "size must be in [1, " + std::to_string(kMaxDof) + "]");
  require(c.series_stiffness.allFinite() && (c.series_stiffness.array() > 0.0).all(), "series_stiffness",
          "must be finite and > 0 (N/m)");
  require(sized_and_finite(c.joint_lower, n) && sized_and_finite(c.joint_upper, n) &&
              (c.joint_lower.array() < c.joint_upper.array()).all(),
          "joint_lower/joint_upper", "must be finite, of the task size, with lower < upper (rad)");
  require(sized_and_finite(c.actuator_lower, n) && sized_and_finite(c.actuator_upper, n) &&
              (c.actuator_lower.array() < c.actuator_upper.array()).all(),
          "actuator_lower/actuator_upper", "must be finite, of the task size, with lower < upper (m)");
  require(sized_and_finite(c.task_damping, n) && (c.task_damping.array() >= 0.0).all(), "task_damping",
          "must be finite, >= 0 and of the task size");
  require(c.object_centre.allFinite(), "object_centre", "must be finite (m)");
  require(std::isfinite(c.dt) && c.dt > 0.0, "dt", "must be finite and > 0 (s)");
  require(std::isfinite(c.force_filter_tau) && c.force_filter_tau >= 0.0, "force_filter_tau",
          "must be finite and >= 0 (s)");
  require(std::isfinite(c.singular_threshold) && c.singular_threshold > 0.0, "singular_threshold",
          "must be finite and > 0");
  require(std::isfinite(c.damping_lambda) && c.damping_lambda >= 0.0, "damping_lambda",
          "must be finite and >= 0");
}

DofMat StiffnessController::task_jacobian(int block) const noexcept {
  const int o = layout().block_offset(block);
  const int s = layout().block_sizes[block];
  return j_task_.block(o, o, s, s);
}

void StiffnessController::reset() noexcept {
  fault_ = ControllerFault::kNone;
  force_filter_.reset(DofVec::Zero(size()));
  force_raw_.setZero();
  x_d_.setZero();
  f_d_.setZero();
  tau_.setZero();
  k_ = k_lim_ = limits_.k_max();
  has_setpoint_ = has_command_ = has_previous_x_ = false;
  saturated_ = joint_limited_ = false;
}

void StiffnessController::trip(ControllerFault fault) noexcept {
  if (fault_ == ControllerFault::kNone) fault_ = fault;
}

bool StiffnessController::set_setpoint(const DofVec& x_d, double k, double k_lim) noexcept {
  if (faulted()) return false;
  if (!sized_and_finite(x_d, size()) || !std::isfinite(k) || !std::isfinite(k_lim)) {
    trip(ControllerFault::kNonFiniteSetpoint);
    return false;
  }
  x_d_ = x_d;
  const Stiffness s = limits_.clamp(k, k_lim);
  k_ = s.k;
  k_lim_ = s.k_lim;
  has_setpoint_ = true;
  return true;
}

bool StiffnessController::hold(const DofVec& q, DofVec& actuator_cmd) noexcept {
  if (!has_command_) {
    // Never commanded: the zero-force command R q where q is known, else the actuator rest position.
    DofVec rest = DofVec::Zero(size());
    if (sized_and_finite(q, size()))
      for (int b = 0, o = 0; b < layout().blocks(); o += layout().block_sizes[b], ++b) {
        const int s = layout().block_sizes[b];
        rest.segment(o, s) = config_.routing[b] * q.segment(o, s);
      }
    a_cmd_ = rest.cwiseMax(config_.actuator_lower).cwiseMin(config_.actuator_upper);
  }
  actuator_cmd = a_cmd_;
  return false;
}

bool StiffnessController::update(const Vec4& q, const Vec4& actuator_pos, Vec4& actuator_cmd) noexcept {
  DofVec cmd;
  const bool ok = update(DofVec(q), DofVec(actuator_pos), cmd);
  if (cmd.size() == kJoints) actuator_cmd = cmd;
  return ok;
}

bool StiffnessController::update(const DofVec& q, const DofVec& actuator_pos, DofVec& actuator_cmd) noexcept {
  const ControllerConfig& c = config_;
  const int n = size();
  if (faulted()) return hold(q, actuator_cmd);
  if (!sized_and_finite(q, n) || !sized_and_finite(actuator_pos, n)) {
    trip(ControllerFault::kNonFiniteInput);
    return hold(q, actuator_cmd);
  }
  DofVec x(n);
  DofMat jacobian(n, n);
  if (!task_map_->evaluate(q, x, jacobian)) {
    trip(ControllerFault::kNumerical);
    return hold(q, actuator_cmd);
  }

  const detail::CycleInputs in{q,      actuator_pos, x, jacobian, x_d_, x_prev_, layout(),
                               c.series_stiffness, c.task_damping, c.joint_lower, c.joint_upper,
                               k_ / limits_.k_max(), c.dt, c.singular_threshold, c.damping_lambda,
                               has_setpoint_, has_previous_x_,
                               c.force_estimate == ForceEstimate::kCommandedForce};
  detail::CycleOutputs out;
  out.k_passive = out.k_task = out.f_d = out.tau = out.a_cmd = out.force_raw = DofVec::Zero(n);
  for (int b = 0, o = 0; b < layout().blocks(); o += layout().block_sizes[b], ++b) {
    if (layout().block_sizes[b] == 1)
      detail::block_law<1>(o, c.routing[b], routing_inv_t_[b], in, out);
    else
      detail::block_law<2>(o, c.routing[b], routing_inv_t_[b], in, out);
  }

  if (!out.a_cmd.allFinite() || !out.force_raw.allFinite() || !x.allFinite()) {
    trip(ControllerFault::kNumerical);
    return hold(q, actuator_cmd);
  }
  const DofVec clamped = out.a_cmd.cwiseMax(c.actuator_lower).cwiseMin(c.actuator_upper);
  saturated_ = (clamped.array() != out.a_cmd.array()).any();
  joint_limited_ = out.joint_limited;

  // Commit.
  if (!has_setpoint_) {
    x_d_ = x;
    has_setpoint_ = true;
  }
  x_ = x;
  x_prev_ = x;
  has_previous_x_ = true;
  k_passive_ = out.k_passive;
  k_task_ = out.k_task;
  f_d_ = out.f_d;
  tau_ = out.tau;
  j_task_ = jacobian;
  force_raw_ = out.force_raw;
  force_filter_.update(out.force_raw);
  a_cmd_ = clamped;
  has_command_ = true;
  actuator_cmd = a_cmd_;
  return true;
}

}  // namespace scape
