// Python face of the simulation loop: NuFingersSimulation steps a Python-owned MuJoCo model with the
// C++ stiffness controller in the loop, the GIL released.
#include <array>
#include <cstdint>
#include <stdexcept>
#include <string>

#include <pybind11/eigen.h>
#include <pybind11/pybind11.h>
#include <pybind11/stl.h>

#include <mujoco/mujoco.h>

#include "scape/control_loop.hpp"
#include "scape/mujoco_backend.hpp"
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

int id_of(const mjModel* m, mjtObj type, const std::string& name, const char* kind) {
  const int id = mj_name2id(m, type, name.c_str());
  if (id < 0) throw py::value_error(std::string("the model has no ") + kind + " named '" + name + "'");
  return id;
}

// Owns the C++ loop; keeps the Python model, data and controller alive as long as it lives.
class NuFingersSimulation {
 public:
  NuFingersSimulation(py::object model, py::object data, py::object controller,
                      const std::array<std::string, kJoints>& joint_names,
                      const std::array<std::string, kJoints>& actuator_names, double motor_pulley_radius,
                      int physics_steps_per_cycle, const std::string& force_sensor, double force_filter_tau,
                      bool forward_after_step)
      : model_obj_(std::move(model)),
        data_obj_(std::move(data)),
        controller_obj_(std::move(controller)),
        controller_(controller_obj_.cast<StiffnessController&>()),
        backend_(address_of<const mjModel>(model_obj_, "MjModel"), address_of<mjData>(data_obj_, "MjData"),
                 make_config(address_of<const mjModel>(model_obj_, "MjModel"), joint_names, actuator_names,
                             motor_pulley_radius, physics_steps_per_cycle, force_sensor, force_filter_tau)),
        loop_(backend_, controller_),
        forward_after_step_(forward_after_step) {}

  // Sets the controller's set-point and runs n_cycles control cycles.
  int step(const Vec4& x_d, double k, double k_lim, int n_cycles) {
    if (!controller_.set_setpoint(x_d, k, k_lim))
      throw py::value_error("set-point rejected by the controller (non-finite x_d, k or k_lim)");
    return run(n_cycles);
  }

  // Runs n_cycles control cycles with the current set-point.
  int run(int n_cycles) {
    if (n_cycles < 0) throw py::value_error("n_cycles must be >= 0");
    const std::uint64_t advance_failures = loop_.cycle().stats().advance_failures;
    backend_.reset_sensor_peak();
    int good = 0;
    {
      py::gil_scoped_release release;
      good = loop_.run(n_cycles);
      if (forward_after_step_) backend_.forward();
    }
    if (loop_.cycle().stats().advance_failures != advance_failures)
      throw std::runtime_error(
          "MuJoCo diverged (bad acceleration) and reset its data; the episode must be reset");
    return good;
  }

  void forward() { backend_.forward(); }
  double force_true() const { return backend_.sensor_filtered(); }
  double force_true_raw() const { return backend_.sensor_raw(); }
  double force_true_peak() const { return backend_.sensor_filtered_peak(); }
  void reset_force_filter(double value) { backend_.reset_sensor_filter(value); }
  void reset_stats() { loop_.cycle().reset_stats(); }
  Vec4 last_command() const { return loop_.cycle().command(); }
  Vec4 last_q() const { return loop_.cycle().sample().q; }
  Vec4 last_actuator_position() const { return loop_.cycle().sample().actuator_pos; }
  py::dict stats() const {
    const CycleStats& s = loop_.cycle().stats();
    py::dict d;
    d["cycles"] = s.cycles;
    d["read_failures"] = s.read_failures;
    d["controller_failures"] = s.controller_failures;
    d["write_failures"] = s.write_failures;
    d["advance_failures"] = s.advance_failures;
    return d;
  }
  const MujocoBackendConfig& config() const { return backend_.config(); }
  const py::object& model() const { return model_obj_; }
  const py::object& data() const { return data_obj_; }
  const py::object& controller() const { return controller_obj_; }
  double control_period() const {
    return backend_.model()->opt.timestep * backend_.config().physics_steps_per_cycle;
  }

