"""A software stand-in for the NuFingers robot on a CAN bus (raw SocketCAN, or any python-can bus).

Four MIT-mode motors and the sensor board. Each motor runs the stiff position loop the firmware
runs (the command's kp, kd, position, velocity and feed-forward torque) on a rotor with inertia,
Coulomb friction, a torque limit and optional backlash; its shaft is the position source of a
series spring (the MuJoCo position actuator of ``sim/nufingers``), so the simulated fingers move as
the real ones do. Faults can be injected: drop or delay replies, corrupt frames, report error codes,
go silent.

Timing: one thread serves the bus and the physics. Every command is answered as soon as it is read,
with the latest simulated state (a reply never waits for more than the physics step in progress);
the bus is read again between any two physics steps. The physics advances its own simulated clock
in fixed steps of ``physics_dt``, paced to real time; where the machine cannot keep up (an emulated
CPU) the simulated clock runs slower than real time instead of skipping physics. The sensor board
sends its frames on the simulated clock (one joint frame per sensor period of simulated time), so a
host that counts them follows the simulated robot's time. One thread rather than two: with the GIL,
a second Python thread only adds switching latency to the replies.
"""
from __future__ import annotations

import heapq
import math
import re
import select
import socket
import struct
import threading
import time
from dataclasses import dataclass, field

import numpy as np

from scape.can import frames
from scape.can.motor_config import MotorConfig

_IDLE = frames.MitCommand()  # out of motor mode: no torque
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


class SocketCanLink:
    """A raw SocketCAN socket (standard frames only), without python-can's per-frame objects: the
    emulator's bus on Linux. ``recv()`` never blocks (None when nothing is queued); ``wait(t)``
    blocks until a frame is readable or t seconds passed."""

    _FRAME = struct.Struct("=IB3x8s")
    _SKIP = socket.CAN_EFF_FLAG | socket.CAN_RTR_FLAG | socket.CAN_ERR_FLAG if hasattr(socket, "CAN_EFF_FLAG") else 0

    def __init__(self, channel: str):
        self.sock = socket.socket(socket.AF_CAN, socket.SOCK_RAW, socket.CAN_RAW)
        try:
            self.sock.bind((channel,))
        except OSError:
            self.sock.close()
            raise
        self.sock.setblocking(False)

    def send(self, arbitration_id: int, data: bytes) -> bool:
        try:
            self.sock.send(self._FRAME.pack(arbitration_id, len(data), data))
            return True
        except OSError:  # ENOBUFS and the like: the frame is lost, as on a full bus
            return False

    def recv(self):
        while True:
            try:
                raw = self.sock.recv(16)
            except (BlockingIOError, InterruptedError):
                return None
            can_id, dlc, data = self._FRAME.unpack(raw)
            if can_id & self._SKIP:
                continue
            return can_id, data[:dlc]

    def wait(self, timeout: float) -> None:
        if timeout > 0:
            select.select([self.sock], [], [], timeout)

    def shutdown(self) -> None:
        self.sock.close()


