// Python bindings of the stiffness controller, the fingertip kinematics and the action law.
// numpy in, numpy out; shapes are checked and reported as ValueError.
#include <chrono>
#include <cmath>
#include <sstream>
#include <string>

#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>
#include <pybind11/stl.h>

#include "scape/action_law.hpp"
#include "scape/finger_kinematics.hpp"
#include "scape/stiffness_controller.hpp"

namespace py = pybind11;

namespace scape::bindings {
namespace {

using Array = py::array_t<double, py::array::c_style | py::array::forcecast>;

std::string shape_of(const py::array& a) {
  std::ostringstream out;
  out << "(";
  for (py::ssize_t i = 0; i < a.ndim(); ++i) out << (i ? ", " : "") << a.shape(i);
  if (a.ndim() == 1) out << ",";
  out << ")";
  return out.str();
}

template <int N>
Eigen::Matrix<double, N, 1> to_vec(const py::handle& obj, const char* name) {
  Array a = Array::ensure(obj);
  if (!a) {
    PyErr_Clear();
    throw py::value_error(std::string(name) + " must be an array of numbers with shape (" +
                          std::to_string(N) + ",)");
  }
  if (a.ndim() != 1 || a.shape(0) != N)
    throw py::value_error(std::string(name) + " must have shape (" + std::to_string(N) + ",), got " +
                          shape_of(a));
  Eigen::Matrix<double, N, 1> v;
  for (int i = 0; i < N; ++i) v[i] = a.at(i);
  return v;
}

template <int N>
py::array_t<double> from_vec(const Eigen::Matrix<double, N, 1>& v) {
  py::array_t<double> out(N);
  auto m = out.mutable_unchecked<1>();
  for (int i = 0; i < N; ++i) m(i) = v[i];
  return out;
}

py::array_t<double> from_mat2_pair(const std::array<Mat2, kFingers>& m) {
  py::array_t<double> out({kFingers, 2, 2});
  auto o = out.mutable_unchecked<3>();
  for (int f = 0; f < kFingers; ++f)
    for (int i = 0; i < 2; ++i)
      for (int j = 0; j < 2; ++j) o(f, i, j) = m[f](i, j);
  return out;
}

std::array<Mat2, kFingers> to_mat2_pair(const py::handle& obj, const char* name) {
  Array a = Array::ensure(obj);
  if (!a) {
    PyErr_Clear();
    throw py::value_error(std::string(name) + " must be an array of numbers with shape (2, 2, 2)");
  }
  if (a.ndim() != 3 || a.shape(0) != 2 || a.shape(1) != 2 || a.shape(2) != 2)
    throw py::value_error(std::string(name) + " must have shape (2, 2, 2), got " + shape_of(a));
  std::array<Mat2, kFingers> m;
  for (int f = 0; f < kFingers; ++f)
    for (int i = 0; i < 2; ++i)
      for (int j = 0; j < 2; ++j) m[f](i, j) = a.at(f, i, j);
  return m;
}

#define SCAPE_VEC4_FIELD(cls, field, doc)                                                          \
  cls.def_property(                                                                                \
      #field, [](const ControllerConfig& c) { return from_vec<4>(c.field); },                      \
      [](ControllerConfig& c, const py::object& v) { c.field = to_vec<4>(v, #field); }, doc)

void bind_config(py::module_& m) {
  py::class_<ControllerConfig> cls(m, "ControllerConfig", R"doc(
Configuration of the stiffness controller. Orders: joints [L1, L2, R1, R2] (rad), actuators
[T1_L, T2_L, T1_R, T2_R] (tendon displacement, m), task [l_L, theta_L, l_R, theta_R] (m, rad).
Build the NuFingers one with scape.robot.nufingers_controller_config() (from the YAML) or
_core.nufingers_config(urdf_path). Validated when a StiffnessController is built.)doc");
  cls.def(py::init<>());
  cls.def_readwrite("urdf_path", &ControllerConfig::urdf_path, "URDF file read by Pinocchio (str).");
  cls.def_readwrite("tip_frames", &ControllerConfig::tip_frames, "Fingertip frame names [left, right].");
  cls.def_readwrite("joint_names", &ControllerConfig::joint_names, "URDF joint names [L1, L2, R1, R2].");
  cls.def_property(
      "routing", [](const ControllerConfig& c) { return from_mat2_pair(c.routing); },
      [](ControllerConfig& c, const py::object& v) { c.routing = to_mat2_pair(v, "routing"); },
      "Tendon routing R per finger, shape (2, 2, 2) [finger, tendon, joint]: a_f = R_f q_f (m/rad).");
  SCAPE_VEC4_FIELD(cls, series_stiffness, "Series (tendon) stiffness K_a per actuator, shape (4,) (N/m).");
  SCAPE_VEC4_FIELD(cls, joint_lower, "Lower joint limits, shape (4,) (rad).");
  SCAPE_VEC4_FIELD(cls, joint_upper, "Upper joint limits, shape (4,) (rad).");
  SCAPE_VEC4_FIELD(cls, actuator_lower, "Lower actuator (tendon) limits, shape (4,) (m).");
  SCAPE_VEC4_FIELD(cls, actuator_upper, "Upper actuator (tendon) limits, shape (4,) (m).");
  SCAPE_VEC4_FIELD(cls, task_damping,
                   "Task damping D, shape (4,) (N s/m radial, N m s/rad tangential); default 0 (off).");
  cls.def_property(
      "object_centre", [](const ControllerConfig& c) { return from_vec<2>(c.object_centre); },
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
  cls.def_readwrite("dt", &ControllerConfig::dt, "Control period (s).");
  cls.def_readwrite("force_filter_tau", &ControllerConfig::force_filter_tau,
                    "Force-estimate low-pass time constant (s); 0 disables the filter.");
  cls.def_readwrite("singular_threshold", &ControllerConfig::singular_threshold,
                    "Damped inverse of J is used when its smallest singular value is below this.");
  cls.def_readwrite("damping_lambda", &ControllerConfig::damping_lambda,
                    "Largest damping lambda of the damped inverse (reached at a singularity).");
  cls.def("__repr__", [](const ControllerConfig& c) {
    return "ControllerConfig(urdf_path='" + c.urdf_path + "', k_max=" + std::to_string(c.k_max) +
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
The SCAPE stiffness controller (C++). Set-point: x_d = [l_L, theta_L, l_R, theta_R] (m, rad), k, k_lim
(units of k_max). update(q, actuator_pos) returns the actuator (tendon) command (4,) in m.
k_lim is clamped to [k_max/25, k_max] and k to [0, k_lim]. Non-finite input faults the controller:
update() then returns the last good command until reset().)doc")
      .def(py::init<const ControllerConfig&>(), py::arg("config"))
      .def("reset", &StiffnessController::reset,
           "Clear the fault, the force filter, the held command; set-point back to hold, k = k_lim = k_max.")
      .def(
          "set_setpoint",
          [](StiffnessController& c, const py::object& x_d, double k, double k_lim) {
            const Vec4 target = to_vec<4>(x_d, "x_d");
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
          "Set x_d (4,) [m, rad, m, rad], k and k_lim (units of k_max). Returns True when accepted, False "
          "when the controller is already faulted. Non-finite values raise ValueError (and fault the controller).")
      .def(
          "update",
          [](StiffnessController& c, const py::object& q, const py::object& a) {
            Vec4 cmd;
            c.update(to_vec<4>(q, "q"), to_vec<4>(a, "actuator_pos"), cmd);
            return from_vec<4>(cmd);
          },
          py::arg("q"), py::arg("actuator_pos"),
          "One control cycle: q (4,) rad, measured actuator positions (4,) m -> actuator command (4,) m. "
          "When faulted it returns the last good command (check .faulted).")
      .def_property_readonly("task_position", [](const StiffnessController& c) { return from_vec<4>(c.task_position()); },
                             "x = [l_L, theta_L, l_R, theta_R] (m, rad), shape (4,).")
      .def_property_readonly("force_estimate", [](const StiffnessController& c) { return from_vec<4>(c.force_estimate()); },
                             "Filtered series-elastic force estimate [F_l_L, F_t_L, F_l_R, F_t_R], shape (4,): "
                             "radial N (+ away from the object), tangential N m (torque about the object centre).")
      .def_property_readonly("force_estimate_raw", [](const StiffnessController& c) { return from_vec<4>(c.force_estimate_raw()); },
                             "Unfiltered force estimate, shape (4,), same units.")
      .def_property_readonly("task_stiffness", [](const StiffnessController& c) { return from_vec<4>(c.task_stiffness()); },
                             "Commanded diagonal task stiffness, shape (4,) (N/m, N m/rad); radial scaled by k/k_max.")
      .def_property_readonly("passive_task_stiffness",
                             [](const StiffnessController& c) { return from_vec<4>(c.passive_task_stiffness()); },
                             "Diagonal of the passive task stiffness J^-T R^T K_a R J^-1, shape (4,).")
      .def_property_readonly("desired_force", [](const StiffnessController& c) { return from_vec<4>(c.desired_force()); },
                             "F_d = K (x_d - x) - D xdot, shape (4,) (N, N m).")
      .def_property_readonly("joint_torque", [](const StiffnessController& c) { return from_vec<4>(c.joint_torque()); },
                             "tau = J^T F_d after the joint-limit rule, shape (4,) (N m).")
      .def_property_readonly("actuator_command", [](const StiffnessController& c) { return from_vec<4>(c.actuator_command()); },
                             "Last good actuator command, shape (4,) (m).")
      .def_property_readonly("setpoint", [](const StiffnessController& c) { return from_vec<4>(c.setpoint()); },
                             "Current x_d, shape (4,) (m, rad).")
      .def_property_readonly("task_jacobian",
                             [](const StiffnessController& c) {
                               return from_mat2_pair({c.task_jacobian(0), c.task_jacobian(1)});
                             },
                             "Task Jacobians d x_f / d q_f, shape (2, 2, 2) [finger, (l, theta), joint] (m/rad, 1).")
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
        const Vec4 qv = to_vec<4>(q, "q");
        const Vec4 av = to_vec<4>(a, "actuator_pos");
        Vec4 cmd = Vec4::Zero();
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
            return py::make_tuple(from_vec<4>(x_d), k, k_lim);
          },
          py::arg("action"), "Apply one action; returns (x_d (4,) [m, rad, m, rad], k, k_lim).")
      .def_property_readonly("L", &ActionLaw::L, "Accumulated grasp length L (m), in [-0.16, 0.16].")
      .def_property_readonly("theta", &ActionLaw::theta, "Accumulated angle Theta (rad), in [-pi/3, pi/3].")
      .def_property_readonly("k", &ActionLaw::k)
      .def_property_readonly("k_lim", &ActionLaw::k_lim)
      .def_property_readonly("k_max", &ActionLaw::k_max)
      .def_property_readonly("k_lim_min", &ActionLaw::k_lim_min)
      .def_property_readonly("setpoint", [](const ActionLaw& law) { return from_vec<4>(law.setpoint()); },
                             "x_d = [L/2, Theta, L/2, Theta], shape (4,).");
}

}  // namespace

void bind_controller(py::module_& m) {
  bind_config(m);
  bind_kinematics(m);
  bind_stiffness_controller(m);
  bind_action_law(m);
}

}  // namespace scape::bindings
