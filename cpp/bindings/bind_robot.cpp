// Python bindings of the robot stand-in (scape/can/emulated_robot.hpp): configure it, inject faults,
// read its status. The physics and the bus are served in C++ (advance() and the thread release the
// GIL); the MuJoCo model and data are the Python objects, kept alive by the binding.
#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include <pybind11/pybind11.h>
#include <pybind11/stl.h>

#include "can_config.hpp"
#include "scape/can/emulated_robot.hpp"
#include "scape/can/hardware_loop.hpp"

namespace py = pybind11;

namespace scape::bindings {
namespace {

using namespace scape::can;

template <typename T>
T* address_of(const py::object& obj, const char* what) {
  if (!py::hasattr(obj, "_address")) throw py::type_error(std::string(what) + " must be a mujoco." + what);
  return reinterpret_cast<T*>(obj.attr("_address").cast<std::uintptr_t>());
}

// The model's names of each motor's joint and actuator, and of the object's hinge and touch sensor.
struct ModelNames {
  std::vector<std::string> joints, actuators;
  std::string object_joint, touch_sensor;
};

EmulatedRobotConfig robot_config(const py::dict& backend, const ModelNames& names, double sensor_rate_hz,
                                 int object_divider, uint64_t seed, double max_lag, double poll_interval) {
  const CanBackendConfig c = to_backend_config(backend);
  if (names.joints.size() != c.motors.size() || names.actuators.size() != c.motors.size())
    throw py::value_error("robot: joints and actuators need one name per motor (" + std::to_string(c.motors.size()) +
                          "), got " + std::to_string(names.joints.size()) + " and " +
                          std::to_string(names.actuators.size()));
  EmulatedRobotConfig r;
  for (size_t i = 0; i < c.motors.size(); ++i) {
    const CanMotorConfig& m = c.motors[i];
    r.motors.push_back(EmulatedMotorConfig{m.can_id, m.protocol, m.ranges, m.extended_reply, names.joints[i],
                                           names.actuators[i]});
  }
  r.object_joint = names.object_joint;
  r.touch_sensor = names.touch_sensor;
  r.host_id = c.host_id;
  r.joints_id = c.joints_id;
  r.object_id = c.object_id;
  r.sensor_rate_hz = sensor_rate_hz;
  r.object_divider = object_divider;
  r.seed = seed;
  r.max_lag = max_lag;
  r.poll_interval = poll_interval;
  return r;
}

// Keeps the Python model and data alive as long as the C++ robot lives.
class PyRobot {
 public:
  PyRobot(py::object model, py::object data, const py::dict& backend, const ModelNames& names, const py::object& bus,
          const std::string& interface, double sensor_rate_hz, int object_divider, uint64_t seed, double max_lag,
          double poll_interval)
      : model_(std::move(model)), data_(std::move(data)) {
    const EmulatedRobotConfig c =
        robot_config(backend, names, sensor_rate_hz, object_divider, seed, max_lag, poll_interval);
    const std::vector<uint32_t> ids = EmulatedRobot::listen_ids(c);
    std::unique_ptr<CanTransport> transport;
    if (!bus.is_none()) {
      transport = bus.cast<std::shared_ptr<LoopbackBus>>()->endpoint(ids);
    } else {
      transport = std::make_unique<SocketCanTransport>(interface, ids);
    }
    robot_ = std::make_unique<EmulatedRobot>(std::move(transport), address_of<const mjModel>(model_, "MjModel"),
                                             address_of<mjData>(data_, "MjData"), c);
  }
  EmulatedRobot& robot() { return *robot_; }
  const EmulatedRobot& robot() const { return *robot_; }