 private:
  static MujocoBackendConfig make_config(const mjModel* m, const std::array<std::string, kJoints>& joint_names,
                                         const std::array<std::string, kJoints>& actuator_names,
                                         double motor_pulley_radius, int physics_steps_per_cycle,
                                         const std::string& force_sensor, double force_filter_tau) {
    MujocoBackendConfig c;
    for (int i = 0; i < kJoints; ++i) {
      c.joint_ids[i] = id_of(m, mjOBJ_JOINT, joint_names[i], "joint");
      c.actuator_ids[i] = id_of(m, mjOBJ_ACTUATOR, actuator_names[i], "actuator");
    }
    c.motor_pulley_radius = motor_pulley_radius;
    c.physics_steps_per_cycle = physics_steps_per_cycle;
    c.force_sensor_id = force_sensor.empty() ? -1 : id_of(m, mjOBJ_SENSOR, force_sensor, "sensor");
    c.force_filter_tau = force_filter_tau;
    return c;
  }

  py::object model_obj_, data_obj_, controller_obj_;
  StiffnessController& controller_;
  MujocoBackend backend_;
  ControlLoop loop_;
  bool forward_after_step_;
};

}  // namespace

void bind_simulation(py::module_& m) {
  py::class_<NuFingersSimulation>(m, "NuFingersSimulation", R"doc(
NuFingers in MuJoCo with the C++ stiffness controller in the loop.

Each control cycle reads the joints and the actuator positions from `data`, runs
`controller.update`, writes `data.ctrl` (motor rad) and calls `mj_step` `physics_steps_per_cycle`
times; the object's touch sensor is low-pass filtered at every physics step (ground truth for
evaluation). `model`, `data` and `controller` stay owned by Python. The GIL is released while stepping.
)doc")
      .def(py::init<py::object, py::object, py::object, const std::array<std::string, kJoints>&,
                    const std::array<std::string, kJoints>&, double, int, const std::string&, double, bool>(),
           py::arg("model"), py::arg("data"), py::arg("controller"),
           py::arg("joint_names") = std::array<std::string, kJoints>{"left_joint1", "left_joint2", "right_joint1",
                                                                     "right_joint2"},
           py::arg("actuator_names") = std::array<std::string, kJoints>{"T1_L", "T2_L", "T1_R", "T2_R"},
           py::arg("motor_pulley_radius") = 0.0285, py::arg("physics_steps_per_cycle") = 1,
           py::arg("force_sensor") = "object_touch", py::arg("force_filter_tau") = 0.05,
           py::arg("forward_after_step") = true)
      .def("step", &NuFingersSimulation::step, py::arg("x_d"), py::arg("k"), py::arg("k_lim"), py::arg("n_cycles"),
           "Set the set-point (x_d = [l_L, theta_L, l_R, theta_R], k, k_lim) and run n_cycles control cycles "
           "(then mj_forward if forward_after_step). Returns the number of fully successful cycles; raises "
           "RuntimeError if the physics diverged.")
      .def("run", &NuFingersSimulation::run, py::arg("n_cycles"), "Run n_cycles control cycles with the current set-point.")
      .def("forward", &NuFingersSimulation::forward, "mj_forward on the data.")
      .def_property_readonly("force_true", &NuFingersSimulation::force_true,
                             "Ground-truth sensor (object touch, N), low-pass filtered.")
      .def_property_readonly("force_true_peak", &NuFingersSimulation::force_true_peak,
                             "Largest filtered ground-truth value during the last step()/run() (N).")
      .def_property_readonly("force_true_raw", &NuFingersSimulation::force_true_raw,
                             "Ground-truth sensor value at the last physics step (N).")
      .def("reset_force_filter", &NuFingersSimulation::reset_force_filter, py::arg("value") = 0.0)
      .def("reset_stats", &NuFingersSimulation::reset_stats)
      .def_property_readonly("stats", &NuFingersSimulation::stats, "Cycle counters (cycles, *_failures).")
      .def_property_readonly("last_command", &NuFingersSimulation::last_command,
                             "Last actuator command written (tendon m).")
      .def_property_readonly("last_q", &NuFingersSimulation::last_q, "Joint angles read at the last cycle (rad).")
      .def_property_readonly("last_actuator_position", &NuFingersSimulation::last_actuator_position,
                             "Actuator positions read at the last cycle (tendon m).")
      .def_property_readonly("control_period", &NuFingersSimulation::control_period, "Seconds per control cycle.")
      .def_property_readonly("physics_steps_per_cycle",
                             [](const NuFingersSimulation& s) { return s.config().physics_steps_per_cycle; })
      .def_property_readonly("model", &NuFingersSimulation::model)
      .def_property_readonly("data", &NuFingersSimulation::data)
      .def_property_readonly("controller", &NuFingersSimulation::controller);
}

}  // namespace scape::bindings
