// Python bindings of the CAN side: the motor-protocol seam and the MIT, ODrive and sensor-board
// codecs (for tests and tools) and the library's HardwareLoop (telemetry and statistics as dicts);
// nothing here runs control logic.
#include <memory>
#include <stdexcept>
#include <string>
#include <vector>

#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>
#include <pybind11/stl.h>

#include "scape/can/can_backend.hpp"
#include "scape/can/can_transport.hpp"
#include "scape/can/hardware_loop.hpp"
#include "scape/can/mit_protocol.hpp"
#include "scape/can/motor_protocol.hpp"
#include "scape/can/odrive_protocol.hpp"
#include "scape/can/sensor_board_protocol.hpp"
#include "scape/realtime_loop.hpp"
#include "scape/stiffness_controller.hpp"
#include "can_config.hpp"

namespace py = pybind11;

namespace scape::bindings {

using namespace scape::can;

static Range to_range(const py::dict& d, const char* key) {
  if (!d.contains(key)) throw py::value_error(std::string("ranges is missing '") + key + "'");
  auto t = d[key].cast<std::pair<double, double>>();
  return Range{t.first, t.second};
}

MotorRanges to_ranges(const py::dict& d) {
  MotorRanges r;
  r.position = to_range(d, "position");
  r.velocity = to_range(d, "velocity");
  r.torque = to_range(d, "torque");
  r.kp = to_range(d, "kp");
  r.kd = to_range(d, "kd");
  return r;
}

CanBackendConfig to_backend_config(const py::dict& d) {
  CanBackendConfig c;
  c.host_id = d["host_id"].cast<uint32_t>();
  c.joints_id = d["joints_id"].cast<uint32_t>();
  c.object_id = d["object_id"].cast<uint32_t>();
  c.reply_timeout_cycles = d["reply_timeout_cycles"].cast<int>();
  c.sensor_timeout_cycles = d["sensor_timeout_cycles"].cast<int>();
  c.startup_timeout_cycles = d["startup_timeout_cycles"].cast<int>();
  if (d.contains("exit_repeats")) c.exit_repeats = d["exit_repeats"].cast<int>();
  if (d.contains("joint_limit_margin")) c.joint_limit_margin = d["joint_limit_margin"].cast<double>();
  auto motors = d["motors"].cast<py::list>();
  if (motors.empty() || motors.size() > static_cast<size_t>(kMaxMotors))
    throw py::value_error("backend config needs 1.." + std::to_string(kMaxMotors) + " motors, got " +
                          std::to_string(motors.size()));
  c.motors.resize(motors.size());
  for (size_t i = 0; i < motors.size(); ++i) {
    py::dict m = motors[i].cast<py::dict>();
    CanMotorConfig& o = c.motors[i];
    o.can_id = m["can_id"].cast<uint32_t>();
    if (m.contains("protocol")) o.protocol = m["protocol"].cast<std::string>();
    o.ranges = to_ranges(m["ranges"].cast<py::dict>());
    o.extended_reply = m["extended_reply"].cast<bool>();
    o.direction = m["direction"].cast<int>();
    o.zero_offset = m["zero_offset"].cast<double>();
    o.tendon_per_motor_rad = m["tendon_per_motor_rad"].cast<double>();
    auto ml = m["motor_limits"].cast<std::pair<double, double>>();
    o.motor_min = ml.first;
    o.motor_max = ml.second;
    auto jl = m["joint_limits"].cast<std::pair<double, double>>();
    o.joint_min = jl.first;
    o.joint_max = jl.second;
    o.kp = m["kp"].cast<double>();
    o.kd = m["kd"].cast<double>();
    o.velocity_limit = m["velocity_limit"].cast<double>();
  }
  return c;
}

namespace {

CanFrame to_frame(uint32_t id, const py::bytes& data) {
  const std::string s = data;
  if (s.size() > 8) throw py::value_error("a classic CAN frame has at most 8 data bytes");
  CanFrame f;
  f.id = id;
  f.len = static_cast<uint8_t>(s.size());
  for (size_t i = 0; i < s.size(); ++i) f.data[i] = static_cast<uint8_t>(s[i]);
  return f;
}

py::bytes frame_bytes(const CanFrame& f) {
  return py::bytes(reinterpret_cast<const char*>(f.data), f.len);
}

template <typename T, size_t N>
py::list to_list(const T (&v)[N], int n) {
  py::list out;
  for (int i = 0; i < n && i < static_cast<int>(N); ++i) out.append(v[i]);
  return out;
}

// Python's view of the library's HardwareLoop: the telemetry and statistics as dicts.
py::dict telemetry_dict(const CanTelemetry& t, const TransportStats& ts) {
  py::dict d;
  d["time"] = static_cast<double>(t.time_ns) * 1e-9;
  d["cycle"] = t.cycle;
  d["state"] = to_string(static_cast<BackendState>(t.state));
  d["fault"] = to_string(static_cast<CanFault>(t.fault));
  d["fault_motor"] = t.fault_motor;
  d["fault_detail"] = t.fault_detail;
  d["q"] = to_list(t.q, t.motors);
  d["motor_position"] = to_list(t.motor_position, t.motors);
  d["motor_velocity"] = to_list(t.motor_velocity, t.motors);
  d["motor_torque"] = to_list(t.motor_torque, t.motors);
  d["motor_temperature"] = to_list(t.motor_temperature, t.motors);
  d["motor_error"] = to_list(t.motor_error, t.motors);
  d["actuator_position"] = to_list(t.actuator_position, t.motors);
  d["actuator_command"] = to_list(t.actuator_command, t.motors);
  d["motor_command"] = to_list(t.motor_command, t.motors);
  d["x"] = to_list(t.x, t.task_size);
  d["x_d"] = to_list(t.x_d, t.task_size);
  d["force"] = to_list(t.force, t.task_size);
  d["k"] = t.k;
  d["k_lim"] = t.k_lim;
  d["object_angle"] = t.object_angle;
  d["object_force"] = t.object_force;
  d["watchdog"] = t.watchdog;
  d["setpoint_age"] = t.setpoint_age_s;
  d["setpoints"] = t.setpoints;
  d["replies_lost"] = t.replies_lost;
  d["sensor_frames_lost"] = t.sensor_frames_lost;
  d["invalid_frames"] = t.invalid_frames;
  d["error_frames"] = t.error_frames;
  d["commands_clamped"] = t.commands_clamped;
  d["send_failures"] = t.send_failures;
  d["rx_dropped"] = ts.rx_dropped;
  d["latency_last_us"] = to_list(t.latency_last_us, t.motors);
  d["latency_max_us"] = to_list(t.latency_max_us, t.motors);
  d["latency_mean_us"] = to_list(t.latency_mean_us, t.motors);
  return d;
}

py::dict stats_dict(const HardwareLoop& h) {
  const LoopStats& s = h.loop_stats();
  const RealtimeLoop& loop = h.realtime_loop();
  const TransportStats& ts = h.transport_stats();
  py::dict d;
  py::array_t<uint64_t> hist(LoopStats::kBins);
  auto hv = hist.mutable_unchecked<1>();
  for (int i = 0; i < LoopStats::kBins; ++i) hv(i) = s.period_histogram[i].load(std::memory_order_relaxed);
  py::array_t<uint64_t> lat(CanBackend::kLatencyBins);
  auto lv = lat.mutable_unchecked<1>();
  for (int i = 0; i < CanBackend::kLatencyBins; ++i)
    lv(i) = h.backend().latency_histogram()[i].load(std::memory_order_relaxed);
  d["rate_hz"] = loop.options().rate_hz;
  d["period_ns"] = loop.period_ns();
  d["cycles"] = s.cycles.load();
  d["deadline_misses"] = s.deadline_misses.load();
  d["skipped_periods"] = s.skipped_periods.load();
  d["period_min_ns"] = s.period_min_ns.load();
  d["period_max_ns"] = s.period_max_ns.load();
  d["period_sum_ns"] = s.period_sum_ns.load();
  d["period_sq_sum_ns"] = s.period_sq_sum_ns.load();
  d["wake_latency_max_ns"] = s.wake_latency_max_ns.load();
  d["compute_max_ns"] = s.compute_max_ns.load();
  d["period_histogram"] = hist;
  d["period_bin_ns"] = LoopStats::kBinNs;
  d["latency_histogram"] = lat;
  d["latency_bin_us"] = 10.0;
  d["tx_frames"] = ts.tx_frames;
  d["tx_failed"] = ts.tx_failed;
  d["rx_frames"] = ts.rx_frames;
  d["rx_error_frames"] = ts.rx_error_frames;
  d["rx_dropped"] = ts.rx_dropped;
  d["realtime_scheduling"] = loop.realtime_scheduling();
  d["memory_locked"] = loop.memory_locked();
  d["realtime_warning"] = loop.realtime_warning();
  return d;
}

HardwareLoopOptions loop_options(double rate_hz, bool realtime, double setpoint_timeout_s, double safe_k) {
  return HardwareLoopOptions{rate_hz, realtime, setpoint_timeout_s, safe_k};
}

}  // namespace

void bind_can(py::module_& m) {
  m.def("socketcan_available", &socketcan_available, "True when this kernel can open an AF_CAN raw socket.");

  m.def("mit_encode_command",
        [](uint32_t motor_id, double position, double velocity, double kp, double kd, double torque,
           const py::dict& ranges) {
          CanFrame f;
          encode_command(motor_id, MitCommand{position, velocity, kp, kd, torque}, to_ranges(ranges), f);
          return frame_bytes(f);
        },
        py::arg("motor_id"), py::arg("position"), py::arg("velocity"), py::arg("kp"), py::arg("kd"),
        py::arg("torque"), py::arg("ranges"),
        "8-byte MIT command frame data; ranges = {'position': (lo, hi), 'velocity', 'torque', 'kp', 'kd'}.");
  m.def("mit_decode_command",
        [](const py::bytes& data, const py::dict& ranges) -> py::object {
          MitCommand c;
          if (!decode_command(to_frame(1, data), to_ranges(ranges), c)) return py::none();
          py::dict d;
          d["position"] = c.position;
          d["velocity"] = c.velocity;
          d["kp"] = c.kp;
          d["kd"] = c.kd;
          d["torque"] = c.torque;
          return d;
        },
        py::arg("data"), py::arg("ranges"), "Decoded command, or None (wrong length or a special frame).");
  m.def("mit_encode_reply",
        [](uint32_t motor_id, double position, double velocity, double torque, double temperature, int error,
           const py::dict& ranges, bool extended) {
          MitReply r;
          r.motor_id = static_cast<uint8_t>(motor_id);
          r.position = position;
          r.velocity = velocity;
          r.torque = torque;
          r.temperature = temperature;
          r.error = static_cast<uint8_t>(error);
          CanFrame f;
          encode_reply(0, r, to_ranges(ranges), extended, f);
          return frame_bytes(f);
        },
        py::arg("motor_id"), py::arg("position"), py::arg("velocity"), py::arg("torque"),
        py::arg("temperature") = 0.0, py::arg("error") = 0, py::arg("ranges"), py::arg("extended") = true);
  m.def("mit_decode_reply",
        [](const py::bytes& data, const py::dict& ranges) -> py::object {
          MitReply r;
          if (!decode_reply(to_frame(0, data), to_ranges(ranges), r)) return py::none();
          py::dict d;
          d["motor_id"] = r.motor_id;
          d["position"] = r.position;
          d["velocity"] = r.velocity;
          d["torque"] = r.torque;
          d["temperature"] = r.temperature;
          d["error"] = r.error;
          return d;
        },
        py::arg("data"), py::arg("ranges"));
  m.def("mit_special_frame",
        [](const std::string& which) {
          MitSpecial w;
          if (which == "enter") w = MitSpecial::kEnterMotorMode;
          else if (which == "exit") w = MitSpecial::kExitMotorMode;
          else if (which == "zero") w = MitSpecial::kSetZero;
          else throw py::value_error("special frame must be 'enter', 'exit' or 'zero', got '" + which + "'");
          CanFrame f;
          encode_special(1, w, f);
          return frame_bytes(f);
        },
        py::arg("which"));
  // The motor-protocol seam, by name: what the backend and the stand-in send and read.
  m.def("motor_protocol_names", &motor_protocol_names, "The protocols a motor map can name.");
  m.def("motor_command_frame",
        [](const std::string& protocol, uint32_t motor_id, double position, double velocity, double kp, double kd,
           double torque, const py::dict& ranges, bool extended) {
          CanFrame f;
          make_motor_protocol(protocol, to_ranges(ranges), extended)
              ->command_frame(motor_id, MotorCommand{position, velocity, kp, kd, torque}, f);
          return py::make_tuple(f.id, frame_bytes(f));
        },
        py::arg("protocol"), py::arg("motor_id"), py::arg("position"), py::arg("velocity"), py::arg("kp"),
        py::arg("kd"), py::arg("torque"), py::arg("ranges"), py::arg("extended") = true,
        "(id, data) of one command in `protocol`; seam units (rad, rad/s, N m).");
  m.def("motor_engage_frames",
        [](const std::string& protocol, uint32_t motor_id, double position, double kp, double kd,
           const py::dict& ranges) {
          CanFrame f[MotorProtocol::kMaxFrames];
          const int n = make_motor_protocol(protocol, to_ranges(ranges))
                            ->engage_frames(motor_id, MotorCommand{position, 0.0, kp, kd, 0.0}, f);
          py::list out;
          for (int k = 0; k < n; ++k) out.append(py::make_tuple(f[k].id, frame_bytes(f[k])));
          return out;
        },
        py::arg("protocol"), py::arg("motor_id"), py::arg("position"), py::arg("kp"), py::arg("kd"), py::arg("ranges"));
  m.def("motor_disable_frames",
        [](const std::string& protocol, uint32_t motor_id, const py::dict& ranges) {
          CanFrame f[MotorProtocol::kMaxFrames];
          const int n = make_motor_protocol(protocol, to_ranges(ranges))->disable_frames(motor_id, f);
          py::list out;
          for (int k = 0; k < n; ++k) out.append(py::make_tuple(f[k].id, frame_bytes(f[k])));
          return out;
        },
        py::arg("protocol"), py::arg("motor_id"), py::arg("ranges"));
  m.def("motor_report_frames",
        [](const std::string& protocol, uint32_t host_id, uint32_t motor_id, double position, double velocity,
           double torque, double temperature, uint32_t error, bool enabled, bool status, const py::dict& ranges,
           bool extended) {
          MotorReply r;
          r.motor_id = motor_id;
          r.position = position;
          r.velocity = velocity;
          r.torque = torque;
          r.temperature = temperature;
          r.error = error;
          r.enabled = enabled;
          CanFrame f[MotorProtocol::kMaxFrames];
          const int n = make_motor_protocol(protocol, to_ranges(ranges), extended)->report_frames(host_id, r, status, f);
          py::list out;
          for (int k = 0; k < n; ++k) out.append(py::make_tuple(f[k].id, frame_bytes(f[k])));
          return out;
        },
        py::arg("protocol"), py::arg("host_id"), py::arg("motor_id"), py::arg("position"), py::arg("velocity"),
        py::arg("torque") = 0.0, py::arg("temperature") = 0.0, py::arg("error") = 0, py::arg("enabled") = false,
        py::arg("status") = true, py::arg("ranges"), py::arg("extended") = true,
        "The frames a motor of `protocol` reports its state with, as (id, data).");
  m.def("motor_decode_reply",
        [](const std::string& protocol, uint32_t id, const py::bytes& data, const py::dict& ranges,
           uint32_t host_id) -> py::object {
          MotorReply r;
          if (!make_motor_protocol(protocol, to_ranges(ranges))->decode_reply(to_frame(id, data), host_id, r))
            return py::none();
          py::dict d;
          d["motor_id"] = r.motor_id;
          d["state"] = r.state;
          d["status"] = r.status;
          d["position"] = r.position;
          d["velocity"] = r.velocity;
          d["torque"] = r.torque;
          d["temperature"] = r.temperature;
          d["error"] = r.error;
          d["enabled"] = r.enabled;
          return d;
        },
        py::arg("protocol"), py::arg("id"), py::arg("data"), py::arg("ranges"), py::arg("host_id") = 0,
        "A motor's report decoded at the host, or None.");
  m.def("motor_handle_frame",
        [](const std::string& protocol, uint32_t motor_id, const std::vector<std::pair<uint32_t, py::bytes>>& frames,
           const py::dict& ranges) {
          auto p = make_motor_protocol(protocol, to_ranges(ranges));
          MotorDrive d;
          py::list kinds;
          for (const auto& [id, data] : frames) kinds.append(static_cast<int>(p->handle_frame(to_frame(id, data), motor_id, d)));
          py::dict out;
          out["kinds"] = kinds;
          out["enabled"] = d.enabled;
          out["command"] = py::make_tuple(d.command.position, d.command.velocity, d.command.kp, d.command.kd,
                                          d.command.torque);
          return out;
        },
        py::arg("protocol"), py::arg("motor_id"), py::arg("frames"), py::arg("ranges"),
        "The motor side: frames applied in order to a fresh drive; kinds (MotorFrameKind), enabled, command.");
  m.def("encode_sensor_joints",
        [](const std::vector<double>& q, int counter, int status) {
          if (q.size() != 4) throw py::value_error("q must have 4 entries [L1, L2, R1, R2]");
          SensorJoints s;
          for (int i = 0; i < 4; ++i) s.q[i] = q[i];
          s.counter = static_cast<uint8_t>(counter);
          s.status = static_cast<uint8_t>(status);
          CanFrame f;
          encode_sensor_joints(0x10, s, f);
          return frame_bytes(f);
        },
        py::arg("q"), py::arg("counter"), py::arg("status") = 0);
  m.def("decode_sensor_joints",
        [](const py::bytes& data) -> py::object {
          SensorJoints s;
          if (!decode_sensor_joints(to_frame(0x10, data), s)) return py::none();
          py::dict d;
          d["q"] = std::vector<double>(s.q, s.q + 4);
          d["counter"] = s.counter;
          d["status"] = s.status;
          return d;
        },
        py::arg("data"));
  m.def("encode_sensor_object",
        [](double angle, double force, int counter, int status) {
          SensorObject s;
          s.angle = angle;
          s.force = force;
          s.counter = static_cast<uint8_t>(counter);
          s.status = static_cast<uint8_t>(status);
          CanFrame f;
          encode_sensor_object(0x11, s, f);
          return frame_bytes(f);
        },
        py::arg("angle"), py::arg("force"), py::arg("counter"), py::arg("status") = 0);
  m.def("decode_sensor_object",
        [](const py::bytes& data) -> py::object {
          SensorObject s;
          if (!decode_sensor_object(to_frame(0x11, data), s)) return py::none();
          py::dict d;
          d["angle"] = s.angle;
          d["force"] = s.force;
          d["counter"] = s.counter;
          d["status"] = s.status;
          return d;
        },
        py::arg("data"));

  py::class_<LoopbackBus, std::shared_ptr<LoopbackBus>>(m, "LoopbackBus", R"doc(
An in-process CAN bus: every frame one endpoint sends reaches every other endpoint whose id filter
accepts it. For a HardwareLoop and an EmulatedRobot in one process where there is no SocketCAN.)doc")
      .def(py::init([] { return LoopbackBus::create(); }));

  py::class_<HardwareLoop>(m, "HardwareLoop", R"doc(
The hardware control loop (cpp/include/scape/can/hardware_loop.hpp): a CAN transport, CanBackend (the
motor map's motors, each in its protocol, + sensor board) and the StiffnessController, run by a real-time thread (start/stop) or in
lock-step with an EmulatedRobot on a synthetic clock (scape._core.step_lockstep). backend_config is
scape.can.motor_config.backend_config(cfg). Set-points go through a lock-free buffer; telemetry() and
stats() read the running loop.
)doc")
      .def(py::init([](const std::string& interface, const py::dict& backend_config, const ControllerConfig& controller,
                       double rate_hz, bool realtime, double setpoint_timeout_s, double safe_k) {
             return std::make_unique<HardwareLoop>(interface, to_backend_config(backend_config), controller,
                                                   loop_options(rate_hz, realtime, setpoint_timeout_s, safe_k));
           }),
           py::arg("interface"), py::arg("backend_config"), py::arg("controller_config"), py::arg("rate_hz") = 500.0,
           py::arg("realtime") = true, py::arg("setpoint_timeout_s") = 0.5, py::arg("safe_k") = 0.04)
      .def_static(
          "loopback",
          [](std::shared_ptr<LoopbackBus> bus, const py::dict& backend_config, const ControllerConfig& controller,
             double rate_hz, bool realtime, double setpoint_timeout_s, double safe_k) {
            return std::make_unique<HardwareLoop>(bus, to_backend_config(backend_config), controller,
                                                  loop_options(rate_hz, realtime, setpoint_timeout_s, safe_k));
          },
          py::arg("bus"), py::arg("backend_config"), py::arg("controller_config"), py::arg("rate_hz") = 500.0,
          py::arg("realtime") = true, py::arg("setpoint_timeout_s") = 0.5, py::arg("safe_k") = 0.04,
          "The same loop on an endpoint of an in-process LoopbackBus (an EmulatedRobot on the same bus).")
      .def("start", &HardwareLoop::start, "Start the thread: enter motor mode, start-up check, then control.")
      .def("stop", &HardwareLoop::stop, py::call_guard<py::gil_scoped_release>(),
           "Stop the thread; every motor gets exit-motor-mode.")
      .def("finish_steps", &HardwareLoop::finish_steps, "End a lock-step run: exit motor mode on every motor.")
      .def("set_setpoint",
           [](HardwareLoop& h, const std::vector<double>& x_d, double k, double k_lim) {
             const size_t n = static_cast<size_t>(h.task_size());
             if (x_d.size() != n)
               throw py::value_error("x_d must have " + std::to_string(n) + " entries (the task size), got " +
                                     std::to_string(x_d.size()));
             Setpoint s;
             s.n = static_cast<int>(x_d.size());
             for (size_t i = 0; i < x_d.size(); ++i) s.x_d[i] = x_d[i];
             s.k = k;
             s.k_lim = k_lim;
             h.set_setpoint(s);
           },
           py::arg("x_d"), py::arg("k"), py::arg("k_lim"))
      .def("telemetry", [](const HardwareLoop& h) { return telemetry_dict(h.telemetry(), h.transport_stats()); })
      .def("stats", &stats_dict)
      .def_property_readonly("running", &HardwareLoop::running)
      .def_property_readonly("state", [](const HardwareLoop& h) { return std::string(to_string(h.backend().state())); })
      .def_property_readonly("fault", [](const HardwareLoop& h) { return std::string(to_string(h.backend().fault())); });
}

}  // namespace scape::bindings