 private:
  py::object model_, data_;
  std::unique_ptr<EmulatedRobot> robot_;
};

py::dict status_dict(const RobotStatus& s) {
  py::dict d;
  d["sim_time"] = s.sim_time;
  d["t"] = s.fault_time;
  d["lag_dropped"] = s.lag_dropped;
  d["q"] = std::vector<double>(s.q, s.q + s.motors);
  d["phi"] = s.phi;
  d["force"] = s.force;
  d["force_filtered"] = s.force_filtered;
  d["force_peak"] = s.force_peak;
  d["motor_position"] = std::vector<double>(s.motor_position, s.motor_position + s.motors);
  d["motor_torque"] = std::vector<double>(s.motor_torque, s.motor_torque + s.motors);
  d["enabled"] = std::vector<bool>(s.enabled, s.enabled + s.motors);
  d["diverged"] = s.diverged;
  d["commands"] = s.counts.commands;
  d["replies"] = s.counts.replies;
  d["dropped"] = s.counts.dropped;
  d["specials"] = s.counts.specials;
  d["exits"] = s.counts.exits;
  d["sensor_frames"] = s.counts.sensor_frames;
  d["send_failures"] = s.counts.send_failures;
  return d;
}

RobotFault to_fault(const py::tuple& t) {
  if (t.size() != 5) throw py::value_error("a fault is (kind, motor, value, start, duration)");
  const int kind = t[0].cast<int>();
  if (kind < 0 || kind > static_cast<int>(RobotFaultKind::kSensorSilence)) throw py::value_error("unknown fault kind");
  return RobotFault{static_cast<RobotFaultKind>(kind), t[1].cast<int>(), t[2].cast<double>(), t[3].cast<double>(),
                    t[4].cast<double>()};
}

}  // namespace

void bind_robot(py::module_& m) {
  py::class_<RobotEffects>(m, "RobotEffects", "Effects the training model lacks (emulated_robot.hpp).")
      .def(py::init([](double latency, double backlash, double friction, double torque_limit, double encoder_resolution,
                       double joint_noise, double object_noise, double rotor_inertia) {
             RobotEffects e;
             e.latency = latency;
             e.motor.backlash = backlash;
             e.motor.coulomb_friction = friction;
             e.motor.torque_limit = torque_limit;
             e.motor.encoder_resolution = encoder_resolution;
             e.motor.rotor_inertia = rotor_inertia;
             e.joint_noise = joint_noise;
             e.object_noise = object_noise;
             return e;
           }),
           py::arg("latency") = 0.0, py::arg("backlash") = 0.0, py::arg("friction") = 0.0,
           py::arg("torque_limit") = 0.0, py::arg("encoder_resolution") = 0.0, py::arg("joint_noise") = 0.0,
           py::arg("object_noise") = 0.0, py::arg("rotor_inertia") = 1e-4)
      .def_readonly("latency", &RobotEffects::latency)
      .def_readonly("joint_noise", &RobotEffects::joint_noise)
      .def_readonly("object_noise", &RobotEffects::object_noise)
      .def_property_readonly("backlash", [](const RobotEffects& e) { return e.motor.backlash; })
      .def_property_readonly("friction", [](const RobotEffects& e) { return e.motor.coulomb_friction; })
      .def_property_readonly("torque_limit", [](const RobotEffects& e) { return e.motor.torque_limit; })
      .def_property_readonly("encoder_resolution", [](const RobotEffects& e) { return e.motor.encoder_resolution; });

  py::class_<PyRobot>(m, "EmulatedRobot", R"doc(
A robot in software on a CAN bus: the motor map's motors (each in its protocol) driving the MuJoCo
model (model, data) through its series springs, and the sensor board. On a LoopbackBus (bus=) or a
SocketCAN interface (interface=). backend_config: scape.can.motor_config.backend_config(cfg); joints,
actuators: the model's joint and position-actuator name of each motor; object_joint, touch_sensor:
the object's hinge and touch sensor (the board's object frame). Run it in
lock-step (HardwareLoop.step_with, advance) or on its own thread paced to real time (start/stop).
reset() takes the posture from data (qpos, and ctrl = pulley angles).)doc")
      .def(py::init([](py::object model, py::object data, const py::dict& backend, std::vector<std::string> joints,
                       std::vector<std::string> actuators, std::string object_joint, std::string touch_sensor,
                       const py::object& bus, const std::string& interface, double sensor_rate_hz, int object_divider,
                       uint64_t seed, double max_lag, double poll_interval) {
             return std::make_unique<PyRobot>(std::move(model), std::move(data), backend,
                                              ModelNames{std::move(joints), std::move(actuators),
                                                         std::move(object_joint), std::move(touch_sensor)},
                                              bus, interface, sensor_rate_hz, object_divider, seed, max_lag,
                                              poll_interval);
           }),
           py::arg("model"), py::arg("data"), py::arg("backend_config"), py::arg("joints"), py::arg("actuators"),
           py::arg("object_joint"), py::arg("touch_sensor"), py::arg("bus") = py::none(),
           py::arg("interface") = "", py::arg("sensor_rate_hz") = 500.0, py::arg("object_divider") = 5,
           py::arg("seed") = 0, py::arg("max_lag") = 0.02, py::arg("poll_interval") = 50e-6)
      .def("reset", [](PyRobot& r) { r.robot().reset(); })
      .def("set_effects", [](PyRobot& r, const RobotEffects& e) { r.robot().set_effects(e); }, py::arg("effects"))
      .def("set_faults",
           [](PyRobot& r, const std::vector<py::tuple>& faults) {
             std::vector<RobotFault> f;
             for (const auto& t : faults) f.push_back(to_fault(t));
             r.robot().set_faults(f.data(), static_cast<int>(f.size()));
           },
           py::arg("faults"), "Faults as (kind index, motor or -1, value, start s, duration s).")
      .def("advance", [](PyRobot& r, double s) { py::gil_scoped_release g; return r.robot().advance(s); },
           py::arg("seconds"))
      .def("start", [](PyRobot& r) { r.robot().start(); })
      .def("stop", [](PyRobot& r) { py::gil_scoped_release g; r.robot().stop(); })
      .def_property_readonly("running", [](const PyRobot& r) { return r.robot().running(); })
      .def_property_readonly("effects", [](const PyRobot& r) { return r.robot().effects(); })
      .def("status", [](const PyRobot& r) { return status_dict(r.robot().status()); });

  m.def("step_lockstep",
        [](HardwareLoop& loop, PyRobot& robot, int cycles) {
          py::gil_scoped_release g;
          return loop.step_with(robot.robot(), cycles);
        },
        py::arg("loop"), py::arg("robot"), py::arg("cycles"),
        "Run `cycles` cycles of the loop on its synthetic clock, the robot advanced one period after each.");
}

}  // namespace scape::bindings
