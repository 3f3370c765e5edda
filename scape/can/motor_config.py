"""Load and validate a motor map (``hardware/<robot>/motors*.yaml``: the motors on the CAN bus, each
model's protocol and ranges, the sensor board, the loop's timing). NuFingers ships
``hardware/nufingers/motors.yaml`` (MIT mode) and ``motors_odrive.yaml`` (ODrive CANSimple).

Every problem is reported as one line naming the file and the field, e.g.
``motors.yaml: motors[2].kp = 600.0 is outside the model's kp range [0.0, 500.0]``.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import yaml

from scape.paths import hardware_dir

ACTUATOR_NAMES = ("T1_L", "T2_L", "T1_R", "T2_R")
JOINT_NAMES = ("L1", "L2", "R1", "R2")
# Robots whose motor map must list its actuators and joints in a fixed order (the top-level `robot`):
# NuFingers' sensor board reports [L1, L2, R1, R2]. Any other robot: 1..MAX_MOTORS motors, unique names.
ROBOT_ORDERS = {"nufingers": (ACTUATOR_NAMES, JOINT_NAMES)}
MAX_MOTORS = 4  # the sensor board's joints (C++: kSensorBoardJoints; the backend takes up to kMaxMotors = 8)
MIT_FIELDS = ("position", "velocity", "torque", "kp", "kd")


class MotorConfigError(ValueError):
    """A motors.yaml that cannot be used; the message is one line naming the field."""


@dataclass(frozen=True)
class MotorModel:
    name: str
    protocol: str  # a name of scape.can.motor_protocols.PROTOCOLS (and of the C++ make_motor_protocol)
    position: tuple[float, float]
    velocity: tuple[float, float]
    torque: tuple[float, float]
    kp: tuple[float, float]
    kd: tuple[float, float]
    extended_reply: bool

    def ranges(self) -> dict[str, tuple[float, float]]:
        return {f: getattr(self, f) for f in MIT_FIELDS}


@dataclass(frozen=True)
class Motor:
    name: str
    can_id: int
    model: MotorModel
    direction: int
    zero_offset: float
    tendon_per_motor_rad: float
    motor_limits: tuple[float, float]
    joint: str
    joint_limits: tuple[float, float]
    kp: float
    kd: float
    velocity_limit: float

    def motor_from_tendon(self, tendon_m: float) -> float:
        """Motor angle (rad) of a tendon displacement (m)."""
        return self.direction * tendon_m / self.tendon_per_motor_rad + self.zero_offset

    def tendon_from_motor(self, motor_rad: float) -> float:
        return self.direction * (motor_rad - self.zero_offset) * self.tendon_per_motor_rad


@dataclass(frozen=True)
class BusConfig:
    bitrate: int
    host_id: int
    joints_id: int
    object_id: int
    object_divider: int
    sensor_rate_hz: float  # bus.sensor_board.rate_hz: joint frames per second the board sends


@dataclass(frozen=True)
class LoopConfig:
    rate_hz: float
    reply_timeout_cycles: int
    sensor_timeout_cycles: int
    setpoint_timeout_s: float
    safe_k: float
    startup_timeout_s: float
    max_torque_feedforward: float


@dataclass(frozen=True)
class MotorConfig:
    path: Path
    bus: BusConfig
    loop: LoopConfig
    models: dict[str, MotorModel]
    motors: tuple[Motor, ...] = field(default_factory=tuple)

    def motor_by_id(self, can_id: int) -> Motor:
        for m in self.motors:
            if m.can_id == can_id:
                return m
        raise KeyError(can_id)

    @property
    def motor_ids(self) -> tuple[int, ...]:
        return tuple(m.can_id for m in self.motors)


def default_motor_config_path() -> Path:
    return hardware_dir("nufingers") / "motors.yaml"


class _Reader:
    """Small typed accessors that turn every mistake into a one-line MotorConfigError."""

    def __init__(self, filename: str):
        self.filename = filename

    def fail(self, where: str, message: str) -> MotorConfigError:
        return MotorConfigError(f"{self.filename}: {where} {message}")

    def mapping(self, node: Any, where: str) -> dict:
        if not isinstance(node, dict):
            raise self.fail(where, f"must be a mapping, got {type(node).__name__}")
        return node

    def get(self, node: dict, key: str, where: str) -> Any:
        if key not in node:
            raise self.fail(f"{where}.{key}" if where else key, "is missing")
        return node[key]

    def number(self, node: dict, key: str, where: str, *, positive: bool = False,
               nonnegative: bool = False) -> float:
        value = self.get(node, key, where)
        name = f"{where}.{key}" if where else key
        if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
            raise self.fail(name, f"= {value!r} must be a finite number")
        if positive and value <= 0:
            raise self.fail(name, f"= {value!r} must be > 0")
        if nonnegative and value < 0:
            raise self.fail(name, f"= {value!r} must be >= 0")
        return float(value)

    def integer(self, node: dict, key: str, where: str, lo: int, hi: int) -> int:
        value = self.get(node, key, where)
        name = f"{where}.{key}" if where else key
        if isinstance(value, bool) or not isinstance(value, int):
            raise self.fail(name, f"= {value!r} must be an integer")
        if not lo <= value <= hi:
            raise self.fail(name, f"= {value!r} must be in [{lo}, {hi}]")
        return value

    def interval(self, node: dict, key: str, where: str) -> tuple[float, float]:
        value = self.get(node, key, where)
        name = f"{where}.{key}" if where else key
        if (not isinstance(value, (list, tuple)) or len(value) != 2
                or any(isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v)
                       for v in value)):
            raise self.fail(name, f"= {value!r} must be a list [min, max] of two finite numbers")
        lo, hi = float(value[0]), float(value[1])
        if not lo < hi:
            raise self.fail(name, f"= {value!r} needs min < max")
        return lo, hi


def _within(inner: tuple[float, float], outer: tuple[float, float]) -> bool:
    return outer[0] <= inner[0] and inner[1] <= outer[1]


def parse_motor_config(data: Any, path: Path) -> MotorConfig:
    r = _Reader(path.name)
    root = r.mapping(data, "top level")

    bus_node = r.mapping(r.get(root, "bus", ""), "bus")
    board = r.mapping(r.get(bus_node, "sensor_board", "bus"), "bus.sensor_board")
    bus = BusConfig(
        bitrate=r.integer(bus_node, "bitrate", "bus", 10_000, 1_000_000),
        host_id=r.integer(bus_node, "host_id", "bus", 0, 0x7FF),
        joints_id=r.integer(board, "joints_id", "bus.sensor_board", 0, 0x7FF),
        object_id=r.integer(board, "object_id", "bus.sensor_board", 0, 0x7FF),
        object_divider=r.integer(board, "object_divider", "bus.sensor_board", 1, 1000),
        sensor_rate_hz=r.number(board, "rate_hz", "bus.sensor_board", positive=True),
    )
    if bus.sensor_rate_hz > 2000:
        raise r.fail("bus.sensor_board.rate_hz", f"= {bus.sensor_rate_hz} is above 2000 Hz, more than one bus "
                     "can carry")

    loop_node = r.mapping(r.get(root, "loop", ""), "loop")
    loop = LoopConfig(
        rate_hz=r.number(loop_node, "rate_hz", "loop", positive=True),
        reply_timeout_cycles=r.integer(loop_node, "reply_timeout_cycles", "loop", 1, 1000),
        sensor_timeout_cycles=r.integer(loop_node, "sensor_timeout_cycles", "loop", 1, 1000),
        setpoint_timeout_s=r.number(loop_node, "setpoint_timeout_s", "loop", positive=True),
        safe_k=r.number(loop_node, "safe_k", "loop", positive=True),
        startup_timeout_s=r.number(loop_node, "startup_timeout_s", "loop", positive=True),
        max_torque_feedforward=r.number(loop_node, "max_torque_feedforward", "loop", nonnegative=True),
    )
    if loop.rate_hz > 2000:
        raise r.fail("loop.rate_hz", f"= {loop.rate_hz} is above 2000 Hz, more than one bus can carry")
    problem = loop_rate_problem(loop.rate_hz, bus.sensor_rate_hz)
    if problem:
        raise r.fail("loop.rate_hz", f"= {loop.rate_hz:g}: {problem}")
    if loop.safe_k > 1.0:
        raise r.fail("loop.safe_k", f"= {loop.safe_k} must be <= k_max = 1")

    from scape.can.motor_protocols import PROTOCOLS

    models_node = r.mapping(r.get(root, "models", ""), "models")
    models: dict[str, MotorModel] = {}
    for name, node in models_node.items():
        where = f"models.{name}"
        node = r.mapping(node, where)
        protocol = node.get("protocol", "mit")
        if protocol not in PROTOCOLS:
            raise r.fail(f"{where}.protocol", f"= {protocol!r} is not one of {sorted(PROTOCOLS)}")
        reply = r.get(node, "reply", where) if PROTOCOLS[protocol].needs_reply_field else "basic"
        if reply not in ("extended", "basic"):
            raise r.fail(f"{where}.reply", f"= {reply!r} must be 'extended' or 'basic'")
        ranges = {f: r.interval(node, f, where) for f in MIT_FIELDS}
        for gain in ("kp", "kd"):
            if ranges[gain][0] < 0:
                raise r.fail(f"{where}.{gain}", f"= {list(ranges[gain])} must not go below 0")
        models[str(name)] = MotorModel(name=str(name), protocol=protocol, extended_reply=reply == "extended",
                                       **ranges)

    motors_node = r.get(root, "motors", "")
    order = ROBOT_ORDERS.get(root.get("robot"))
    count = len(motors_node) if isinstance(motors_node, list) else type(motors_node).__name__
    if order is not None and (not isinstance(motors_node, list) or len(motors_node) != len(order[0])):
        raise r.fail("motors", f"must list {len(order[0])} motors {list(order[0])}, got {count}")
    if order is None and (not isinstance(motors_node, list) or not 1 <= len(motors_node) <= MAX_MOTORS):
        raise r.fail("motors", f"must list 1..{MAX_MOTORS} motors (the sensor board's joints), got {count}")
    motors = []
    for i, node in enumerate(motors_node):
        where = f"motors[{i}]"
        node = r.mapping(node, where)
        name = r.get(node, "name", where)
        if order is not None and name != order[0][i]:
            raise r.fail(f"{where}.name", f"= {name!r} must be {order[0][i]!r} (actuator order "
                         f"{', '.join(order[0])})")
        if any(m.name == name for m in motors):
            raise r.fail(f"{where}.name", f"= {name!r} is used twice")
        model_name = r.get(node, "model", where)
        if model_name not in models:
            raise r.fail(f"{where}.model", f"= {model_name!r} is not one of models: {sorted(models)}")
        model = models[model_name]
        joint = r.get(node, "joint", where)
        if order is not None and joint != order[1][i]:
            raise r.fail(f"{where}.joint", f"= {joint!r} must be {order[1][i]!r} (joint order)")
        direction = r.get(node, "direction", where)
        if direction not in (1, -1) or isinstance(direction, bool):
            raise r.fail(f"{where}.direction", f"= {direction!r} must be 1 or -1")
        motor = Motor(
            name=name, can_id=r.integer(node, "can_id", where, 1, 0x7FF), model=model,
            direction=int(direction), zero_offset=r.number(node, "zero_offset", where),
            tendon_per_motor_rad=r.number(node, "tendon_per_motor_rad", where, positive=True),
            motor_limits=r.interval(node, "motor_limits", where), joint=joint,
            joint_limits=r.interval(node, "joint_limits", where),
            kp=r.number(node, "kp", where, nonnegative=True), kd=r.number(node, "kd", where, nonnegative=True),
            velocity_limit=r.number(node, "velocity_limit", where, positive=True),
        )
        for gain in ("kp", "kd"):
            lo, hi = model.ranges()[gain]
            value = getattr(motor, gain)
            if not lo <= value <= hi:
                raise r.fail(f"{where}.{gain}", f"= {value} is outside the model's {gain} range [{lo}, {hi}]")
        if motor.kp == 0:
            raise r.fail(f"{where}.kp", "= 0 gives no position loop; the tendon springs need a stiff motor")
        if not _within(motor.motor_limits, model.position):
            raise r.fail(f"{where}.motor_limits", f"= {list(motor.motor_limits)} exceed the model's position "
                         f"range {list(model.position)}")
        if motor.velocity_limit > model.velocity[1]:
            raise r.fail(f"{where}.velocity_limit", f"= {motor.velocity_limit} exceeds the model's velocity "
                         f"range {list(model.velocity)}")
        if not (model.position[0] <= motor.zero_offset <= model.position[1]):
            raise r.fail(f"{where}.zero_offset", f"= {motor.zero_offset} is outside the position range")
        motors.append(motor)

    ids = [m.can_id for m in motors]
    reserved = {bus.host_id: "bus.host_id", bus.joints_id: "bus.sensor_board.joints_id",
                bus.object_id: "bus.sensor_board.object_id"}
    if len(reserved) != 3:
        raise r.fail("bus", "host_id, joints_id and object_id must be three different CAN ids")
    sensor_ids = {bus.joints_id: "bus.sensor_board.joints_id", bus.object_id: "bus.sensor_board.object_id"}
    commands: dict[int, int] = {}  # id a motor listens on -> motor index
    for i, (can_id, motor) in enumerate(zip(ids, motors)):
        protocol = PROTOCOLS[motor.model.protocol]
        if ids.index(can_id) != i and motors[ids.index(can_id)].model.protocol == motor.model.protocol:
            raise r.fail(f"motors[{i}].can_id", f"= 0x{can_id:03X} is used twice")
        protocol.check_motor(motor, f"motors[{i}]", r.fail)
        for frame_id in sorted(protocol.listen_ids(motor) | protocol.report_ids(motor, bus)):
            if frame_id in sensor_ids or (frame_id == bus.host_id and frame_id in protocol.listen_ids(motor)):
                name = sensor_ids.get(frame_id, "bus.host_id")
                raise r.fail(f"motors[{i}].can_id", f"= 0x{can_id:03X} collides with {name} (frame id "
                             f"0x{frame_id:03X} of {protocol.name})")
        for frame_id in sorted(protocol.listen_ids(motor)):
            if commands.get(frame_id, i) != i:
                raise r.fail(f"motors[{i}].can_id", f"= 0x{can_id:03X}: frame id 0x{frame_id:03X} is also "
                             f"motors[{commands[frame_id]}]'s")
            commands[frame_id] = i
    ffwd = loop.max_torque_feedforward
    for i, m in enumerate(motors):
        if ffwd > m.model.torque[1]:
            raise r.fail("loop.max_torque_feedforward", f"= {ffwd} exceeds motors[{i}]'s torque range")

    return MotorConfig(path=path, bus=bus, loop=loop, models=models, motors=tuple(motors))


def loop_rate_problem(loop_rate_hz: float, sensor_rate_hz: float) -> str | None:
    """Why the sensor board cannot feed a loop at ``loop_rate_hz``, or None.

    The controller needs a new joint frame (SENSOR_JOINTS) every cycle: a loop faster than the board
    runs on stale joint angles and, once the gap between frames reaches ``sensor_timeout_cycles``
    (sooner where the board's frames are late), faults with ``sensor_timeout``.
    """
    if loop_rate_hz > sensor_rate_hz * (1.0 + 1e-9):
        return (f"a loop at {loop_rate_hz:g} Hz is faster than the sensor board sends joint frames "
                f"({sensor_rate_hz:g} Hz, bus.sensor_board.rate_hz); it needs one every cycle, so run "
                f"at {sensor_rate_hz:g} Hz or less")
    return None


def load_motor_config(path: str | Path | None = None) -> MotorConfig:
    """Read and validate a motor map; raises MotorConfigError with a one-line message."""
    path = Path(path) if path is not None else default_motor_config_path()
    try:
        text = path.read_text()
    except OSError as error:
        raise MotorConfigError(f"{path}: cannot be read ({error.strerror or error})") from None
    try:
        data = yaml.safe_load(text)
    except yaml.YAMLError as error:
        mark = getattr(error, "problem_mark", None)
        where = f" line {mark.line + 1}" if mark is not None else ""
        raise MotorConfigError(f"{path.name}:{where} is not valid YAML ({getattr(error, 'problem', error)})") from None
    return parse_motor_config(data, path)


def backend_config(config: MotorConfig, *, rate_hz: float | None = None) -> dict:
    """The dict ``scape._core.HardwareLoop`` takes: ids, timeouts in cycles, one entry per motor."""
    rate = rate_hz or config.loop.rate_hz
    return {
        "host_id": config.bus.host_id,
        "joints_id": config.bus.joints_id,
        "object_id": config.bus.object_id,
        "reply_timeout_cycles": config.loop.reply_timeout_cycles,
        "sensor_timeout_cycles": config.loop.sensor_timeout_cycles,
        "startup_timeout_cycles": max(1, int(round(config.loop.startup_timeout_s * rate))),
        "motors": [
            {
                "can_id": m.can_id, "protocol": m.model.protocol, "ranges": m.model.ranges(),
                "extended_reply": m.model.extended_reply,
                "direction": m.direction, "zero_offset": m.zero_offset,
                "tendon_per_motor_rad": m.tendon_per_motor_rad, "motor_limits": m.motor_limits,
                "joint_limits": m.joint_limits, "kp": m.kp, "kd": m.kd, "velocity_limit": m.velocity_limit,
            }
            for m in config.motors
        ],
    }
