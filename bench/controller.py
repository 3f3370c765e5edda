"""Benchmark: one stiffness-controller update (both fingers) in C++ vs a plain numpy version of the law.

    PYTHONPATH=. python bench/controller.py [--cycles 200000] [--numpy-cycles 20000]

The C++ update is timed inside C++ (``_core.time_controller_update``), the numpy one with
``time.perf_counter`` around a Python loop; both run in this process, on the same state. Before timing,
the two are checked to give the same actuator command and force estimate on random states.
"""
from __future__ import annotations

import argparse
import math
import time

import numpy as np

from scape import _core
from scape.tasks.nufingers import robot as scape_robot

L1, L2 = 0.100, 0.075
J1 = np.array([[0.0873, -0.0635], [0.0873, 0.0635]])
SIGN2 = np.array([1.0, -1.0])  # joint 2 turns about +z (left) / -z (right)


class NumpyStiffnessController:
    """The same law as the C++ StiffnessController, in plain numpy (no damping term, exact inverse)."""

    def __init__(self, robot: scape_robot.NuFingersDescription, dt: float, tau: float):
        self.robot = robot
        self.alpha = 1.0 - math.exp(-dt / tau) if tau > 0 else 1.0
        self.force = np.zeros(4)
        self.x_d = np.zeros(4)
        self.k = robot.k_max
        self.r_inv_t = np.linalg.inv(robot.routing).transpose(0, 2, 1)

    def set_setpoint(self, x_d, k, k_lim):
        k_max = self.robot.k_max
        k_lim = min(max(k_lim, k_max / 25), k_max)
        self.k = min(max(k, 0.0), k_lim)
        self.x_d = np.asarray(x_d, dtype=float)

    def update(self, q, a_meas):
        rb = self.robot
        cmd = np.empty(4)
        raw = np.empty(4)
        for f in range(2):
            q1, q2 = q[2 * f], q[2 * f + 1]
            phi = q1 + SIGN2[f] * q2
            tip = J1[f] + np.array([-L1 * math.cos(q1) - L2 * math.cos(phi), -L1 * math.sin(q1) - L2 * math.sin(phi)])
            jxy = np.array([[L1 * math.sin(q1) + L2 * math.sin(phi), SIGN2[f] * L2 * math.sin(phi)],
                            [-L1 * math.cos(q1) - L2 * math.cos(phi), -SIGN2[f] * L2 * math.cos(phi)]])
            d = tip - rb.object_centre
            u = rb.grasp_axes[f]
            l = np.linalg.norm(d)
            x = np.array([l, math.atan2(u[0] * d[1] - u[1] * d[0], u @ d)])
            jp = np.array([[d[0] / l, d[1] / l], [-d[1] / l**2, d[0] / l**2]])
            j = jp @ jxy
            j_inv = np.linalg.inv(j)
            r = rb.routing[f]
            ka = rb.tendon_stiffness[2 * f:2 * f + 2]
            k_x = j_inv.T @ (r.T @ np.diag(ka) @ r) @ j_inv
            stiffness = np.array([self.k / rb.k_max * k_x[0, 0], k_x[1, 1]])
            error = self.x_d[2 * f:2 * f + 2] - x
            error[1] = math.remainder(error[1], 2 * math.pi)
            tau = j.T @ (stiffness * error)
            qf = q[2 * f:2 * f + 2]
            for i in range(2):
                n = 2 * f + i
                if (q[n] >= rb.joint_upper[n] and tau[i] > 0) or (q[n] <= rb.joint_lower[n] and tau[i] < 0):
                    tau[i] = 0.0
            a_now = r @ qf
            cmd[2 * f:2 * f + 2] = a_now + (self.r_inv_t[f] @ tau) / ka
            raw[2 * f:2 * f + 2] = j_inv.T @ (r.T @ (ka * (a_meas[2 * f:2 * f + 2] - a_now)))
        self.force = self.force + self.alpha * (raw - self.force)
        return np.clip(cmd, rb.actuator_lower, rb.actuator_upper)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--cycles", type=int, default=200_000, help="C++ updates timed")
    parser.add_argument("--numpy-cycles", type=int, default=20_000, help="numpy updates timed")
    args = parser.parse_args()

    robot = scape_robot.load_nufingers()
    dt, tau = 0.002, 0.05
    config = scape_robot.controller_config(robot, dt=dt, force_filter_tau=tau)

    # Agreement on random states near the initial pose.
    rng = np.random.default_rng(0)
    worst_cmd = worst_force = 0.0
    for _ in range(200):
        q = robot.initial_q + rng.uniform(-0.3, 0.3, 4)
        a_meas = np.concatenate([robot.routing[f] @ q[2 * f:2 * f + 2] for f in range(2)]) + rng.uniform(-2e-3, 2e-3, 4)
        cpp = _core.StiffnessController(config)
        ref = NumpyStiffnessController(robot, dt, tau)
        cpp.update(q, a_meas)
        x_d = cpp.task_position + rng.uniform([-0.01, -0.2, -0.01, -0.2], [0.01, 0.2, 0.01, 0.2])
        k, k_lim = rng.uniform(-0.2, 1.2, 2)
        cpp.set_setpoint(x_d, k, k_lim)
        ref.set_setpoint(x_d, k, k_lim)
        ref.update(q, a_meas)
        cmd_cpp = cpp.update(q, a_meas)
        cmd_ref = ref.update(q, a_meas)
        worst_cmd = max(worst_cmd, float(np.max(np.abs(cmd_cpp - cmd_ref))))
        worst_force = max(worst_force, float(np.max(np.abs(cpp.force_estimate - ref.force))))
    if worst_cmd > 1e-12 or worst_force > 1e-9:
        raise SystemExit(f"C++ and numpy disagree: command {worst_cmd:.3e} m, force {worst_force:.3e}")

    q = robot.initial_q.copy()
    a_meas = np.concatenate([robot.routing[f] @ q[2 * f:2 * f + 2] for f in range(2)]) + 1e-3
    cpp = _core.StiffnessController(config)
    cpp.update(q, a_meas)
    x_d = cpp.task_position + np.array([-0.005, 0.05, -0.005, -0.05])
    cpp.set_setpoint(x_d, 0.5, 0.8)
    _core.time_controller_update(cpp, q, a_meas, 10_000)  # warm-up
    cpp_s = min(_core.time_controller_update(cpp, q, a_meas, args.cycles) for _ in range(5))

    ref = NumpyStiffnessController(robot, dt, tau)
    ref.set_setpoint(x_d, 0.5, 0.8)
    for _ in range(200):
        ref.update(q, a_meas)
    best = math.inf
    for _ in range(3):
        start = time.perf_counter()
        for _ in range(args.numpy_cycles):
            ref.update(q, a_meas)
        best = min(best, (time.perf_counter() - start) / args.numpy_cycles)

    print(f"agreement on 200 random states: |d cmd| <= {worst_cmd:.1e} m, |d force| <= {worst_force:.1e}")
    print(f"C++   StiffnessController.update (both fingers): {cpp_s * 1e6:8.3f} us/update "
          f"(timed in C++, best of 5 x {args.cycles})")
    print(f"numpy reference update (both fingers):          {best * 1e6:8.3f} us/update "
          f"(best of 3 x {args.numpy_cycles})")
    print(f"ratio numpy / C++: {best / cpp_s:.0f}x")


if __name__ == "__main__":
    main()
