// Python bindings of the stiffness controller and its config, the stiffness rules, the fingertip
// kinematics and the action law. numpy in, numpy out; shapes are checked and reported as ValueError.
#include <chrono>
#include <cmath>
#include <optional>
#include <string>
#include <vector>

#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>
#include <pybind11/stl.h>

#include "arrays.hpp"
#include "scape/action_law.hpp"
#include "scape/finger_kinematics.hpp"
#include "scape/stiffness_controller.hpp"
#include "scape/stiffness_limits.hpp"

namespace py = pybind11;

namespace scape::bindings {
namespace {

// Per-block matrices as one array (blocks, s, s) when all blocks have the size s, else (n, n).
py::array_t<double> from_blocks(const std::vector<DofMat>& blocks) {
  const py::ssize_t count = static_cast<py::ssize_t>(blocks.size());
  const py::ssize_t s = count ? blocks[0].rows() : 0;
  py::array_t<double> out({count, s, s});
  auto o = out.mutable_unchecked<3>();
  for (py::ssize_t b = 0; b < count; ++b)
    for (py::ssize_t i = 0; i < s; ++i)
      for (py::ssize_t j = 0; j < s; ++j) o(b, i, j) = blocks[b](i, j);
  return out;
}

std::string blocks_shape(const std::vector<DofMat>& blocks) {
  const auto s = std::to_string(blocks.empty() ? 0 : blocks[0].rows());
  return "(" + std::to_string(blocks.size()) + ", " + s + ", " + s + ")";
}

// Replaces the blocks by an array of the same shape (blocks, s, s).
std::vector<DofMat> to_blocks(const py::handle& obj, const char* name, const std::vector<DofMat>& like) {
  const std::string want = blocks_shape(like);
  Array a = numeric(obj, name, want);
  const py::ssize_t s = like.empty() ? 0 : like[0].rows();
  if (a.ndim() != 3 || a.shape(0) != static_cast<py::ssize_t>(like.size()) || a.shape(1) != s || a.shape(2) != s)
    throw py::value_error(std::string(name) + " must have shape " + want + ", got " + shape_of(a));
  std::vector<DofMat> m(like.size(), DofMat::Zero(s, s));
  for (std::size_t b = 0; b < like.size(); ++b)
    for (py::ssize_t i = 0; i < s; ++i)
      for (py::ssize_t j = 0; j < s; ++j) m[b](i, j) = a.at(b, i, j);
  return m;
}

std::vector<DofMat> jacobian_blocks(const StiffnessController& c) {
  std::vector<DofMat> blocks;
  for (int b = 0; b < c.layout().blocks(); ++b) blocks.push_back(c.task_jacobian(b));
  return blocks;
}

bool uniform_blocks(const TaskLayout& layout) {
  for (const int s : layout.block_sizes)
    if (s != layout.block_sizes[0]) return false;
  return true;
}

#define SCAPE_DOF_FIELD(cls, field, doc)                                                           \
  cls.def_property(                                                                                \
      #field, [](const ControllerConfig& c) { return from_vec(c.field); },                         \
      [](ControllerConfig& c, const py::object& v) {                                               \
        c.field = to_dof(v, #field, static_cast<int>(c.field.size()));                             \
      },                                                                                           \
      doc)

void bind_config(py::module_& m) {
  py::class_<ControllerConfig> cls(m, "ControllerConfig", R"doc(
Configuration of the stiffness controller: the task map, its sizes and the robot's limits. The default
is NuFingers-shaped: joints [L1, L2, R1, R2] (rad), actuators [T1_L, T2_L, T1_R, T2_R] (tendon
displacement, m), task [l_L, theta_L, l_R, theta_R] (m, rad); build it with
scape.tasks.nufingers.robot.nufingers_controller_config() (from the YAML) or _core.nufingers_config(urdf_path).
ControllerConfig.joint_space(...) builds a joint-space one (x = q). Validated when a
StiffnessController is built.)doc");
  cls.def(py::init<>());
  cls.def_readwrite("urdf_path", &ControllerConfig::urdf_path, "URDF file read by Pinocchio (str).");
  cls.def_readwrite("tip_frames", &ControllerConfig::tip_frames, "Fingertip frame names [left, right].");
  cls.def_readwrite("joint_names", &ControllerConfig::joint_names, "URDF joint names [L1, L2, R1, R2].");
  cls.def_property(
      "routing", [](const ControllerConfig& c) { return from_blocks(c.routing); },
      [](ControllerConfig& c, const py::object& v) { c.routing = to_blocks(v, "routing", c.routing); },
      "Routing R per task-map block, shape (blocks, s, s) [block, actuator, joint]: a_b = R_b q_b. "
      "NuFingers: (2, 2, 2) tendon routing in m/rad; joint space: identity (n, 1, 1).");
  SCAPE_DOF_FIELD(cls, series_stiffness, "Series stiffness K_a per actuator, shape (n,) (N/m or N m/rad).");
  SCAPE_DOF_FIELD(cls, joint_lower, "Lower joint limits, shape (n,).");
  SCAPE_DOF_FIELD(cls, joint_upper, "Upper joint limits, shape (n,).");
  SCAPE_DOF_FIELD(cls, actuator_lower, "Lower actuator limits, shape (n,) (NuFingers tendon m).");
  SCAPE_DOF_FIELD(cls, actuator_upper, "Upper actuator limits, shape (n,) (NuFingers tendon m).");
  SCAPE_DOF_FIELD(cls, task_damping,
                   "Task damping D, shape (n,); grasp entries scaled by k/k_max; default 0 (off).");
  cls.def_property(
      "object_centre", [](const ControllerConfig& c) { return from_vec(c.object_centre); },
      [](ControllerConfig& c, const py::object& v) { c.object_centre = to_vec<2>(v, "object_centre"); },
      "Object centre in the world xy-plane, shape (2,) (m).");
  cls.def_property(
      "grasp_axes",
      [](const ControllerConfig& c) {
        py::array_t<double> out({kFingers, 2});
        auto o = out.mutable_unchecked<2>();
        for (int f = 0; f < kFingers; ++f)
          for (int i = 0; i < 2; ++i) o(f, i) = c.grasp_axes[f][i];
        return out;
      },
      [](ControllerConfig& c, const py::object& v) {
        Array a = Array::ensure(v);
        if (!a || a.ndim() != 2 || a.shape(0) != 2 || a.shape(1) != 2) {
          PyErr_Clear();
          throw py::value_error("grasp_axes must have shape (2, 2) [finger, xy]");
        }
        for (int f = 0; f < kFingers; ++f) c.grasp_axes[f] = Vec2(a.at(f, 0), a.at(f, 1));
      },
      "Unit grasp axis u per finger (world xy, from the object centre towards the finger), shape (2, 2).");
  cls.def_readwrite("k_max", &ControllerConfig::k_max, "Stiffness unit; k = k_max is the passive stiffness.");
  cls.def_readwrite("k_lim_min", &ControllerConfig::k_lim_min,
                    "Floor of k_lim, in (0, k_max]; None = k_max / 25.");
  cls.def_readwrite("grasp", &ControllerConfig::grasp,
                    "Joint-space map: grasp-direction entries (scaled by k/k_max), list of bool; empty = all.");
  cls.def_property_readonly(
      "task_map",
      [](const ControllerConfig& c) {
        return std::string(c.task_map == TaskMapKind::kPolarFingertips ? "polar_fingertips" : "joint_identity");
      },
      "The task map: 'polar_fingertips' (NuFingers) or 'joint_identity' (x = q).");
  cls.def_property_readonly("size", &ControllerConfig::size, "Task size n.");
  cls.def_static(
      "joint_space",
      [](const py::object& series_stiffness, const py::object& joint_lower, const py::object& joint_upper,
         const py::object& actuator_lower, const py::object& actuator_upper, double k_max,
         std::optional<double> k_lim_min, double dt, double force_filter_tau, const py::object& grasp) {
        const DofVec ka = to_dof(series_stiffness, "series_stiffness");
        const int n = static_cast<int>(ka.size());
        std::vector<bool> mask;
        if (!grasp.is_none()) mask = grasp.cast<std::vector<bool>>();
        if (!mask.empty() && static_cast<int>(mask.size()) != n)
          throw py::value_error("grasp must have " + std::to_string(n) + " entries");
        return joint_space_config(ka, to_dof(joint_lower, "joint_lower", n), to_dof(joint_upper, "joint_upper", n),
                                  to_dof(actuator_lower, "actuator_lower", n),
                                  to_dof(actuator_upper, "actuator_upper", n), k_max, k_lim_min, dt,
                                  force_filter_tau, mask);
      },
      py::arg("series_stiffness"), py::arg("joint_lower"), py::arg("joint_upper"), py::arg("actuator_lower"),
      py::arg("actuator_upper"), py::arg("k_max"), py::arg("k_lim_min") = py::none(), py::arg("dt") = 0.002,
      py::arg("force_filter_tau") = 0.05, py::arg("grasp") = py::none(),
      "A joint-space config: identity task map and routing (x = q), n = len(series_stiffness) <= 8 joints, "
      "each driven by a position servo of stiffness K_a (N/m or N m/rad). grasp: which entries k/k_max "
      "scales (default all). k_lim_min: floor of k_lim (default k_max / 25).");
  cls.def_property(
      "force_estimate",
      [](const ControllerConfig& c) {
        return std::string(c.force_estimate == ForceEstimate::kCommandedForce ? "commanded" : "deflection");
      },
      [](ControllerConfig& c, const std::string& v) {
        if (v == "deflection")
          c.force_estimate = ForceEstimate::kSpringDeflection;
        else if (v == "commanded")
          c.force_estimate = ForceEstimate::kCommandedForce;
        else
          throw py::value_error("force_estimate must be 'deflection' or 'commanded', got '" + v + "'");
      },
      "What the force estimate reads: 'deflection' (default): the series spring's deflection "
      "K_a (a_cmd - R q) through J^-T, after the joint-limit rule (about 0 at a limit); 'commanded': "
      "the spring force the law asks for, k (x_d - x) - D xdot, before that rule (at a limit, the "
      "commanded push). Elsewhere the two agree.");
  cls.def_readwrite("dt", &ControllerConfig::dt, "Control period (s).");
  cls.def_readwrite("force_filter_tau", &ControllerConfig::force_filter_tau,
                    "Force-estimate low-pass time constant (s); 0 disables the filter.");
  cls.def_readwrite("singular_threshold", &ControllerConfig::singular_threshold,
                    "Damped inverse of J is used when its smallest singular value is below this.");
  cls.def_readwrite("damping_lambda", &ControllerConfig::damping_lambda,
                    "Largest damping lambda of the damped inverse (reached at a singularity).");
  cls.def("__repr__", [](const ControllerConfig& c) {
    const std::string map = c.task_map == TaskMapKind::kPolarFingertips ? "polar_fingertips" : "joint_identity";
    return "ControllerConfig(task_map=" + map + ", size=" + std::to_string(c.size()) + ", urdf_path='" + c.urdf_path + "', k_max=" + std::to_string(c.k_max) +
           ", dt=" + std::to_string(c.dt) + ", force_filter_tau=" + std::to_string(c.force_filter_tau) + ")";
  });

  m.def("nufingers_config", &nufingers_config, py::arg("urdf_path"), py::arg("dt") = 0.002,
        py::arg("force_filter_tau") = 0.05,
        "The built-in NuFingers ControllerConfig (same values as hardware/nufingers/nufingers.yaml).");
}

void bind_kinematics(py::module_& m) {
  py::class_<FingerKinematics>(m, "FingerKinematics", R"doc(
Fingertip forward kinematics of NuFingers from the URDF (Pinocchio).)doc")
      .def(py::init([](const std::string& urdf_path, const py::object& tip_frames, const py::object& joint_names) {
             auto tips = tip_frames.is_none() ? default_tip_frames()
                                              : tip_frames.cast<std::array<std::string, kFingers>>();
             auto joints = joint_names.is_none() ? default_joint_names()
                                                 : joint_names.cast<std::array<std::string, kJoints>>();
             return std::make_unique<FingerKinematics>(urdf_path, tips, joints);
           }),
           py::arg("urdf_path"), py::arg("tip_frames") = py::none(), py::arg("joint_names") = py::none())
      .def(
          "tip_positions",
          [](FingerKinematics& k, const py::object& q) {
            k.update(to_vec<4>(q, "q"));
            py::array_t<double> out({kFingers, 3});
            auto o = out.mutable_unchecked<2>();
            for (int f = 0; f < kFingers; ++f)
              for (int i = 0; i < 3; ++i) o(f, i) = k.tip_position(f)[i];
            return out;
          },
          py::arg("q"), "Fingertip positions in the world frame, shape (2, 3) [left, right] (m), at q (4,) rad.")
      .def(
          "tip_jacobians",
          [](FingerKinematics& k, const py::object& q) {
            k.update(to_vec<4>(q, "q"));
            py::array_t<double> out({kFingers, 3, kJoints});
            auto o = out.mutable_unchecked<3>();
            for (int f = 0; f < kFingers; ++f)
              for (int i = 0; i < 3; ++i)
                for (int j = 0; j < kJoints; ++j) o(f, i, j) = k.tip_jacobian(f)(i, j);
            return out;
          },
          py::arg("q"),
          "World-aligned translational fingertip Jacobians d p_tip / d q, shape (2, 3, 4) "
          "[finger, world xyz, joint L1 L2 R1 R2] (m/rad), at q (4,) rad.")
      .def_property_readonly("urdf_path", &FingerKinematics::urdf_path);
}

void bind_stiffness_controller(py::module_& m) {
  py::class_<StiffnessController>(m, "StiffnessController", R"doc(
The SCAPE stiffness controller (C++), one law for every task map. Sizes are the task's n
(NuFingers: 4, task x_d = [l_L, theta_L, l_R, theta_R] in m, rad; joint space: x_d = joint targets).
update(q, actuator_pos) returns the actuator command (n,). k_lim is clamped to [k_lim_min, k_max] and
k to [0, k_lim]. Non-finite input faults the controller: update() then returns the last good command
until reset().)doc")
      .def(py::init<const ControllerConfig&>(), py::arg("config"))
      .def("reset", &StiffnessController::reset,
           "Clear the fault, the force filter, the held command; set-point back to hold, k = k_lim = k_max.")
      .def(
          "set_setpoint",
          [](StiffnessController& c, const py::object& x_d, double k, double k_lim) {
            const DofVec target = to_dof(x_d, "x_d", c.size());
            const bool was_faulted = c.faulted();
            const bool ok = c.set_setpoint(target, k, k_lim);
            if (!ok && !was_faulted) {
              throw py::value_error("set_setpoint: x_d, k and k_lim must be finite (x_d=" +
                                    std::string(py::str(x_d)) + ", k=" + std::to_string(k) +
                                    ", k_lim=" + std::to_string(k_lim) + "); the controller is now faulted");
            }
            return ok;
          },
          py::arg("x_d"), py::arg("k"), py::arg("k_lim"),
          "Set x_d (n,) in task order (NuFingers [m, rad, m, rad]), k and k_lim (units of k_max). Returns True when accepted, False "
          "when the controller is already faulted. Non-finite values raise ValueError (and fault the controller).")
      .def(
          "update",
          [](StiffnessController& c, const py::object& q, const py::object& a) {
            DofVec cmd;
            c.update(to_dof(q, "q", c.size()), to_dof(a, "actuator_pos", c.size()), cmd);
            return from_vec(cmd);
          },
          py::arg("q"), py::arg("actuator_pos"),
          "One control cycle: q (n,), measured actuator positions (n,) -> actuator command (n,). "
          "When faulted it returns the last good command (check .faulted).")
      .def_property_readonly("task_position", [](const StiffnessController& c) { return from_vec(c.task_position()); },
                             "Task coordinates x, shape (n,) (NuFingers [l_L, theta_L, l_R, theta_R] in m, rad).")
      .def_property_readonly("force_estimate", [](const StiffnessController& c) { return from_vec(c.force_estimate()); },
                             "Filtered series-elastic force estimate J^-T R^T K_a (a - R q), shape (n,). NuFingers "
                             "[F_l_L, F_t_L, F_l_R, F_t_R]: radial N (+ away from the object), tangential N m.")
      .def_property_readonly("force_estimate_raw", [](const StiffnessController& c) { return from_vec(c.force_estimate_raw()); },
                             "Unfiltered force estimate, shape (n,), same units.")
      .def_property_readonly("task_stiffness", [](const StiffnessController& c) { return from_vec(c.task_stiffness()); },
                             "Commanded diagonal task stiffness, shape (n,); grasp entries scaled by k/k_max.")
      .def_property_readonly("passive_task_stiffness",
                             [](const StiffnessController& c) { return from_vec(c.passive_task_stiffness()); },
                             "Diagonal of the passive task stiffness J^-T R^T K_a R J^-1, shape (n,).")
      .def_property_readonly("desired_force", [](const StiffnessController& c) { return from_vec(c.desired_force()); },
                             "F_d = K (x_d - x) - D xdot, shape (n,).")
      .def_property_readonly("joint_torque", [](const StiffnessController& c) { return from_vec(c.joint_torque()); },
                             "tau = J^T F_d after the joint-limit rule, shape (n,).")
      .def_property_readonly("actuator_command", [](const StiffnessController& c) { return from_vec(c.actuator_command()); },
                             "Last good actuator command, shape (n,).")
      .def_property_readonly("setpoint", [](const StiffnessController& c) { return from_vec(c.setpoint()); },
                             "Current x_d, shape (n,).")
      .def_property_readonly("task_jacobian",
                             [](const StiffnessController& c) {
                               if (uniform_blocks(c.layout())) return from_blocks(jacobian_blocks(c));
                               return from_blocks({c.task_jacobian()});  // (1, n, n)
                             },
                             "Task Jacobian blocks d x_b / d q_b, shape (blocks, s, s) [block, task entry, joint]; NuFingers "
                             "(2, 2, 2) [finger, (l, theta), joint] (m/rad, 1).")
      .def_property_readonly("size", &StiffnessController::size, "Task size n (joints = actuators = task entries).")
      .def_property_readonly("k", &StiffnessController::k)
      .def_property_readonly("k_lim", &StiffnessController::k_lim)
      .def_property_readonly("k_max", &StiffnessController::k_max)
      .def_property_readonly("k_lim_min", &StiffnessController::k_lim_min)
      .def_property_readonly("faulted", &StiffnessController::faulted)
      .def_property_readonly("fault", [](const StiffnessController& c) { return std::string(to_string(c.fault())); },
                             "Why the controller is faulted ('none' when it is not).")
      .def_property_readonly("saturated", &StiffnessController::saturated,
                             "True when the last command was clamped to the actuator limits.")
      .def_property_readonly("joint_limited", &StiffnessController::joint_limited,
                             "True when the joint-limit rule dropped a torque in the last update.")
      .def_property_readonly("config", &StiffnessController::config);

  m.def(
      "time_controller_update",
      [](StiffnessController& c, const py::object& q, const py::object& a, long n_cycles) {
        if (n_cycles < 1) throw py::value_error("n_cycles must be >= 1");
        const DofVec qv = to_dof(q, "q", c.size());
        const DofVec av = to_dof(a, "actuator_pos", c.size());
        DofVec cmd = DofVec::Zero(c.size());
        double sink = 0.0;
        std::chrono::steady_clock::duration elapsed{};
        {
          py::gil_scoped_release release;
          const auto start = std::chrono::steady_clock::now();
          for (long i = 0; i < n_cycles; ++i) {
            c.update(qv, av, cmd);
            sink += cmd[0];
          }
          elapsed = std::chrono::steady_clock::now() - start;
        }
        if (!std::isfinite(sink)) throw py::value_error("time_controller_update: non-finite command");
        return std::chrono::duration<double>(elapsed).count() / static_cast<double>(n_cycles);
      },
      py::arg("controller"), py::arg("q"), py::arg("actuator_pos"), py::arg("n_cycles") = 100000,
      "Run controller.update(q, actuator_pos) n_cycles times inside C++; returns seconds per update.");
}

py::tuple stiffness_tuple(const Stiffness& s) { return py::make_tuple(s.k, s.k_lim); }

void bind_stiffness_rules(py::module_& m) {
  py::class_<StiffnessLimits>(m, "StiffnessLimits", R"doc(
The stiffness clamp every task shares: k_lim to [k_lim_min, k_max], then k to [0, k_lim].
k_lim_min defaults to k_max / 25.)doc")
      .def(py::init<double, std::optional<double>>(), py::arg("k_max") = 1.0, py::arg("k_lim_min") = py::none())
      .def("clamp", [](const StiffnessLimits& l, double k, double k_lim) { return stiffness_tuple(l.clamp(k, k_lim)); },
           py::arg("k"), py::arg("k_lim"), "Returns the clamped (k, k_lim).")
      .def_property_readonly("k_max", &StiffnessLimits::k_max)
      .def_property_readonly("k_lim_min", &StiffnessLimits::k_lim_min);

  py::class_<StiffnessCommand>(m, "StiffnessCommand", R"doc(
Incremental stiffness command: per action (a_k, a_klim), each clipped to [-1, 1],
k_lim += 0.2 k_max a_klim (clamped to [k_lim_min, k_max]), then k += 0.2 k_max a_k (clamped to [0, k_lim]).
Starts (and resets) at k = k_lim = k_max.)doc")
      .def(py::init([](double k_max, std::optional<double> k_lim_min) {
             return StiffnessCommand(StiffnessLimits(k_max, k_lim_min));
           }),
           py::arg("k_max") = 1.0, py::arg("k_lim_min") = py::none())
      .def("reset", &StiffnessCommand::reset, "k = k_lim = k_max.")
      .def(
          "apply",
          [](StiffnessCommand& c, double a_k, double a_klim) {
            if (!c.apply(a_k, a_klim)) throw py::value_error("StiffnessCommand.apply: a_k and a_klim must be finite");
            return stiffness_tuple(c.stiffness());
          },
          py::arg("a_k"), py::arg("a_klim"), "Apply one action; returns the new (k, k_lim).")
      .def_property_readonly("k", &StiffnessCommand::k)
      .def_property_readonly("k_lim", &StiffnessCommand::k_lim)
      .def_property_readonly("k_max", [](const StiffnessCommand& c) { return c.limits().k_max(); })
      .def_property_readonly("k_lim_min", [](const StiffnessCommand& c) { return c.limits().k_lim_min(); })
      .def_property_readonly("rate", [](const StiffnessCommand&) { return StiffnessCommand::kRate; },
                             "Change per unit action, in units of k_max (0.2).");
}

void bind_action_law(py::module_& m) {
  py::class_<ActionLaw>(m, "ActionLaw", R"doc(
NuFingers incremental action rule: action (2,) [a_l, a_theta] or (4,) [a_l, a_theta, a_k, a_klim] in
[-1, 1] (clipped) -> set-point x_d = [L/2, Theta, L/2, Theta] (m, rad), k, k_lim.)doc")
      .def(py::init<double>(), py::arg("k_max") = 1.0)
      .def("reset", &ActionLaw::reset, "L = 0.08 m, Theta = 0, k = k_lim = k_max.")
      .def(
          "apply",
          [](ActionLaw& law, const py::object& action) {
            Array a = Array::ensure(action);
            if (!a) {
              PyErr_Clear();
              throw py::value_error("action must be an array of numbers with shape (2,) or (4,)");
            }
            if (a.ndim() != 1 || (a.shape(0) != 2 && a.shape(0) != 4))
              throw py::value_error("action must have shape (2,) or (4,), got " + shape_of(a));
            Vec4 x_d;
            double k = 0.0, k_lim = 0.0;
            if (!law.apply(a.data(), static_cast<int>(a.shape(0)), x_d, k, k_lim))
              throw py::value_error("action must be finite, got " + std::string(py::str(action)));
            return py::make_tuple(from_vec(x_d), k, k_lim);
          },
          py::arg("action"), "Apply one action; returns (x_d (4,) [m, rad, m, rad], k, k_lim).")
      .def_property_readonly("L", &ActionLaw::L, "Accumulated grasp length L (m), in [-0.16, 0.16].")
      .def_property_readonly("theta", &ActionLaw::theta, "Accumulated angle Theta (rad), in [-pi/3, pi/3].")
      .def_property_readonly("k", &ActionLaw::k)
      .def_property_readonly("k_lim", &ActionLaw::k_lim)
      .def_property_readonly("k_max", &ActionLaw::k_max)
      .def_property_readonly("k_lim_min", &ActionLaw::k_lim_min)
      .def_property_readonly("setpoint", [](const ActionLaw& law) { return from_vec(law.setpoint()); },
                             "x_d = [L/2, Theta, L/2, Theta], shape (4,).");
}

}  // namespace

void bind_controller(py::module_& m) {
  bind_config(m);
  bind_kinematics(m);
  bind_stiffness_controller(m);
  bind_stiffness_rules(m);
  bind_action_law(m);
}

}  // namespace scape::bindings
