"""NuFingers observation: one pure function shared by the simulation and the robot.

The policy sees the same vector in MuJoCo and on the hardware, built by :func:`build_observation`
from quantities both have: the joint angles q now and one policy step ago, the object angle phi (the
potentiometer on the robot; the hinge angle plus noise in simulation), the goal angle, the
controller's filtered force estimate and the current stiffness pair.

Entries (fingers left before right, always; ``control="position"`` drops the last two):

=====  ====================  ========  =================================================
index  content               unit      meaning / normalisation
=====  ====================  ========  =================================================
0      10 l_L - 1            1         left fingertip distance from the object centre
                                       l (m); 0 at 0.1 m, -1 at the centre
1      10 l_R - 1            1         same, right finger
2      theta_L               rad       left fingertip polar angle about the object centre
                                       (0 on the grasp axis, counter-clockwise positive)
3      theta_R               rad       same, right finger
4      phi - theta_L         rad       object angle relative to the left finger
5      phi - theta_R         rad       object angle relative to the right finger
6      phi_goal - phi        rad       orientation error
7      0.1 F_L               1/10 N    left radial force estimate (series elasticity,
                                       filtered; negative = squeezing)
8      0.1 F_R               1/10 N    same, right finger
9-12   q - q_prev            rad/step  joint motion over the last policy step,
                                       [L1, L2, R1, R2]
13     k / k_max             1         commanded radial stiffness (stiffness mode only)
14     k_lim / k_max         1         stiffness limit (stiffness mode only)
=====  ====================  ========  =================================================

Polar coordinates follow docs/architecture.md: ``d = p_tip - p_object`` in the world xy-plane,
``l = |d|``, ``theta = atan2(u x d, u . d)`` with ``u`` the finger's grasp axis (+y right, -y left),
about the *nominal* object centre (the controller's; domain randomisation moves the real one).

Unlike the authors' code, entries 0-8 are in one consistent order (left, right) and labelled so.
"""
from __future__ import annotations

import math
from typing import Protocol

import numpy as np

STIFFNESS_LABELS: tuple[str, ...] = (
    "10*l_L-1", "10*l_R-1", "theta_L", "theta_R", "phi-theta_L", "phi-theta_R", "phi_goal-phi",
    "0.1*F_L", "0.1*F_R", "dq_L1", "dq_L2", "dq_R1", "dq_R2", "k/k_max", "k_lim/k_max",
)
POSITION_LABELS: tuple[str, ...] = STIFFNESS_LABELS[:13]


def observation_size(stiffness: bool) -> int:
    return len(STIFFNESS_LABELS) if stiffness else len(POSITION_LABELS)


class TipKinematics(Protocol):
    def tip_positions(self, q: np.ndarray) -> np.ndarray:  # (2, 3) world, m; [left, right]
        ...


def polar_coordinates(
    tip_xy: np.ndarray, object_xy: np.ndarray, grasp_axes: np.ndarray
) -> np.ndarray:
    """Polar task coordinates ``[l_L, theta_L, l_R, theta_R]`` of the fingertips.

    tip_xy: (2, >=2) world positions of the [left, right] tips (x, y used); object_xy: (2,);
    grasp_axes: (2, 2) unit vectors. (Scalar arithmetic: this runs once per env step.)
    """
    out = np.empty(4)
    tips, axes = np.asarray(tip_xy).tolist(), np.asarray(grasp_axes).tolist()
    ox, oy = float(object_xy[0]), float(object_xy[1])
    for f in range(2):
        dx, dy = tips[f][0] - ox, tips[f][1] - oy
        ux, uy = axes[f]
        out[2 * f] = math.hypot(dx, dy)
        out[2 * f + 1] = math.atan2(ux * dy - uy * dx, ux * dx + uy * dy)
    return out


def build_observation(
    task_position: np.ndarray,
    joint_motion: np.ndarray,
    phi: float,
    phi_goal: float,
    force_estimate: np.ndarray,
    k: float,
    k_lim: float,
    k_max: float,
    stiffness: bool,
) -> np.ndarray:
    """The observation vector (see the module docstring).

    task_position: ``[l_L, theta_L, l_R, theta_R]`` (m, rad); joint_motion: ``q - q_prev`` (4,) rad;
    force_estimate: the controller's ``[F_l_L, F_t_L, F_l_R, F_t_R]`` (N, N m), of which the radial
    entries are used; k, k_lim, k_max in the controller's stiffness unit.
    """
    l_l, theta_l, l_r, theta_r = np.asarray(task_position, dtype=np.float64).tolist()
    phi, phi_goal = float(phi), float(phi_goal)
    entries = [10.0 * l_l - 1.0, 10.0 * l_r - 1.0, theta_l, theta_r, phi - theta_l, phi - theta_r,
               phi_goal - phi, 0.1 * float(force_estimate[0]), 0.1 * float(force_estimate[2]),
               *np.asarray(joint_motion, dtype=np.float64).tolist()]
    if stiffness:
        entries += [float(k) / float(k_max), float(k_lim) / float(k_max)]
    return np.array(entries)


class NuFingersObserver:
    """Builds observations from joint angles with the robot's kinematics (FingerKinematics).

    Holds the previous joint angles, so call :meth:`reset` at the start of every episode.
    """

    def __init__(
        self,
        kinematics: TipKinematics,
        object_centre: np.ndarray,
        grasp_axes: np.ndarray,
        k_max: float = 1.0,
        stiffness: bool = True,
    ) -> None:
        self.kinematics = kinematics
        self.object_centre = np.asarray(object_centre, dtype=np.float64).reshape(2)
        self.grasp_axes = np.asarray(grasp_axes, dtype=np.float64).reshape(2, 2)
        self.k_max = float(k_max)
        self.stiffness = bool(stiffness)
        self._q_prev: np.ndarray | None = None

    @property
    def size(self) -> int:
        return observation_size(self.stiffness)

    def reset(self, q: np.ndarray) -> None:
        """Starts an episode at joint angles q: the first joint motion is zero."""
        self._q_prev = np.array(q, dtype=np.float64)

    def task_position(self, q: np.ndarray) -> np.ndarray:
        tips = self.kinematics.tip_positions(np.asarray(q, dtype=np.float64))
        return polar_coordinates(tips, self.object_centre, self.grasp_axes)

    def observe(
        self,
        q: np.ndarray,
        phi: float,
        phi_goal: float,
        force_estimate: np.ndarray,
        k: float,
        k_lim: float,
    ) -> tuple[np.ndarray, np.ndarray]:
        """Returns (observation, joint_motion) and makes q the previous joint angles."""
        if self._q_prev is None:
            raise RuntimeError("NuFingersObserver.reset(q) must be called before observe()")
        q = np.array(q, dtype=np.float64)
        motion = q - self._q_prev
        self._q_prev = q
        obs = build_observation(
            self.task_position(q), motion, phi, phi_goal, force_estimate, k, k_lim, self.k_max, self.stiffness
        )
        return obs, motion
