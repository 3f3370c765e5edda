// Python bindings of the MuJoCo simulation loop (mujoco_simulation.hpp): MujocoSimulation for any
// task and NuFingersSimulation with the NuFingers names and units. The model and data are the Python
// mujoco objects (shared through their _address); stepping releases the GIL.
#include <cstdint>
#include <stdexcept>
#include <string>
#include <vector>

#include <pybind11/pybind11.h>
#include <pybind11/stl.h>

#include <mujoco/mujoco.h>

#include "arrays.hpp"
#include "scape/mujoco_simulation.hpp"
#include "scape/stiffness_controller.hpp"

namespace py = pybind11;

namespace scape::bindings {

namespace {

template <typename T>
T* address_of(const py::object& obj, const char* what) {
  if (!py::hasattr(obj, "_address"))
    throw py::type_error(std::string(what) + " must be a mujoco." + what + " (it has no _address)");
  const auto address = obj.attr("_address").cast<std::uintptr_t>();
  if (address == 0) throw py::value_error(std::string(what) + " has a null address");
  return reinterpret_cast<T*>(address);
}

// actuator_scale: one number for every actuator, or one per actuator.
std::vector<double> scales_of(const py::object& scale, std::size_t n) {
  if (py::isinstance<py::float_>(scale) || py::isinstance<py::int_>(scale))
    return std::vector<double>(n, scale.cast<double>());
  const DofVec v = to_dof(scale, "actuator_scale", static_cast<int>(n));
  return std::vector<double>(v.data(), v.data() + v.size());
}

// Keeps the Python model, data and controller alive as long as the C++ simulation lives.
class PySimulation {
 public:
  PySimulation(py::object model, py::object data, py::object controller, const std::vector<std::string>& joint_names,
               const std::vector<std::string>& actuator_names, const py::object& actuator_scale,
               int physics_steps_per_cycle, const std::string& force_sensor, double force_filter_tau,
               bool kinematics_after_step)
      : model_obj_(std::move(model)), data_obj_(std::move(data)), controller_obj_(std::move(controller)) {
    const auto* m = address_of<const mjModel>(model_obj_, "MjModel");
    sim_ = std::make_unique<MujocoSimulation>(
        m, address_of<mjData>(data_obj_, "MjData"), controller_obj_.cast<StiffnessController&>(),
        mujoco_backend_config(m, joint_names, actuator_names, scales_of(actuator_scale, joint_names.size()),
                              physics_steps_per_cycle, force_sensor, force_filter_tau),
        kinematics_after_step);
  }

  int step(const py::object& x_d, double k, double k_lim, int n_cycles) {
    StiffnessController& c = sim_->controller();
    if (!c.set_setpoint(to_dof(x_d, "x_d", c.size()), k, k_lim))
      throw py::value_error("set-point rejected by the controller (non-finite x_d, k or k_lim)");
    return run(n_cycles);
  }

  int run(int n_cycles) {
    if (n_cycles < 0) throw py::value_error("n_cycles must be >= 0");
    SimulationRun result;
    {
      py::gil_scoped_release release;
      result = sim_->run(n_cycles);
    }
    if (result.diverged)
      throw std::runtime_error("MuJoCo diverged (bad acceleration) and reset its data; the episode must be reset");
    return result.good_cycles;
  }

  py::dict stats() const {
    const CycleStats& s = sim_->cycle().stats();
    py::dict d;
    d["cycles"] = s.cycles;
    d["read_failures"] = s.read_failures;
    d["controller_failures"] = s.controller_failures;
    d["write_failures"] = s.write_failures;
    d["advance_failures"] = s.advance_failures;
    return d;
  }

  MujocoSimulation& sim() const { return *sim_; }
  const py::object& model() const { return model_obj_; }
  const py::object& data() const { return data_obj_; }
  const py::object& controller() const { return controller_obj_; }