class PythonCanLink:
    """The same interface over any python-can bus (virtual buses, other interfaces)."""

    def __init__(self, bus):
        self.bus = bus
        self._held = None

    def send(self, arbitration_id: int, data: bytes) -> bool:
        import can

        try:
            self.bus.send(can.Message(arbitration_id=arbitration_id, data=data, is_extended_id=False), timeout=0.01)
            return True
        except can.CanError:
            return False

    def _take(self, timeout: float):
        msg = self.bus.recv(timeout=timeout)
        while msg is not None and (msg.is_error_frame or msg.is_extended_id or msg.is_remote_frame):
            msg = self.bus.recv(timeout=0.0)
        return None if msg is None else (msg.arbitration_id, bytes(msg.data))

    def recv(self):
        if self._held is not None:
            frame, self._held = self._held, None
            return frame
        return self._take(0.0)

    def wait(self, timeout: float) -> None:
        if self._held is None and timeout > 0:
            self._held = self._take(timeout)

    def shutdown(self) -> None:
        self.bus.shutdown()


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
    """Run with :meth:`run` (blocks) or :meth:`start`/:meth:`stop` (thread). ``bus``: a
    :class:`SocketCanLink` or a python-can bus. ``max_lag``: how far (s) the physics may fall behind
    real time before the simulated clock gives up catching up (it then runs slower than real time)."""

    def __init__(self, bus, config: MotorConfig, *, effects: MotorEffects | None = None,
                 faults: list[Fault] | None = None, sensor_rate_hz: float | None = None,
                 physics_dt: float = 0.002, seed: int = 0, object_angle: float = 0.0, max_lag: float = 0.02):
        import mujoco

        from scape.tasks.nufingers.env import NuFingersEnv

        self.link = bus if isinstance(bus, SocketCanLink) else PythonCanLink(bus)
        self.max_lag = max_lag
        self.config = config
        self.effects = effects or MotorEffects()
        self.faults = list(faults or [])
        self.sensor_period = 1.0 / (sensor_rate_hz or config.bus.sensor_rate_hz)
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
        self._act = [int(a) for a in env._actuators]
        self._obj = env._object_qpos
        self._routing = np.asarray(env.controller_config.routing)
        self._touch = int(self.model.sensor("object_touch").adr[0])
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
            self.sim_time = 0.0  # the simulated clock (s)
            self._next_sensor = 0.0
            self._wall_start = time.monotonic()
            self._sim_at_enable = None  # sim_time at the first enter-motor-mode
            self.lag_dropped = 0.0  # s of real time the physics gave up catching up on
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
    def _send(self, arbitration_id: int, data: bytes) -> bool:
        return self.link.send(arbitration_id, data)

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
            if self._send(host, data):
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
                        self._sim_at_enable = self.sim_time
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

    # ---- physics side
    def _motor_step(self, m: _Motor, dt: float, spring_torque: float) -> None:
        """Rotor under the firmware's PD law (implicit Euler: stable at stiff gains), the spring,
        Coulomb friction and the torque limit; then backlash between rotor and pulley."""
        c = m.command if m.enabled else _IDLE
        effects = self.effects
        inertia = effects.rotor_inertia
        kp, kd = c.kp, c.kd
        rotor, v0 = m.rotor, m.rotor_velocity
        drive = kp * (c.position - rotor) + kd * c.velocity + c.torque
        v = (inertia * v0 + dt * (drive - spring_torque)) / (inertia + dt * kd + dt * dt * kp)
        tau = kp * (c.position - rotor - dt * v) + kd * (c.velocity - v) + c.torque
        limit = m.ranges["torque"][1]
        if tau > limit or tau < -limit:
            tau = math.copysign(limit, tau)
            v = v0 + dt * (tau - spring_torque) / inertia
        friction = effects.coulomb_friction
        if friction > 0.0:
            dv = friction * dt / inertia
            if -dv <= v <= dv:
                v = 0.0
            else:
                v -= math.copysign(dv, v)
        m.torque = tau
        m.rotor_velocity = v
        rotor += v * dt
        m.rotor = rotor
        half = 0.5 * effects.backlash
        if rotor - m.shaft > half:
            m.shaft = rotor - half
        elif m.shaft - rotor > half:
            m.shaft = rotor + half

    def step_physics(self) -> None:
        """One physics step: motors, then MuJoCo with the shaft angles as the spring sources; the
        sensor board's frames when a sensor period of simulated time has passed."""
        mj, model, data, act = self._mujoco, self.model, self.data, self._act
        dt = self.physics_dt
        with self._lock:
            force = data.actuator_force.tolist()
            ctrl = data.ctrl
            for i, m in enumerate(self.motors):
                # The position actuator is the spring; its force (ctrl in motor rad) is the torque
                # the spring puts on the motor, so the reaction on the rotor is that force.
                a = act[i]
                self._motor_step(m, dt, force[a])
                ctrl[a] = m.shaft
            mj.mj_step(model, data)
            self.sim_time += dt
            self.force_filtered += self._force_alpha * (float(data.sensordata[self._touch]) - self.force_filtered)
            if self.force_filtered > self.force_peak:
                self.force_peak = self.force_filtered
            sensor_due = self.sim_time >= self._next_sensor - 1e-9
            if sensor_due:
                self._next_sensor += self.sensor_period
        if sensor_due:
            self._sensor_frames()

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

    def _serve(self) -> None:
        """The bus and the physics in one loop: every readable frame is handled (and answered) before
        the next physics step; physics steps are due every physics_dt of real time."""
        link = self.link
        next_step = time.monotonic()
        while not self._stop.is_set():
            frame = link.recv()
            while frame is not None:
                self.handle(frame[0], frame[1])
                frame = link.recv()
            now = time.monotonic()
            if self._pending:
                with self._lock:
                    due = []
                    while self._pending and self._pending[0][0] <= now:
                        due.append(heapq.heappop(self._pending))
                for _, _, data, arbitration_id in due:
                    if self._send(arbitration_id, data):
                        self.counts["replies"] += 1
            if next_step <= now:
                self.step_physics()
                next_step += self.physics_dt
                if now - next_step > self.max_lag:  # cannot keep up: the simulated clock slows down
                    self.lag_dropped += now - next_step
                    next_step = now
                continue  # read the bus again before the next step
            wake = next_step
            if self._pending:
                wake = min(wake, self._pending[0][0])
            link.wait(min(wake - now, 0.05))

    def start(self) -> None:
        self._stop.clear()
        self._threads = [threading.Thread(target=self._serve, daemon=True, name="emulator")]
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
        """Counters and state; ``sim_time``: the simulated clock since the reset, ``sim_rate``: simulated
        seconds per real second since the first enter-motor-mode (since the reset before it)."""
        t = self.fault_time()
        if t > 0 and self._sim_at_enable is not None:
            rate = (self.sim_time - self._sim_at_enable) / t
        else:
            wall = time.monotonic() - self._wall_start
            rate = self.sim_time / wall if wall > 0 else 0.0
        return {"t": t, "sim_time": round(self.sim_time, 3), "sim_rate": round(rate, 3),
                "lag_dropped": round(self.lag_dropped, 3), "enabled": [m.enabled for m in self.motors],
                "q": self.joint_angles.round(4).tolist(), "phi": round(self.object_angle, 4),
                "force": round(self.object_force, 3), "force_filtered": round(self.force_filtered, 3),
                "force_peak": round(self.force_peak, 3), "faults": len(self.faults), **self.counts}
