// The test rig shared by the loop and robot tests: the host side (CanBackend, StiffnessController,
// CanControlTask) and the robot stand-in (EmulatedRobot on the MuJoCo NuFingers) on one in-process
// loopback bus, stepped in lock-step on a synthetic clock, plus a tap that records every frame sent
// to the motors (the tests' bus log).
#pragma once

#include <mujoco/mujoco.h>

#include <memory>
#include <stdexcept>
#include <string>
#include <vector>

#include "scape/can/can_backend.hpp"
#include "scape/can/emulated_robot.hpp"
#include "scape/can/mit_protocol.hpp"

namespace scape::test {

using namespace scape::can;

inline const double kQ0[4] = {0.537, -1.72, -0.537, -1.72};
constexpr double kC = 0.01575, kRm = 0.0285;

// Tendon displacement of the routing T1_L = c q1L, T2_L = c (q1L + q2L), T1_R = c q1R, T2_R = c (-q1R + q2R).
inline void tendons(const double q[4], double a[4]) {
  a[0] = kC * q[0];
  a[1] = kC * (q[0] + q[1]);
  a[2] = kC * q[2];
  a[3] = kC * (-q[2] + q[3]);
}

// The NuFingers model of sim/, owned here.
struct Model {
  mjModel* m = nullptr;
  mjData* d = nullptr;
  Model() {
    char error[512] = "";
    m = mj_loadXML(SCAPE_SOURCE_DIR "/sim/nufingers/nufingers.xml", nullptr, error, sizeof(error));
    if (!m) throw std::runtime_error(std::string("cannot load the NuFingers model: ") + error);
    d = mj_makeData(m);
  }
  ~Model() {
    mj_deleteData(d);
    mj_deleteModel(m);
  }
  // Fingers at q with relaxed springs (ctrl = pulley angle), object at 0.
  void place(const double q[4]) {
    mj_resetData(m, d);
    const char* joints[4] = {"left_joint1", "left_joint2", "right_joint1", "right_joint2"};
    const char* actuators[4] = {"T1_L", "T2_L", "T1_R", "T2_R"};
    double a[4];
    tendons(q, a);
    for (int i = 0; i < 4; ++i) {
      d->qpos[m->jnt_qposadr[mj_name2id(m, mjOBJ_JOINT, joints[i])]] = q[i];
      d->ctrl[mj_name2id(m, mjOBJ_ACTUATOR, actuators[i])] = a[i] / kRm;
    }
    mj_forward(m, d);
  }
};

// NuFingers on the bus: four MIT motors with ids 1..4, the values of hardware/nufingers/motors.yaml.
inline CanBackendConfig backend_config() {
  CanBackendConfig c;
  c.motors.resize(4);
  for (int i = 0; i < 4; ++i) {
    c.motors[i].can_id = static_cast<uint32_t>(i + 1);
    c.motors[i].tendon_per_motor_rad = 0.0285;
    c.motors[i].motor_min = -3.0;
    c.motors[i].motor_max = 3.0;
    c.motors[i].kp = 100.0;
    c.motors[i].kd = 1.0;
    c.motors[i].velocity_limit = 30.0;
    c.motors[i].joint_min = (i % 2 == 0) ? -1.5 : -2.5;
    c.motors[i].joint_max = (i % 2 == 0) ? 1.5 : 0.0;
  }
  c.startup_timeout_cycles = 50;
  return c;
}

// The NuFingers stand-in of a backend config: the model's joint and actuator of each motor.
inline EmulatedRobotConfig robot_config(const CanBackendConfig& c, double sensor_rate_hz = 500.0) {
  static const char* const joints[4] = {"left_joint1", "left_joint2", "right_joint1", "right_joint2"};
  static const char* const actuators[4] = {"T1_L", "T2_L", "T1_R", "T2_R"};
  EmulatedRobotConfig r;
  for (size_t i = 0; i < c.motors.size(); ++i) {
    const CanMotorConfig& m = c.motors[i];
    r.motors.push_back(EmulatedMotorConfig{m.can_id, m.protocol, m.ranges, m.extended_reply, joints[i], actuators[i]});
  }
  r.object_joint = "object_hinge";
  r.touch_sensor = "object_touch";
  r.sensor_rate_hz = sensor_rate_hz;
  return r;
}

// Every frame on the bus to the motors, decoded on demand.
struct Tap {
  std::unique_ptr<LoopbackBus::Endpoint> port;
  std::vector<CanFrame> frames;
  const CanBackendConfig* config;
  Tap(const std::shared_ptr<LoopbackBus>& bus, const CanBackendConfig& c) : port(bus->endpoint({1, 2, 3, 4})), config(&c) {}
  void drain() {
    CanFrame in[64];
    int n;
    while ((n = port->receive(in, 64)) > 0) frames.insert(frames.end(), in, in + n);
  }
  void clear() {
    drain();
    frames.clear();
  }
  int torque_commands() {  // commands with a non-zero kp (torque applied)
    drain();
    int n = 0;
    for (const CanFrame& f : frames) {
      MitCommand c;
      if (decode_command(f, config->motors[f.id - 1].ranges, c) && c.kp > 0) ++n;
    }
    return n;
  }
  int exits(int motor) {
    drain();
    int n = 0;
    for (const CanFrame& f : frames) {
      MitSpecial w;
      if (f.id == config->motors[motor].can_id && is_special(f, w) && w == MitSpecial::kExitMotorMode) ++n;
    }
    return n;
  }
};

struct Rig {
  Rig() : Rig(backend_config()) {}
  explicit Rig(const CanBackendConfig& c, const RobotEffects& effects = {}) : config(c) {
    model.place(kQ0);
    robot = std::make_unique<EmulatedRobot>(bus->endpoint(EmulatedRobot::listen_ids(robot_config(config))), model.m,
                                            model.d, robot_config(config), effects);
  }

  Model model;
  std::shared_ptr<LoopbackBus> bus = LoopbackBus::create();
  CanBackendConfig config;
  std::unique_ptr<EmulatedRobot> robot;
  Tap tap{bus, config};
  std::unique_ptr<LoopbackBus::Endpoint> host = bus->endpoint(CanBackend::receive_ids(config));
  CanBackend backend{*host, config};
  StiffnessController controller{nufingers_config(SCAPE_SOURCE_DIR "/hardware/nufingers/nufingers.urdf", 0.002)};
  CanTaskOptions options{0.002, 0.05, 0.04};
  CanControlTask task{backend, controller, options};
  uint64_t cycle = 0;
  int64_t now = 1'000'000'000;

  void run(int n) { run_lockstep(task, *robot, 0.002, cycle, now, n); }
  // A fault from the robot's present time on.
  void inject(RobotFaultKind kind, int motor, double value = 0.0) {
    RobotFault f{kind, motor, value, robot->status().fault_time, 1e300};
    robot->set_faults(&f, 1);
  }
};

}  // namespace scape::test
