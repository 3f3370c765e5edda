"""The policy side of a deployment on the robot: one call per policy step turns the C++ loop's
telemetry into the policy's observation and the policy's action into the loop's next set-point."""
from __future__ import annotations

import numpy as np

POLICY_DT = 0.2  # s, the NuFingers environment's step (policy_dt)


class PolicyDriver:
    """The policy side of a deployment, one call per policy step: the observation from the loop's
    telemetry (scape.tasks.nufingers.observation), the policy, the action law, the new set-point
    sent to the loop. scape-deploy and scape-transfer both drive the C++ loop through it."""

    def __init__(self, policy, goal: float):
        from scape import _core

        self.policy = policy
        self.goal = float(goal)
        # a position-control policy sees no [k, k_lim] and acts on [a_l, a_theta] (k stays k_max)
        self.stiffness = policy.metadata.get("control", "stiffness") == "stiffness"
        self.law = _core.ActionLaw(1.0)
        self.law.reset()
        self.q_prev: np.ndarray | None = None
        self.steps = 0

    def step(self, loop, t: dict) -> None:
        from scape.tasks.nufingers.observation import build_observation

        q = np.array(t["q"])
        if self.q_prev is None:
            self.q_prev = q
        obs = build_observation(np.array(t["x"]), q - self.q_prev, t["object_angle"], self.goal,
                                np.array(t["force"]), t["k"], t["k_lim"], 1.0, self.stiffness)
        self.q_prev = q
        action = np.clip(np.asarray(self.policy(obs, np.array([self.goal])), dtype=np.float64), -1.0, 1.0)
        x_d, k, k_lim = self.law.apply(action)
        loop.set_setpoint(list(np.asarray(x_d)), float(k), float(k_lim))
        self.steps += 1
