"""A software stand-in for the NuFingers robot on a CAN bus (python-can).

Four MIT-mode motors and the sensor board. Each motor runs the stiff position loop the firmware
runs (the command's kp, kd, position, velocity and feed-forward torque) on a rotor with inertia,
Coulomb friction, a torque limit and optional backlash; its shaft is the position source of a
series spring (the MuJoCo position actuator of ``sim/nufingers``), so the simulated fingers move as
the real ones do. Replies go out when a command arrives (optionally late), sensor frames at a
fixed rate. Faults can be injected: drop or delay replies, corrupt frames, report error codes,
go silent.
"""
from __future__ import annotations

import dataclasses
import heapq
import math
import re
import threading
import time
from dataclasses import dataclass, field

import numpy as np

from scape.can import frames
from scape.can.motor_config import MotorConfig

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

    def active(self, t: float) -> bool:
        return self.start <= t < self.start + self.duration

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


@dataclass
class MotorEffects:
    """Effects the training model lacks."""

    latency: float = 0.0          # s from command to reply
    backlash: float = 0.0         # rad of play between rotor and pulley
    coulomb_friction: float = 0.0  # N m on the rotor
    rotor_inertia: float = 1e-4   # kg m^2 (reflected through the gearbox)


@dataclass
class _Motor:
    can_id: int
    ranges: dict
    extended: bool
    temperature: float = 30.0
    enabled: bool = False
    rotor: float = 0.0      # rad
    rotor_velocity: float = 0.0
    shaft: float = 0.0      # pulley angle after backlash (rad): the spring's position source
    torque: float = 0.0
    command: frames.MitCommand = field(default_factory=frames.MitCommand)


