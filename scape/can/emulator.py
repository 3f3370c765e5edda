"""The NuFingers robot in software on a CAN bus, from Python: configuration of the C++ stand-in.

The stand-in itself is C++ (``scape._core.EmulatedRobot``, cpp/include/scape/can/emulated_robot.hpp):
the motor map's motors, each in its protocol (rotor PD, torque limit, Coulomb friction, backlash,
latency, encoder quantisation), drive the MuJoCo NuFingers through the series springs, and the sensor board reports
the joints and the object; the bus and the physics are served in C++ with the GIL released. This
module builds it on the NuFingers model, puts the object and the fingers where a run starts, and
turns fault specs and dynamics into its settings. Python never steps the physics.

The motor angle the robot reports is the model's pulley angle (ctrl, rad): the motor map's
``direction`` must be +1 and ``zero_offset`` 0 (as in hardware/nufingers/motors.yaml).
"""
from __future__ import annotations

import math
import re
import time
from dataclasses import dataclass

import numpy as np

from scape.can.motor_config import MotorConfig, backend_config

FAULT_KINDS = ("drop", "delay", "corrupt", "error", "silence", "sensor-silence")


@dataclass
class Fault:
    """One injected fault: kind, the motor it concerns (None: all), a value, a time window (s after
    the first enter-motor-mode)."""

    kind: str
    motor: int | None = None
    value: float = 0.0
    start: float = 0.0
    duration: float = math.inf

    @classmethod
    def parse(cls, text: str, names: tuple[str, ...]) -> Fault:
        """``KIND[:MOTOR][=VALUE][@START[+DURATION]]``, e.g. ``drop:T2_L@1.0``, ``error:T1_R=1@2``,
        ``delay:T1_L=0.02``, ``silence@1.5+0.5``. MOTOR is an actuator name or an index 0..3."""
        m = re.fullmatch(r"([a-z-]+)(?::([A-Za-z0-9_]+))?(?:=([-+0-9.e]+))?(?:@([0-9.e]+)(?:\+([0-9.e]+))?)?", text)
        if not m or m.group(1) not in FAULT_KINDS:
            raise ValueError(f"fault {text!r}: expected KIND[:MOTOR][=VALUE][@START[+DURATION]] with KIND one of "
                             f"{', '.join(FAULT_KINDS)}")
        motor = m.group(2)
        index = None
        if motor is not None:
            if motor in names:
                index = names.index(motor)
            elif motor.isdigit() and int(motor) < len(names):
                index = int(motor)
            else:
                raise ValueError(f"fault {text!r}: unknown motor {motor!r} (one of {', '.join(names)})")
        return cls(kind=m.group(1), motor=index, value=float(m.group(3) or 0.0), start=float(m.group(4) or 0.0),
                   duration=float(m.group(5)) if m.group(5) else math.inf)

    def as_tuple(self) -> tuple:
        return (FAULT_KINDS.index(self.kind), -1 if self.motor is None else self.motor, self.value, self.start,
                1e300 if math.isinf(self.duration) else self.duration)


@dataclass(frozen=True)
class RobotDynamics:
    """Effects the training model lacks (all zero: ideal motors, exact sensors)."""

    latency: float = 0.0             # s, command -> reply
    backlash: float = 0.0            # rad between rotor and pulley (full width)
    friction: float = 0.0            # N m, Coulomb friction on the rotor
    torque_limit: float = 0.0        # N m (0: the motor model's range)
    encoder_resolution: float = 0.0  # rad per count of the reported motor angle (0: exact)
    joint_noise: float = 0.0         # rad, standard deviation on the reported joint angles
    object_noise: float = 0.0        # rad, standard deviation on the reported object angle

    def effects(self):
        from scape import _core

        return _core.RobotEffects(latency=self.latency, backlash=self.backlash, friction=self.friction,
                                  torque_limit=self.torque_limit, encoder_resolution=self.encoder_resolution,
                                  joint_noise=self.joint_noise, object_noise=self.object_noise)


