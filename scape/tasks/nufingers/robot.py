"""The NuFingers robot description: ``hardware/nufingers/nufingers.yaml`` (+ the URDF it names).

``load_nufingers()`` reads and validates the YAML; every problem is reported as one
``RobotConfigError`` (a ``ValueError``) that names the offending key. ``nufingers_controller_config()``
turns the description into the ``scape._core.ControllerConfig`` of the C++ stiffness controller.

Orders (docs/architecture.md): fingers [left, right]; joints [L1, L2, R1, R2] (rad); actuators
[T1_L, T2_L, T1_R, T2_R] (tendon displacement, m); task [l_L, theta_L, l_R, theta_R] (m, rad).
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import yaml

from scape.paths import hardware_dir

__all__ = ["NuFingersDescription", "RobotConfigError", "controller_config", "hardware_dir", "load_nufingers",
           "nufingers_controller_config"]

FINGERS = ("left", "right")


class RobotConfigError(ValueError):
    """A robot YAML file is missing a key or holds a bad value."""


@dataclass(frozen=True)
class NuFingersDescription:
    """Validated contents of ``nufingers.yaml``. Arrays are float64 numpy arrays."""

    path: Path                    # the YAML file
    urdf_path: Path               # absolute path of the URDF
    joint_names: tuple[str, ...]  # URDF joint names [L1, L2, R1, R2]
    tip_frames: tuple[str, str]   # fingertip frames [left, right]
    link_lengths: np.ndarray      # (2,) L1, L2 (m)
    joint_pulley_radius: float    # c (m)
    motor_pulley_radius: float    # Rm (m)
    routing: np.ndarray           # (2, 2, 2) [finger, tendon, joint]: a_f = R_f q_f (m/rad), c included
    tendon_stiffness: np.ndarray  # (4,) series stiffness K_a (N/m)
    joint_lower: np.ndarray       # (4,) rad
    joint_upper: np.ndarray       # (4,) rad
    motor_limits: np.ndarray      # (2,) motor angle range (rad)
    actuator_lower: np.ndarray    # (4,) tendon limits = motor limits * Rm (m)
    actuator_upper: np.ndarray    # (4,) m
    object_centre: np.ndarray     # (2,) world xy (m)
    grasp_axes: np.ndarray        # (2, 2) unit grasp axis per finger, world xy
    k_max: float                  # stiffness unit
    initial_q: np.ndarray         # (4,) rad


def _get(data: dict[str, Any], key: str, where: Path) -> Any:
    node: Any = data
    for part in key.split("."):
        if not isinstance(node, dict) or part not in node:
            raise RobotConfigError(f"{where}: missing key '{key}'")
        node = node[part]
    return node


def _array(data: dict[str, Any], key: str, shape: tuple[int, ...], where: Path) -> np.ndarray:
    value = _get(data, key, where)
    try:
        array = np.asarray(value, dtype=float)
    except (TypeError, ValueError) as error:
        raise RobotConfigError(f"{where}: key '{key}' must hold numbers, got {value!r}") from error
    if array.shape != shape:
        raise RobotConfigError(f"{where}: key '{key}' must have shape {shape}, got {array.shape}")
    if not np.all(np.isfinite(array)):
        raise RobotConfigError(f"{where}: key '{key}' must be finite, got {value!r}")
    return array


def _positive(data: dict[str, Any], key: str, where: Path) -> float:
    value = _get(data, key, where)
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value) or value <= 0:
        raise RobotConfigError(f"{where}: key '{key}' must be a finite number > 0, got {value!r}")
    return float(value)


def _names(data: dict[str, Any], key: str, count: int, where: Path) -> tuple[str, ...]:
    value = _get(data, key, where)
    if not isinstance(value, list) or len(value) != count or not all(isinstance(v, str) and v for v in value):
        raise RobotConfigError(f"{where}: key '{key}' must be a list of {count} names, got {value!r}")
    return tuple(value)


def load_nufingers(path: str | Path | None = None) -> NuFingersDescription:
    """Load and validate the NuFingers YAML (default: ``hardware_dir() / 'nufingers.yaml'``)."""
    path = Path(path) if path is not None else hardware_dir("nufingers") / "nufingers.yaml"
    if not path.is_file():
        raise FileNotFoundError(f"NuFingers robot description not found: {path}")
    try:
        data = yaml.safe_load(path.read_text())
    except yaml.YAMLError as error:
        raise RobotConfigError(f"{path}: not valid YAML ({error})") from error
    if not isinstance(data, dict):
        raise RobotConfigError(f"{path}: expected a mapping at the top level")

    urdf = _get(data, "urdf", path)
    if not isinstance(urdf, str) or not urdf:
        raise RobotConfigError(f"{path}: key 'urdf' must be a file name, got {urdf!r}")
    urdf_path = (path.parent / urdf).resolve()
    if not urdf_path.is_file():
        raise RobotConfigError(f"{path}: key 'urdf' names a missing file {urdf_path}")

    c = _positive(data, "joint_pulley_radius", path)
    rm = _positive(data, "motor_pulley_radius", path)
    routing = np.stack([_array(data, f"tendon_routing.{side}", (2, 2), path) for side in FINGERS]) * c
    for f, side in enumerate(FINGERS):
        if abs(np.linalg.det(routing[f])) < 1e-12:
            raise RobotConfigError(f"{path}: key 'tendon_routing.{side}' must be an invertible 2x2 matrix")
    stiffness = _array(data, "tendon_stiffness", (4,), path)
    if np.any(stiffness <= 0):
        raise RobotConfigError(f"{path}: key 'tendon_stiffness' must be > 0 (N/m), got {stiffness.tolist()}")
    lower = _array(data, "joint_limits.lower", (4,), path)
    upper = _array(data, "joint_limits.upper", (4,), path)
    if np.any(lower >= upper):
        raise RobotConfigError(f"{path}: key 'joint_limits' needs lower < upper, got {lower.tolist()} / {upper.tolist()}")
    motor = _array(data, "motor_limits", (2,), path)
    if motor[0] >= motor[1]:
        raise RobotConfigError(f"{path}: key 'motor_limits' must be [lower, upper] with lower < upper")
    axes = np.stack([_array(data, f"grasp_axes.{side}", (2,), path) for side in FINGERS])
    norms = np.linalg.norm(axes, axis=1)
    if np.any(np.abs(norms - 1.0) > 1e-9):
        raise RobotConfigError(f"{path}: key 'grasp_axes' must hold unit vectors, got norms {norms.tolist()}")
    k_max = _positive(data, "k_max", path)

    return NuFingersDescription(
        path=path.resolve(),
        urdf_path=urdf_path,
        joint_names=_names(data, "joint_names", 4, path),
        tip_frames=_names(data, "tip_frames", 2, path),  # type: ignore[arg-type]
        link_lengths=_array(data, "link_lengths", (2,), path),
        joint_pulley_radius=c,
        motor_pulley_radius=rm,
        routing=routing,
        tendon_stiffness=stiffness,
        joint_lower=lower,
        joint_upper=upper,
        motor_limits=motor,
        actuator_lower=np.full(4, motor[0] * rm),
        actuator_upper=np.full(4, motor[1] * rm),
        object_centre=_array(data, "object_centre_xy", (2,), path),
        grasp_axes=axes,
        k_max=k_max,
        initial_q=_array(data, "initial_q", (4,), path),
    )


def controller_config(robot: NuFingersDescription, dt: float = 0.002, force_filter_tau: float = 0.05):
    """The ``_core.ControllerConfig`` for a loaded description (dt, tau in s)."""
    from scape import _core

    if not (math.isfinite(dt) and dt > 0):
        raise ValueError(f"dt must be a finite number > 0 (s), got {dt!r}")
    if not (math.isfinite(force_filter_tau) and force_filter_tau >= 0):
        raise ValueError(f"force_filter_tau must be a finite number >= 0 (s), got {force_filter_tau!r}")
    config = _core.nufingers_config(str(robot.urdf_path))  # the polar fingertip map; values below
    config.urdf_path = str(robot.urdf_path)
    config.joint_names = list(robot.joint_names)
    config.tip_frames = list(robot.tip_frames)
    config.routing = robot.routing
    config.series_stiffness = robot.tendon_stiffness
    config.joint_lower = robot.joint_lower
    config.joint_upper = robot.joint_upper
    config.actuator_lower = robot.actuator_lower
    config.actuator_upper = robot.actuator_upper
    config.object_centre = robot.object_centre
    config.grasp_axes = robot.grasp_axes
    config.k_max = robot.k_max
    config.dt = dt
    config.force_filter_tau = force_filter_tau
    return config


def nufingers_controller_config(dt: float = 0.002, force_filter_tau: float = 0.05, path: str | Path | None = None):
    """Load ``nufingers.yaml`` and build the controller config (control period dt and filter tau in s)."""
    return controller_config(load_nufingers(path), dt=dt, force_filter_tau=force_filter_tau)