class Emulator:
    """Run with :meth:`run` (blocks) or :meth:`start`/:meth:`stop` (thread). ``bus`` is a python-can bus."""

    def __init__(self, bus, config: MotorConfig, *, effects: MotorEffects | None = None,
                 faults: list[Fault] | None = None, sensor_rate_hz: float | None = None,
                 physics_dt: float = 0.002, seed: int = 0, object_angle: float = 0.0):
        import mujoco

        from scape.envs.nufingers import NuFingersEnv

        self.bus = bus
        self.config = config
        self.effects = effects or MotorEffects()
        self.faults = list(faults or [])
        self.sensor_period = 1.0 / (sensor_rate_hz or config.loop.rate_hz)
        self.physics_dt = physics_dt
        self.motors = [_Motor(m.can_id, m.model.ranges(), m.model.extended_reply) for m in config.motors]
        self._by_id = {m.can_id: i for i, m in enumerate(config.motors)}
        env = NuFingersEnv(uncertainties=False, domain_randomisation=False)
        env.reset(seed=seed)
        self.env = env
        self.model, self.data = env.model, env.data
        self._mujoco = mujoco
        self.model.opt.timestep = physics_dt
        self._qadr = env._finger_qpos
        self._act = env._actuators
        self._obj = env._object_qpos
        self._routing = np.asarray(env.controller_config.routing)
        self._touch = self.model.sensor("object_touch").adr[0]
        # The ground-truth force as the env filters it (first-order low-pass, tau 0.05 s) and its peak.
        self.force_filter_tau = 0.05
        self._force_alpha = 1.0 - math.exp(-physics_dt / self.force_filter_tau)
        self._lock = threading.Lock()
        self._stop = threading.Event()
        self._threads: list[threading.Thread] = []
        self.reset(object_angle=object_angle, faults=self.faults)
        self.rng = np.random.default_rng(seed)

    def reset(self, *, object_angle: float = 0.0, faults: list[Fault] | None = None) -> None:
        """Back to the start of a run: fingers at the home posture with relaxed springs, object at
        object_angle, motors out of motor mode, fault clock stopped (it starts at the next
        enter-motor-mode), counters zero; faults replaced by the given ones."""
        mj = self._mujoco
        with self._lock:
            self.faults = list(faults or [])
            mj.mj_resetData(self.model, self.data)
            q = np.asarray(self.env.home_q)
            self.data.qpos[self._qadr] = q
            self.data.qpos[self._obj] = object_angle
            tendon = np.concatenate([self._routing[0] @ q[0:2], self._routing[1] @ q[2:4]])
            for i, m in enumerate(self.config.motors):
                motor = self.motors[i]
                motor.rotor = motor.shaft = m.motor_from_tendon(float(tendon[i]))
                motor.rotor_velocity = motor.torque = 0.0
                motor.enabled = False
                motor.command = frames.MitCommand()
                self.data.ctrl[self._act[i]] = motor.shaft
            mj.mj_forward(self.model, self.data)
            self._t0 = None  # first enter-motor-mode
            self._pending = []  # (due, seq, data, arbitration id)
            self._seq = 0
            self._joints_counter = 0
            self._object_counter = 0
            self._sensor_cycles = 0
            self.force_filtered = 0.0
            self.force_peak = 0.0
            self.counts = {"commands": 0, "replies": 0, "dropped": 0, "specials": 0, "sensor_frames": 0,
                           "exits": 0}

    # ---- state for tests and status
    def fault_time(self) -> float:
        return -1.0 if self._t0 is None else time.monotonic() - self._t0

    def _faults(self, kind: str, motor: int | None = None):
        t = self.fault_time()
        if t < 0:
            return []
        return [f for f in self.faults if f.kind == kind and f.active(t) and (f.motor is None or motor is None
                                                                                 or f.motor == motor)]

    @property
    def joint_angles(self) -> np.ndarray:
        return np.array(self.data.qpos[self._qadr])

    @property
    def object_angle(self) -> float:
        return float(self.data.qpos[self._obj])

    @property
    def object_force(self) -> float:
        return float(self.data.sensordata[self._touch])

    # ---- bus side
    def _send(self, arbitration_id: int, data: bytes) -> None:
        import can

        try:
            self.bus.send(can.Message(arbitration_id=arbitration_id, data=data, is_extended_id=False), timeout=0.01)
        except can.CanError:
            pass

    def _reply(self, i: int) -> None:
        m = self.motors[i]
        if self._faults("silence") or self._faults("drop", i):
            self.counts["dropped"] += 1
            return
        error = 0
        for f in self._faults("error", i):
            error = int(f.value) or 1
        reply = frames.MitReply(m.can_id, m.shaft, m.rotor_velocity, m.torque, m.temperature, error)
        data = frames.encode_reply(reply, m.ranges, m.extended)
        if self._faults("corrupt", i):
            data = data[:3]  # a truncated frame: wrong length, the host must reject it
        delay = self.effects.latency + sum(f.value for f in self._faults("delay", i))
        host = self.config.bus.host_id
        if delay <= 0:
            self._send(host, data)
            self.counts["replies"] += 1
        else:
            with self._lock:
                self._seq += 1
                heapq.heappush(self._pending, (time.monotonic() + delay, self._seq, data, host))

    def handle(self, arbitration_id: int, data: bytes) -> None:
        i = self._by_id.get(arbitration_id)
        if i is None:
            return
        m = self.motors[i]
        special = frames.special_kind(bytes(data))
        with self._lock:
            if special is not None:
                self.counts["specials"] += 1
                if special == frames.ENTER_MOTOR_MODE:
                    m.enabled = True
                    if self._t0 is None:
                        self._t0 = time.monotonic()
                elif special == frames.EXIT_MOTOR_MODE:
                    self.counts["exits"] += 1
                    m.enabled = False
                    m.command = frames.MitCommand()
                elif special == frames.SET_ZERO:
                    m.rotor -= m.shaft
                    m.shaft = 0.0
            else:
                cmd = frames.decode_command(bytes(data), m.ranges)
                if cmd is None:
                    return
                self.counts["commands"] += 1
                m.command = cmd
        self._reply(i)

    def _receive_loop(self) -> None:
        while not self._stop.is_set():
            msg = self.bus.recv(timeout=0.05)
            if msg is None or msg.is_error_frame or msg.is_extended_id:
                continue
            self.handle(msg.arbitration_id, bytes(msg.data))

    # ---- physics side
    def _motor_step(self, m: _Motor, dt: float, spring_torque: float) -> None:
        """Rotor under the firmware's PD law (implicit Euler: stable at stiff gains), the spring,
        Coulomb friction and the torque limit; then backlash between rotor and pulley."""
        c = m.command if m.enabled else frames.MitCommand()
        limit = m.ranges["torque"][1]
        inertia = self.effects.rotor_inertia
        kp, kd = c.kp, c.kd
        drive = kp * (c.position - m.rotor) + kd * c.velocity + c.torque
        v = (inertia * m.rotor_velocity + dt * (drive - spring_torque)) / (inertia + dt * kd + dt * dt * kp)
        tau = kp * (c.position - m.rotor - dt * v) + kd * (c.velocity - v) + c.torque
        if abs(tau) > limit:
            tau = math.copysign(limit, tau)
            v = m.rotor_velocity + dt * (tau - spring_torque) / inertia
        friction = self.effects.coulomb_friction
        if friction > 0.0:
            if abs(v) <= friction * dt / inertia:
                v = 0.0
            else:
                v -= math.copysign(friction * dt / inertia, v)
        m.torque = tau
        m.rotor_velocity = v
        m.rotor += v * dt
        half = 0.5 * self.effects.backlash
        if m.rotor - m.shaft > half:
            m.shaft = m.rotor - half
        elif m.shaft - m.rotor > half:
            m.shaft = m.rotor + half

    def step_physics(self) -> None:
        """One physics step: motors, then MuJoCo with the shaft angles as the spring sources."""
        mj, model, data = self._mujoco, self.model, self.data
        with self._lock:
            for i, m in enumerate(self.motors):
                # The position actuator is the spring; its force (ctrl in motor rad) is the torque
                # the spring puts on the motor, so the reaction on the rotor is that force.
                a = self._act[i]
                self._motor_step(m, self.physics_dt, float(data.actuator_force[a]))
                data.ctrl[a] = m.shaft
            mj.mj_step(model, data)
            self.force_filtered += self._force_alpha * (float(data.sensordata[self._touch]) - self.force_filtered)
            self.force_peak = max(self.force_peak, self.force_filtered)

    def _sensor_frames(self) -> None:
        if self._faults("silence") or self._faults("sensor-silence"):
            return
        q = self.joint_angles
        self._send(self.config.bus.joints_id, frames.encode_sensor_joints(q, self._joints_counter))
        self._joints_counter = (self._joints_counter + 1) & 0xF
        self.counts["sensor_frames"] += 1
        self._sensor_cycles += 1
        if self._sensor_cycles % self.config.bus.object_divider == 0:
            force = max(-100.0, min(100.0, self.object_force))
            self._send(self.config.bus.object_id,
                       frames.encode_sensor_object(self.object_angle, force, self._object_counter))
            self._object_counter = (self._object_counter + 1) & 0xFF

    def _physics_loop(self) -> None:
        next_physics = next_sensor = time.monotonic()
        while not self._stop.is_set():
            now = time.monotonic()
            steps = 0
            while next_physics <= now and steps < 4:  # bounded, so sensor frames and replies still go out
                self.step_physics()
                next_physics += self.physics_dt
                steps += 1
            if now - next_physics > 0.05:  # far behind (slow machine): drop the backlog
                next_physics = now
            if next_sensor <= now:
                self._sensor_frames()
                next_sensor += self.sensor_period
                if now - next_sensor > 0.1:
                    next_sensor = now
            with self._lock:
                due = [heapq.heappop(self._pending) for _ in range(len(self._pending))
                       if self._pending and self._pending[0][0] <= now]
            for _, _, data, arbitration_id in due:
                self._send(arbitration_id, data)
                self.counts["replies"] += 1
            wake = min(next_physics, next_sensor)
            delay = wake - time.monotonic()
            if delay > 0:
                time.sleep(min(delay, 0.002))

    def start(self) -> None:
        self._stop.clear()
        self._threads = [threading.Thread(target=self._receive_loop, daemon=True, name="emulator-rx"),
                         threading.Thread(target=self._physics_loop, daemon=True, name="emulator-physics")]
        for t in self._threads:
            t.start()

    def stop(self) -> None:
        self._stop.set()
        for t in self._threads:
            t.join(timeout=2.0)

    def run(self) -> None:
        self.start()
        try:
            while any(t.is_alive() for t in self._threads):
                time.sleep(0.2)
        finally:
            self.stop()

    def status(self) -> dict:
        return {"t": self.fault_time(), "enabled": [m.enabled for m in self.motors],
                "q": self.joint_angles.round(4).tolist(), "phi": round(self.object_angle, 4),
                "force": round(self.object_force, 3), "force_filtered": round(self.force_filtered, 3),
                "force_peak": round(self.force_peak, 3), "faults": len(self.faults), **self.counts}