class EmulatedNuFingers:
    """The stand-in on a bus: ``bus`` a ``scape._core.LoopbackBus`` (in process) or ``interface`` a
    SocketCAN interface (vcan0). ``physics_dt``: the model's timestep (s); ``poll_interval``: how often
    (s) the robot's own thread reads the bus between physics steps (the extra reply latency at most)."""

    def __init__(self, config: MotorConfig, *, bus=None, interface: str = "", dynamics: RobotDynamics | None = None,
                 faults: list[Fault] | None = None, sensor_rate_hz: float | None = None,
                 physics_dt: float = 0.002, seed: int = 0, object_angle: float = 0.0, max_lag: float = 0.02,
                 poll_interval: float = 50e-6, domain_randomisation: bool = False):
        from scape import _core
        from scape.tasks.nufingers.env import ACTUATOR_NAMES, JOINT_NAMES, OBJECT_JOINT, TOUCH_SENSOR, NuFingersEnv

        for m in config.motors:
            if m.direction != 1 or m.zero_offset != 0.0:
                raise ValueError(f"motor {m.name}: the emulated robot needs direction 1 and zero_offset 0")
        self.config = config
        self.env = NuFingersEnv(uncertainties=False, domain_randomisation=domain_randomisation,
                                physics_timestep=physics_dt)
        self.env.reset(seed=seed)
        self.sensor_rate_hz = float(sensor_rate_hz or config.bus.sensor_rate_hz)
        self.robot = _core.EmulatedRobot(self.env.model, self.env.data, backend_config(config),
                                         joints=list(JOINT_NAMES), actuators=list(ACTUATOR_NAMES),
                                         object_joint=OBJECT_JOINT, touch_sensor=TOUCH_SENSOR, bus=bus,
                                         interface=interface, sensor_rate_hz=self.sensor_rate_hz,
                                         object_divider=config.bus.object_divider, seed=seed, max_lag=max_lag,
                                         poll_interval=poll_interval)
        self.set_dynamics(dynamics or RobotDynamics())
        self.reset(object_angle=object_angle, faults=faults)

    def set_dynamics(self, dynamics: RobotDynamics) -> None:
        self.dynamics = dynamics
        with self._paused():
            self.robot.set_effects(dynamics.effects())

    class _Pause:
        def __init__(self, robot):
            self.robot, self.was = robot, robot.running

        def __enter__(self):
            if self.was:
                self.robot.stop()

        def __exit__(self, *exc):
            if self.was:
                self.robot.start()

    def _paused(self):
        return self._Pause(self.robot)

    def place(self, seed: int) -> dict:
        """A new episode's object and goal, drawn as the environment draws them (``reset(seed)``: goal,
        and with domain randomisation the object's width, band stiffness and offset); fingers at the
        home posture with relaxed springs. Returns {goal, object parameters}."""
        with self._paused():
            self.env.reset(seed=seed)
            self._rest()
        p = self.env.object_parameters
        return {"goal": self.env.goal, "band_stiffness": p.band_stiffness,
                "object_half_width": p.object_half_width, "object_offset": p.object_offset}

    def reset(self, *, object_angle: float = 0.0, faults: list[Fault] | None = None) -> None:
        """Back to the start of a run: home posture with relaxed springs, object at object_angle,
        motors out of motor mode, fault clock stopped until the next enter-motor-mode, counters zero;
        the given faults replace the old ones."""
        import mujoco

        with self._paused():
            env = self.env
            mujoco.mj_resetData(env.model, env.data)
            env.data.qpos[env._finger_qpos] = env.home_q
            env.data.qpos[env._object_qpos] = object_angle
            self._rest()
            self.robot.set_faults([f.as_tuple() for f in faults or []])
        self.faults = list(faults or [])

    def _rest(self) -> None:
        import mujoco

        env = self.env
        env.data.ctrl[env._actuators] = env._rest_command(np.asarray(env.data.qpos[env._finger_qpos]))
        mujoco.mj_forward(env.model, env.data)
        self.robot.reset()
        self._wall_start = time.monotonic()

    def start(self) -> None:
        self.robot.start()

    def stop(self) -> None:
        self.robot.stop()

    def status(self) -> dict:
        """The robot's status (true joints and object, ground-truth force: raw, filtered, peak;
        counters; ``sim_time``) and ``sim_rate``, simulated s per real s since the last reset."""
        s = self.robot.status()
        wall = time.monotonic() - self._wall_start
        s["sim_rate"] = round(s["sim_time"] / wall, 3) if wall > 0 else 0.0
        s["faults"] = len(self.faults)
        return s