 private:
  py::object model_obj_, data_obj_, controller_obj_;
  std::unique_ptr<MujocoSimulation> sim_;
};

// NuFingers: ctrl in motor rad, actuator positions in tendon m (scale = motor pulley radius).
class PyNuFingersSimulation : public PySimulation {
 public:
  using PySimulation::PySimulation;
};

template <typename Class>
void bind_common(Class& cls, const char* units) {
  cls.def("step", &PySimulation::step, py::arg("x_d"), py::arg("k"), py::arg("k_lim"), py::arg("n_cycles"),
          "Set the controller's set-point (x_d in task order, k, k_lim) and run n_cycles control cycles "
          "(then the poses and velocities, without collision or solve, if kinematics_after_step). Returns the "
          "number of fully successful cycles; raises RuntimeError if the physics diverged.")
      .def("run", &PySimulation::run, py::arg("n_cycles"), "Run n_cycles control cycles with the current set-point.")
      .def_property_readonly("force_true", [](const PySimulation& s) { return s.sim().backend().sensor_filtered(); },
                             "Ground-truth sensor value, low-pass filtered (0 without a sensor).")
      .def_property_readonly("force_true_peak",
                             [](const PySimulation& s) { return s.sim().backend().sensor_filtered_peak(); },
                             "Largest filtered ground-truth value during the last step()/run().")
      .def_property_readonly("force_true_raw", [](const PySimulation& s) { return s.sim().backend().sensor_raw(); },
                             "Ground-truth sensor value at the last physics step.")
      .def("reset_force_filter", [](PySimulation& s, double v) { s.sim().backend().reset_sensor_filter(v); },
           py::arg("value") = 0.0)
      .def("reset_stats", [](PySimulation& s) { s.sim().cycle().reset_stats(); })
      .def_property_readonly("last_command", [](const PySimulation& s) { return from_vec(s.sim().cycle().command()); },
                             (std::string("Last actuator command written (") + units + ").").c_str())
      .def_property_readonly("last_q", [](const PySimulation& s) { return from_vec(s.sim().cycle().sample().q); },
                             "Joint positions read at the last cycle.")
      .def_property_readonly("last_actuator_position",
                             [](const PySimulation& s) { return from_vec(s.sim().cycle().sample().actuator_pos); },
                             (std::string("Actuator positions read at the last cycle (") + units + ").").c_str())
      .def_property_readonly("control_period", [](const PySimulation& s) { return s.sim().control_period(); },
                             "Seconds per control cycle.")
      .def_property_readonly("physics_steps_per_cycle",
                             [](const PySimulation& s) { return s.sim().backend().config().physics_steps_per_cycle; })
      .def_property_readonly("model", &PySimulation::model)
      .def_property_readonly("data", &PySimulation::data)
      .def_property_readonly("controller", &PySimulation::controller);
}

}  // namespace

void bind_simulation(py::module_& m) {
  py::class_<PySimulation> generic(m, "MujocoSimulation", R"doc(
A task in MuJoCo with the C++ stiffness controller in the loop.

Each control cycle reads the listed joints and the actuator positions (clamped ctrl x actuator_scale)
from `data`, runs `controller.update`, writes `data.ctrl` (command / actuator_scale, clamped to
ctrlrange) and calls `mj_step` `physics_steps_per_cycle` times; an optional sensor is low-pass
filtered at every physics step (ground truth). `model`, `data` and `controller` stay owned by Python.
The GIL is released while stepping.)doc");
  generic.def(py::init<py::object, py::object, py::object, const std::vector<std::string>&,
                       const std::vector<std::string>&, const py::object&, int, const std::string&, double, bool>(),
              py::arg("model"), py::arg("data"), py::arg("controller"), py::arg("joint_names"),
              py::arg("actuator_names"), py::arg("actuator_scale") = 1.0, py::arg("physics_steps_per_cycle") = 1,
              py::arg("force_sensor") = "", py::arg("force_filter_tau") = 0.05,
              py::arg("kinematics_after_step") = false);
  bind_common(generic, "controller units");
  generic.def("stats", &PySimulation::stats, "Cycle counters (cycles, *_failures).");

  py::class_<PyNuFingersSimulation, PySimulation> nufingers(m, "NuFingersSimulation", R"doc(
NuFingers in MuJoCo with the C++ stiffness controller in the loop: a MujocoSimulation whose ctrl is
the motor angle (rad) and whose actuator positions are tendon displacements (m = rad x Rm).)doc");
  nufingers.def(
      py::init([](py::object model, py::object data, py::object controller, const std::vector<std::string>& joints,
                  const std::vector<std::string>& actuators, double motor_pulley_radius, int physics_steps_per_cycle,
                  const std::string& force_sensor, double force_filter_tau, bool kinematics_after_step) {
        return std::make_unique<PyNuFingersSimulation>(std::move(model), std::move(data), std::move(controller),
                                                       joints, actuators, py::float_(motor_pulley_radius),
                                                       physics_steps_per_cycle, force_sensor, force_filter_tau,
                                                       kinematics_after_step);
      }),
      py::arg("model"), py::arg("data"), py::arg("controller"),
      py::arg("joint_names") = std::vector<std::string>{"left_joint1", "left_joint2", "right_joint1", "right_joint2"},
      py::arg("actuator_names") = std::vector<std::string>{"T1_L", "T2_L", "T1_R", "T2_R"},
      py::arg("motor_pulley_radius") = 0.0285, py::arg("physics_steps_per_cycle") = 1,
      py::arg("force_sensor") = "object_touch", py::arg("force_filter_tau") = 0.05,
      py::arg("kinematics_after_step") = true);
  nufingers.def_property_readonly("stats", &PySimulation::stats, "Cycle counters (cycles, *_failures).");
}

}  // namespace scape::bindings
